"""Placement of the object: its shape, the grasp pose and centre, the pedestal under it.

The scene puts the object where the fingers, open at the pre-grasp pose, clear it by
``SceneOptions.finger_clearance`` (the model's :func:`umlm_ros.model.grasp.grasp_depth`), on a
pedestal that brings its centre to that point; or where ``SceneOptions.object_pos`` says. The
pose is the object's entry of the model's grasp-pose table and the point the planner's grasp
point of that pose (:mod:`umlm_ros.model.grasp_poses`): one place says where an object is
grasped, for the scene and for the planner.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from umlm_ros.model import UMLMKinematics, UMLMParameters, VehicleArmPlanner
from umlm_ros.model.grasp import ConvexObject, grasp_depth
from umlm_ros.model.grasp_poses import GraspPose, pregrasp_point
from umlm_ros.model.grasp_poses import grasp_pose as object_grasp_pose
from umlm_ros.model.planar import FloatArray
from umlm_ros.sim.objects import ObjectShape, convex_form, object_shape
from umlm_ros.sim.scene_options import SceneOptions


def object_position(
    params: UMLMParameters, options: SceneOptions, shape: ObjectShape
) -> FloatArray:
    """World position of the object's centre, m: ``options.object_pos`` or the default."""
    if options.object_pos is not None:
        return np.asarray(options.object_pos, dtype=float)
    return default_object_pos(params, options, shape)


def grasp_pose(options: SceneOptions) -> GraspPose:
    """Return the grasp pose of the scene's object, with ``theta1_pregrasp`` if it is set."""
    pose = object_grasp_pose(options.object_name)
    if options.theta1_pregrasp is None:
        return pose
    return GraspPose(options.theta1_pregrasp, pose.theta1_lift)


def grasp_centre(params: UMLMParameters, options: SceneOptions) -> FloatArray:
    """World point ``grasp_depth`` below O3 along -y3 at the pre-grasp pose, m.

    The planner's grasp point of that pose (:func:`umlm_ros.model.grasp_poses.pregrasp_point`),
    so that the vehicle_arm_planner, given the object's centre, plans back to the same pose.
    """
    depth = options.grasp_depth
    if depth is None:
        depth = default_grasp_depth(params, options)
    return pregrasp_point(VehicleArmPlanner(params), grasp_pose(options).theta1_pregrasp,
                          options.vehicle_x, depth)


def grasped_object(shape: ObjectShape, quat_wxyz: Sequence[float]) -> ConvexObject:
    """Return the model's convex form of the scene's object geom, turned by ``quat_wxyz``.

    The cylinder geom lies along the object frame's x (``zaxis = (1, 0, 0)`` in
    :func:`umlm_ros.sim.world.add_object`); :func:`umlm_ros.sim.objects.convex_form`.
    """
    return convex_form(shape, quat_wxyz)


def default_grasp_depth(params: UMLMParameters, options: SceneOptions) -> float:
    """Return the depth below O3 (m) at which the open fingers clear the scene's object.

    At the object's pre-grasp pose: the model's :func:`umlm_ros.model.grasp.grasp_depth`, with
    the object's geom as MuJoCo sees it and ``options.finger_clearance``. test/sim/
    test_objects.py checks with MuJoCo's ``mj_geomDistance`` that the open phalanges clear each
    object by that much.

    Raises
    ------
    ValueError
        If no depth in 40-250 mm clears the object.
    """
    kinematics = UMLMKinematics(params)
    theta0 = float(kinematics.arm.solve_lifting(grasp_pose(options).theta1_pregrasp).theta0)
    shape = scene_object_shape(params, options)
    grasped = grasped_object(shape, options.object_quat_wxyz)
    return grasp_depth(kinematics, grasped, theta0, options.finger_clearance)


def scene_object_shape(params: UMLMParameters, options: SceneOptions) -> ObjectShape:
    """Return the geometry of the scene's object (``options.object_name`` and its sizes)."""
    return object_shape(
        options.object_name, params.objects, prism_length=options.prism_length,
        irregular_size=options.irregular_size, irregular_seed=options.irregular_seed,
    )


def support_top(params: UMLMParameters, options: SceneOptions, shape: ObjectShape) -> float:
    """Height of the pedestal's top, m (see :attr:`SceneOptions.support_height`)."""
    if options.support_height is not None:
        return float(options.support_height)
    if options.object_pos is not None:
        return 0.0  # a placed object gets a pedestal only when support_height says so
    top = float(grasp_centre(params, options)[2]) - shape.rest_height
    if top < 0.0:
        raise ValueError(
            f"the {shape.name} cannot reach the grasp centre: it would need a pedestal "
            f"{-top * 1e3:.1f} mm below the ground (lower grasp_depth or theta1_pregrasp)"
        )
    return top


def default_object_pos(
    params: UMLMParameters, options: SceneOptions, shape: ObjectShape
) -> FloatArray:
    """World position of the object's centre when ``options.object_pos`` is None, m.

    Above the grasp centre (:func:`grasp_centre`) in x, on the arm's plane y = 0, resting on
    the pedestal (:func:`support_top`).
    """
    centre = grasp_centre(params, options)
    return np.array([centre[0], 0.0, support_top(params, options, shape) + shape.rest_height])
