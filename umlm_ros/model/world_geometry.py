"""The UMLM in the world frame from measured joint positions: joints, polylines, phalanx frames.

Pure numpy/scipy (no ROS, no MuJoCo): ``umlm_ros.nodes.markers`` draws what this computes. Every
point comes from the model's forward kinematics and the parameters the simulator is built from
(:mod:`umlm_ros.sim.assembly` lays its bodies out with the same functions), so there is no
second copy of a length or an offset:

* **Arm** (Eqs. 1-2, 6): :meth:`ArmKinematics.points` at the measured theta1, theta0, theta4
  and slider travel, in O1 (origin at joint A, ``h_base`` above the ground and
  ``l1 - x_ofs`` ahead of the vehicle origin, which is at ``vehicle_x`` on world x; O1's y is
  world z). C is the end of the rocker l7.
* **Slider input and cross-section** (Eqs. 10, 13, 17): :func:`solve_gripper_input` at the
  measured slider travel, in O2 (origin at the slider pin of l4, x2 along the arm, y2 towards
  the arm rod) and O3 (origin at the bell-crank pivot, x3 = world -y, y3 = y2).
* **Fingers** (Eqs. 20-26): :meth:`FingerKinematics.linkage_points` at each finger's measured
  alpha1, alpha2, alpha3, in the finger frames of :func:`finger_frames` (the left finger's is O3
  at its MCP joint, the right finger's O3 turned by pi about y3).

The measured angles are used as they are (not clipped to their ranges), so a drawing shows the
state the sensors report. Where a linkage loop cannot close for the measured values (angles far
outside what the mechanism reaches), :class:`~umlm_ros.model.errors.MeasurementError` says so.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import ConvexHull

from umlm_ros.model.arm import ArmPose, arm_direction
from umlm_ros.model.errors import MeasurementError
from umlm_ros.model.gripper import link_direction, link_direction_derivative, solve_gripper_input
from umlm_ros.model.kinematics import UMLMKinematics
from umlm_ros.model.parameters import UMLMParameters
from umlm_ros.model.planar import FloatArray

SIDES = ("left", "right")
PHALANGES = ("proximal", "middle", "distal")
PHALANX_FRAMES = tuple(f"{side}_{part}" for side in SIDES for part in PHALANGES)
"""The phalanx frames (hardware_sim's bodies), in the order of every (6, ...) array."""

JOINT_NAMES = (
    "theta1", "theta0", "theta2", "theta4", "slider", "vehicle_x",
    "left_alpha1", "left_alpha2", "left_alpha3", "right_alpha1", "right_alpha2", "right_alpha3",
)
"""The joint-state names (hardware_sim's ``joint_states``)."""

WORLD_Y = np.array([0.0, 1.0, 0.0])


@dataclass(frozen=True)
class JointPositions:
    """Measured joint positions: rad, and m for ``slider_travel`` and ``vehicle_x``.

    ``left_alpha`` and ``right_alpha`` are (alpha1, alpha2, alpha3) of each finger.
    """

    theta1: float
    theta0: float
    theta2: float
    theta4: float
    slider_travel: float
    vehicle_x: float
    left_alpha: tuple[float, float, float]
    right_alpha: tuple[float, float, float]

    @classmethod
    def from_mapping(cls, position: Mapping[str, float]) -> JointPositions:
        """Build from positions by joint-state name (:data:`JOINT_NAMES`).

        Raises
        ------
        MeasurementError
            If a name is missing or a value is NaN or infinite.
        """
        missing = [name for name in JOINT_NAMES if name not in position]
        if missing:
            raise MeasurementError(f"joint state position lacks {', '.join(missing)}")
        for name in JOINT_NAMES:
            if not math.isfinite(position[name]):
                raise MeasurementError(f"joint state position of {name} = {position[name]!r} "
                                       "is not finite")
        return cls(
            theta1=float(position["theta1"]), theta0=float(position["theta0"]),
            theta2=float(position["theta2"]), theta4=float(position["theta4"]),
            slider_travel=float(position["slider"]), vehicle_x=float(position["vehicle_x"]),
            left_alpha=tuple(float(position[f"left_alpha{i}"]) for i in (1, 2, 3)),
            right_alpha=tuple(float(position[f"right_alpha{i}"]) for i in (1, 2, 3)),
        )

    def alphas(self, side: str) -> tuple[float, float, float]:
        """(alpha1, alpha2, alpha3) of the ``left`` or ``right`` finger, rad."""
        return self.left_alpha if side == "left" else self.right_alpha


def o1_origin(params: UMLMParameters, vehicle_x: float) -> FloatArray:
    """Return the world position of O1 (joint A), m.

    ``l1 - x_ofs`` ahead of the vehicle origin on world x (the vehicle at ``vehicle_x``, m),
    ``h_base`` above the ground.
    """
    return np.array([vehicle_x + params.arm.l1 - params.vehicle.x_ofs, 0.0,
                     params.vehicle.h_base])


def finger_frames(
    kinematics: UMLMKinematics, theta0: float, vehicle_x: float
) -> list[tuple[FloatArray, FloatArray, FloatArray, FloatArray]]:
    """World origin (MCP joint) and axes (x, y, z) of the left and right finger frames, m.

    The frames of :mod:`umlm_ros.sim.assembly`: O3 lies on the arm at l8 + l6 + l9 from G
    (constant, docs/model.md) and l5 towards the slider side; x3 is world -y, y3 the arm's
    normal in the x-z plane, z3 = x3 x y3; the right finger's frame is O3 turned by pi about
    y3. Depends only on theta0 (rad) and vehicle_x (m).
    """
    params = kinematics.params
    arm, gi = params.arm, params.gripper_input
    s0, c0 = math.sin(theta0), math.cos(theta0)
    along = arm.l8 + kinematics.arm.slider_left + gi.l9_open
    o3x = -arm.l1 + along * s0 - arm.l5 * c0
    o3y = arm.l0 - along * c0 - arm.l5 * s0
    origin = np.array([vehicle_x + arm.l1 - params.vehicle.x_ofs + o3x, 0.0,
                       params.vehicle.h_base + o3y])
    mcp = (-gi.l17 * math.cos(gi.theta10), -gi.l17 * math.sin(gi.theta10))
    x3 = np.array([0.0, -1.0, 0.0])
    y3 = np.array([c0, 0.0, s0])
    z3 = np.array([-s0, 0.0, c0])
    frames = []
    for flip in (1.0, -1.0):
        frames.append((origin + flip * mcp[0] * x3 + mcp[1] * y3, flip * x3, y3, flip * z3))
    return frames


@dataclass(frozen=True)
class Polyline:
    """One drawn chain of joints: its name, the names of its points in order, its group.

    ``group`` is ``arm`` (the arm's bars), ``gripper_input`` (slider, l11, bell crank, pusher,
    l15), ``finger_link`` (l16, l21 to l24), ``phalanx`` (MCP - PIP - DIP - tip) or
    ``vehicle`` (the base columns under A and G).
    """

    name: str
    points: tuple[str, ...]
    group: str


POLYLINES: tuple[Polyline, ...] = (
    Polyline("base_motor", ("A_base", "A"), "vehicle"),
    Polyline("base_pivot", ("G_base", "G"), "vehicle"),
    Polyline("crank", ("A", "B"), "arm"),
    Polyline("coupler", ("B", "C"), "arm"),
    Polyline("arm", ("G", "P", "rail_end", "bell_crank_pivot"), "arm"),
    Polyline("rocker", ("P", "C"), "arm"),
    Polyline("slider_coupler", ("slider", "C"), "arm"),
    Polyline("slider", ("slider", "slider_pin_l11"), "gripper_input"),
    Polyline("gripper_coupler", ("slider_pin_l11", "bell_crank_joint"), "gripper_input"),
    Polyline("bell_crank", ("bell_crank_joint", "bell_crank_pivot", "bell_crank_tip"),
             "gripper_input"),
    Polyline("pusher", ("pusher_slot", "drive_pin"), "gripper_input"),
    *(item for side in SIDES for item in (
        Polyline(f"{side}_l15", ("drive_pin", f"{side}_input_middle"), "gripper_input"),
        Polyline(f"{side}_input_link", (f"{side}_mcp", f"{side}_K"), "finger_link"),
        Polyline(f"{side}_l23", (f"{side}_K", f"{side}_N"), "finger_link"),
        Polyline(f"{side}_l21", (f"{side}_pip", f"{side}_N"), "finger_link"),
        Polyline(f"{side}_l24", (f"{side}_N", f"{side}_S"), "finger_link"),
        Polyline(f"{side}_l22", (f"{side}_dip", f"{side}_S"), "finger_link"),
        Polyline(f"{side}_phalanges",
                 (f"{side}_mcp", f"{side}_pip", f"{side}_dip", f"{side}_tip"), "phalanx"),
    )),
)
"""Every polyline :meth:`WorldGeometry.polylines` returns, in a fixed order (stable marker
ids)."""


@dataclass(frozen=True)
class PhalanxPoses:
    """World pose of each phalanx frame (hardware_sim's bodies), :data:`PHALANX_FRAMES` order.

    ``origins`` (6, 3), m: the phalanx's proximal joint. ``rotations`` (6, 3, 3): maps a vector
    given in the phalanx frame (a ``WrenchStamped`` of ``sim/contact_wrench`` or
    ``estimated_wrench``) to the world.
    """

    origins: FloatArray
    rotations: FloatArray

    def to_world(self, index: int, vector: ArrayLike) -> FloatArray:
        """Return ``vector`` of phalanx ``index``'s frame in world axes."""
        return self.rotations[index] @ np.asarray(vector, dtype=float)

    def force_arrow(
        self, index: int, force: ArrayLike, torque: ArrayLike, metres_per_newton: float
    ) -> tuple[FloatArray, FloatArray] | None:
        """Tail and head (world, m) of an arrow drawing a wrench on phalanx ``index``.

        ``force`` (N) and ``torque`` (N*m, about the phalanx's joint) in the phalanx frame,
        as ``sim/contact_wrench`` and ``estimated_wrench`` carry them. The tail is the point
        of the line of action nearest the joint (:func:`line_of_action_point`: for one contact
        the foot of the contact on the phalanx's axis), the arrow runs along the force, its
        length ``metres_per_newton`` times the force's. None for a zero force.
        """
        force = np.asarray(force, dtype=float)
        point = line_of_action_point(force, torque)
        if point is None:
            return None
        tail = self.origins[index] + self.rotations[index] @ point
        return tail, tail + metres_per_newton * (self.rotations[index] @ force)


class WorldGeometry:
    """World points of the UMLM from measured joint positions (see the module docstring).

    Parameters
    ----------
    kinematics : UMLMKinematics
        The chain, built from the parameters the simulator uses.
    home_theta1 : float, rad
        Motor angle of the configuration at which every phalanx frame is parallel to the world
        (hardware_sim's initial configuration, ``SceneOptions.theta1_home``): the reference of
        :meth:`phalanx_poses`.
    base_height : float, m
        Height at which the base columns under A and G (``A_base``, ``G_base``) end: the top
        of the vehicle's chassis in the drawing.
    """

    def __init__(
        self, kinematics: UMLMKinematics, home_theta1: float, base_height: float = 0.0
    ) -> None:
        self.kinematics = kinematics
        self.params = kinematics.params
        self.base_height = float(base_height)
        arm = kinematics.arm
        self._rail = arm.slider_left + self.params.gripper_input.l9_open
        theta0_home = float(arm.solve_lifting(home_theta1).theta0)
        alpha1_home = float(kinematics.finger.free_alpha1(
            kinematics.gripper_input.solve(0.0).theta9))
        home_frames = finger_frames(kinematics, theta0_home, 0.0)
        # At home alpha2 = alpha3 = 0: every phalanx of a finger lies at alpha1_home.
        self._home_bases = np.array([
            _phalanx_basis(alpha1_home, frame) for frame in home_frames for _ in PHALANGES])

    # ------------------------------------------------------------------ points
    def points(self, joints: JointPositions) -> dict[str, FloatArray]:
        """Every named joint in the world, m (shape (3,) each).

        Arm: ``A B C G P`` (:meth:`ArmKinematics.points`), ``rail_end`` (the end of the slider
        rail, l8 + l6 + l9 along the arm from G), ``slider`` (pin of l4), ``A_base`` and
        ``G_base`` (below A and G at ``base_height``). Slider input: ``slider_pin_l11``,
        ``bell_crank_pivot`` (O3), ``bell_crank_joint``, ``bell_crank_tip``, ``pusher_slot``,
        ``drive_pin``. Each finger (``left_``, ``right_``): ``mcp pip dip tip K N S
        input_middle`` (:meth:`FingerKinematics.linkage_points`).

        Raises
        ------
        MeasurementError
            If a linkage loop cannot be closed at the measured values.
        """
        kin = self.kinematics
        params = self.params
        theta0 = joints.theta0
        pose = ArmPose(*(np.asarray(value, dtype=float) for value in (
            joints.theta1, theta0, joints.theta2, joints.theta4)))
        arm_points = kin.arm.points(pose, joints.slider_travel)
        origin = o1_origin(params, joints.vehicle_x)

        def from_o1(xy: FloatArray) -> FloatArray:
            return origin + np.array([xy[0], 0.0, xy[1]])

        out = {name: from_o1(value) for name, value in arm_points.items()}
        u = np.asarray(arm_direction(theta0))
        towards_rod = np.array([math.cos(theta0), math.sin(theta0)])
        out["rail_end"] = from_o1(arm_points["P"] + self._rail * u)
        for name in ("A", "G"):
            out[f"{name}_base"] = np.array([out[name][0], out[name][1], self.base_height])
        state, closes = solve_gripper_input(params.gripper_input, params.group.l16,
                                            joints.slider_travel)
        if not bool(closes):
            raise MeasurementError(
                f"joint state position of slider = {joints.slider_travel!r} m: the gripper "
                "input cannot be assembled there")
        o2 = arm_points["slider"]
        for name, xy in kin.gripper_input.slider_input_points(state).items():
            key = "slider_pin_l11" if name == "slider_pin" else name
            out[key] = from_o1(o2 + xy[0] * u + xy[1] * towards_rod)
        frames = finger_frames(kin, theta0, joints.vehicle_x)
        o3 = out["bell_crank_pivot"]
        x3, y3 = frames[0][1], frames[0][2]
        cross_section = kin.gripper_input.pusher_points(state)
        for name in ("pusher_slot", "drive_pin"):
            xy = cross_section[name]
            out[name] = o3 + xy[0] * x3 + xy[1] * y3
        for side, (mcp, x_axis, y_axis, _) in zip(SIDES, frames, strict=True):
            alpha = joints.alphas(side)
            local, closes = kin.finger.linkage_points(*alpha)
            if not bool(closes):
                raise MeasurementError(
                    f"joint state positions of {side}_alpha2 = {alpha[1]!r}, {side}_alpha3 = "
                    f"{alpha[2]!r} rad: the finger's loops cannot be closed there")
            for name, xy in local.items():
                out[f"{side}_{name}"] = mcp + xy[0] * x_axis + xy[1] * y_axis
        return out

    def polylines(
        self, joints: JointPositions, points: Mapping[str, FloatArray] | None = None
    ) -> dict[str, FloatArray]:
        """Each :data:`POLYLINES` entry's world points, (n, 3) m, by name in that order.

        ``points`` may pass what :meth:`points` returned for ``joints`` (saves the work).
        """
        points = self.points(joints) if points is None else points
        return {line.name: np.array([points[name] for name in line.points])
                for line in POLYLINES}

    def vehicle_origin(self, joints: JointPositions) -> FloatArray:
        """World position of the vehicle origin (on the ground at ``vehicle_x``), m."""
        return np.array([joints.vehicle_x, 0.0, 0.0])

    # ------------------------------------------------------------------ phalanx frames
    def phalanx_poses(
        self, joints: JointPositions, points: Mapping[str, FloatArray] | None = None
    ) -> PhalanxPoses:
        """World pose of every phalanx frame (for wrenches given in those frames).

        A phalanx frame is parallel to the world at the home configuration and turns with the
        phalanx: its rotation is ``F F_home^T`` with F the phalanx's orthonormal basis (its
        direction e(a), inward normal e'(a) and hinge axis, in the world) now and at home.
        """
        points = self.points(joints) if points is None else points
        frames = finger_frames(self.kinematics, joints.theta0, joints.vehicle_x)
        origins, rotations = [], []
        for side, frame in zip(SIDES, frames, strict=True):
            a1, a2, a3 = joints.alphas(side)
            for angle, joint in zip((a1, a1 + a2, a1 + a2 + a3), ("mcp", "pip", "dip"),
                                    strict=True):
                home = self._home_bases[len(origins)]
                rotations.append(_phalanx_basis(angle, frame) @ home.T)
                origins.append(points[f"{side}_{joint}"])
        return PhalanxPoses(np.array(origins), np.array(rotations))


def _phalanx_basis(
    angle: float, frame: tuple[FloatArray, FloatArray, FloatArray, FloatArray]
) -> FloatArray:
    """Columns: direction e(a), inward normal e'(a), hinge axis z of a phalanx at ``angle``."""
    _, x_axis, y_axis, z_axis = frame
    e = link_direction(angle)
    n = link_direction_derivative(angle)
    return np.column_stack([e[0] * x_axis + e[1] * y_axis, n[0] * x_axis + n[1] * y_axis,
                            z_axis])


def line_of_action_point(force: ArrayLike, torque: ArrayLike) -> FloatArray | None:
    """Return the point of a wrench's line of action nearest the moment's reference, m.

    For a force F (N) with moment tau (N*m) about a reference point, ``F x tau / |F|^2`` from
    that point; a single contact force at p gives the foot of the perpendicular from the
    reference to the line through p along F. None for a zero force.
    """
    force = np.asarray(force, dtype=float)
    torque = np.asarray(torque, dtype=float)
    norm_sq = float(force @ force)
    if not norm_sq > 0.0:
        return None
    return np.cross(force, torque) / norm_sq


def convex_hull_triangles(vertices: ArrayLike) -> FloatArray:
    """Return the triangles (m, 3, 3) of the convex hull of ``vertices`` (n, 3), m.

    Each is counter-clockwise seen from outside (its normal points out): a triangle-list
    drawing of a convex object.
    """
    vertices = np.asarray(vertices, dtype=float)
    hull = ConvexHull(vertices)
    triangles = vertices[hull.simplices]
    centre = vertices[hull.vertices].mean(axis=0)
    normals = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    inward = np.einsum("ij,ij->i", normals, triangles.mean(axis=1) - centre) < 0.0
    triangles[inward] = triangles[inward][:, ::-1]
    return triangles


def quat_multiply_wxyz(first: ArrayLike, second: ArrayLike) -> FloatArray:
    """Return the Hamilton product ``first * second`` of two quaternions (w, x, y, z).

    The rotation of ``second`` followed by that of ``first``: a frame turned by ``first``
    whose body is turned by ``second`` within it.
    """
    w1, x1, y1, z1 = np.asarray(first, dtype=float)
    w2, x2, y2, z2 = np.asarray(second, dtype=float)
    return np.array([
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    ])
