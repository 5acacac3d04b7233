"""The vehicle-arm planner (paper Sec. 3, Eqs. 27-29): from a target to the vehicle and motor.

Given the centre of an object in frame ``world`` (x forward along the vehicle's track, z up; the
arm moves in the plane y = 0), :class:`VehicleArmPlanner` gives the pre-grasp arm angle theta0,
the vehicle position along world x and the three motor angles of the loading cycle (descend to
the pre-grasp pose in topology 1, close in topology 2 until the slider locks at its right stop,
lift in topology 1). Two modes say which point of the arm is put on the target:

* ``"paper"``: the end effector of Eq. 27, on the arm line at L = l8 + l6 + l9 + l_ofs from the
  pivot G, with theta0 from Eq. 28 (theta0 = pi/2 + asin q) and x_veh from Eq. 29, as printed.
* ``"mechanism"`` (default): the grasp point of our linkage, ``grasp_depth`` below the palm O3
  (:mod:`umlm_ros.model.grasp`). O3 lies off the arm line, on the slider side, by l5, so the
  grasp point is G + (l8 + l6 + l9) u(theta0) + (l5 + grasp_depth) n(theta0), with u the arm's
  direction and n = (-cos theta0, -sin theta0) perpendicular to it; Eq. 27 leaves out the second
  term. theta0 and x_veh then follow in closed form. l_ofs is not part of the linkage (the
  fingers close in the plane through O3) and enters only the paper mode.

In both modes l6 + l9 is constant (l9 = l9_open - slider_travel, docs/model.md), so the point does
not move along the arm during the grasp; l6 is the slider's left-stop position.

Lift height. The lift is defined by the vertical rise of the same point between the locked pose
(theta0 of the pre-grasp, slider at its right stop) and the end of the lift (topology 1 with theta4
at the right stop): Delta h = z(theta0_lift) - z(theta0). The paper names Delta h but gives no
equation for it.

Reachability: a plan exists only if theta0 is reached in topology 1 with the slider at its left
stop and the motor angle in the servo's range, if topology 2 at that theta0 runs from the
pre-grasp angle to the slider's right stop, if the lift stays in topology 1's range at the right
stop, and if the vehicle stays within ``vehicle.travel_min`` ... ``travel_max``. Anything else is
refused with an :class:`~umlm_ros.model.errors.UnreachableTargetError` that names the limit and
the value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from umlm_ros.model.arm import Topology, arm_direction
from umlm_ros.model.errors import KinematicsError, PlanningError, UnreachableTargetError
from umlm_ros.model.grasp import DEFAULT_FINGER_CLEARANCE, ConvexObject, grasp_depth
from umlm_ros.model.kinematics import UMLMKinematics
from umlm_ros.model.parameters import UMLMParameters
from umlm_ros.model.planar import circle_intersection

TWO_PI = 2.0 * math.pi
MODES = ("paper", "mechanism")
DEFAULT_LIFT_HEIGHT = 0.08
"""Default Delta h, m: the rise of the grasp point from the locked pose to the end of the lift."""

_ANGLE_TOLERANCE = 1e-9  # rad: how closely a closed-form motor angle must give back its pose
_DEPTH_TOLERANCE = 1e-12  # m: the fixed point of depth(theta0) and theta0(depth)


@dataclass(frozen=True)
class Plan:
    """One planned loading cycle, SI units (m, rad).

    Attributes
    ----------
    mode : str
        ``"paper"`` or ``"mechanism"``.
    target : tuple of float
        The object's centre in ``world``, m.
    theta0 : float, rad
        Pre-grasp arm angle (held during the grasp).
    vehicle_x : float, m
        Absolute position of the vehicle origin along world (odom) x; the paper's x_veh, the
        distance from the vehicle to the target, is ``target[0] - vehicle_x``.
    theta1_pregrasp : float, rad
        Motor angle that gives ``theta0`` in topology 1 with the slider at its left stop.
    theta1_lock : float, rad
        Motor angle at which the slider reaches its right stop in topology 2 at ``theta0``.
    theta1_lift : float, rad
        Motor angle at the end of the lift (topology 1, theta4 at the right stop).
    theta0_lift : float, rad
        Arm angle at the end of the lift.
    lift_height : float, m
        Delta h: the rise of the planned point from the locked pose to the end of the lift.
    grasp_depth : float or None, m
        Depth of the grasp point below O3 (mechanism mode); None in the paper mode.
    """

    mode: str
    target: tuple[float, float, float]
    theta0: float
    vehicle_x: float
    theta1_pregrasp: float
    theta1_lock: float
    theta1_lift: float
    theta0_lift: float
    lift_height: float
    grasp_depth: float | None


# ------------------------------------------------------------------ the paper's Eqs. 27-29
def paper_end_effector(
    theta0: float, x_veh: float, y_veh: float, *, reach: float, l0: float, h_base: float,
    x_ofs: float,
) -> tuple[float, float]:
    """Eq. 27 as printed: the end effector (EE_x, EE_y) in the object's frame O4, m.

    ``EE_x = -x_veh - x_ofs + L cos(theta0 - pi/2)``,
    ``EE_y = -y_veh + h_base + l0 + L sin(theta0 - pi/2)``, with ``reach`` = L = l8 + l6 + l9
    + l_ofs. x_veh is the horizontal distance from the vehicle to the object, y_veh the height of
    the object's centre O4 above the ground the vehicle stands on.
    """
    ee_x = -x_veh - x_ofs + reach * math.cos(theta0 - 0.5 * math.pi)
    ee_y = -y_veh + h_base + l0 + reach * math.sin(theta0 - 0.5 * math.pi)
    return ee_x, ee_y


def paper_theta0(
    ee_y: float, y_veh: float, *, reach: float, l0: float, h_base: float
) -> float:
    """Eq. 28 as printed: ``theta0 = asin((EE_y + y_veh - h_base - l0) / L) + pi/2``, rad.

    asin has a second root, ``3 pi/2 - asin q``: the arm pointing backwards, which no pose of
    the mechanism reaches; it is refused by never being taken.

    Raises
    ------
    UnreachableTargetError
        If |q| > 1: the height is beyond the reach L of Eq. 27.
    """
    q = (ee_y + y_veh - h_base - l0) / reach
    if abs(q) > 1.0:
        raise UnreachableTargetError(
            "q of Eq. 28", q, "the domain of asin", math.copysign(1.0, q), "",
            f"(the height is beyond the reach L = {reach:.6g} m of Eq. 27 from the pivot G at "
            f"{h_base + l0:.6g} m)",
        )
    return math.asin(q) + 0.5 * math.pi


def paper_vehicle_distance(
    ee_x: float, theta0: float, *, reach: float, x_ofs: float
) -> float:
    """Eq. 29 as printed: ``x_veh = -EE_x - x_ofs + L cos(theta0 - pi/2)``, m."""
    return -ee_x - x_ofs + reach * math.cos(theta0 - 0.5 * math.pi)


# ------------------------------------------------------------------ the servo's range
def _intersect(first: tuple[float, float], second: tuple[float, float]) -> tuple[float, float]:
    """Intersection of two angle intervals (rad), in the window of ``first``; empty: high < low."""
    best = (first[0], first[0] - 1.0)
    for shift in (-TWO_PI, 0.0, TWO_PI):
        low = max(first[0], second[0] + shift)
        high = min(first[1], second[1] + shift)
        if high - low > best[1] - best[0]:
            best = (low, high)
    return best


def _wrapped_into(theta1: float, interval: tuple[float, float]) -> float | None:
    """``theta1`` moved by whole turns into ``interval`` (rad), or None if it is not in it."""
    low, high = interval
    wrapped = low + (theta1 - low) % TWO_PI
    if wrapped > high + 1e-12 and wrapped - TWO_PI >= low - 1e-12:
        wrapped -= TWO_PI  # theta1 a hair below low
    if wrapped > high + 1e-12:
        return None
    return min(max(wrapped, low), high)


def _degrees(interval: tuple[float, float]) -> str:
    return f"[{math.degrees(interval[0]):.3f}, {math.degrees(interval[1]):.3f}] deg"


class VehicleArmPlanner:
    """Plans the vehicle position and the motor angles that grasp and lift an object.

    Parameters
    ----------
    params : UMLMParameters
        Geometry, vehicle mounting and travel.
    mode : {"mechanism", "paper"}
        Which point is put on the target (module docstring).
    kinematics : UMLMKinematics, optional
        The chain built from ``params``, to share one.

    Raises
    ------
    ValueError
        For an unknown mode.
    """

    def __init__(
        self,
        params: UMLMParameters,
        mode: str = "mechanism",
        *,
        kinematics: UMLMKinematics | None = None,
    ) -> None:
        if mode not in MODES:
            raise ValueError(f"mode = {mode!r} is not one of {', '.join(MODES)}")
        self.params = params
        self.mode = mode
        self.kinematics = UMLMKinematics(params) if kinematics is None else kinematics
        arm = self.kinematics.arm
        g = params.arm
        self.servo_range = arm.servo_range()
        self.pivot_height = params.vehicle.h_base + g.l0
        self.along = g.l8 + arm.slider_left + params.gripper_input.l9_open
        """Distance of O3's foot on the arm line from G, m (l8 + l6 + l9, constant)."""
        self.reach = self.along + params.vehicle.l_ofs
        """The paper's L = l8 + l6 + l9 + l_ofs of Eq. 27, m."""
        self._pregrasp = self._motor_interval(g.theta4_left_stop)
        self._lifted = self._motor_interval(g.theta4_right_stop)

    # ------------------------------------------------------------------ ranges
    def _motor_interval(self, theta4: float) -> tuple[float, float]:
        """Topology 1's theta1 interval at ``theta4`` within the servo's range, rad."""
        interval = _intersect(self.kinematics.arm.lifting_interval(theta4), self.servo_range)
        if not interval[1] > interval[0]:
            raise KinematicsError(
                f"topology 1 at theta4 = {math.degrees(theta4):.3f} deg has no motor angle in "
                f"the servo's range {_degrees(self.servo_range)}"
            )
        return interval

    def _theta0_interval(self, motor: tuple[float, float], theta4: float) -> tuple[float, float]:
        ends = self.kinematics.arm.solve_lifting(np.array(motor), theta4).theta0
        return float(ends.min()), float(ends.max())

    def theta0_range(self) -> tuple[float, float]:
        """Pre-grasp theta0 range (rad): topology 1, slider at its left stop, theta1 in range."""
        return self._theta0_interval(self._pregrasp, self.params.arm.theta4_left_stop)

    def lift_theta0_range(self) -> tuple[float, float]:
        """theta0 range (rad) of the lift: topology 1 with theta4 at the slider's right stop."""
        return self._theta0_interval(self._lifted, self.params.arm.theta4_right_stop)

    # ------------------------------------------------------------------ the planned point
    def _offsets(self, depth: float | None) -> tuple[float, float]:
        """(along, across): the planned point is G + along u(theta0) + across n(theta0), m."""
        if self.mode == "paper":
            return self.reach, 0.0
        if depth is None:
            raise ValueError("the mechanism mode needs the grasp depth (m) or the object")
        return self.along, self.params.arm.l5 + depth

    def grasp_point(
        self, theta0: float, vehicle_x: float, grasp_depth: float | None = None
    ) -> np.ndarray:
        """World position (m) of the planned point at arm angle theta0 (rad), vehicle at x (m).

        The paper mode's end effector of Eq. 27, or the mechanism's grasp point ``grasp_depth``
        (m) below O3. Both are rigid with the arm, whatever the slider does.
        """
        along, across = self._offsets(grasp_depth)
        s, c = math.sin(theta0), math.cos(theta0)
        pivot_x = vehicle_x - self.params.vehicle.x_ofs
        return np.array([pivot_x + along * s - across * c, 0.0,
                         self.pivot_height - along * c - across * s])

    def _theta0_for_height(self, height: float, depth: float | None) -> float:
        """Closed-form theta0 (rad) that puts the planned point at ``height`` (m)."""
        v = self.params.vehicle
        if self.mode == "paper":
            # Eq. 28 with EE_y = 0 at the object's centre, whose height is y_veh.
            return paper_theta0(0.0, height, reach=self.reach, l0=self.params.arm.l0,
                                h_base=v.h_base)
        along, across = self._offsets(depth)
        radius = math.hypot(along, across)
        cosine = (self.pivot_height - height) / radius
        if abs(cosine) > 1.0:
            top = height > self.pivot_height
            bound = self.pivot_height + (radius if top else -radius)
            raise UnreachableTargetError(
                "target z", height, "the grasp point's reach", bound, "m",
                f"(pivot G at {self.pivot_height:.6g} m, grasp point {radius:.6g} m from it)",
            )
        # along cos + across sin = pivot height - height; the root with the arm forward.
        return math.atan2(across, along) + math.acos(cosine)

    def _vehicle_x(self, target_x: float, theta0: float, depth: float | None) -> float:
        v = self.params.vehicle
        if self.mode == "paper":
            x_veh = paper_vehicle_distance(0.0, theta0, reach=self.reach, x_ofs=v.x_ofs)
            return target_x - x_veh
        return target_x - float(self.grasp_point(theta0, 0.0, depth)[0])

    # ------------------------------------------------------------------ motor angles
    def _pose_theta1(
        self, theta0: float, theta4: float, interval: tuple[float, float], topology: Topology
    ) -> float | None:
        """theta1 (rad) in ``interval`` that gives (theta0, theta4), in closed form, or None.

        C = P + l7 u(theta0 - theta4) is known; B is one of the two intersections of the crank
        circle with the circle of radius l3 about C. The one whose forward solution (arm.py,
        topology 1 or 2) gives back the pose is taken.
        """
        arm = self.kinematics.arm
        g = arm.geometry
        p = arm.pivot_g + g.l8 * arm_direction(theta0)
        c = p + g.l7 * arm_direction(theta0 - theta4)
        for branch in (1, -1):
            b, exists = circle_intersection(np.zeros(2), g.l2, c, g.l3, branch)
            if not exists:
                continue
            theta1 = _wrapped_into(float(np.arctan2(b[1], b[0])), interval)
            if theta1 is None:
                continue
            try:
                if topology == Topology.LIFTING:
                    pose = arm.solve_lifting(theta1, theta4)
                else:
                    pose = arm.solve_grasping(theta1, theta0)
            except KinematicsError:  # OutOfReachError: that root is outside the interval
                continue
            if (abs(float(pose.theta0) - theta0) < _ANGLE_TOLERANCE
                    and abs(float(pose.theta4) - theta4) < _ANGLE_TOLERANCE):
                return theta1
        return None

    def _grasp_theta1(self, theta0: float, theta1_pregrasp: float) -> float:
        """Return the slider-lock motor angle (rad) of topology 2 at theta0, path checked."""
        arm = self.kinematics.arm
        g = arm.geometry
        context = f"(topology 2 at theta0 = {math.degrees(theta0):.3f} deg)"
        try:
            interval = arm.grasping_interval(theta0)
        except KinematicsError as error:
            raise UnreachableTargetError(
                "theta0", theta0, "the grasping topology's assembly", math.nan, "rad",
                f"{context}: {error}",
            ) from error
        interval = _intersect(interval, self.servo_range)
        start = self._pose_theta1(theta0, g.theta4_left_stop, interval, Topology.GRASPING)
        if start is None or abs(start - theta1_pregrasp) > _ANGLE_TOLERANCE:
            raise UnreachableTargetError(
                "theta0", theta0, "the grasping topology's assembly", math.nan, "rad",
                f"{context}: it does not start from the pre-grasp pose theta1 = "
                f"{math.degrees(theta1_pregrasp):.3f} deg with the slider at its left stop",
            )
        lock = self._pose_theta1(theta0, g.theta4_right_stop, interval, Topology.GRASPING)
        if lock is None:
            lowest = float(arm.solve_grasping(np.array(interval), theta0).theta4.min())
            raise UnreachableTargetError(
                "theta4", lowest, "the slider's right stop", g.theta4_right_stop, "rad",
                f"{context}: the lowest theta4 with theta1 in {_degrees(interval)}",
            )
        if not lock < theta1_pregrasp:
            raise PlanningError(
                f"the slider locks at theta1 = {math.degrees(lock):.3f} deg, not below the "
                f"pre-grasp theta1 = {math.degrees(theta1_pregrasp):.3f} deg {context}"
            )
        return lock

    # ------------------------------------------------------------------ planning
    def _solve_theta0(
        self, height: float, grasp: float | ConvexObject | None, clearance: float
    ) -> tuple[float, float | None]:
        """theta0 (rad) and the grasp depth (m) that put the planned point at ``height``."""
        if self.mode == "paper" or not isinstance(grasp, ConvexObject):
            depth = None if grasp is None or self.mode == "paper" else float(grasp)
            if depth is not None and not (math.isfinite(depth) and depth >= 0.0):
                raise ValueError(f"grasp depth = {grasp!r} m must be a finite number >= 0")
            return self._theta0_for_height(height, depth), depth
        # The depth at which the open fingers clear the object depends on theta0 (the object
        # turns relative to the fingers with the arm) and theta0 on the depth: a fixed point,
        # reached by iteration: the depth changes by tens of mm per rad of theta0, theta0 by
        # about 2 rad per m of depth, so each step shrinks the error more than tenfold.
        low, high = self.theta0_range()
        theta0 = 0.5 * (low + high)
        depth = grasp_depth(self.kinematics, grasp, theta0, clearance)
        for _ in range(50):
            theta0 = self._theta0_for_height(height, depth)
            if not low - 0.5 <= theta0 <= high + 0.5:
                return theta0, depth  # far outside the range: the range check refuses it
            new_depth = grasp_depth(self.kinematics, grasp, theta0, clearance, near=depth)
            if abs(new_depth - depth) < _DEPTH_TOLERANCE:
                return self._theta0_for_height(height, new_depth), new_depth
            depth = new_depth
        raise PlanningError(
            f"the grasp depth of the {grasp.name} did not settle with theta0 (last change "
            f"{abs(new_depth - depth) * 1e3:.3g} mm)"
        )

    def plan(
        self,
        target: ArrayLike,
        grasp: float | ConvexObject | None = None,
        *,
        lift_height: float = DEFAULT_LIFT_HEIGHT,
        clearance: float = DEFAULT_FINGER_CLEARANCE,
    ) -> Plan:
        """Plan the vehicle position and motor angles that grasp the object at ``target``.

        Parameters
        ----------
        target : array (3,), m
            The object's centre in ``world``.
        grasp : float or ConvexObject, optional
            Mechanism mode: the grasp depth below O3 (m), or the object, whose depth is then the
            one at which the open fingers clear it by ``clearance`` at the planned theta0
            (:func:`umlm_ros.model.grasp.grasp_depth`). Ignored by the paper mode.
        lift_height : float, m
            Delta h, the rise of the planned point during the lift (default 0.08 m).
        clearance : float, m
            Gap between the open fingers and the object (with ``grasp`` an object), and the
            largest distance of the target from the arm's plane y = 0: farther off, one open
            finger would touch the object on the way down.

        Raises
        ------
        UnreachableTargetError
            If the target is off the arm's plane, too high, too low, needs the vehicle beyond
            its travel or a motor angle beyond the servo's range, or the slider cannot lock or
            the arm lift by ``lift_height`` there; the message names the limit and the value.
        ValueError
            For a target that is not three finite numbers, a negative lift height or clearance,
            or a missing grasp depth in the mechanism mode.
        """
        point = np.asarray(target, dtype=float)
        if point.shape != (3,) or not np.all(np.isfinite(point)):
            raise ValueError(f"target = {target!r} must be three finite numbers (x, y, z) in m")
        for name, value in (("lift_height", lift_height), ("clearance", clearance)):
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} = {value!r} m must be a finite number >= 0")
        target_x, target_y, target_z = (float(value) for value in point)
        if abs(target_y) > clearance:
            raise UnreachableTargetError(
                "target |y|", abs(target_y), "the finger clearance", clearance, "m",
                "(the arm moves in the plane y = 0 of world and the vehicle along x only)",
            )
        g = self.params.arm
        theta0, depth = self._solve_theta0(target_z, grasp, clearance)
        low, high = self.theta0_range()
        if not low <= theta0 <= high:
            bound = high if theta0 > high else low
            raise UnreachableTargetError(
                "theta0", theta0, "the arm's pre-grasp range", bound, "rad",
                f"for the target height z = {target_z:.6g} m (topology 1, slider at its left "
                f"stop, theta1 in {_degrees(self._pregrasp)})",
            )
        vehicle_x = self._vehicle_x(target_x, theta0, depth)
        travel = self.params.vehicle
        if not travel.travel_min <= vehicle_x <= travel.travel_max:
            name = "vehicle.travel_max" if vehicle_x > travel.travel_max else "vehicle.travel_min"
            raise UnreachableTargetError(
                "vehicle_x", vehicle_x, name, getattr(travel, name.split(".")[1]), "m",
                f"for the target x = {target_x:.6g} m",
            )
        theta1_pregrasp = self._pose_theta1(theta0, g.theta4_left_stop, self._pregrasp,
                                           Topology.LIFTING)
        if theta1_pregrasp is None:  # theta0 is in range, so this is a bug, not a target
            raise PlanningError(f"no pre-grasp theta1 for theta0 = {math.degrees(theta0):.3f} deg")
        theta1_lock = self._grasp_theta1(theta0, theta1_pregrasp)
        lift_low, lift_high = self.lift_theta0_range()
        lifted_z = target_z + lift_height
        try:
            theta0_lift = self._theta0_for_height(lifted_z, depth)
        except UnreachableTargetError as error:
            top = self.pivot_height + math.hypot(*self._offsets(depth))
            raise UnreachableTargetError(
                "lifted z", lifted_z, "the planned point's reach", top, "m",
                f"(lift_height = {lift_height:.6g} m)",
            ) from error
        if not lift_low <= theta0_lift <= lift_high:
            raise UnreachableTargetError(
                "theta0_lift", theta0_lift, "the lift's range",
                lift_high if theta0_lift > lift_high else lift_low, "rad",
                f"for lift_height = {lift_height:.6g} m (topology 1, slider at its right stop, "
                f"theta1 in {_degrees(self._lifted)})",
            )
        theta1_lift = self._pose_theta1(theta0_lift, g.theta4_right_stop, self._lifted,
                                        Topology.LIFTING)
        lock_lifting = self._pose_theta1(theta0, g.theta4_right_stop, self._lifted,
                                         Topology.LIFTING)
        if theta1_lift is None or lock_lifting is None:
            raise UnreachableTargetError(
                "theta0", theta0, "the lift's range", lift_low, "rad",
                "(the locked pose is not in topology 1's range at the right stop)",
            )
        if abs(lock_lifting - theta1_lock) > _ANGLE_TOLERANCE or not theta1_lift <= theta1_lock:
            raise PlanningError(
                f"the lift from theta1 = {math.degrees(theta1_lock):.3f} deg does not continue "
                f"the lock in topology 1 (theta1 {math.degrees(lock_lifting):.3f} deg there)"
            )
        return Plan(
            mode=self.mode,
            target=(target_x, target_y, target_z),
            theta0=theta0,
            vehicle_x=vehicle_x,
            theta1_pregrasp=theta1_pregrasp,
            theta1_lock=theta1_lock,
            theta1_lift=theta1_lift,
            theta0_lift=theta0_lift,
            lift_height=lift_height,
            grasp_depth=depth,
        )
