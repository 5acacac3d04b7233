"""The servo range in the scene (issue 8): the actuator's actrange (its set-point's range) is
``ArmKinematics.servo_range()``, targets beyond it are clamped, and the arm comes back from
both ends. Before, a target at the crank's dead point (4.833 rad) jammed the arm there: lifting
it out needed more torque than the motor's 60 N m (docs/simulation.md, "The servo range")."""

import math

import pytest

from umlm_ros.model import UMLMKinematics, load_parameters
from umlm_ros.sim.mjcf import build_spec
from umlm_ros.sim.scene import UMLMScene
from umlm_ros.sim.scene_options import MOTOR_ACTUATOR

MOVE_TIME = 3.0  # s at the full 2 rad/s: enough to cross the whole range and settle
RETURN_TIME = 3.0  # s to come back to mid-range
RETURN_TOLERANCE = 0.02  # rad: the servo lags by its load over kp = 2000 N m/rad (7 mrad here)
UNSATURATED = 0.9  # the motor's torque after the return, as a fraction of its peak


@pytest.fixture(scope="module")
def scene():
    return UMLMScene.from_parameters(object_name="sphere")


@pytest.fixture(scope="module")
def params():
    return load_parameters()


@pytest.fixture(scope="module")
def arm(params):
    return UMLMKinematics(params).arm


def _servo_range(scene):
    return tuple(scene.model.actuator_actrange[scene.model.actuator(MOTOR_ACTUATOR).id])


def test_actrange_is_the_model_servo_range(scene, arm):
    assert _servo_range(scene) == pytest.approx(arm.servo_range(), abs=1e-12)


def _visit_and_return(scene, target):
    """From mid-range, go to ``target`` at full speed, then back to mid-range.

    Returns the theta1 extremes of the visit (rad), the theta1 after the return (rad) and
    the largest motor torque over the last 0.5 s of the return (N m).
    """
    low, high = _servo_range(scene)
    middle = 0.5 * (low + high)
    scene.reset()
    scene.command_motor(position=middle, velocity=scene.peak_speed)
    scene.step_for(MOVE_TIME)
    scene.command_motor(position=target)
    visited = []
    for _ in range(round(MOVE_TIME / 0.01)):
        scene.step_for(0.01)
        visited.append(scene.joint_positions()["theta1"])
    scene.command_motor(position=middle)
    scene.step_for(RETURN_TIME - 0.5)
    torques = []
    for _ in range(50):
        scene.step_for(0.01)
        torques.append(abs(scene.motor_torque()))
    return (min(visited), max(visited)), scene.joint_positions()["theta1"], max(torques)


@pytest.mark.parametrize(
    "target, end",
    [("high", "high"), (100.0, "high"), ("low", "low"), (-100.0, "low")],
    ids=["high end", "beyond the high end", "low end", "beyond the low end"],
)
def test_the_arm_comes_back_from_each_end_of_the_servo_range(scene, arm, params, target, end):
    low, high = _servo_range(scene)
    position = {"high": high, "low": low}.get(target, target)
    (lowest, highest), back, torque = _visit_and_return(scene, position)
    assert scene.motor_target == pytest.approx(0.5 * (low + high))
    # The visit stayed inside topology 1's reach at both slider stops: on the model's branch.
    for theta4 in (params.arm.theta4_left_stop, params.arm.theta4_right_stop):
        reach_low, reach_high = arm.lifting_interval(theta4)
        assert reach_low < lowest and highest < reach_high
    reached = lowest if end == "low" else highest
    assert reached == pytest.approx(low if end == "low" else high, abs=0.02)
    assert back == pytest.approx(0.5 * (low + high), abs=RETURN_TOLERANCE)
    assert torque < UNSATURATED * scene.peak_torque


def test_a_target_at_the_dead_point_jams_the_arm(arm, params):
    """Why the range ends short of the dead point: with the old range (topology 1's reach
    at the right stop, up to 4.833 rad) the arm stays at the dead point, the motor saturated."""
    scene = UMLMScene.from_parameters(object_name="sphere")
    motor = scene.model.actuator(MOTOR_ACTUATOR).id
    scene.model.actuator_actrange[motor] = arm.lifting_interval(params.arm.theta4_right_stop)
    scene.command_motor(position=100.0)
    scene.step_for(MOVE_TIME)
    scene.command_motor(position=math.radians(60.0))
    scene.step_for(RETURN_TIME)
    # Still at 4.821 rad (r = 1.08): lifting the arm out needs about 82 N m.
    assert scene.joint_positions()["theta1"] > arm.servo_range()[1]
    assert abs(scene.motor_torque()) == pytest.approx(scene.peak_torque)


@pytest.mark.parametrize("theta1_home_deg", [56.5, 276.0])
def test_a_home_pose_outside_the_servo_range_is_refused(theta1_home_deg):
    """Inside topology 1's reach but outside the servo range: the servo could not hold it."""
    with pytest.raises(ValueError, match=r"theta1_home = .* outside the servo range"):
        build_spec(theta1_home=math.radians(theta1_home_deg))
