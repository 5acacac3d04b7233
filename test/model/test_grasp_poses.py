"""The grasp-pose table and the point a pose grasps (umlm_ros/model/grasp_poses.py, issue 11)."""

import math

import numpy as np
import pytest

from umlm_ros.model import VehicleArmPlanner
from umlm_ros.model.grasp_poses import GRASP_POSES, PAPER_PREGRASP, grasp_pose, pregrasp_point


def test_every_object_has_a_pose_below_its_lock():
    assert grasp_pose("sphere") == PAPER_PREGRASP
    assert math.degrees(grasp_pose("cylinder").theta1_pregrasp) == pytest.approx(110.0)
    for pose in GRASP_POSES.values():
        assert pose.theta1_lift < pose.theta1_pregrasp
    with pytest.raises(ValueError, match="object = 'cube' has no grasp pose; the objects are "
                                         "sphere, prism, irregular, cylinder"):
        grasp_pose("cube")


@pytest.mark.parametrize("object_name", sorted(GRASP_POSES))
@pytest.mark.parametrize("vehicle_x", [0.0, 0.4])
def test_a_target_on_the_pregrasp_point_plans_back_to_the_pose(params, object_name, vehicle_x):
    """The placement's point and the planner's plan are one function: planned from the point,
    the pose and the vehicle come back (closed form with a given depth)."""
    planner = VehicleArmPlanner(params)
    pose = grasp_pose(object_name)
    depth = 0.1
    point = pregrasp_point(planner, pose.theta1_pregrasp, vehicle_x, depth)
    theta0 = float(np.asarray(planner.kinematics.arm.solve_lifting(pose.theta1_pregrasp).theta0))
    assert point == pytest.approx(planner.grasp_point(theta0, vehicle_x, depth), abs=0.0)
    assert point[1] == 0.0
    plan = planner.plan(point, depth)
    assert plan.theta1_pregrasp == pytest.approx(pose.theta1_pregrasp, abs=1e-9)
    assert plan.vehicle_x == pytest.approx(vehicle_x, abs=1e-9)
    assert plan.theta0 == pytest.approx(theta0, abs=1e-9)
