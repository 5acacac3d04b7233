"""Shared simulation fixtures: the calibrated torque-ramp experiment (issue 4)."""

import math
from dataclasses import dataclass

import numpy as np
import pytest

from umlm_ros.sim.scene import UMLMScene

RAMP_RATE = 1.0  # N m/s: slow against the mechanism's dynamics (tens of ms)
RAMP_STEP = 0.01  # s between torque-limit updates and samples
PREGRASP_THETA1 = math.radians(153.8)


@dataclass(frozen=True)
class TorqueRamp:
    """Samples of the torque-ramp experiment at the pre-grasp pose.

    ``torque`` is the ramped torque limit (N m, clockwise); ``states`` the joint positions at
    each sample; ``descent_loop_error`` and ``loop_error`` the largest loop-closure error (m)
    during the descent and at each ramp sample.
    """

    torque: np.ndarray
    states: list
    loop_error: np.ndarray
    descent_loop_error: float
    theta0_pregrasp: float
    stroke: float


def run_torque_ramp(max_torque=40.0, object_name="sphere", **options):
    """Descend to the pre-grasp pose, then ramp the clockwise torque limit from zero.

    The motor's position target is far clockwise (theta1 = 60 deg), so the servo saturates and
    applies exactly the torque limit: a torque ramp, as in the calibration of issue 4.
    """
    scene = UMLMScene.from_parameters(object_name=object_name, **options)
    scene.command_motor(position=PREGRASP_THETA1, velocity=0.5, effort=40.0)
    descent_error = 0.0
    while scene.time < 5.0:
        scene.step_for(0.05)
        descent_error = max(descent_error, scene.loop_closure_errors().max)
    theta0 = scene.joint_positions()["theta0"]
    scene.command_motor(position=math.radians(60.0), velocity=scene.peak_speed, effort=0.0)
    torques, states, errors = [], [], []
    torque = 0.0
    while torque < max_torque:
        torque += RAMP_RATE * RAMP_STEP
        scene.command_motor(effort=torque)
        scene.step_for(RAMP_STEP)
        q = scene.joint_positions()
        q["h"] = scene.joint_position("pusher_joint")
        q["left_theta9"] = scene.joint_position("left_theta9_joint")
        q["right_theta9"] = scene.joint_position("right_theta9_joint")
        torques.append(torque)
        states.append(q)
        errors.append(scene.loop_closure_errors().max)
        if q["theta0"] - theta0 > math.radians(5.0):
            break  # lifted well clear: the experiment is over
    stroke = float(scene.model.jnt_range[scene.model.joint("slider_joint").id][1])
    return TorqueRamp(np.array(torques), states, np.array(errors), descent_error, theta0, stroke)


@pytest.fixture(scope="session")
def torque_ramp():
    """The calibrated experiment with the sphere (Table 1) and group B."""
    return run_torque_ramp()
