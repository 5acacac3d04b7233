"""Closed-loop kinematics of the metamorphic arm (paper Sec. 2.2, Eqs. 1-8).

Conventions (checked against Eq. 2; see docs/model.md):

* Frame O1 has its origin at the motor joint A, x horizontal, y up. The base rods are
  l1 (horizontal, pointing -x) and l0 (vertical), so the arm pivot G is at (-l1, l0).
* ``theta0`` is the angle of the arm rod l8 from the DOWNWARD vertical: the rod points along
  ``u(theta0) = (sin theta0, -cos theta0)``; theta0 = 90 deg is horizontal, pointing +x.
* ``theta1`` is the motor crank l2's angle from +x (counter-clockwise positive).
* ``theta2`` is an exterior angle: the coupler l3 points from B to C along
  ``theta1 + theta2 + pi``. The assembly branch keeps ``0 < theta2 < pi``.
* ``theta4`` is the angle of link l7 from the arm: C = P + l7 u(theta0 - theta4), P the end
  of l8. In the arm's own frame (x along the arm, y towards the slider side, which is the
  clockwise side) C sits at (l7 cos theta4, l7 sin theta4) and the slider pin at (l6, l5).

Topology 1 (lifting/descending, the slider held at a stop) fixes theta4: the arm and l7 form
one body and the mechanism is the four-bar ABCG. Topology 2 (grasping/releasing) holds theta0:
l7 swings about P and drives the slider (Eq. 6). Every solve is in closed form (circle
intersections) and vectorised over arrays of theta1.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import brentq

from umlm_ros.model.errors import KinematicsError, OutOfReachError
from umlm_ros.model.parameters import ArmGeometry
from umlm_ros.model.planar import FloatArray, circle_intersection, polar

TWO_PI = 2.0 * math.pi

# Assembly modes (see planar.circle_intersection): C lies to the right of B->G in topology 1
# and to the right of B->P in topology 2. Both give 0 < theta2 < pi and join continuously at
# the switch between topologies (test_arm.py checks it).
LIFTING_BRANCH = -1
GRASPING_BRANCH = -1
# The slider-crank (Eq. 6) works on the branch with the crank end below the slider line.
SLIDER_BRANCH = 1

SERVO_MAX_LEVER = 0.5
"""Largest |d theta0 / d theta1| (motor torque per N*m at the arm pivot) at an end of the
servo range (:meth:`ArmKinematics.servo_range`)."""
SERVO_END_MARGIN = math.radians(1.0)
"""Least distance (rad of theta1) between an end of the servo range and an end of a lifting
interval (:meth:`ArmKinematics.servo_range`)."""


class Topology(IntEnum):
    """The arm's two topologies (Sec. 2.1, Fig. 4)."""

    LIFTING = 1
    """Slider held at a stop, theta4 fixed: four-bar ABCG lifts or lowers the arm."""
    GRASPING = 2
    """theta0 held, the slider travels: six-bar ABCDEF with four-bar EHIJ closes the gripper."""


@dataclass(frozen=True)
class ArmPose:
    """Angles of one or many arm configurations, rad (arrays of equal shape)."""

    theta1: FloatArray
    theta0: FloatArray
    theta2: FloatArray
    theta4: FloatArray


@dataclass(frozen=True)
class ArmRates:
    """Angular velocities, rad/s (Eqs. 3-4); omega4 = 0 in topology 1, omega0 = 0 in 2."""

    omega1: FloatArray
    omega0: FloatArray
    omega2: FloatArray
    omega4: FloatArray


@dataclass(frozen=True)
class ArmAccelerations:
    """Angular accelerations, rad/s^2 (Eq. 5, corrected; lifting form derived likewise)."""

    beta1: FloatArray
    beta0: FloatArray
    beta2: FloatArray
    beta4: FloatArray


def arm_direction(theta0: ArrayLike) -> FloatArray:
    """Return the unit vector of the arm rod, ``(sin theta0, -cos theta0)``."""
    theta0 = np.asarray(theta0, dtype=float)
    return np.stack([np.sin(theta0), -np.cos(theta0)], axis=-1)


def _angle_of_direction(vector: FloatArray) -> FloatArray:
    """Inverse of :func:`arm_direction`: theta with ``vector`` parallel to u(theta)."""
    return np.arctan2(vector[..., 0], -vector[..., 1])


def _solve2(
    m00: FloatArray, m01: FloatArray, m10: FloatArray, m11: FloatArray,
    r0: FloatArray, r1: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Solve the 2x2 systems [[m00, m01], [m10, m11]] x = r by Cramer's rule."""
    det = m00 * m11 - m01 * m10
    return (r0 * m11 - m01 * r1) / det, (m00 * r1 - r0 * m10) / det


class ArmKinematics:
    """Positions, velocities and accelerations of the arm in both topologies.

    Parameters
    ----------
    geometry : ArmGeometry
        Link lengths (m) and slider-stop angles (rad).

    Raises
    ------
    KinematicsError
        If the geometry cannot be assembled over the working range of both topologies.
    """

    def __init__(self, geometry: ArmGeometry) -> None:
        self.geometry = geometry
        g = geometry
        self.pivot_g = np.array([-g.l1, g.l0])
        self._check_slider_crank()
        self.slider_left = float(self.slider_position(g.theta4_left_stop))
        self.slider_stroke = float(self.slider_position(g.theta4_right_stop)) - self.slider_left
        if self.slider_stroke <= 0.0:
            raise KinematicsError(
                "slider travel must grow from arm.theta4_left_stop to arm.theta4_right_stop; "
                f"got a stroke of {self.slider_stroke * 1e3:.3f} mm"
            )
        self._lifting_interval_cache: dict[float, tuple[float, float]] = {}
        self._servo_range: tuple[float, float] | None = None
        self.lifting_interval()  # raises if topology 1 cannot be assembled

    # ------------------------------------------------------------------ slider (Eqs. 6-8)
    def _check_slider_crank(self) -> None:
        g = self.geometry
        toggle = self.slider_toggle_theta4
        if not toggle < g.theta4_right_stop:
            raise KinematicsError(
                f"arm.theta4_right_stop = {math.degrees(g.theta4_right_stop):.3f} deg must "
                f"stay above the slider-crank toggle at {math.degrees(toggle):.3f} deg"
            )
        for name in ("theta4_left_stop", "theta4_right_stop"):
            value = getattr(g, name)
            if abs(g.l7 * math.sin(value) - g.l5) > g.l4:
                raise KinematicsError(
                    f"arm.{name} = {math.degrees(value):.3f} deg: the slider coupler "
                    f"l4 = {g.l4} m cannot reach the slider line (Eq. 6 has no solution)"
                )

    @property
    def slider_toggle_theta4(self) -> float:
        """theta4 (rad) where l7 and l4 align and l6 is largest (slider-crank toggle)."""
        g = self.geometry
        return math.asin(g.l5 / (g.l7 + g.l4))

    def _theta4_checked(self, theta4: ArrayLike) -> FloatArray:
        g = self.geometry
        theta4 = np.asarray(theta4, dtype=float)
        low, high = self.slider_toggle_theta4, math.pi / 2
        bad = ~((theta4 >= low) & (theta4 <= high))
        if np.any(bad):
            raise OutOfReachError(
                "theta4", theta4[bad].flat[0], (low, high), "rad",
                f"of the slider crank (l4 = {g.l4} m, l5 = {g.l5} m, l7 = {g.l7} m)",
            )
        return theta4

    def slider_position(self, theta4: ArrayLike) -> FloatArray:
        """Slider position l6 along the arm from the end of l8, m (Eq. 6)."""
        g = self.geometry
        theta4 = self._theta4_checked(theta4)
        return g.l7 * np.cos(theta4) + np.sqrt(g.l4**2 - (g.l7 * np.sin(theta4) - g.l5) ** 2)

    def slider_velocity(self, theta4: ArrayLike, omega4: ArrayLike) -> FloatArray:
        """Slider velocity dl6/dt, m/s (Eq. 7)."""
        g = self.geometry
        theta4 = self._theta4_checked(theta4)
        c = g.l5 - g.l7 * np.sin(theta4)
        root = np.sqrt(g.l4**2 - c**2)
        return np.asarray(omega4) * (-g.l7 * np.sin(theta4) + c * g.l7 * np.cos(theta4) / root)

    def slider_acceleration(
        self, theta4: ArrayLike, omega4: ArrayLike, beta4: ArrayLike
    ) -> FloatArray:
        """Slider acceleration d2l6/dt2, m/s^2 (Eq. 8, with a, b, c as in the paper)."""
        g = self.geometry
        theta4 = self._theta4_checked(theta4)
        omega4 = np.asarray(omega4, dtype=float)
        beta4 = np.asarray(beta4, dtype=float)
        a = np.cos(theta4) ** 2
        c = g.l5 - g.l7 * np.sin(theta4)
        b = 1.0 - c**2 / g.l4**2
        return (
            -g.l7 * (beta4 * np.sin(theta4) + omega4**2 * np.cos(theta4))
            + c / np.sqrt(b) * g.l7 * (beta4 * np.cos(theta4) - omega4**2 * np.sin(theta4)) / g.l4
            - a / np.sqrt(b) * g.l7**2 * omega4**2 / g.l4 * (1.0 + c**2 / (b * g.l4**2))
        )

    def slider_travel(self, theta4: ArrayLike) -> FloatArray:
        """Slider travel from its left stop, m (0 at theta4_left_stop, grows as theta4 falls)."""
        return self.slider_position(theta4) - self.slider_left

    def theta4_from_slider_travel(self, slider_travel: ArrayLike) -> FloatArray:
        """Inverse of :meth:`slider_travel` on the working branch (closed form), rad."""
        g = self.geometry
        travel = np.asarray(slider_travel, dtype=float)
        top = float(self.slider_position(self.slider_toggle_theta4)) - self.slider_left
        bad = ~((travel >= -1e-12) & (travel <= top))
        if np.any(bad):
            raise OutOfReachError("slider_travel", travel[bad].flat[0], (0.0, top), "m")
        position = self.slider_left + travel
        pin = np.stack([position, np.full_like(position, g.l5)], axis=-1)
        crank_end, _ = circle_intersection(np.zeros_like(pin), g.l7, pin, g.l4, SLIDER_BRANCH)
        # Toggle point: both intersections coincide; clip rounding there.
        return np.arctan2(crank_end[..., 1], crank_end[..., 0])

    # -------------------------------------------------------------------- loop closure
    def loop_residual(self, pose: ArmPose) -> FloatArray:
        """Residual of Eq. 2 (left minus right side), m, shape (..., 2)."""
        g = self.geometry
        t1, t0, t2, t4 = pose.theta1, pose.theta0, pose.theta2, pose.theta4
        rx = (
            g.l2 * np.cos(t1) - g.l3 * np.cos(t1 + t2) - g.l7 * np.sin(t0 - t4)
            + g.l1 - g.l8 * np.sin(t0)
        )
        ry = (
            g.l2 * np.sin(t1) - g.l3 * np.sin(t1 + t2) + g.l7 * np.cos(t0 - t4)
            - g.l0 + g.l8 * np.cos(t0)
        )
        return np.stack([rx, ry], axis=-1)

    def points(self, pose: ArmPose) -> dict[str, FloatArray]:
        """Joint positions in O1, m: A, B, C, G, P (end of l8) and the slider pin S."""
        g = self.geometry
        u = arm_direction(pose.theta0)
        side = -np.stack([np.cos(pose.theta0), np.sin(pose.theta0)], axis=-1)  # slider side
        b = polar(pose.theta1, g.l2)
        p = self.pivot_g + g.l8 * u
        c = p + g.l7 * arm_direction(pose.theta0 - pose.theta4)
        slider = p + self.slider_position(pose.theta4)[..., None] * u + g.l5 * side
        return {
            "A": np.zeros_like(b), "B": b, "C": c, "G": np.broadcast_to(self.pivot_g, b.shape),
            "P": p, "slider": slider,
        }

    def _theta2(self, theta1: FloatArray, b: FloatArray, c: FloatArray) -> FloatArray:
        direction = np.arctan2(-(c[..., 1] - b[..., 1]), -(c[..., 0] - b[..., 0]))
        return np.mod(direction - theta1, TWO_PI)

    # ------------------------------------------------------------------ topology 1
    def _lifting_rocker(self, theta4: float) -> tuple[float, float]:
        """Radius |GC| and angle delta with GC = r u(theta0 - delta) when theta4 is fixed."""
        g = self.geometry
        along = g.l8 + g.l7 * math.cos(theta4)
        across = g.l7 * math.sin(theta4)
        return math.hypot(along, across), math.atan2(across, along)

    def _lifting_raw(self, theta1: FloatArray, theta4: float) -> tuple[ArmPose, FloatArray]:
        g = self.geometry
        radius, delta = self._lifting_rocker(theta4)
        b = polar(theta1, g.l2)
        c, exists = circle_intersection(b, g.l3, self.pivot_g, radius, LIFTING_BRANCH)
        theta0 = _angle_of_direction(c - self.pivot_g) + delta
        theta2 = self._theta2(theta1, b, c)
        valid = exists & (theta2 > 0.0) & (theta2 < math.pi)
        pose = ArmPose(theta1, theta0, theta2, np.full_like(theta1, theta4))
        return pose, valid

    def lifting_interval(self, theta4: float | None = None) -> tuple[float, float]:
        """Reachable theta1 interval (rad) of topology 1 with theta4 fixed.

        Each end is either a rocker extreme (crank and coupler aligned, theta2 = 0 or pi, where
        theta0 turns back) or a dead point of the crank (coupler and rocker aligned, where the
        loop stops closing); between them theta0 falls monotonically as theta1 rises
        (Fig. 3b). With the paper's lengths and l7 = l8 = 200 mm that is theta2 = pi at
        55.9 deg and the dead point at 276.7 deg. The left stop's theta4 is the default.
        """
        theta4 = self.geometry.theta4_left_stop if theta4 is None else float(theta4)
        if theta4 not in self._lifting_interval_cache:
            g = self.geometry
            radius, _ = self._lifting_rocker(theta4)
            candidates = self._alignment_angles(self.pivot_g, radius)
            candidates += self._tangency_angles(self.pivot_g, radius)
            interval = self._largest_valid_arc(
                candidates, lambda t: self._lifting_raw(t, theta4)[1],
                f"topology 1 (arm.theta4 = {math.degrees(theta4):.3f} deg, l7 = {g.l7} m, "
                f"l8 = {g.l8} m)",
            )
            self._lifting_interval_cache[theta4] = interval
        return self._lifting_interval_cache[theta4]

    def solve_lifting(self, theta1: ArrayLike, theta4: float | None = None) -> ArmPose:
        """Topology 1: theta0 and theta2 from theta1 with theta4 fixed (Eq. 2).

        Parameters
        ----------
        theta1 : float or array, rad
            Motor angle; wrapped into the reachable interval's 2 pi window.
        theta4 : float, rad, optional
            The fixed theta4 (default: slider at its left stop).

        Raises
        ------
        OutOfReachError
            If any theta1 lies outside :meth:`lifting_interval`; the message gives it.
        """
        theta4 = self.geometry.theta4_left_stop if theta4 is None else float(theta4)
        interval = self.lifting_interval(theta4)
        context = f"of topology 1 at theta4 = {math.degrees(theta4):.3f} deg"
        theta1 = self._wrap_checked(theta1, interval, context)
        pose, _ = self._lifting_raw(theta1, theta4)
        return self._checked(pose, interval, context)

    def servo_range(self) -> tuple[float, float]:
        """Return the theta1 interval (rad) the motor may be commanded to, in both topologies.

        It lies inside the lifting interval at both slider stops and ends before any pose the
        motor cannot leave. The motor's lever on the arm is the velocity ratio
        ``r = |d theta0 / d theta1|`` of topology 1 (Eq. 3 with omega1 = 1); by virtual work
        it is also the motor torque needed per N*m of load at the arm pivot G (gravity and
        the pivot's friction). Two criteria give the ends:

        1. **Torque** (an end at a dead point of the crank, where coupler and rocker align
           and r grows without bound: the high end at the left stop, 276.686 deg). The range
           ends where r falls to :data:`SERVO_MAX_LEVER` = 0.5: the motor needs at most
           0.5 N*m per N*m at G to lift the arm out. That is 275.079 deg, 1.608 deg
           (0.0281 rad) before the dead point, with the transmission angle (coupler to
           rocker) 173.0 deg. In the simulator (60 N*m motor, 55 N*m dry friction at G) the
           arm jammed at 4.821 rad (r = 1.08, 276.2 deg): lifting it out needed about
           82 N*m. At r = 0.5 it needs about 38 N*m, under two thirds of the motor's peak
           (docs/simulation.md, "The servo range"). The lift never needs r above 0.429,
           its hump at 109.5 deg, so the cap cuts only next to the dead point.
        2. **Margin** (every end): each end stays :data:`SERVO_END_MARGIN` = 1 deg inside
           both lifting intervals. At a rocker extreme (crank and coupler aligned: the low
           ends, and the high end at the right stop) r falls to 0. The motor can always
           leave such a pose, but past it theta2 leaves (0, pi), and with it the model's
           branch. theta0 hardly moves there (0.005 deg over the last degree at the low end),
           so the margin costs no reach.

        With the configured geometry the range is [56.908, 275.079] deg (0.993239 to
        4.801031 rad). At the left stop theta0 runs from 85.920 to 39.820 deg.

        Returns
        -------
        low, high : float, rad
            The ends of the range; ``low < high``, both in the lifting intervals' 2 pi window.

        Raises
        ------
        KinematicsError
            If no theta1 meets both criteria at both stops.
        """
        if self._servo_range is None:
            g = self.geometry
            ranges = [self._servo_interval(stop)
                      for stop in (g.theta4_left_stop, g.theta4_right_stop)]
            low = max(start for start, _ in ranges)
            high = min(stop for _, stop in ranges)
            if not low < high:
                raise KinematicsError(
                    "the servo ranges at the two slider stops do not overlap: "
                    + ", ".join(f"[{math.degrees(a):.3f}, {math.degrees(b):.3f}] deg"
                                for a, b in ranges)
                )
            self._servo_range = (low, high)
        return self._servo_range

    def _lifting_lever(self, theta1: ArrayLike, theta4: float) -> FloatArray:
        """|d theta0 / d theta1| of topology 1 at fixed theta4 (Eq. 3 with omega1 = 1)."""
        pose = self.solve_lifting(theta1, theta4)
        return np.abs(self.velocities(pose, 1.0, Topology.LIFTING).omega0)

    def _servo_interval(self, theta4: float) -> tuple[float, float]:
        """Return the servo range at one slider stop (criteria in :meth:`servo_range`), rad.

        Each end moves in by the margin and, where the lever exceeds the cap all the way
        to the end (a dead point), further in to where it falls to the cap.
        """
        low, high = self.lifting_interval(theta4)
        start, stop = float(low) + SERVO_END_MARGIN, float(high) - SERVO_END_MARGIN
        if not start < stop:
            raise KinematicsError(
                f"the lifting interval of topology 1 at theta4 = {math.degrees(theta4):.3f} "
                f"deg is shorter than twice the servo's end margin"
            )
        grid = np.linspace(start, stop, 4001)
        within = self._lifting_lever(grid, theta4) <= SERVO_MAX_LEVER
        if not np.any(within):
            raise KinematicsError(
                f"|d theta0 / d theta1| exceeds the servo's cap {SERVO_MAX_LEVER} everywhere "
                f"in topology 1 at theta4 = {math.degrees(theta4):.3f} deg"
            )

        def excess(t: float) -> float:
            return float(self._lifting_lever(t, theta4)) - SERVO_MAX_LEVER

        first, last = int(np.argmax(within)), int(within.size - 1 - np.argmax(within[::-1]))
        if first > 0:  # over the cap from the low end up to grid[first]
            start = float(brentq(excess, grid[first - 1], grid[first], xtol=1e-12))
        if last < within.size - 1:
            stop = float(brentq(excess, grid[last], grid[last + 1], xtol=1e-12))
        return start, stop

    # ------------------------------------------------------------------ topology 2
    def _grasping_raw(self, theta1: FloatArray, theta0: float) -> tuple[ArmPose, FloatArray]:
        g = self.geometry
        p = self.pivot_g + g.l8 * arm_direction(theta0)
        b = polar(theta1, g.l2)
        c, exists = circle_intersection(b, g.l3, p, g.l7, GRASPING_BRANCH)
        theta4 = theta0 - _angle_of_direction(c - p)
        theta4 = np.mod(theta4 + math.pi, TWO_PI) - math.pi
        theta2 = self._theta2(theta1, b, c)
        valid = (
            exists & (theta2 > 0.0) & (theta2 < math.pi)
            & (theta4 >= g.theta4_right_stop - 1e-12) & (theta4 <= g.theta4_left_stop + 1e-12)
        )
        return ArmPose(theta1, np.full_like(theta1, theta0), theta2, theta4), valid

    def grasping_interval(self, theta0: float) -> tuple[float, float]:
        """Reachable theta1 interval (rad) of topology 2 with theta0 held.

        Its ends put the slider at its two stops (theta4 = theta4_left_stop and
        theta4_right_stop), unless the loop cannot be assembled before that.
        """
        g = self.geometry
        theta0 = float(theta0)
        p = self.pivot_g + g.l8 * arm_direction(theta0)
        candidates = self._alignment_angles(p, g.l7) + self._tangency_angles(p, g.l7)
        for stop in (g.theta4_left_stop, g.theta4_right_stop):
            c = p + g.l7 * arm_direction(theta0 - stop)
            for branch in (1, -1):
                b, exists = circle_intersection(np.zeros(2), g.l2, c, g.l3, branch)
                if exists:
                    candidates.append(float(np.arctan2(b[1], b[0])))
        return self._largest_valid_arc(
            candidates, lambda t: self._grasping_raw(t, theta0)[1],
            f"of topology 2 at theta0 = {math.degrees(theta0):.3f} deg",
        )

    def solve_grasping(self, theta1: ArrayLike, theta0: float) -> ArmPose:
        """Topology 2: theta4 and theta2 from theta1 with theta0 held (Eq. 2).

        Raises
        ------
        OutOfReachError
            If any theta1 lies outside :meth:`grasping_interval` (the slider stops).
        """
        interval = self.grasping_interval(theta0)
        context = f"of topology 2 at theta0 = {math.degrees(theta0):.3f} deg"
        theta1 = self._wrap_checked(theta1, interval, context)
        pose, _ = self._grasping_raw(theta1, float(theta0))
        return self._checked(pose, interval, context)

    # ------------------------------------------------------------------ rates
    def velocities(self, pose: ArmPose, omega1: ArrayLike, topology: Topology) -> ArmRates:
        """Angular velocities from omega1 (rad/s): Eq. 3 (topology 1) or Eq. 4 (topology 2)."""
        g = self.geometry
        t1, t0, t2, t4 = pose.theta1, pose.theta0, pose.theta2, pose.theta4
        omega1 = np.broadcast_to(np.asarray(omega1, dtype=float), np.shape(t1))
        s1, c1 = np.sin(t1), np.cos(t1)
        s12, c12 = np.sin(t1 + t2), np.cos(t1 + t2)
        s04, c04 = np.sin(t0 - t4), np.cos(t0 - t4)
        rhs0 = (-g.l2 * s1 + g.l3 * s12) * omega1
        rhs1 = (g.l2 * c1 - g.l3 * c12) * omega1
        zero = np.zeros_like(omega1)
        if topology == Topology.LIFTING:
            omega0, omega2 = _solve2(
                g.l7 * c04 + g.l8 * np.cos(t0), -g.l3 * s12,
                g.l7 * s04 + g.l8 * np.sin(t0), g.l3 * c12, rhs0, rhs1,
            )
            return ArmRates(omega1, omega0, omega2, zero)
        omega2, omega4 = _solve2(-g.l3 * s12, -g.l7 * c04, g.l3 * c12, -g.l7 * s04, rhs0, rhs1)
        return ArmRates(omega1, zero, omega2, omega4)

    def accelerations(
        self, pose: ArmPose, rates: ArmRates, topology: Topology, beta1: ArrayLike = 0.0
    ) -> ArmAccelerations:
        """Angular accelerations, rad/s^2, from the second derivative of Eq. 2.

        Topology 2 is the paper's Eq. 5 with its first right-hand vector corrected (errata:
        row x reads -l2 w1 cos t1 + l3 (w1 + w2) cos(t1 + t2)); topology 1 is derived the
        same way from Eq. 3. ``beta1`` defaults to 0, the paper's constant motor speed.
        """
        g = self.geometry
        t1, t0, t2, t4 = pose.theta1, pose.theta0, pose.theta2, pose.theta4
        w1, w0, w2, w4 = rates.omega1, rates.omega0, rates.omega2, rates.omega4
        beta1 = np.broadcast_to(np.asarray(beta1, dtype=float), np.shape(t1))
        s1, c1 = np.sin(t1), np.cos(t1)
        s12, c12 = np.sin(t1 + t2), np.cos(t1 + t2)
        s04, c04 = np.sin(t0 - t4), np.cos(t0 - t4)
        s0, c0 = np.sin(t0), np.cos(t0)
        w12, w04 = w1 + w2, w0 - w4
        rx = (
            -g.l2 * c1 * w1**2 - g.l2 * s1 * beta1 + g.l3 * c12 * w12**2 + g.l3 * s12 * beta1
            + g.l7 * s04 * w04**2 + g.l8 * s0 * w0**2
        )
        ry = (
            -g.l2 * s1 * w1**2 + g.l2 * c1 * beta1 + g.l3 * s12 * w12**2 - g.l3 * c12 * beta1
            - g.l7 * c04 * w04**2 - g.l8 * c0 * w0**2
        )
        zero = np.zeros_like(beta1)
        if topology == Topology.LIFTING:
            beta0, beta2 = _solve2(
                g.l7 * c04 + g.l8 * c0, -g.l3 * s12, g.l7 * s04 + g.l8 * s0, g.l3 * c12, rx, ry
            )
            return ArmAccelerations(beta1, beta0, beta2, zero)
        beta2, beta4 = _solve2(-g.l3 * s12, -g.l7 * c04, g.l3 * c12, -g.l7 * s04, rx, ry)
        return ArmAccelerations(beta1, zero, beta2, beta4)

    # ------------------------------------------------------------------ intervals
    def _alignment_angles(self, center: FloatArray, radius: float) -> list[float]:
        """theta1 where crank and coupler align (theta2 = 0 or pi) with C on the circle."""
        g = self.geometry
        out: list[float] = []
        for reach, sign in ((g.l2 + g.l3, 1.0), (abs(g.l3 - g.l2), math.copysign(1, g.l2 - g.l3))):
            for branch in (1, -1):
                c, exists = circle_intersection(np.zeros(2), reach, center, radius, branch)
                if exists:
                    out.append(float(np.arctan2(sign * c[1], sign * c[0])))
        return out

    def _tangency_angles(self, center: FloatArray, radius: float) -> list[float]:
        """theta1 where coupler and rocker align (the circles about B and the pivot touch)."""
        g = self.geometry
        out: list[float] = []
        for reach in (g.l3 + radius, abs(g.l3 - radius)):
            for branch in (1, -1):
                b, exists = circle_intersection(np.zeros(2), g.l2, center, reach, branch)
                if exists:
                    out.append(float(np.arctan2(b[1], b[0])))
        return out

    @staticmethod
    def _largest_valid_arc(
        candidates: list[float], is_valid: Callable[[FloatArray], FloatArray], context: str
    ) -> tuple[float, float]:
        """Return the longest run of valid arcs of theta1 between candidate ends.

        Candidates are every angle where the solution can change validity (alignments,
        tangencies, stops) on either assembly branch; some are events of the other branch
        only, so neighbouring valid arcs are merged.
        """
        ends = np.unique(np.mod(np.asarray(candidates, dtype=float), TWO_PI))
        if ends.size == 0:
            if np.all(is_valid(np.linspace(0.0, TWO_PI, 721))):
                return 0.0, TWO_PI
            raise KinematicsError(f"the arm cannot be assembled {context}")
        starts = ends
        stops = np.append(ends[1:], ends[0] + TWO_PI)
        valid = is_valid(starts + 0.5 * (stops - starts))
        if not np.any(valid):
            raise KinematicsError(f"the arm cannot be assembled on its working branch {context}")
        if np.all(valid):
            return 0.0, TWO_PI
        # Rotate so that the list starts after an invalid arc, then collect runs.
        first = int(np.argmin(valid)) + 1
        order = [(i + first) % valid.size for i in range(valid.size)]
        best: tuple[float, float] = (0.0, -1.0)
        run_start: float | None = None
        offset = 0.0
        previous_stop = None
        for index in order:
            start, stop = starts[index] + offset, stops[index] + offset
            if previous_stop is not None and start < previous_stop - 1e-12:
                offset += TWO_PI
                start, stop = start + TWO_PI, stop + TWO_PI
            previous_stop = stop
            if valid[index]:
                run_start = start if run_start is None else run_start
                if stop - run_start > best[1] - best[0]:
                    best = (run_start, stop)
            else:
                run_start = None
        low = float(np.mod(best[0], TWO_PI))
        return low, low + (best[1] - best[0])

    @staticmethod
    def _checked(pose: ArmPose, interval: tuple[float, float], context: str) -> ArmPose:
        """Return ``pose`` if every sample is finite, else raise (never hand out NaN)."""
        finite = np.isfinite(pose.theta0) & np.isfinite(pose.theta2) & np.isfinite(pose.theta4)
        if not np.all(finite):
            raise OutOfReachError(
                "theta1", np.asarray(pose.theta1)[~finite].flat[0], interval, "rad",
                context + " (the loop does not close there)",
            )
        return pose

    @staticmethod
    def _wrap_checked(
        theta1: ArrayLike, interval: tuple[float, float], context: str
    ) -> FloatArray:
        low, high = interval
        theta1 = np.asarray(theta1, dtype=float)
        wrapped = low + np.mod(theta1 - low, TWO_PI)
        # Accept the ends up to rounding.
        wrapped = np.where(np.abs(wrapped - low - TWO_PI) < 1e-12, low, wrapped)
        bad = ~(wrapped <= high + 1e-12)
        if np.any(bad):
            raise OutOfReachError("theta1", theta1[bad].flat[0], interval, "rad", context)
        return np.minimum(wrapped, high)
