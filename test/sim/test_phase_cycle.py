"""The phase machine runs whole loading cycles in the simulator (no ROS)."""

import math
from dataclasses import dataclass

import numpy as np
import pytest

from umlm_ros.model import UMLMKinematics, load_parameters
from umlm_ros.model.phases import CYCLE, Phase, PhaseMachine, PhaseSettings
from umlm_ros.sim.cycle import apply_step, measure, run_phase_cycle
from umlm_ros.sim.scene import UMLMScene


@dataclass(frozen=True)
class Plan:
    vehicle_x: float
    theta0: float
    theta1_pregrasp: float
    theta1_lock: float
    theta1_lift: float


def plan_for(scene, kinematics):
    """The object's grasp pose as a plan (vehicle where it stands)."""
    arm = kinematics.arm
    pose = scene.grasp_pose
    theta0 = float(arm.solve_lifting(pose.theta1_pregrasp).theta0)
    return Plan(0.0, theta0, pose.theta1_pregrasp, arm.grasping_interval(theta0)[0],
                pose.theta1_lift)


@pytest.fixture(scope="module")
def kinematics():
    return UMLMKinematics(load_parameters())


def machine_for(kinematics, **settings):
    arm = kinematics.arm
    stroke = float(arm.slider_travel(arm.geometry.theta4_right_stop))
    return PhaseMachine(PhaseSettings(**settings), stroke,
                        lambda theta0: arm.grasping_interval(theta0)[1])


@pytest.mark.parametrize("object_name", ["sphere", "cylinder", "prism", "irregular"])
def test_the_phase_machine_loads_each_object_and_lets_it_go(kinematics, object_name):
    scene = UMLMScene.from_parameters(object_name=object_name)
    cycle = run_phase_cycle(scene, machine_for(kinematics), plan_for(scene, kinematics))
    assert cycle.phases == [*CYCLE, Phase.RELEASE, Phase.RETRACT, Phase.IDLE], \
        cycle.transitions
    record = cycle.record
    z = np.array([p[2] for p in record.object_position])
    hold = record.of(Phase.HOLD)
    assert z[hold[-1]] - z[0] >= 0.05  # lifted at least 50 mm
    assert record.time[hold[-1]] - record.time[hold[0]] >= 2.0 - 0.011  # held 2 s
    assert record.slip(Phase.HOLD) < 1e-3
    retract = record.of(Phase.RETRACT)
    assert z[retract[-1]] < z[hold[-1]] - 0.05  # let go: it fell
    locked = next(reason for _, phase, reason in cycle.transitions if phase is Phase.LOCKED)
    assert "slider stopped" in locked


def test_the_prism_locks_the_slider_before_its_stop(kinematics):
    scene = UMLMScene.from_parameters(object_name="prism")
    cycle = run_phase_cycle(scene, machine_for(kinematics), plan_for(scene, kinematics),
                            release=False, hold_time=0.5)
    locked_at = next(t for t, phase, _ in cycle.transitions if phase is Phase.LOCKED)
    index = next(i for i, t in enumerate(cycle.record.time) if t >= locked_at)
    assert 0.008 < cycle.record.joints[index]["slider"] < 0.015  # 11.5 mm of the 21.4 mm
    assert cycle.phases[-1] is Phase.HOLD


def test_no_estimated_grasp_force_keeps_the_slider_from_locking_and_times_out(kinematics):
    # A (simulated) estimator that reports no force: the slider stops, but the lock guard
    # never passes, as for an object the fingers missed.
    scene = UMLMScene.from_parameters(object_name="sphere")
    machine = machine_for(kinematics, grasp_timeout=3.0)
    cycle = run_phase_cycle(scene, machine, plan_for(scene, kinematics),
                            grasp_force=lambda _scene: 0.0)
    assert cycle.phases[-1] is Phase.FAULT
    assert "GRASP timed out" in cycle.transitions[-1][2]
    assert "estimated grasp force 0.0 N" in cycle.transitions[-1][2]
    assert math.isfinite(cycle.record.time[-1])


@pytest.mark.parametrize("object_name", ["sphere", "prism"])
def test_an_object_taken_out_of_the_gripper_in_hold_is_a_fault_with_the_reason(
        kinematics, object_name):
    # The sphere is held with the slider on its stop, the prism with the slider held by it:
    # either way the fingers close on nothing once it is gone.
    scene = UMLMScene.from_parameters(object_name=object_name)
    machine = machine_for(kinematics)
    cycle = run_phase_cycle(scene, machine, plan_for(scene, kinematics), release=False,
                            hold_time=0.5)
    assert machine.phase is Phase.HOLD  # held 0.5 s: nothing moved
    theta1 = scene.joint_positions()["theta1"]
    taken_at = scene.time
    scene.remove_object()
    while machine.phase is Phase.HOLD and scene.time < taken_at + 2.0:
        scene.step(20)
        step = machine.update(measure(scene))
        apply_step(scene, step)
    assert machine.phase is Phase.FAULT, cycle.transitions
    assert machine.reason.startswith("object lost: finger angle"), machine.reason
    # Detected within settle_time (0.2 s) and a few samples of the fingers closing.
    assert scene.time - taken_at <= machine.settings.settle_time + 0.1
    assert scene.vehicle_command == 0.0
    assert scene.motor_target == pytest.approx(theta1, abs=math.radians(1.0))  # it holds


def test_a_grip_opened_behind_the_machines_back_in_hold_is_a_fault_with_the_reason(kinematics):
    # A raw motor command from elsewhere raises theta1 in HOLD: the slider runs back (the grip
    # opens, as in RELEASE) and the object falls.
    scene = UMLMScene.from_parameters(object_name="sphere")
    machine = machine_for(kinematics)
    run_phase_cycle(scene, machine, plan_for(scene, kinematics), release=False, hold_time=0.5)
    assert machine.phase is Phase.HOLD
    opened_at = scene.time
    scene.command_motor(position=scene.joint_positions()["theta1"] + math.radians(30.0),
                        velocity=0.3)
    while machine.phase is Phase.HOLD and scene.time < opened_at + 3.0:
        scene.step(20)
        apply_step(scene, machine.update(measure(scene)))
    assert machine.phase is Phase.FAULT
    # The slider's 1 mm first (7 mm by then), 0.29 s after the command.
    assert machine.reason.startswith("object lost: slider travel"), machine.reason
    assert scene.time - opened_at < 0.5
