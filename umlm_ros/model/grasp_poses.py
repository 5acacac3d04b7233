"""Where each object is grasped: its pre-grasp and lift motor angles, and the point they grasp.

One place says where an object can be grasped: the simulator places its objects with
:func:`pregrasp_point` at the object's :data:`GRASP_POSES` entry (``umlm_ros.sim.placement``),
which is the planner's own grasp point (:meth:`VehicleArmPlanner.grasp_point`, Eqs. 27-29 in
the mechanism mode), so a target put there plans back to that pose. No ROS, no MuJoCo.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from umlm_ros.model.planar import FloatArray
from umlm_ros.model.planner import VehicleArmPlanner


@dataclass(frozen=True)
class GraspPose:
    """Motor angles of an object's loading cycle, rad.

    ``theta1_pregrasp`` is the top of the descent (topology 1, slider at its left stop): the
    pose whose grasp point (:func:`pregrasp_point`) the object's centre is put on.
    ``theta1_lift`` is where the close-and-lift command goes (below the slider's lock).
    """

    theta1_pregrasp: float
    theta1_lift: float


PAPER_PREGRASP = GraspPose(math.radians(153.8), math.radians(96.0))
"""The pre-grasp pose of the errata (theta0 = 56.4 deg, the arm 34 deg below horizontal)."""

GRASP_POSES = {
    "sphere": PAPER_PREGRASP,
    "prism": PAPER_PREGRASP,
    "irregular": PAPER_PREGRASP,
    "cylinder": GraspPose(math.radians(110.0), math.radians(65.0)),
}
"""Each object's grasp pose. The cylinder (600 mm long, 4.94 kg, lying along x) is grasped
with the arm 18 deg below horizontal (theta0 = 71.6 deg): the fingers close in the plane
perpendicular to the arm, so at the paper's pose they meet its cross-section 34 deg obliquely
and slide along it as the arm lifts (docs/simulation.md)."""


def grasp_pose(object_name: str) -> GraspPose:
    """Return the grasp pose of ``object_name`` (a key of :data:`GRASP_POSES`).

    Raises
    ------
    ValueError
        If the object has no grasp pose.
    """
    try:
        return GRASP_POSES[object_name]
    except KeyError:
        raise ValueError(f"object = {object_name!r} has no grasp pose; the objects are "
                         f"{', '.join(GRASP_POSES)}") from None


def pregrasp_point(planner: VehicleArmPlanner, theta1_pregrasp: float, vehicle_x: float,
                   grasp_depth: float) -> FloatArray:
    """World point (m) that the pre-grasp pose ``theta1_pregrasp`` (rad) grasps.

    theta0 from topology 1 with the slider at its left stop (Eq. 2), then the planner's grasp
    point ``grasp_depth`` (m) below O3 with the vehicle at ``vehicle_x`` (m): the point a plan
    for a target there puts on it (Eqs. 27-29, mechanism mode).
    """
    theta0 = float(np.asarray(planner.kinematics.arm.solve_lifting(theta1_pregrasp).theta0))
    return planner.grasp_point(theta0, vehicle_x, grasp_depth)
