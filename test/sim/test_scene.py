"""The simulated mechanism against the model layer's kinematics, loop closure and determinism.

Topology is never scripted: in topology 1 the slider stays at its left stop because its
preloaded spring holds it there; topology 2 comes from the calibrated torque ramp
(test/sim/conftest.py, test_calibration.py), or from a known push on the slider.
"""

import math

import numpy as np
import pytest

from umlm_ros.model import UMLMKinematics, load_parameters
from umlm_ros.sim.errors import SimulationDivergedError
from umlm_ros.sim.scene import UMLMScene

DESCEND_LOOP_BOUND = 0.5e-3  # m, issue 4
ANGLE_TOLERANCE = math.radians(0.5)  # issue 4: same theta1 -> theta0 / theta4 within 0.5 deg
TRAVEL_TOLERANCE = 1e-3  # m, issue 4: slider travel within 1 mm


@pytest.fixture(scope='module')
def kin():
    return UMLMKinematics(load_parameters())


def wrapped(angle):
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@pytest.fixture(scope='module')
def descend():
    """Descend driven by the servo: theta1 from 60 to 150 deg at 0.5 rad/s, then settle."""
    scene = UMLMScene.from_parameters()
    scene.command_motor(position=math.radians(150.0), velocity=0.5)
    rows = []
    while scene.time < 3.6:
        scene.step(20)
        q = scene.joint_positions()
        rows.append((q['theta1'], q['theta0'], q['theta4'], q['slider'],
                     scene.loop_closure_errors().max))
    return np.array(rows)


def test_loop_closure_error_stays_below_half_a_millimetre_while_descending(descend):
    errors = descend[:, 4]
    message = f'max {errors.max() * 1e3:.4f} mm, median {np.median(errors) * 1e3:.4f} mm'
    assert errors.max() <= DESCEND_LOOP_BOUND, message


def test_descend_covers_the_range_with_the_slider_held_at_its_left_stop(descend, kin):
    theta1, theta4, slider = descend[:, 0], descend[:, 2], descend[:, 3]
    assert math.degrees(theta1[0]) < 61.0 and math.degrees(theta1[-1]) == pytest.approx(150.0,
                                                                                        abs=0.5)
    assert np.all(np.abs(slider) < 0.05e-3)
    assert np.all(np.abs(theta4 - kin.params.arm.theta4_left_stop) < math.radians(0.05))


def test_theta0_follows_topology_1_over_the_whole_descend(descend, kin):
    # Paper's signs: theta1 increasing lowers the arm (theta0 decreasing).
    theta1, theta0 = descend[:, 0], descend[:, 1]
    expected = kin.arm.solve_lifting(theta1).theta0
    assert np.max(np.abs(theta0 - expected)) < ANGLE_TOLERANCE
    assert theta0[-1] < theta0[0] - math.radians(25.0)


@pytest.mark.parametrize('theta1_deg', [75.0, 100.0, 125.0, 150.0, 200.0])
def test_quasi_static_theta0_agrees_with_the_model_in_topology_1(kin, theta1_deg):
    scene = UMLMScene.from_parameters()
    scene.command_motor(position=math.radians(theta1_deg), velocity=1.0)
    scene.step_for(abs(math.radians(theta1_deg - 60.0)) / 1.0 + 1.0)
    q, v = scene.joint_positions(), scene.joint_velocities()
    assert abs(v['theta1']) < 1e-3
    assert q['theta1'] == pytest.approx(math.radians(theta1_deg), abs=math.radians(1.0))
    expected = float(kin.arm.solve_lifting(q['theta1']).theta0)
    assert abs(q['theta0'] - expected) < ANGLE_TOLERANCE
    assert abs(q['slider']) < TRAVEL_TOLERANCE


def snapshot(scene):
    q = scene.joint_positions()
    q['h'] = scene.joint_position('pusher_joint')
    q['left_theta9'] = scene.joint_position('left_theta9_joint')
    q['right_theta9'] = scene.joint_position('right_theta9_joint')
    q['slider_speed'] = scene.joint_velocities()['slider']
    q['loop_error'] = scene.loop_closure_errors().max
    return q


@pytest.fixture(scope='module')
def ramp_states(torque_ramp):
    """Torque-ramp states in topology 2 before the fingers touch the sphere (at about 12 mm).

    Once they grip, the loads strain the soft loop constraints by a few tenths of a degree;
    the kinematic comparison is for the unloaded mechanism.
    """
    states = [q for q in torque_ramp.states if 1e-3 < q['slider'] < 10e-3]
    assert len(states) > 50
    return states[::10]


@pytest.fixture(scope='module')
def pushed_slider(kin):
    """Quasi-static states with the slider held mid-stroke by a known force on it.

    The force (qfrc_applied on slider_joint) is the spring force at the wanted travel, so
    with the default (light) arm the slider settles there; the fingers do not collide with
    each other, so they stay free (alpha2 = alpha3 = 0) over the stroke.
    """
    # A light, frictionless arm: the push alone decides the travel (a kinematic check).
    scene = UMLMScene.from_parameters(fingers_collide=False, arm_ballast_mass=0.0,
                                      arm_pivot_friction=0.0)
    stiffness = kin.params.dynamics.slider_spring_stiffness
    joint = scene.model.joint('slider_joint')
    preload = stiffness * (0.0 - scene.model.qpos_spring[joint.qposadr[0]])
    dof = joint.dofadr[0]
    scene.command_motor(position=math.radians(150.0), velocity=0.5)
    scene.step_for(3.5)
    states, force = [], 0.0
    # The push is the spring force at a nominal travel; the arm's weight pushes the slider the
    # same way (about 30 N here), so the travels come out at about 2, 6, 10, 13 and 18 mm.
    pushes = ((150.0, -0.005), (140.0, -0.002), (125.0, 0.002), (110.0, 0.004), (100.0, 0.008))
    for theta1, travel in pushes:
        scene.command_motor(position=math.radians(theta1), velocity=0.5)
        target = preload + stiffness * travel
        for step in range(1, 21):  # ramp the push over 1 s: a step would make it overshoot
            scene.data.qfrc_applied[dof] = force + (target - force) * step / 20
            scene.step_for(0.05)
        force = target
        scene.step_for(2.0)
        states.append(snapshot(scene))
    return states


@pytest.mark.parametrize('states', ['ramp_states', 'pushed_slider'])
def test_theta4_and_slider_travel_agree_with_the_model_in_topology_2(states, kin, request):
    for q in request.getfixturevalue(states):
        assert 1e-3 < q['slider'] < kin.arm.slider_stroke - 1e-3
        pose = kin.arm.solve_grasping(q['theta1'], q['theta0'])
        assert abs(q['theta4'] - float(pose.theta4)) < ANGLE_TOLERANCE
        assert abs(q['slider'] - float(kin.arm.slider_travel(q['theta4']))) < TRAVEL_TOLERANCE


@pytest.mark.parametrize('states', ['ramp_states', 'pushed_slider'])
def test_gripper_input_agrees_with_the_model_for_the_simulated_travel(states, kin, request):
    for q in request.getfixturevalue(states):
        state = kin.gripper_input.solve(q['slider'])
        assert abs(q['h'] - float(state.h)) < TRAVEL_TOLERANCE
        for side in ('left', 'right'):
            assert abs(wrapped(q[f'{side}_theta9'] - float(state.theta9))) < ANGLE_TOLERANCE


def test_free_fingers_agree_with_the_model_over_the_stroke(pushed_slider, kin):
    travels = [q['slider'] for q in pushed_slider]
    assert max(travels) - min(travels) > 0.015
    for q in pushed_slider:
        alpha1 = float(kin.finger.free_alpha1(kin.gripper_input.solve(q['slider']).theta9))
        for side in ('left', 'right'):
            assert abs(wrapped(q[f'{side}_alpha1'] - alpha1)) < ANGLE_TOLERANCE
            assert abs(q[f'{side}_alpha2']) < math.radians(0.1)
            assert abs(q[f'{side}_alpha3']) < math.radians(0.1)


def run_with_noise(seed, duration=0.5):
    scene = UMLMScene.from_parameters()
    rng = np.random.default_rng(seed)
    home = scene.motor_target
    history = []
    for _ in range(round(duration / scene.timestep / 10)):
        scene.command_motor(position=home + 0.05 * rng.standard_normal(), velocity=3.0)
        scene.command_vehicle(0.1 * rng.standard_normal())
        scene.step(10)
        history.append(np.array(list(scene.joint_positions().values())))
    return np.array(history)


def test_same_commands_and_seed_give_identical_joint_trajectories():
    first, second = run_with_noise(7), run_with_noise(7)
    assert np.array_equal(first, second)
    assert not np.array_equal(first, run_with_noise(8))


def test_reset_returns_to_the_initial_configuration():
    scene = UMLMScene.from_parameters()
    start = scene.joint_positions()
    scene.command_motor(position=math.radians(120.0), velocity=3.0, effort=20.0)
    scene.step_for(0.5)
    assert scene.joint_positions()['theta1'] != pytest.approx(start['theta1'])
    scene.reset()
    assert scene.time == 0.0
    assert scene.joint_positions() == start
    assert scene.motor_target == pytest.approx(start['theta1'])
    peak = scene.peak_torque
    assert scene.model.actuator_forcerange[0] == pytest.approx([-peak, peak])


def test_speed_limit_moves_the_set_point_at_the_commanded_speed():
    scene = UMLMScene.from_parameters()
    start = scene.motor_setpoint
    scene.command_motor(position=start + 1.0, velocity=0.5)
    scene.step_for(0.2)
    assert scene.motor_setpoint - start == pytest.approx(0.1, rel=1e-6)
    scene.command_motor(velocity=100.0)  # clamped to the no-load speed, 2 rad/s
    assert scene.peak_speed == 2.0
    scene.step_for(0.1)
    assert scene.motor_setpoint - start == pytest.approx(0.1 + 0.2, rel=1e-6)


def ramp_by_single_steps(scene, target, speed, steps):
    """The servo ramp as UMLMScene stepped it before: set-point moved in Python, one step per
    mj_step call; returns the set-point after each step."""
    import mujoco

    motor = scene.model.actuator('theta1_motor').id
    adr = scene.model.actuator_actadr[motor]
    max_move = speed * scene.timestep
    scene.data.ctrl[motor] = 0.0
    setpoints = []
    for _ in range(steps):
        gap = target - scene.data.act[adr]
        scene.data.act[adr] = target if abs(gap) <= max_move else (
            scene.data.act[adr] + math.copysign(max_move, gap))
        mujoco.mj_step(scene.model, scene.data)
        setpoints.append(float(scene.data.act[adr]))
    return setpoints


@pytest.mark.parametrize('block', [1, 7, 20, 333])
def test_stepping_in_blocks_is_bit_for_bit_the_step_by_step_ramp(block):
    """The set-point ramps inside MuJoCo (intvelocity, actearly) and lands on the target
    exactly: any block size gives the trajectory of a ramp moved one step at a time, up and
    down, landing between two blocks or inside one."""
    ours, theirs = UMLMScene.from_parameters(), UMLMScene.from_parameters()
    home = ours.motor_setpoint
    for target, speed in ((home + 0.2337, 1.9), (home + 0.03, 0.7), (home + 0.1, 2.0)):
        ours.command_motor(position=target, velocity=speed)
        steps = 800
        expected = ramp_by_single_steps(theirs, target, speed, steps)
        done = 0
        while done < steps:
            ours.step(min(block, steps - done))
            done = min(done + block, steps)
            assert ours.motor_setpoint == expected[done - 1]
        assert ours.motor_setpoint == target
        assert np.array_equal(ours.data.qpos, theirs.data.qpos)
        assert np.array_equal(ours.data.qvel, theirs.data.qvel)


def test_a_zero_speed_holds_the_set_point_short_of_the_target():
    scene = UMLMScene.from_parameters()
    start = scene.motor_setpoint
    scene.command_motor(position=start + 0.5, velocity=0.0)
    scene.step(100)
    assert scene.motor_setpoint == start
    assert scene.motor_target == pytest.approx(start + 0.5)


def test_a_diverged_state_is_reported():
    scene = UMLMScene.from_parameters()
    scene.data.qvel[0] = float('nan')
    with pytest.raises(SimulationDivergedError, match='diverged'):
        scene.step(1)


def test_a_sphere_let_go_rolling_comes_to_rest_on_the_ground():
    """Issue 10: without rolling resistance a knocked-off sphere rolled on past x = -39 m."""
    scene = UMLMScene.from_parameters(object_name='sphere')
    joint = scene.model.joint('object_joint')
    position, velocity = joint.qposadr[0], joint.dofadr[0]
    scene.data.qpos[position:position + 3] = (1.0, 0.0, 0.05)
    scene.data.qvel[velocity:velocity + 3] = (0.7, 0.0, 0.0)
    scene.step_for(8.0)
    assert np.linalg.norm(scene.data.qvel[velocity:velocity + 6]) < 1e-3
    assert scene.data.qpos[position] - 1.0 < 1.0
