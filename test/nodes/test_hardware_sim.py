"""hardware_sim in process: the topic contract, commands, bad input, services, parameters."""

import math
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, Twist, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger

from umlm_ros.model.commands import MotorLimits, check_motor_command
from umlm_ros.model.parameters import default_config_path
from umlm_ros.nodes import hardware_sim
from umlm_ros.nodes.conversions import (
    MotorCommand,
    joint_state_arrays,
    motor_command_message,
    stamp_ns_of,
    vector_of,
)
from umlm_ros.nodes.errors import CommandError, ConfigurationError
from umlm_ros.nodes.hardware_sim import PARAMETERS, HardwareSim
from umlm_ros.sim.scene import JOINT_STATE_NAMES

WRENCH_NAMES = [f'{side}_{index}' for side in ('left', 'right') for index in (1, 2, 3)]
PHALANX_FRAMES = {f'{side}_{index}': f'{side}_{part}'
                  for side in ('left', 'right')
                  for index, part in ((1, 'proximal'), (2, 'middle'), (3, 'distal'))}

CONTRACT_TOPICS = {
    '/clock': 'rosgraph_msgs/msg/Clock',
    '/umlm/joint_states': 'sensor_msgs/msg/JointState',
    '/umlm/odom': 'nav_msgs/msg/Odometry',
    '/umlm/sim/object_pose': 'geometry_msgs/msg/PoseStamped',
    '/umlm/motor_command': 'sensor_msgs/msg/JointState',
    '/umlm/cmd_vel': 'geometry_msgs/msg/Twist',
    **{f'/umlm/sim/contact_wrench/{name}': 'geometry_msgs/msg/WrenchStamped'
       for name in WRENCH_NAMES},
}
CONTRACT_SERVICES = {
    '/umlm/sim/reset': 'std_srvs/srv/Trigger',
    '/umlm/sim/pause': 'std_srvs/srv/SetBool',
    '/umlm/sim/drop_object': 'std_srvs/srv/Trigger',
}
HOME_THETA1 = math.radians(60.0)


def parameters(**values):
    return [Parameter(name, value=value) for name, value in values.items()]


def graph(node):
    topics = dict(node.get_topic_names_and_types())
    services = dict(node.get_service_names_and_types())
    return topics, services


def contract_visible(node, topics, services, prefix='/umlm'):
    found_topics, found_services = graph(node)
    wanted = {name.replace('/umlm', prefix, 1): kind for name, kind in topics.items()}
    wanted_services = {name.replace('/umlm', prefix, 1): kind for name, kind in services.items()}
    return all(found_topics.get(name) == [kind] for name, kind in wanted.items()) and all(
        found_services.get(name) == [kind] for name, kind in wanted_services.items())


def latest_joints(sim, condition=lambda joints, msg: True, timeout=10.0):
    msg = sim.wait_for_message(
        JointState, '/umlm/joint_states',
        lambda m: condition(joint_state_arrays(m), m), timeout=timeout)
    return joint_state_arrays(msg), msg


def test_every_topic_and_service_appears_with_the_contract_names_and_types(make_sim):
    sim = make_sim(real_time_factor=1.0)
    assert sim.spin_until(lambda: contract_visible(sim.probe, CONTRACT_TOPICS,
                                                   CONTRACT_SERVICES)), graph(sim.probe)
    assert sim.node.get_fully_qualified_name() == '/umlm/hardware_sim'


def test_joint_states_name_every_joint_with_sane_values(make_sim):
    sim = make_sim(real_time_factor=2.0)
    joints, msg = latest_joints(sim)
    assert list(msg.name) == list(JOINT_STATE_NAMES)
    values = np.array(list(joints.values()))
    assert np.all(np.isfinite(values))
    theta1, _, theta1_torque = joints['theta1']
    assert theta1 == pytest.approx(HOME_THETA1, abs=math.radians(1.0))
    assert 0.0 < abs(theta1_torque) <= sim.node.limits.peak_torque  # it holds the arm
    assert abs(joints['slider'][0]) < 1e-3  # at the left stop, m
    assert joints['slider'][2] < 0.0  # the preloaded spring pushes it to the left stop
    assert joints['theta0'][0] == pytest.approx(
        sim.node._scene.joint_positions()['theta0'], abs=math.radians(2.0))
    assert stamp_ns_of(msg.header.stamp) > 0


def test_clock_advances_and_stamps_the_state(make_sim):
    sim = make_sim(real_time_factor=0.0, publish_rate=50.0)
    clocks = sim.listen(Clock, '/clock')
    assert sim.spin_until(lambda: len(clocks) >= 5)
    stamps = [stamp_ns_of(msg.clock) for msg in clocks]
    assert all(later > earlier for earlier, later in zip(stamps, stamps[1:], strict=False))
    # 50 Hz of sim time: every stamp is a multiple of 20 ms.
    assert all(stamp % 20_000_000 == 0 for stamp in stamps)
    _, msg = latest_joints(sim)
    assert stamp_ns_of(msg.header.stamp) % 20_000_000 == 0


def test_real_time_factor_paces_the_clock(make_sim):
    sim = make_sim(real_time_factor=2.0)
    first = sim.wait_for_message(Clock, '/clock')
    start_wall = time.monotonic()
    sim.spin_for(1.0)
    last = sim.wait_for_message(Clock, '/clock')
    elapsed_wall = time.monotonic() - start_wall
    simulated = (stamp_ns_of(last.clock) - stamp_ns_of(first.clock)) / 1e9
    assert simulated / elapsed_wall == pytest.approx(2.0, rel=0.2)


def test_run_time_change_of_real_time_factor_is_validated(make_sim):
    sim = make_sim(real_time_factor=1.0)
    for bad in (-1.0, math.nan, math.inf, 101.0):
        refused = sim.node.set_parameters([Parameter('real_time_factor', value=bad)])[0]
        assert not refused.successful and 'real_time_factor' in refused.reason, bad
        assert sim.node.runner.real_time_factor == 1.0
    read_only = sim.node.set_parameters([Parameter('timestep', value=0.001)])[0]
    assert not read_only.successful
    accepted = sim.node.set_parameters([Parameter('real_time_factor', value=0.0)])[0]
    assert accepted.successful
    assert sim.node.config.real_time_factor == 0.0
    # Flat out now: well above 1x.
    first = sim.wait_for_message(Clock, '/clock')
    start = time.monotonic()
    sim.spin_for(0.5)
    last = sim.wait_for_message(Clock, '/clock')
    assert (stamp_ns_of(last.clock) - stamp_ns_of(first.clock)) / 1e9 > 2.0 * (
        time.monotonic() - start)


def test_motor_command_moves_theta1_and_lowers_the_arm(make_sim):
    sim = make_sim(real_time_factor=0.0)
    before, _ = latest_joints(sim)
    target = math.radians(90.0)
    sim.publish(JointState, '/umlm/motor_command',
                motor_command_message(MotorCommand(position=target, velocity=2.0)))
    after, _ = latest_joints(
        sim, lambda joints, msg: abs(joints['theta1'][0] - target) < math.radians(0.5))
    assert sim.node.motor_target == pytest.approx(target)
    # Paper's signs (Fig. 3): theta1 increasing lowers the arm, theta0 decreasing.
    assert after['theta0'][0] < before['theta0'][0] - math.radians(5.0)


@pytest.mark.parametrize('object_name, pregrasp_deg, lift_deg',
                         [('sphere', 153.8, 96.0), ('cylinder', 110.0, 65.0)])
def test_a_topic_level_loading_cycle_lifts_the_object(make_sim, object_name, pregrasp_deg,
                                                      lift_deg):
    """What a user's script does: descend, one close-and-lift command, watch object_pose."""
    sim = make_sim(real_time_factor=0.0, object=object_name)
    start = sim.wait_for_message(PoseStamped, '/umlm/sim/object_pose')
    pregrasp, lift = math.radians(pregrasp_deg), math.radians(lift_deg)
    sim.publish(JointState, '/umlm/motor_command',
                motor_command_message(MotorCommand(position=pregrasp, velocity=0.5)))
    # The servo lags its target by the load over its stiffness (2000 N m/rad): up to 1 deg.
    latest_joints(sim, lambda joints, msg: abs(joints['theta1'][0] - pregrasp) < math.radians(1.0),
                  timeout=30.0)
    sim.publish(JointState, '/umlm/motor_command',
                motor_command_message(MotorCommand(position=lift, velocity=0.3)))
    joints, _ = latest_joints(
        sim, lambda joints, msg: abs(joints['theta1'][0] - lift) < math.radians(2.0),
        timeout=30.0)
    assert joints['slider'][0] > 0.02  # the slider closed the gripper on its way
    lifted = sim.wait_for_message(
        PoseStamped, '/umlm/sim/object_pose',
        lambda msg: stamp_ns_of(msg.header.stamp) > stamp_ns_of(start.header.stamp) + 10**9)
    assert lifted.pose.position.z - start.pose.position.z > 0.05


def bad_motor_commands():
    def state(**fields):
        msg = JointState()
        msg.name = fields.pop('name', ['theta1'])
        for key, value in fields.items():
            setattr(msg, key, value)
        return msg

    return {
        'NaN position': state(position=[math.nan]),
        'inf speed': state(position=[2.0], velocity=[math.inf]),
        'NaN torque': state(effort=[math.nan]),
        'wrong name': state(name=['theta0'], position=[2.0]),
        'two names': state(name=['theta1', 'theta0'], position=[2.0, 1.0]),
        'no name': state(name=[], position=[2.0]),
        'two positions for one name': state(position=[2.0, 2.1]),
        'negative speed': state(position=[2.0], velocity=[-1.0]),
        'zero speed': state(position=[2.0], velocity=[0.0]),
        'negative torque limit': state(position=[2.0], effort=[-5.0]),
    }


def test_bad_motor_commands_are_dropped_and_leave_the_target_alone(make_sim):
    sim = make_sim(real_time_factor=0.0)
    target = sim.node.motor_target
    torque_limit = sim.node.motor_torque_limit
    bad = bad_motor_commands()
    publisher = sim.publish(JointState, '/umlm/motor_command', JointState(name=['theta1']))
    for msg in bad.values():
        publisher.publish(msg)
    assert sim.spin_until(lambda: sim.node.rejected['motor_command'] == len(bad)), \
        sim.node.rejected
    clock = sim.wait_for_message(Clock, '/clock')  # still publishing
    later = sim.wait_for_message(
        Clock, '/clock', lambda msg: stamp_ns_of(msg.clock) > stamp_ns_of(clock.clock))
    assert later
    assert sim.node.motor_target == target
    assert sim.node.motor_torque_limit == torque_limit
    joints, _ = latest_joints(sim)
    assert np.all(np.isfinite(np.array(list(joints.values()))))
    assert joints['theta1'][0] == pytest.approx(HOME_THETA1, abs=math.radians(1.0))


def test_limits_beyond_the_motor_are_clamped_and_applied(make_sim):
    sim = make_sim(real_time_factor=0.0)
    warned = []
    warn = sim.node._warn
    sim.node._warn = lambda kind, text: (warned.append((kind, text)), warn(kind, text))
    peak = sim.node.limits.peak_torque
    sim.publish(JointState, '/umlm/motor_command', motor_command_message(
        MotorCommand(position=100.0, velocity=1e3, effort=10 * peak)))
    assert sim.spin_until(lambda: sim.node.motor_torque_limit == peak
                          and sim.node.motor_target == sim.node.limits.position_high)
    assert sim.node.rejected['motor_command:clamped'] == 1  # one message
    # One warning for the message, naming every clamped field (issue 10).
    (kind, text), = [item for item in warned if item[0] == 'motor_command_clamped']
    assert 'position = 100.0' in text and 'velocity = 1000.0' in text and 'effort' in text
    assert sim.node.rejected['motor_command'] == 0
    # A torque limit below the peak is applied as is; missing fields keep their values.
    sim.publish(JointState, '/umlm/motor_command',
                motor_command_message(MotorCommand(effort=5.0)))
    assert sim.spin_until(lambda: sim.node.motor_torque_limit == 5.0)
    assert sim.node.motor_target == sim.node.limits.position_high


def test_the_arm_comes_back_from_a_target_beyond_the_servo_range(make_sim):
    """Issue 8: position 100 used to reach the crank's dead point and jam the arm there."""
    sim = make_sim(real_time_factor=0.0)
    high = sim.node.limits.position_high
    sim.publish(JointState, '/umlm/motor_command',
                motor_command_message(MotorCommand(position=100.0)))
    latest_joints(sim, lambda joints, msg: joints['theta1'][0] > high - 0.02, timeout=30.0)
    sim.publish(JointState, '/umlm/motor_command',
                motor_command_message(MotorCommand(position=HOME_THETA1)))
    joints, _ = latest_joints(
        sim, lambda joints, msg: abs(joints['theta1'][0] - HOME_THETA1) < 0.01, timeout=30.0)
    assert abs(joints['theta1'][2]) < 0.9 * sim.node.limits.peak_torque


def test_check_motor_command_clamps_to_the_motor_and_refuses_what_makes_no_sense():
    limits = MotorLimits(position_low=1.0, position_high=4.0, peak_torque=40.0,
                         peak_speed=3.0, vehicle_speed=1.0)
    command, notes = check_motor_command(MotorCommand(5.0, 10.0, 100.0), limits)
    assert command == MotorCommand(4.0, 3.0, 40.0)
    assert len(notes) == 3 and 'clamped to 40 N*m' in notes[2]
    assert check_motor_command(MotorCommand(2.0, 1.0, 0.0), limits) == (
        MotorCommand(2.0, 1.0, 0.0), [])
    with pytest.raises(CommandError, match='speed limit'):
        check_motor_command(MotorCommand(velocity=-1.0), limits)
    with pytest.raises(CommandError, match='torque limit'):
        check_motor_command(MotorCommand(effort=-1.0), limits)


def test_cmd_vel_drives_the_vehicle_and_bad_speeds_are_refused(make_sim):
    # Flat out, the default cmd_vel_timeout (0.5 s of sim time) is a fraction of a wall
    # second: the one command here must hold until the checks have seen it.
    sim = make_sim(real_time_factor=0.0, cmd_vel_timeout=10.0)
    start = sim.wait_for_message(Odometry, '/umlm/odom')
    assert (start.header.frame_id, start.child_frame_id) == ('odom', 'base_link')
    publisher = sim.publish(Twist, '/umlm/cmd_vel', Twist())
    nan = Twist()
    nan.linear.x = math.nan
    publisher.publish(nan)
    assert sim.spin_until(lambda: sim.node.rejected['cmd_vel'] == 1)
    assert sim.node.vehicle_command == 0.0
    # NaN anywhere drops the whole message (issue 10: it used to drive at linear.x).
    partly = Twist()
    partly.linear.x, partly.angular.z = 0.2, math.nan
    publisher.publish(partly)
    assert sim.spin_until(lambda: sim.node.rejected['cmd_vel'] == 2)
    sim.spin_for(0.2)
    assert sim.node.vehicle_command == 0.0
    forward = Twist()
    forward.linear.x = 0.3
    publisher.publish(forward)
    moved = sim.wait_for_message(
        Odometry, '/umlm/odom', lambda msg: msg.pose.pose.position.x > start.pose.pose.position.x
        + 0.05)
    assert moved.twist.twist.linear.x == pytest.approx(0.3, abs=0.05)
    joints, _ = latest_joints(sim)
    assert joints['vehicle_x'][0] > 0.05
    too_fast = Twist()
    too_fast.linear.x = -50.0
    publisher.publish(too_fast)
    assert sim.spin_until(lambda: sim.node.vehicle_command == -sim.node.limits.vehicle_speed)


def vehicle_speeds(messages):
    """(stamp ns, vehicle_x speed m/s) of each joint_states message."""
    out = []
    for msg in messages:
        index = list(msg.name).index('vehicle_x')
        out.append((stamp_ns_of(msg.header.stamp), msg.velocity[index]))
    return out


def test_without_cmd_vel_for_cmd_vel_timeout_the_vehicle_stops_and_the_motor_holds(make_sim):
    sim = make_sim(real_time_factor=2.0, cmd_vel_timeout=0.3)
    states = sim.listen(JointState, '/umlm/joint_states')
    sim.publish(JointState, '/umlm/motor_command',
                motor_command_message(MotorCommand(position=math.radians(90.0), velocity=1.0)))
    forward = Twist()
    forward.linear.x = 0.3
    sim.publish(Twist, '/umlm/cmd_vel', forward)  # once: then the link is "lost"
    assert sim.spin_until(lambda: sim.node.vehicle_timeouts)
    stopped_at, = sim.node.vehicle_timeouts
    assert sim.spin_until(lambda: states and stamp_ns_of(states[-1].header.stamp)
                          >= stopped_at + 300_000_000)
    speeds = vehicle_speeds(states)
    # The drive follows its command with a time constant of about 22 ms (vehicle_kv): the
    # first state at 0.1 m/s comes within one publish period (10 ms) of the command.
    moving = [stamp for stamp, speed in speeds if speed > 0.1]
    assert moving, speeds
    assert 0.29 - 1e-9 <= (stopped_at - moving[0]) / 1e9 <= 0.3 + 1e-9
    # The speed then decays with the same time constant: below 2 mm/s 0.15 s later.
    after = [speed for stamp, speed in speeds if stamp >= stopped_at + 150_000_000]
    assert after and max(abs(speed) for speed in after) < 2e-3
    assert sim.node.vehicle_command == 0.0
    assert sim.node.motor_target == pytest.approx(math.radians(90.0))  # the motor holds


def test_cmd_vel_at_20_hz_keeps_the_vehicle_moving_past_the_timeout(make_sim):
    sim = make_sim(real_time_factor=1.0, cmd_vel_timeout=0.5)
    forward = Twist()
    forward.linear.x = 0.1
    publisher = sim.publish(Twist, '/umlm/cmd_vel', forward)
    deadline = time.monotonic() + 1.5  # three timeouts
    while time.monotonic() < deadline:
        publisher.publish(forward)
        sim.spin_for(0.05)
    assert sim.node.vehicle_timeouts == []
    assert sim.node.vehicle_command == pytest.approx(0.1)
    assert sim.spin_until(lambda: sim.node.vehicle_timeouts)  # and once they stop, it stops


def test_pause_stops_the_clock_and_resume_restarts_it(make_sim):
    sim = make_sim(real_time_factor=0.0)
    sim.wait_for_message(Clock, '/clock')
    paused = sim.call(SetBool, '/umlm/sim/pause', SetBool.Request(data=True))
    assert paused.success and paused.message.startswith('paused'), paused.message
    assert sim.node.paused
    stopped_at = sim.node.sim_time_ns()
    clocks = sim.listen(Clock, '/clock')
    sim.spin_for(0.3)
    clocks.clear()
    sim.spin_for(0.3)
    assert clocks == [] and sim.node.sim_time_ns() == stopped_at
    again = sim.call(SetBool, '/umlm/sim/pause', SetBool.Request(data=True))
    assert again.success and again.message.startswith('already paused')
    resumed = sim.call(SetBool, '/umlm/sim/pause', SetBool.Request(data=False))
    assert resumed.success and resumed.message.startswith('running')
    assert sim.spin_until(lambda: any(stamp_ns_of(m.clock) > stopped_at for m in clocks))


def test_reset_returns_to_the_keyframe_and_replaces_the_object(make_sim):
    sim = make_sim(real_time_factor=0.0)
    initial_object = sim.wait_for_message(PoseStamped, '/umlm/sim/object_pose')
    assert initial_object.header.frame_id == 'world'
    sim.publish(JointState, '/umlm/motor_command',
                motor_command_message(MotorCommand(position=math.radians(120.0), velocity=3.0)))
    latest_joints(sim, lambda joints, msg: joints['theta1'][0] > math.radians(100.0))
    scene = sim.node._scene
    address = scene.model.joint('object_joint').qposadr[0]

    def push_object_aside():  # runs on the physics thread, like every request
        scene.data.qpos[address] += 0.2

    assert sim.node.runner.post(push_object_aside).done.wait(5.0)
    x0 = initial_object.pose.position.x
    sim.wait_for_message(PoseStamped, '/umlm/sim/object_pose',
                         lambda msg: msg.pose.position.x > x0 + 0.1)
    before_reset = sim.node.sim_time_ns()
    answer = sim.call(Trigger, '/umlm/sim/reset', Trigger.Request())
    assert answer.success and 'reset' in answer.message, answer.message
    assert sim.node.motor_target == pytest.approx(HOME_THETA1)
    # The clock keeps running across the reset: it happened at or after before_reset.
    reset_at = sim.node.last_reset_ns
    assert reset_at >= before_reset > 0
    joints, _ = latest_joints(sim, lambda joints, msg: stamp_ns_of(msg.header.stamp) > reset_at)
    assert joints['theta1'][0] == pytest.approx(HOME_THETA1, abs=math.radians(2.0))
    pose = sim.wait_for_message(PoseStamped, '/umlm/sim/object_pose',
                                lambda msg: stamp_ns_of(msg.header.stamp) > reset_at)
    assert np.allclose(vector_of(pose.pose.position), vector_of(initial_object.pose.position),
                       atol=2e-3)


def test_drop_object_takes_the_object_away_and_reset_puts_it_back(make_sim):
    sim = make_sim(real_time_factor=0.0)
    initial = vector_of(sim.wait_for_message(PoseStamped, '/umlm/sim/object_pose').pose.position)
    answer = sim.call(Trigger, '/umlm/sim/drop_object', Trigger.Request())
    assert answer.success and 'taken out of the gripper' in answer.message, answer.message
    dropped = sim.wait_for_message(
        PoseStamped, '/umlm/sim/object_pose',
        lambda msg: msg.pose.position.y > initial[1] + 0.9 and msg.pose.position.z < 0.1)
    assert dropped.pose.position.x == pytest.approx(initial[0], abs=0.05)  # on the ground
    assert not sim.node.object_outside  # still on the ground plane
    assert sim.call(Trigger, '/umlm/sim/reset', Trigger.Request()).success
    reset_at = sim.node.last_reset_ns
    pose = sim.wait_for_message(PoseStamped, '/umlm/sim/object_pose',
                                lambda msg: stamp_ns_of(msg.header.stamp) > reset_at)
    assert np.allclose(vector_of(pose.pose.position), initial, atol=2e-3)


def test_contact_wrenches_are_zero_without_contact_and_framed_by_their_phalanx(make_sim):
    sim = make_sim(real_time_factor=0.0)
    for name in WRENCH_NAMES:
        msg = sim.wait_for_message(WrenchStamped, f'/umlm/sim/contact_wrench/{name}')
        assert msg.header.frame_id == PHALANX_FRAMES[name]
        assert np.all(vector_of(msg.wrench.force) == 0.0)
        assert np.all(vector_of(msg.wrench.torque) == 0.0)


def test_namespace_remap_moves_every_relative_name_but_not_clock(make_sim):
    sim = make_sim(cli_args=['--ros-args', '-r', '__ns:=/other'], real_time_factor=1.0)
    assert sim.node.get_fully_qualified_name() == '/other/hardware_sim'
    assert sim.spin_until(lambda: contract_visible(sim.probe, CONTRACT_TOPICS,
                                                   CONTRACT_SERVICES, prefix='/other'))
    topics, _ = graph(sim.probe)
    assert not any(name.startswith('/umlm/') for name in topics)
    assert '/clock' in topics


@pytest.mark.parametrize(
    ('values', 'named', 'allowed'),
    [
        ({'real_time_factor': -1.0}, 'real_time_factor', '[0, 100]'),
        ({'real_time_factor': 'fast'}, 'real_time_factor', 'DOUBLE'),
        ({'timestep': 0.1}, 'timestep', '[0.0001, 0.002] s'),
        ({'publish_rate': 0.0}, 'publish_rate', '[1, 1000] Hz'),
        ({'publish_rate': 1000.0, 'timestep': 0.002}, 'publish_rate', '[1, 500] Hz'),
        ({'seed': -3}, 'seed', '[0, 2147483647]'),
        ({'cmd_vel_timeout': 0.0}, 'cmd_vel_timeout', '[0.01, 10] s'),
        ({'support_height': -0.1}, 'support_height', '[0, 1] m'),
        ({'object': 'cube'}, 'object', 'sphere, cylinder, prism, irregular'),
        ({'object_position': [0.5, 0.0]}, 'object_position', '3 values'),
        ({'object_position': [0.5, math.nan, 0.2]}, 'object_position', '3 values'),
        ({'gripper_group': 'Z'}, 'gripper_group', 'A, B'),
        ({'arm.l7': 5.0}, 'arm.l7', '[0.01, 1] m'),
        ({'gripper_groups.B.k1': 2.0}, 'gripper_groups.B.k1', '[0.01, 1] N*m/rad'),
        ({'arm.l7': 'long'}, 'arm.l7', 'DOUBLE'),
    ],
)
def test_a_bad_parameter_is_refused_with_its_name_and_allowed_values(
    ros_context, values, named, allowed
):
    with pytest.raises(ConfigurationError, match=f'parameter {named}') as raised:
        HardwareSim(context=ros_context, parameter_overrides=parameters(**values))
    assert allowed in str(raised.value)


def test_defaults_are_the_contract(ros_context):
    node = HardwareSim(context=ros_context)
    try:
        assert node.get_fully_qualified_name() == '/umlm/hardware_sim'
        expected = {'object': 'sphere', 'gripper_group': 'B', 'real_time_factor': 1.0,
                    'publish_rate': 100.0, 'seed': 0, 'timestep': 0.0005,
                    'cmd_vel_timeout': 0.5}
        for name, value in expected.items():
            assert node.get_parameter(name).value == value, name
        assert node.get_parameter('arm.l7').value == pytest.approx(0.2)
        assert node.get_parameter('gripper_groups.B.k1').value == pytest.approx(0.3465)
        umlm = node.describe_parameter('arm.l7')
        assert umlm.read_only and 'assumption' in umlm.description and '(m)' in umlm.description
        assert umlm.floating_point_range[0].to_value == pytest.approx(1.0)
        descriptor = node.describe_parameter('timestep')
        assert descriptor.read_only and '(s)' in descriptor.description
        assert descriptor.floating_point_range[0].to_value == pytest.approx(0.002)
        assert not node.describe_parameter('real_time_factor').read_only
        timeout = node.describe_parameter('cmd_vel_timeout')
        assert timeout.read_only and '(s)' in timeout.description
        assert timeout.floating_point_range[0].from_value == pytest.approx(0.01)
        assert node.runner.cmd_vel_timeout == 0.5
    finally:
        node.destroy_node()


def simulation_status(sim, condition=lambda status, values: True, timeout=10.0):
    """The next hardware_sim status on /diagnostics that satisfies ``condition``."""
    def wanted(array):
        return any(status.name == 'hardware_sim: simulation' and condition(
            status, {item.key: item.value for item in status.values}) for status in array.status)

    array = sim.wait_for_message(DiagnosticArray, '/diagnostics', wanted, timeout=timeout)
    status, = [s for s in array.status if s.name == 'hardware_sim: simulation']
    return status, {item.key: item.value for item in status.values}


def test_diagnostics_give_the_real_time_factor_the_rate_and_the_inputs(make_sim):
    sim = make_sim(real_time_factor=1.0)
    bad = JointState(name=['theta1'], position=[math.nan])
    sim.publish(JointState, '/umlm/motor_command', bad)
    # Every second (steady clock): one status, whose figures span that second.
    status, values = simulation_status(
        sim, lambda s, v: v['dropped_motor_command'] == '1' and v['published'] != '0')
    assert status.hardware_id == 'umlm'
    assert values['real_time_factor'] == '1'
    assert values['received_motor_command'] == '1' and values['dropped_cmd_vel'] == '0'
    assert 'motor_command: motor command position = nan is not finite' in values['last_error']
    assert values['paused'] == 'false' and values['divergence_resets'] == '0'
    # Over a whole second of a running simulation: sim time per wall second near 1, and the
    # state published at publish_rate (100 Hz) per second of sim time.
    status, values = simulation_status(sim)
    measured = float(values['real_time_factor_measured'])
    assert measured == pytest.approx(1.0, abs=0.3), values  # a loaded machine
    assert float(values['rate_published_Hz']) == pytest.approx(100.0 * measured, rel=0.1)
    assert float(values['capacity']) > 0.0


def test_a_physics_failure_is_not_fatal_when_the_scene_diverges(make_sim):
    """A NaN forced into the state: the node resets, pauses and keeps answering."""
    sim = make_sim(real_time_factor=0.0)
    sim.wait_for_message(Clock, '/clock')
    scene = sim.node._scene

    def poison():
        scene.command_motor(position=math.radians(90.0))
        scene.data.qvel[:] = math.nan

    request = sim.node.runner.post(poison)
    assert request.done.wait(5.0)
    assert sim.spin_until(lambda: sim.node.paused)
    assert sim.node.failure is None
    assert sim.node.motor_target == pytest.approx(HOME_THETA1)  # back to the keyframe
    status, values = simulation_status(sim, lambda s, v: v['paused'] == 'true')
    assert status.level == DiagnosticStatus.WARN and values['divergence_resets'] == '1', values
    assert values['last_error'].startswith('the simulation diverged'), values
    answer = sim.call(SetBool, '/umlm/sim/pause', SetBool.Request(data=False))
    assert answer.success
    joints, _ = latest_joints(sim)
    assert np.all(np.isfinite(np.array(list(joints.values()))))
    assert rclpy.ok(context=sim.context)


def test_docs_list_every_parameter_topic_and_service_of_the_node(documented_parameters):
    docs = (Path(__file__).resolve().parents[2] / 'docs' / 'interfaces.md').read_text()
    section = docs.split('### `hardware_sim`', 1)[1].split('\n## ', 1)[0]
    # gripper_group is a UMLM parameter, shown in the node's table because users set it there.
    assert documented_parameters('hardware_sim') == {*PARAMETERS, 'gripper_group'}
    names = [value for key, value in vars(hardware_sim).items()
             if key.endswith(('_TOPIC', '_SERVICE'))]
    assert len(names) == 11
    for name in names:
        shown = name.replace('{name}', '{left,right}_{1,2,3}')
        assert f'| `{shown}` |' in section, name


GROUP_FILE = (
    '/**:\n  ros__parameters:\n    gripper_groups:\n      pso_test:\n'
    '        l16: 0.028\n        l21: 0.015\n        l22: 0.0135\n        k1: 0.25\n'
    '        k2: 0.75\n        tau_s1: 0.18\n        tau_s2: 0.19\n'
    '    gripper_group: pso_test\n'
)


def test_params_files_set_the_umlm_parameters_the_ros_way(ros_context, tmp_path):
    """--params-file twice: the packaged file, then an optimiser's group file; -p wins last."""
    group = tmp_path / 'pso_test.yaml'
    group.write_text(GROUP_FILE)
    override = tmp_path / 'arm.yaml'
    override.write_text('/umlm/hardware_sim:\n  ros__parameters:\n    objects:\n'
                        '      sphere_mass: 0.6\n'
                        '    dynamics:\n      motor_power: 100\n')
    node = HardwareSim(context=ros_context, autostart=False, cli_args=[
        '--ros-args', '--params-file', str(default_config_path()),
        '--params-file', str(group), '--params-file', str(override),
        '-p', 'real_time_factor:=0.0'])
    try:
        assert node.config.gripper_group == 'pso_test'
        assert node.params.group.k1 == pytest.approx(0.25)
        assert node.get_parameter('gripper_groups.pso_test.k2').value == pytest.approx(0.75)
        assert node.describe_parameter('gripper_groups.pso_test.k2').read_only
        assert node.params.objects.sphere_mass == pytest.approx(0.6)  # the node's own entry
        assert node.get_parameter('dynamics.motor_power').value == 100.0  # int for a double
        assert node.params.arm.l8 == pytest.approx(0.2)  # untouched: the packaged default
        model = node._scene.model
        assert model.jnt_stiffness[model.joint('left_alpha2_joint').id] == pytest.approx(0.25)
    finally:
        node.destroy_node()


def test_an_incomplete_group_in_a_params_file_is_refused_naming_what_is_missing(
        ros_context, tmp_path):
    group = tmp_path / 'partial.yaml'
    group.write_text('/**:\n  ros__parameters:\n    gripper_groups:\n      C:\n'
                     '        l16: 0.028\n')
    with pytest.raises(ConfigurationError, match=r"group 'C' is incomplete.*gripper_groups.C.l21"):
        HardwareSim(context=ros_context, cli_args=['--ros-args', '--params-file', str(group)])


def test_a_relation_between_parameters_is_checked_at_start_up(ros_context):
    with pytest.raises(ConfigurationError, match='theta4_right_stop'):
        HardwareSim(context=ros_context, parameter_overrides=parameters(
            **{'arm.theta4_right_stop': 0.7}))


def test_run_time_change_of_a_umlm_parameter_is_refused_as_read_only(make_sim):
    sim = make_sim(real_time_factor=0.0)
    refused = sim.node.set_parameters([Parameter('arm.l7', value=0.25)])[0]
    assert not refused.successful and 'read-only' in refused.reason
    assert sim.node.get_parameter('arm.l7').value == pytest.approx(0.2)


def test_a_burst_of_reset_calls_is_answered_every_one(make_sim):
    """Issue 10: with the default service depth of 10 the 11th simultaneous call got no answer."""
    sim = make_sim(real_time_factor=0.0)
    clients = [sim.probe.create_client(Trigger, '/umlm/sim/reset') for _ in range(20)]
    try:
        assert sim.spin_until(lambda: all(client.service_is_ready() for client in clients))
        futures = [client.call_async(Trigger.Request()) for client in clients]
        assert sim.spin_until(lambda: all(future.done() for future in futures), timeout=20.0), \
            sum(future.done() for future in futures)
        assert all(future.result().success for future in futures)
    finally:
        for client in clients:
            sim.probe.destroy_client(client)


def test_an_object_leaving_the_workspace_is_reported_once(make_sim):
    sim = make_sim(real_time_factor=0.0)
    sim.wait_for_message(Clock, '/clock')
    scene = sim.node._scene
    joint = scene.model.joint('object_joint')

    def throw_it_off():  # on the physics thread, like every request
        scene.data.qpos[joint.qposadr[0]] = 3.5

    assert sim.node.runner.post(throw_it_off).wait(5.0)
    assert sim.spin_until(lambda: sim.node.object_outside)
    assert sim.call(Trigger, '/umlm/sim/reset', Trigger.Request()).success
    assert sim.spin_until(lambda: not sim.node.object_outside)
