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
l7 swings about P and drives the slider (Eq. 6). It starts from the pre-grasp pose (the
descent's pose at that theta0) and is solved on the assembly branch through it; near the bottom
of the descent that is the other branch, and no grasp reaches the right stop there
(docs/model.md, "Reachable intervals"). Every solve is in closed form (circle intersections)
and vectorised over arrays of theta1.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum, IntEnum

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import brentq

from umlm_ros.model.errors import KinematicsError, OutOfReachError
from umlm_ros.model.parameters import ArmGeometry
from umlm_ros.model.planar import FloatArray, circle_intersection, cross, polar

TWO_PI = 2.0 * math.pi

# Assembly mode of topology 1 (see planar.circle_intersection): C lies to the right of B->G,
# which gives 0 < theta2 < pi. Topology 2 has no fixed mode: it takes the one through the
# pre-grasp pose at the held theta0 (ArmKinematics.grasping_branch), so that both topologies
# share that pose. C is to the right of B->P (-1) over most of the descent and to the left
# (+1) near its bottom, past the pose where B, C and P align (test_arm.py checks both).
LIFTING_BRANCH = -1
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


class GraspEnd(Enum):
    """What ends topology 2's motion from the pre-grasp pose towards the slider's right stop."""

    RIGHT_STOP = "the slider's right stop"
    ALIGNMENT = "an alignment of crank l2 and coupler l3 (theta2 = 0 or 180 deg)"
    DEAD_POINT = "a dead point (coupler l3 and rocker l7 aligned)"
    NO_MOTION = "no motion: the slider cannot leave its left stop"


@dataclass(frozen=True)
class GraspReach:
    """How far topology 2 takes the slider from the pre-grasp pose at one held theta0.

    Attributes
    ----------
    theta0 : float, rad
        The held arm angle.
    pregrasp_theta1 : float, rad
        Motor angle of the pre-grasp pose (the descent's pose at theta0, left stop).
    branch : int
        Assembly mode through the pre-grasp pose (+1: C left of B -> P, -1: right).
    theta1_falls : bool
        Whether theta4 falls (the slider moves towards its right stop) as theta1 falls.
    theta1_end : float, rad
        Where that motion ends (pregrasp_theta1 if it cannot start).
    theta4_end : float, rad
        The smallest theta4 it reaches: theta4_right_stop when a grasp exists.
    end : GraspEnd
        What ends it.
    """

    theta0: float
    pregrasp_theta1: float
    branch: int
    theta1_falls: bool
    theta1_end: float
    theta4_end: float
    end: GraspEnd

    @property
    def grasps(self) -> bool:
        """True if the motor, turning theta1 down, takes the slider to its right stop."""
        return self.end is GraspEnd.RIGHT_STOP and self.theta1_falls

    def describe(self) -> str:
        """One sentence on the motion from the pre-grasp pose (for error messages)."""
        where = (
            f"from the pre-grasp pose theta1 = {math.degrees(self.pregrasp_theta1):.3f} deg "
            f"(branch {self.branch:+d})"
        )
        if self.end is GraspEnd.NO_MOTION:
            return f"{where} the slider cannot leave its left stop"
        reached = (
            f"theta4 falls to {math.degrees(self.theta4_end):.3f} deg, at theta1 = "
            f"{math.degrees(self.theta1_end):.3f} deg, where it meets {self.end.value}"
        )
        if self.theta1_falls:
            return f"{where} {reached}"
        return (
            f"{where} theta4 falls only while theta1 rises (the pre-grasp pose is past "
            f"topology 2's dead point), and {reached}"
        )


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
        self._grasp_reach_cache: dict[float, GraspReach] = {}
        self._grasping_theta0_interval: tuple[float, float] | None = None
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

    def points(
        self, pose: ArmPose, slider_travel: ArrayLike | None = None
    ) -> dict[str, FloatArray]:
        """Joint positions in O1, m: A, B, C, G, P (end of l8) and the slider pin S.

        C is the end of l7 (from theta0 and theta4). The slider pin sits at l6 along the arm
        from P: Eq. 6's l6 for theta4, or, with ``slider_travel`` (m, from the left stop), the
        measured ``slider_left + slider_travel``, which a measured state gives without the
        loop closure (the two agree where the slider crank's loop is closed).
        """
        g = self.geometry
        u = arm_direction(pose.theta0)
        side = -np.stack([np.cos(pose.theta0), np.sin(pose.theta0)], axis=-1)  # slider side
        b = polar(pose.theta1, g.l2)
        p = self.pivot_g + g.l8 * u
        c = p + g.l7 * arm_direction(pose.theta0 - pose.theta4)
        if slider_travel is None:
            l6 = self.slider_position(pose.theta4)
        else:
            l6 = self.slider_left + np.asarray(slider_travel, dtype=float)
        slider = p + np.asarray(l6)[..., None] * u + g.l5 * side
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
    def pregrasp_theta1(self, theta0: float) -> float:
        """theta1 (rad) at which the descent (topology 1, left stop) reaches ``theta0``.

        This is the pre-grasp pose from which topology 2 starts with theta0 held. Closed form:
        C = P + l7 u(theta0 - theta4_left_stop) is known, and B lies on the circles of radius
        l2 about A and l3 about C; of the two, the one that topology 1's branch gives back.

        Parameters
        ----------
        theta0 : float, rad
            Held arm angle.

        Raises
        ------
        OutOfReachError
            If theta0 lies outside the descent's theta0 range (topology 1 at the left stop).
        """
        g = self.geometry
        theta0 = float(theta0)
        low, high = self.lifting_interval()
        radius, _ = self._lifting_rocker(g.theta4_left_stop)
        c = self.pivot_g + g.l8 * arm_direction(theta0) + g.l7 * arm_direction(
            theta0 - g.theta4_left_stop
        )
        best: tuple[float, float] | None = None  # (distance of C, theta1)
        for branch in (1, -1):
            b, exists = circle_intersection(np.zeros(2), g.l2, c, g.l3, branch)
            if not exists:
                continue
            theta1 = low + float(np.mod(np.arctan2(b[1], b[0]) - low, TWO_PI))
            if theta1 > high + 1e-9 and theta1 - TWO_PI > low - 1e-9:
                theta1 -= TWO_PI  # just below the interval's low end, by rounding
            if not low - 1e-9 <= theta1 <= high + 1e-9:
                continue
            theta1 = min(max(theta1, low), high)
            lifted, _ = self._lifting_raw(np.array(theta1), g.theta4_left_stop)
            # With theta4 fixed, C turns about G with theta0: |GC| |d theta0| is C's distance.
            turn = float(np.mod(lifted.theta0 - theta0 + math.pi, TWO_PI)) - math.pi
            distance = radius * abs(turn)
            if best is None or distance < best[0]:
                best = (distance, theta1)
        # The other B gives another C, far away unless both coincide; near a dead point of
        # topology 1 the C solved back from theta1 carries an error of order sqrt(rounding).
        if best is None or not best[0] <= 1e-6:
            ends = self.solve_lifting(np.array([high, low])).theta0  # theta0 falls
            raise OutOfReachError(
                "theta0", theta0, (float(ends[0]), float(ends[1])), "rad",
                "of the descent (topology 1 at theta4 = "
                f"{math.degrees(g.theta4_left_stop):.3f} deg): no pre-grasp pose",
            )
        return best[1]

    def grasping_branch(self, theta0: float) -> int:
        """Assembly mode of topology 2 at held ``theta0``: +1 or -1 (planar.circle_intersection).

        The one whose C, intersected with the circle of radius l7 about P, is the pre-grasp
        pose's C (left (+1) or right (-1) of B -> P). It changes where the pre-grasp pose is a
        dead point of topology 2 (l3 and l7 aligned): at theta0 = 41.636 deg with the
        configured geometry, below which it is +1.

        Raises
        ------
        OutOfReachError
            If theta0 has no pre-grasp pose (:meth:`pregrasp_theta1`).
        """
        return self.grasp_reach(theta0).branch

    def _grasping_raw(
        self, theta1: FloatArray, theta0: float, branch: int
    ) -> tuple[ArmPose, FloatArray]:
        g = self.geometry
        p = self.pivot_g + g.l8 * arm_direction(theta0)
        b = polar(theta1, g.l2)
        c, exists = circle_intersection(b, g.l3, p, g.l7, branch)
        theta4 = theta0 - _angle_of_direction(c - p)
        theta4 = np.mod(theta4 + math.pi, TWO_PI) - math.pi
        theta2 = self._theta2(theta1, b, c)
        valid = (
            exists & (theta2 > 0.0) & (theta2 < math.pi)
            & (theta4 >= g.theta4_right_stop - 1e-12) & (theta4 <= g.theta4_left_stop + 1e-12)
        )
        return ArmPose(theta1, np.full_like(theta1, theta0), theta2, theta4), valid

    def _grasp_events(self, theta0: float) -> FloatArray:
        """theta1 where topology 2's validity can change at theta0, on either branch.

        The same events as :meth:`_alignment_angles` and :meth:`_tangency_angles` about P
        plus the two stops, as one batch of circle intersections (circle of radius r about A
        with a circle about ``center``): crank and coupler aligned (|AC| = l2 + l3 or
        |l3 - l2|, C on the circle of radius l7 about P), coupler and rocker aligned (|PB| =
        l3 + l7 or |l3 - l7|) and the slider at a stop (C fixed, |BC| = l3).
        """
        g = self.geometry
        p = self.pivot_g + g.l8 * arm_direction(theta0)
        stops = p + g.l7 * arm_direction(
            theta0 - np.array([g.theta4_left_stop, g.theta4_right_stop])
        )
        centers = np.concatenate([np.stack([p] * 4), stops])
        radius_about_a = np.array([g.l2 + g.l3, abs(g.l3 - g.l2), g.l2, g.l2, g.l2, g.l2])
        radius_about_center = np.array(
            [g.l7, g.l7, g.l3 + g.l7, abs(g.l3 - g.l7), g.l3, g.l3]
        )
        # An alignment's point is C; the crank points along it, or against it if l3 > l2.
        towards_b = np.array([1.0, math.copysign(1.0, g.l2 - g.l3), 1.0, 1.0, 1.0, 1.0])
        angles = []
        for branch in (1, -1):
            point, exists = circle_intersection(
                np.zeros_like(centers), radius_about_a, centers, radius_about_center, branch
            )
            point = towards_b[:, None] * point
            angles.append(np.arctan2(point[exists, 1], point[exists, 0]))
        return np.concatenate(angles)

    def _grasp_run(
        self, theta0: float, start: float, branch: int, direction: int, events: FloatArray
    ) -> float:
        """Length (rad) of the valid run of topology 2 from ``start`` in ``direction``.

        The arcs between the events (the first one from ``start``) are valid up to the
        first whose midpoint is not; 0 if the first arc is invalid already.
        """
        steps = np.unique(np.mod(direction * (events - start), TWO_PI))
        steps = np.append(steps[steps > 1e-12], TWO_PI)
        middles = start + direction * 0.5 * (np.append(0.0, steps[:-1]) + steps)
        valid = self._grasping_raw(middles, theta0, branch)[1]
        invalid = np.flatnonzero(~valid)
        count = int(invalid[0]) if invalid.size else steps.size
        return float(steps[count - 1]) if count > 0 else 0.0

    def grasp_reach(self, theta0: float) -> GraspReach:
        """How far topology 2 takes the slider from the pre-grasp pose at held theta0.

        On the branch through the pre-grasp pose, the motion is followed from
        :meth:`pregrasp_theta1` in the direction of theta1 in which theta4 falls, from event to
        event (stops, alignments, dead points; closed form), until the slider reaches its
        right stop or the loop stops it. Cached per theta0.

        Raises
        ------
        OutOfReachError
            If theta0 has no pre-grasp pose (:meth:`pregrasp_theta1`).
        """
        theta0 = float(theta0)
        cached = self._grasp_reach_cache.get(theta0)
        if cached is not None:
            return cached
        if len(self._grasp_reach_cache) > 4096:
            self._grasp_reach_cache.clear()
        g = self.geometry
        pregrasp = self.pregrasp_theta1(theta0)
        b = polar(pregrasp, g.l2)
        p = self.pivot_g + g.l8 * arm_direction(theta0)
        c = p + g.l7 * arm_direction(theta0 - g.theta4_left_stop)
        side = float(cross(p - b, c - b)) / (g.l3 * float(np.linalg.norm(p - b)))
        # At a dead point of topology 2 (side ~ 0) both branches pass through the pose.
        branches = (1 if side > 0.0 else -1,) if abs(side) > 1e-9 else (-1, 1)
        events = self._grasp_events(theta0)
        reaches = [self._follow_grasp(theta0, pregrasp, branch, events) for branch in branches]
        reach = next((r for r in reaches if r.grasps), reaches[0])
        self._grasp_reach_cache[theta0] = reach
        return reach

    def _follow_grasp(
        self, theta0: float, pregrasp: float, branch: int, events: FloatArray
    ) -> GraspReach:
        g = self.geometry
        direction = -1
        run = self._grasp_run(theta0, pregrasp, branch, direction, events)
        if run == 0.0:
            direction = 1
            run = self._grasp_run(theta0, pregrasp, branch, direction, events)
        if run == 0.0:
            return GraspReach(theta0, pregrasp, branch, True, pregrasp,
                              g.theta4_left_stop, GraspEnd.NO_MOTION)
        theta1_end = pregrasp + direction * run
        end, _ = self._grasping_raw(np.array(theta1_end), theta0, branch)
        if np.isfinite(end.theta4) and abs(float(end.theta4) - g.theta4_right_stop) <= 1e-9:
            kind = GraspEnd.RIGHT_STOP
        else:
            # A dead point is a tangency: evaluate just inside the run to stay off NaN.
            end, _ = self._grasping_raw(
                np.array(pregrasp + direction * run * (1.0 - 1e-9)), theta0, branch
            )
            aligned = abs(math.sin(float(end.theta2))) < 1e-4
            kind = GraspEnd.ALIGNMENT if aligned else GraspEnd.DEAD_POINT
        return GraspReach(theta0, pregrasp, branch, direction < 0, theta1_end,
                          float(end.theta4), kind)

    def grasping_theta0_interval(self) -> tuple[float, float]:
        """theta0 interval (rad) of the descent in which a grasp reaches the right stop.

        Found by scanning the descent's pre-grasp poses (91 theta1 samples over
        :meth:`lifting_interval`) and bisecting each end to 1e-11 rad of theta1; the longest
        run is returned (a run shorter than the scan's spacing would be missed). With the
        configured geometry it is [41.636, 81.668] deg. Computed once, on first use.

        Raises
        ------
        KinematicsError
            If no pre-grasp pose of the descent has a grasp.
        """
        if self._grasping_theta0_interval is None:
            low, high = self.lifting_interval()

            def exists(theta1: float) -> bool:
                theta0 = float(self.solve_lifting(theta1).theta0)
                try:
                    return self.grasp_reach(theta0).grasps
                except OutOfReachError:  # theta0 rounded just past the descent's ends
                    return False

            samples = np.linspace(low, high, 91)
            flags = np.array([exists(float(t)) for t in samples])
            if not np.any(flags):
                raise KinematicsError(
                    "no pre-grasp pose of the descent lets topology 2 reach the slider's right "
                    f"stop (arm.theta4_right_stop = "
                    f"{math.degrees(self.geometry.theta4_right_stop):.3f} deg)"
                )
            best, run_start = (0, -1), None
            for index, flag in enumerate(flags):
                if flag:
                    run_start = index if run_start is None else run_start
                    if index - run_start > best[1] - best[0]:
                        best = (run_start, index)
                else:
                    run_start = None

            def bisect(inside: float, outside: float) -> float:
                while abs(outside - inside) > 1e-11:
                    middle = 0.5 * (inside + outside)
                    if exists(middle):
                        inside = middle
                    else:
                        outside = middle
                return inside

            first, last = best
            theta1_low = samples[first] if first == 0 else bisect(samples[first],
                                                                   samples[first - 1])
            theta1_high = samples[last] if last == samples.size - 1 else bisect(
                samples[last], samples[last + 1])
            ends = self.solve_lifting(np.array([theta1_high, theta1_low])).theta0
            self._grasping_theta0_interval = (float(ends[0]), float(ends[1]))
        return self._grasping_theta0_interval

    def grasping_interval(self, theta0: float) -> tuple[float, float]:
        """Reachable theta1 interval (rad) of topology 2 with theta0 held: (lock, pre-grasp).

        Computed on the assembly branch through the pre-grasp pose
        (:meth:`grasping_branch`). The upper end is :meth:`pregrasp_theta1` (slider at its left
        stop, the descent's pose); the grasp turns theta1 down from there, theta4 falls, and
        the lower end puts the slider at its right stop, where it locks. The lower end may
        lie below 0 or the upper above 2 pi: the interval is not wrapped.

        Raises
        ------
        OutOfReachError
            If theta0 has no pre-grasp pose, or if topology 2 cannot take the slider from its
            left stop to its right stop with theta1 falling (a dead point, an alignment of
            crank and coupler or a turned motion comes first). The error names theta0 and
            :meth:`grasping_theta0_interval`, and says what stops the motion.
        """
        reach = self.grasp_reach(theta0)
        if not reach.grasps:
            try:
                theta0_interval = self.grasping_theta0_interval()
            except KinematicsError as error:
                raise KinematicsError(
                    f"no grasp in topology 2 at theta0 = {math.degrees(theta0):.3f} deg: "
                    f"{reach.describe()}"
                ) from error
            raise OutOfReachError(
                "theta0", theta0, theta0_interval, "rad",
                "in which topology 2 takes the slider from its left to its right stop "
                f"(theta4 = {math.degrees(self.geometry.theta4_left_stop):.3f} to "
                f"{math.degrees(self.geometry.theta4_right_stop):.3f} deg) with theta1 "
                f"falling: {reach.describe()}",
            )
        return reach.theta1_end, reach.pregrasp_theta1

    def solve_grasping(self, theta1: ArrayLike, theta0: float) -> ArmPose:
        """Topology 2: theta4 and theta2 from theta1 with theta0 held (Eq. 2).

        On the branch through the pre-grasp pose (:meth:`grasping_branch`): at
        ``pregrasp_theta1(theta0)`` it gives the descent's pose back (theta4 at the left stop).

        Raises
        ------
        OutOfReachError
            If any theta1 lies outside :meth:`grasping_interval` (the slider stops), or if
            theta0 has no grasp interval.
        """
        theta0 = float(theta0)
        interval = self.grasping_interval(theta0)
        context = f"of topology 2 at theta0 = {math.degrees(theta0):.3f} deg"
        theta1 = self._wrap_checked(theta1, interval, context)
        pose, _ = self._grasping_raw(theta1, theta0, self.grasp_reach(theta0).branch)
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
