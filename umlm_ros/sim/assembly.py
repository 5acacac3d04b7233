"""The UMLM assembled at its initial configuration: every joint position in the vehicle frame.

The MJCF builder (:mod:`umlm_ros.sim.mjcf`) places every body at the configuration computed
here, so that every closed loop is closed at t = 0. All positions come from the model layer's
closed-form kinematics (:mod:`umlm_ros.model`); no length is typed here.

Frames (3-D, metres, in the world at the initial configuration; the vehicle origin is on the
ground at (vehicle_x, 0, 0), z up):

* **O1** (arm plane): origin at joint A, x = world x (forward), y = world z (up). Its
  z-axis is therefore world -y: an angle that grows counter-clockwise in the (x, up) view is a
  rotation about world -y. G = (-l1, l0) sits ``x_ofs`` behind the vehicle origin and A at
  height h_base.
* **O2** (slider input): origin at the slider pin of l4 (``ArmKinematics.points()['slider']``),
  x2 along the arm towards the gripper, y2 perpendicular to the arm towards the arm rod. It is
  O1 turned counter-clockwise by theta0 - 90 deg, so it shares O1's z-axis.
* **O3** (cross-section): origin at the bell-crank pivot (l9, 0) of O2, x3 across the arm
  towards the right finger (world -y), y3 = y2, z3 = x3 x y3 (back along the arm).
* **Finger frames**: the left finger's is O3 moved to its MCP joint; the right finger's is O3
  turned by pi about y3 (x and z flipped) and moved to the right MCP joint. The right finger is
  the left one's mirror image in x3 = 0 (docs/model.md), and a proper rotation by pi about y3
  maps the left finger onto it, so both fingers are built from the same 2-D points with
  their own frame. Finger angles grow counter-clockwise about the finger frame's z-axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from umlm_ros.model import UMLMKinematics, UMLMParameters
from umlm_ros.model.planar import FloatArray

WORLD_Y = np.array([0.0, 1.0, 0.0])


@dataclass(frozen=True)
class Frame:
    """A right-handed frame: origin and unit axes, all in the world (m)."""

    origin: FloatArray
    x: FloatArray
    y: FloatArray

    @property
    def z(self) -> FloatArray:
        """The frame's z-axis, x cross y."""
        return np.cross(self.x, self.y)

    def point(self, xy: FloatArray) -> FloatArray:
        """World position of the planar point ``xy`` (m) of this frame."""
        xy = np.asarray(xy, dtype=float)
        return self.origin + xy[0] * self.x + xy[1] * self.y

    def vector(self, xy: FloatArray) -> FloatArray:
        """World direction of the planar vector ``xy`` of this frame."""
        xy = np.asarray(xy, dtype=float)
        return xy[0] * self.x + xy[1] * self.y

    def moved_to(self, xy: FloatArray) -> Frame:
        """Return the frame with the same axes and its origin at the planar point ``xy``."""
        return Frame(self.point(xy), self.x, self.y)


def _rotate(xy: FloatArray, angle: float) -> FloatArray:
    """Rotate planar points counter-clockwise by ``angle`` (rad)."""
    c, s = math.cos(angle), math.sin(angle)
    xy = np.asarray(xy, dtype=float)
    return np.stack([c * xy[..., 0] - s * xy[..., 1], s * xy[..., 0] + c * xy[..., 1]], axis=-1)


@dataclass(frozen=True)
class FingerAssembly:
    """One finger at the initial configuration; points in the world, m.

    ``frame`` is the finger frame (origin at the MCP joint); ``points`` holds ``mcp``, ``pip``
    (M), ``dip`` (R), ``tip``, ``K`` (end of the input link l16), ``N`` (l21-l23-l24 joint),
    ``S`` (l24-l22 joint) and ``input_middle`` (where l15 drives l16).
    """

    side: str
    frame: Frame
    points: dict[str, FloatArray]


@dataclass(frozen=True)
class Assembly:
    """Every joint position and joint value of the UMLM at its initial configuration.

    Attributes
    ----------
    angles : dict of str to float
        Joint values in the paper's symbols (rad, or m for ``slider_travel`` and ``h``):
        theta0, theta1, theta2, theta4, theta5, theta6, theta8, theta9, alpha1, psi2.
    points : dict of str to array (3,)
        Arm and gripper-input points in the world, m.
    o1, o2, o3 : Frame
        The paper's frames at the initial configuration.
    fingers : dict of str to FingerAssembly
        ``left`` and ``right``.
    """

    params: UMLMParameters
    kinematics: UMLMKinematics
    angles: dict[str, float]
    points: dict[str, FloatArray]
    o1: Frame
    o2: Frame
    o3: Frame
    fingers: dict[str, FingerAssembly]

    @property
    def arm_axis(self) -> FloatArray:
        """Unit vector along the arm rod l8 (towards the gripper) at the initial pose."""
        return self.o2.x


def assemble(params: UMLMParameters, theta1: float, vehicle_x: float = 0.0) -> Assembly:
    """Solve the whole mechanism in topology 1 with the slider at its left stop.

    Parameters
    ----------
    params : UMLMParameters
        Geometry (and the selected gripper group).
    theta1 : float, rad
        Motor angle of the initial configuration (topology 1).
    vehicle_x : float, m
        Position of the vehicle origin along world x; the points are then world points.

    Raises
    ------
    OutOfReachError
        If ``theta1`` is outside topology 1's reachable interval.
    """
    kin = UMLMKinematics(params)
    arm, gi = params.arm, params.gripper_input
    pose = kin.arm.solve_lifting(theta1)
    arm_points = {name: np.asarray(value) for name, value in kin.arm.points(pose).items()}
    theta0 = float(pose.theta0)
    o1 = Frame(
        origin=np.array([vehicle_x + arm.l1 - params.vehicle.x_ofs, 0.0, params.vehicle.h_base]),
        x=np.array([1.0, 0.0, 0.0]),
        y=np.array([0.0, 0.0, 1.0]),
    )
    along = np.array([math.sin(theta0), -math.cos(theta0)])  # u(theta0), docs/model.md
    towards_rod = np.array([math.cos(theta0), math.sin(theta0)])  # minus the slider side
    o2 = Frame(o1.point(arm_points["slider"]), o1.vector(along), o1.vector(towards_rod))
    state = kin.gripper_input.solve(0.0)
    l9 = float(state.l9)
    o3 = Frame(o2.point([l9, 0.0]), -WORLD_Y, o2.y)
    theta6 = float(state.theta6)
    tip = kin.gripper_input.slider_input_points(state)["bell_crank_tip"]
    h = float(state.h)  # Eq. 13: the tip's y2 coordinate (test_assembly.py checks it)
    points = {name: o1.point(value) for name, value in arm_points.items()}
    points.update(
        {
            "slider_pin_l11": o2.point([0.0, gi.l10]),
            "bell_crank_pivot": o3.origin,
            "bell_crank_joint": o2.point(state.bell_crank_joint),
            "bell_crank_tip": o2.point(tip),
            "pusher_slot": o3.point([0.0, h]),
            "drive_pin": o3.point(state.drive_pin),
        }
    )
    alpha1 = float(kin.finger.free_alpha1(state.theta9))
    linkage = kin.finger.solve(0.0, 0.0)
    input_points = kin.gripper_input.pusher_points(state)
    fingers = {}
    for side, flip in (("left", 1.0), ("right", -1.0)):
        mcp_o3 = input_points[f"{side}_mcp"]
        base = o3.moved_to(mcp_o3)
        frame = Frame(base.origin, flip * o3.x, o3.y)  # right: O3 turned by pi about y3
        local = {name: _rotate(value, alpha1) for name, value in linkage.points.items()}
        middle = np.array([flip, 1.0]) * (input_points[f"{side}_input_middle"] - mcp_o3)
        finger_points = {
            "mcp": frame.point(local["O"]),
            "pip": frame.point(local["M"]),
            "dip": frame.point(local["R"]),
            "tip": frame.point(local["tip"]),
            "K": frame.point(local["K"]),
            "N": frame.point(local["N"]),
            "S": frame.point(local["S"]),
            "input_middle": frame.point(middle),
        }
        fingers[side] = FingerAssembly(side, frame, finger_points)
    angles = {
        "theta0": theta0,
        "theta1": float(pose.theta1),
        "theta2": float(pose.theta2),
        "theta4": float(pose.theta4),
        "theta5": float(state.theta5),
        "theta6": theta6,
        "theta8": float(state.theta8),
        "theta9": float(state.theta9),
        "h": h,
        "alpha1": alpha1,
        "psi2": float(linkage.psi2),
        "slider_travel": 0.0,
    }
    return Assembly(params, kin, angles, points, o1, o2, o3, fingers)
