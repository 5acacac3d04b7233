"""A loading cycle commanded by motor positions only: grasp, lift 50 mm, hold 2 s (issue 4)."""

import math

import numpy as np
import pytest

from umlm_ros.model.arm import ArmKinematics
from umlm_ros.model.grasp_poses import GRASP_POSES
from umlm_ros.model.parameters import default_config_path, load_parameters
from umlm_ros.model.phases import Phase
from umlm_ros.sim.cycle import CycleCommands, CycleRecord, run_loading_cycle
from umlm_ros.sim.scene import UMLMScene

LIFT_HEIGHT = 0.050  # m, issue 4
HOLD_SLIP = 3e-3  # m of object motion in the palm over the 2 s hold
STROKE = ArmKinematics(load_parameters(default_config_path()).arm).slider_stroke


def _cycle(object_name):
    scene = UMLMScene.from_parameters(object_name=object_name)
    return run_loading_cycle(scene, CycleCommands(hold_time=2.0))


@pytest.fixture(scope="module")
def sphere_cycle():
    return _cycle("sphere")


def _lift_and_slip(record):
    """Lift of the object's centre (m) and the largest motion of any of its points in the
    palm over the hold (m): a long object turning in the grasp slips at its ends."""
    hold = record.of(Phase.HOLD)
    z = np.array(record.object_position)[:, 2]
    return z[hold[-1]] - z[0], record.slip(Phase.HOLD)


def test_slip_counts_the_turn_of_the_object_at_its_farthest_point():
    record = CycleRecord(object_radius=0.3)
    angle = 0.01
    turn = np.array([[math.cos(angle), -math.sin(angle), 0.0],
                     [math.sin(angle), math.cos(angle), 0.0], [0.0, 0.0, 1.0]])
    for phase, shift, rotation in ((Phase.LIFT, 0.5, np.eye(3)), (Phase.HOLD, 0.0, np.eye(3)),
                                   (Phase.HOLD, 1e-3, turn), (Phase.HOLD, 0.0, np.eye(3))):
        record.phase.append(phase)
        record.object_in_palm.append(np.array([shift, 0.0, 0.0]))
        record.object_rotation_in_palm.append(rotation)
    assert record.slip(Phase.HOLD) == pytest.approx(1e-3 + 2 * math.sin(angle / 2) * 0.3)
    with pytest.raises(ValueError, match="GRASP"):
        record.slip(Phase.GRASP)


def test_sphere_is_grasped_lifted_50_mm_and_held_2_s(sphere_cycle):
    lift, slip = _lift_and_slip(sphere_cycle)
    assert lift > LIFT_HEIGHT
    # Soft contacts creep: 0.28 mm in the first 0.2 s of the hold, 0.12 mm in the last 0.2 s.
    assert slip < HOLD_SLIP


def test_slider_locks_before_the_arm_lifts_in_the_cycle(sphere_cycle):
    lift = sphere_cycle.of(Phase.LIFT)
    assert lift, "the arm never lifted"
    assert sphere_cycle.joints[lift[0]]["slider"] > STROKE - 0.5e-3
    grasp = sphere_cycle.of(Phase.GRASP)
    theta0 = [sphere_cycle.joints[i]["theta0"] for i in grasp]
    assert max(sphere_cycle.joints[i]["slider"] for i in grasp) > 0.75 * STROKE
    assert np.ptp(theta0) < math.radians(1.0)


def test_loops_stay_closed_over_the_whole_cycle(sphere_cycle):
    assert max(sphere_cycle.loop_error) <= 0.5e-3


@pytest.mark.parametrize("object_name", ["cylinder", "prism", "irregular"])
def test_other_objects_are_grasped_lifted_and_held(object_name):
    """Each from its own grasp pose (docs/simulation.md); the slider never leaves the grip."""
    record = _cycle(object_name)
    lift, slip = _lift_and_slip(record)
    assert lift > LIFT_HEIGHT and slip < HOLD_SLIP
    pose = GRASP_POSES[object_name]
    descend = record.of(Phase.DESCEND)
    assert record.joints[descend[-1]]["theta1"] == pytest.approx(pose.theta1_pregrasp,
                                                                 abs=math.radians(0.5))
    hold = [record.joints[i]["slider"] for i in record.of(Phase.HOLD)]
    assert np.ptp(hold) < 0.1e-3  # the fingers' loads do not push the slider back
