"""World geometry from measured joint positions: closed loops, the layout, phalanx frames.

The comparison with the simulator's bodies is test/sim/test_world_geometry_ground_truth.py.
"""

import math
from dataclasses import replace

import numpy as np
import pytest

from umlm_ros.model.errors import MeasurementError
from umlm_ros.model.estimator import GripperForceEstimator
from umlm_ros.model.objects import pentagonal_prism_vertices
from umlm_ros.model.world_geometry import (
    JOINT_NAMES,
    PHALANX_FRAMES,
    POLYLINES,
    JointPositions,
    WorldGeometry,
    convex_hull_triangles,
    finger_frames,
    line_of_action_point,
)

HOME_THETA1 = math.radians(60.0)


@pytest.fixture(scope="module")
def geometry(kin):
    return WorldGeometry(kin, HOME_THETA1, base_height=0.15)


def joints_of(kin, theta1, theta0, alpha=None, vehicle_x=0.0, grasp=True):
    """Joint positions the model itself closes: topology 2 at theta0 with free fingers, or
    topology 1 (grasp=False) with the slider on its left stop."""
    if grasp:
        state = kin.grasp(theta1, theta0)
        pose, travel, alpha1 = state.arm, float(state.slider_travel), float(state.alpha1_free)
    else:
        pose = kin.arm.solve_lifting(theta1)
        travel = 0.0
        alpha1 = float(kin.finger.free_alpha1(kin.gripper_input.solve(0.0).theta9))
    alpha = alpha or (alpha1, 0.0, 0.0)
    return JointPositions(float(pose.theta1), float(pose.theta0), float(pose.theta2),
                          float(pose.theta4), travel, vehicle_x, alpha, alpha)


def distance(points, a, b):
    return float(np.linalg.norm(points[a] - points[b]))


def grasp_samples(kin):
    theta0 = float(kin.arm.solve_lifting(math.radians(153.8)).theta0)
    low, high = kin.arm.grasping_interval(theta0)
    return [joints_of(kin, theta1, theta0) for theta1 in np.linspace(high, low, 7)]


def test_every_link_keeps_its_length_over_a_grasp(kin, params, geometry):
    """Where the model closes the loops, every drawn link has its parameter's length."""
    arm, gi, finger, group = params.arm, params.gripper_input, params.finger, params.group
    for joints in grasp_samples(kin):
        points = geometry.points(joints)
        lengths = {("A", "B"): arm.l2, ("B", "C"): arm.l3, ("P", "C"): arm.l7,
                   ("G", "P"): arm.l8, ("slider", "C"): arm.l4,
                   ("slider_pin_l11", "bell_crank_joint"): gi.l11,
                   ("bell_crank_pivot", "bell_crank_joint"): gi.l12,
                   ("bell_crank_pivot", "bell_crank_tip"): gi.l13,
                   ("pusher_slot", "drive_pin"): gi.l14}
        for side in ("left", "right"):
            lengths.update({
                ("drive_pin", f"{side}_input_middle"): gi.l15,
                (f"{side}_mcp", f"{side}_K"): group.l16,
                (f"{side}_mcp", f"{side}_pip"): finger.l18,
                (f"{side}_pip", f"{side}_dip"): finger.l19,
                (f"{side}_dip", f"{side}_tip"): finger.l20,
                (f"{side}_pip", f"{side}_N"): group.l21,
                (f"{side}_dip", f"{side}_S"): group.l22,
                (f"{side}_K", f"{side}_N"): finger.l23,
                (f"{side}_N", f"{side}_S"): finger.l24,
            })
        for (a, b), length in lengths.items():
            assert distance(points, a, b) == pytest.approx(length, abs=1e-9), (a, b)
        # The slider pin of l11 is l10 from the slider pin of l4, across the arm.
        assert distance(points, "slider", "slider_pin_l11") == pytest.approx(gi.l10, abs=1e-12)


def test_the_arm_moves_in_the_x_z_plane_and_the_fingers_mirror_each_other(kin, geometry):
    for joints in grasp_samples(kin):
        points = geometry.points(joints)
        for name in ("A", "B", "C", "G", "P", "slider", "bell_crank_tip", "drive_pin"):
            assert points[name][1] == pytest.approx(0.0, abs=1e-12), name
        for name in ("mcp", "pip", "dip", "tip", "K", "N", "S"):
            left, right = points[f"left_{name}"], points[f"right_{name}"]
            np.testing.assert_allclose(right, left * [1.0, -1.0, 1.0], atol=1e-12)


def test_o1_sits_where_the_vehicle_parameters_put_it(kin, params, geometry):
    joints = joints_of(kin, HOME_THETA1, None, grasp=False, vehicle_x=0.7)
    points = geometry.points(joints)
    np.testing.assert_allclose(points["A"], [0.7 + params.arm.l1 - params.vehicle.x_ofs, 0.0,
                                             params.vehicle.h_base], atol=1e-12)
    np.testing.assert_allclose(points["G"] - points["A"], [-params.arm.l1, 0.0, params.arm.l0],
                               atol=1e-12)
    np.testing.assert_allclose(points["A_base"], [points["A"][0], 0.0, 0.15], atol=1e-12)
    np.testing.assert_allclose(geometry.vehicle_origin(joints), [0.7, 0.0, 0.0])
    # Moving the vehicle moves every point by as much along world x.
    moved = geometry.points(joints_of(kin, HOME_THETA1, None, grasp=False, vehicle_x=0.2))
    for name, point in points.items():
        np.testing.assert_allclose(point - moved[name], [0.5, 0.0, 0.0], atol=1e-12)


def test_polylines_follow_the_declared_points_in_order(kin, geometry):
    joints = grasp_samples(kin)[3]
    points = geometry.points(joints)
    lines = geometry.polylines(joints)
    assert list(lines) == [line.name for line in POLYLINES]
    assert len(set(lines)) == len(POLYLINES)
    for line in POLYLINES:
        np.testing.assert_array_equal(lines[line.name],
                                      np.array([points[name] for name in line.points]))
    assert {line.group for line in POLYLINES} == {"vehicle", "arm", "gripper_input",
                                                 "finger_link", "phalanx"}


def test_finger_frames_are_the_estimators(params, kin):
    estimator = GripperForceEstimator(params)
    for theta0, vehicle_x in ((0.9, 0.0), (1.3, -0.4)):
        for ours, theirs in zip(finger_frames(kin, theta0, vehicle_x),
                                estimator.finger_frames(theta0, vehicle_x), strict=True):
            for a, b in zip(ours, theirs, strict=True):
                np.testing.assert_array_equal(a, b)


def test_phalanx_frames_are_the_world_at_home_and_turn_with_the_phalanx(kin, geometry, params):
    home = joints_of(kin, HOME_THETA1, None, grasp=False)
    poses = geometry.phalanx_poses(home)
    np.testing.assert_allclose(poses.rotations, np.broadcast_to(np.eye(3), (6, 3, 3)),
                               atol=1e-12)
    home_points = geometry.points(home)
    theta0 = float(kin.arm.solve_lifting(math.radians(153.8)).theta0)
    bent = joints_of(kin, math.radians(140.0), theta0, alpha=(1.2, 0.4, 0.6))
    points = geometry.points(bent)
    poses = geometry.phalanx_poses(bent, points)
    ends = [("mcp", "pip"), ("pip", "dip"), ("dip", "tip")]
    for index, frame in enumerate(PHALANX_FRAMES):
        side = frame.split("_")[0]
        rotation = poses.rotations[index]
        np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(rotation) == pytest.approx(1.0)
        start, end = ends[index % 3]
        np.testing.assert_allclose(poses.origins[index], points[f"{side}_{start}"])
        # A vector fixed in the phalanx (its axis at home) is its axis now.
        home_axis = home_points[f"{side}_{end}"] - home_points[f"{side}_{start}"]
        axis = points[f"{side}_{end}"] - points[f"{side}_{start}"]
        np.testing.assert_allclose(poses.to_world(index, home_axis), axis, atol=1e-12)


def test_the_estimators_wrench_acts_at_its_contact_point(params, kin, geometry):
    """The estimated wrench (force -f n, moment -f d z about the joint) acts at d along the
    phalanx: its line of action's point nearest the joint is d e."""
    estimator = GripperForceEstimator(params)
    for index in range(6):
        force = -12.0 * estimator.normals[index]
        torque = -12.0 * 0.021 * estimator.hinge_axes[index]
        point = line_of_action_point(force, torque)
        np.testing.assert_allclose(point, 0.021 * estimator.directions[index], atol=1e-12)
    assert line_of_action_point(np.zeros(3), np.ones(3)) is None


def test_convex_hull_triangles_face_outwards_and_cover_the_prism():
    side, length = 0.064, 0.12
    vertices = pentagonal_prism_vertices(side, length)
    triangles = convex_hull_triangles(vertices)
    assert triangles.shape == (3 * 2 + 5 * 2, 3, 3)
    normals = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    outwards = np.einsum("ij,ij->i", normals, triangles.mean(axis=1))  # centre at the origin
    assert np.all(outwards > 0.0)
    area = 0.5 * np.linalg.norm(normals, axis=1).sum()
    pentagon = 0.25 * math.sqrt(5.0 * (5.0 + 2.0 * math.sqrt(5.0))) * side**2
    assert area == pytest.approx(2.0 * pentagon + 5.0 * side * length)


def test_joint_positions_refuse_missing_and_non_finite_values():
    position = dict.fromkeys(JOINT_NAMES, 0.1)
    assert JointPositions.from_mapping(position).left_alpha == (0.1, 0.1, 0.1)
    with pytest.raises(MeasurementError, match="lacks right_alpha3"):
        JointPositions.from_mapping({k: v for k, v in position.items() if k != "right_alpha3"})
    with pytest.raises(MeasurementError, match="theta4 = nan"):
        JointPositions.from_mapping(position | {"theta4": math.nan})


def test_a_state_the_linkage_cannot_take_is_refused(kin, geometry):
    joints = grasp_samples(kin)[0]
    with pytest.raises(MeasurementError, match="slider = 0.5 m"):
        geometry.points(replace(joints, slider_travel=0.5))
    with pytest.raises(MeasurementError, match="left_alpha3 = -0.5 rad"):
        geometry.points(replace(joints, left_alpha=(1.0, 0.0, -0.5)))
