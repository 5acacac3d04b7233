"""phase_manager in process with hardware_sim: a whole cycle over topics, requests, bad input."""

import math
import time

import pytest
from geometry_msgs.msg import PoseStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import UInt8
from std_srvs.srv import SetBool, Trigger

from umlm_ros.model import UMLMKinematics, load_parameters
from umlm_ros.model.grasp_poses import GRASP_POSES
from umlm_ros.model.phases import CYCLE, Phase
from umlm_ros.nodes.conversions import plan_message
from umlm_ros.nodes.errors import ConfigurationError
from umlm_ros.nodes.phase_manager import PhaseManager

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
LATCHED_LISTENER = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.TRANSIENT_LOCAL)


def parameters(**values):
    return [Parameter(name, value=value) for name, value in values.items()]


def plan_for(object_name, vehicle_x=0.0):
    arm = UMLMKinematics(load_parameters()).arm
    pose = GRASP_POSES[object_name]
    theta0 = float(arm.solve_lifting(pose.theta1_pregrasp).theta0)
    return [vehicle_x, theta0, pose.theta1_pregrasp, arm.grasping_interval(theta0)[0],
            pose.theta1_lift]


def send_plan(suite, values):
    """Publish a plan once the probe has the phase manager's latched phase (its IDLE)."""
    assert suite.spin_until(lambda: suite.phases), 'no phase from the phase manager'
    publisher = suite.probe.create_publisher(JointState, '/umlm/plan', LATCHED)
    publisher.publish(plan_message(0, values))
    return publisher


def object_z(suite):
    pose = suite.wait_for_message(PoseStamped, '/umlm/sim/object_pose')
    return pose.pose.position.z


def test_a_plan_runs_the_whole_cycle_over_topics_and_release_retracts(suite):
    s = suite()
    topologies = []
    s.probe.create_subscription(UInt8, '/umlm/topology', lambda m: topologies.append(m.data),
                                LATCHED_LISTENER)
    z0 = object_z(s)
    send_plan(s, plan_for('sphere'))
    assert s.spin_until(lambda: 'HOLD' in s.phases, timeout=30.0), s.phases
    assert s.phases == ['IDLE', *[phase.value for phase in CYCLE]]
    s.spin_for(0.7)  # 2 s of simulation at 3x
    assert object_z(s) - z0 >= 0.05
    assert s.node.phase is Phase.HOLD
    answer = s.call(Trigger, '/umlm/release', Trigger.Request())
    assert answer.success, answer.message
    assert s.spin_until(lambda: s.phases[-1] == 'IDLE', timeout=30.0), s.phases
    assert s.phases[-3:] == ['RELEASE', 'RETRACT', 'IDLE']
    assert 2 in topologies and topologies[-1] == 1  # free in GRASP and RELEASE, else held


def test_requests_in_the_wrong_phase_answer_false_with_why(suite):
    s = suite()
    release = s.call(Trigger, '/umlm/release', Trigger.Request())
    assert not release.success and 'HOLD only' in release.message
    reset = s.call(Trigger, '/umlm/reset_fault', Trigger.Request())
    assert not reset.success and 'FAULT only' in reset.message


def test_abort_mid_grasp_stops_holds_and_faults_then_a_new_cycle_completes(suite):
    s = suite()
    commands = s.listen(JointState, '/umlm/motor_command')
    send_plan(s, plan_for('sphere'))
    assert s.spin_until(lambda: 'GRASP' in s.phases, timeout=30.0), s.phases
    answer = s.call(Trigger, '/umlm/abort', Trigger.Request())
    assert answer.success and s.node.phase is Phase.FAULT
    assert s.spin_until(lambda: s.sim.vehicle_command == 0.0)
    at_abort = s.node.machine._last.theta1  # the measurement the abort was taken on
    assert s.spin_until(lambda: commands and commands[-1].position[0] == pytest.approx(
        at_abort, abs=0.02)), [list(m.position) for m in commands]
    hold = commands[-1].position[0]
    assert s.spin_until(lambda: s.sim.motor_target == hold)
    sent = len(commands)
    s.spin_for(0.3)
    assert s.sim.motor_target == hold and len(commands) == sent  # it holds; nothing new
    assert s.call(Trigger, '/umlm/reset_fault', Trigger.Request()).success
    assert s.node.phase is Phase.IDLE
    # Back to the start of a cycle: the simulator's reset stands in for an operator.
    assert s.call(Trigger, '/umlm/sim/reset', Trigger.Request()).success
    mark = len(s.phases)
    send_plan(s, plan_for('sphere'))
    assert s.spin_until(lambda: 'HOLD' in s.phases[mark:], timeout=30.0), s.phases


def test_a_silent_simulator_trips_the_watchdog(suite):
    s = suite(manager_values={'watchdog_timeout': 0.3})
    assert s.spin_until(lambda: s.node._last is not None)
    assert s.call(SetBool, '/umlm/sim/pause', SetBool.Request(data=True)).success
    started = time.monotonic()
    assert s.spin_until(lambda: s.node.phase is Phase.FAULT, timeout=5.0)
    assert time.monotonic() - started < 2.0
    assert 'watchdog' in s.node.machine.reason
    # IDLE would trip it again at once: reset_fault waits for joint_states.
    reset = s.call(Trigger, '/umlm/reset_fault', Trigger.Request())
    assert not reset.success and 'start or resume the simulator' in reset.message, reset
    assert s.call(SetBool, '/umlm/sim/pause', SetBool.Request(data=False)).success
    heard = s.node._last_stamp_ns
    assert s.spin_until(lambda: s.node._last_stamp_ns > heard)
    assert s.call(Trigger, '/umlm/reset_fault', Trigger.Request()).success
    assert s.node.phase is Phase.IDLE


def test_a_restarted_source_of_joint_states_is_taken_in_fault_only(suite):
    s = suite(manager_values={'watchdog_timeout': 0.3})
    assert s.spin_until(lambda: s.node._last is not None)
    assert s.call(SetBool, '/umlm/sim/pause', SetBool.Request(data=True)).success
    s.spin_for(0.1)
    last = s.node._last_stamp_ns
    # Another source with an earlier clock (a restarted simulator): dropped outside FAULT...
    names = ['theta1', 'theta0', 'slider']
    restarted = JointState(name=names, position=[1.0, 1.5, 0.0], velocity=[0.0] * 3)
    restarted.header.stamp.nanosec = 5
    publisher = s.publish(JointState, '/umlm/joint_states', restarted)
    assert s.spin_until(lambda: s.node.rejected.get('joint_states', 0) >= 1)
    assert s.node._last_stamp_ns == last and s.node.phase is Phase.IDLE
    # ... and taken in FAULT after the watchdog's silence, as the new time.
    assert s.spin_until(lambda: s.node.phase is Phase.FAULT, timeout=5.0)
    publisher.publish(restarted)
    assert s.spin_until(lambda: s.node._last_stamp_ns == 5)
    assert s.node.machine._last.theta1 == 1.0 and s.node._last.finger_angles == ()
    assert s.call(Trigger, '/umlm/reset_fault', Trigger.Request()).success


def test_bad_input_is_dropped_and_the_node_keeps_going(suite):
    s = suite()
    assert s.spin_until(lambda: s.node._last is not None)
    bad_plan = plan_message(0, plan_for('sphere'))
    bad_plan.position[1] = math.nan
    bad_publisher = s.probe.create_publisher(JointState, '/umlm/plan', LATCHED)
    bad_publisher.publish(bad_plan)
    wrong = JointState(name=['theta1', 'bogus'], position=[1.0, 2.0], velocity=[0.0, 0.0])
    odom = Odometry()
    odom.pose.pose.position.x = math.nan
    wrench = WrenchStamped()
    wrench.wrench.force.x = math.inf
    # The node's queues (depth 10) also carry the simulator's 100 Hz: under load a single
    # message can be pushed out before the node takes it, so each is sent until it is counted.
    for msg_type, topic, msg, key in (
            (JointState, '/umlm/joint_states', wrong, 'joint_states'),
            (Odometry, '/umlm/odom', odom, 'odom'),
            (WrenchStamped, '/umlm/estimated_wrench/left_2', wrench, 'estimated_wrench/left_2')):
        publisher = s.publish(msg_type, topic, msg, subscribers=1)
        for _ in range(20):
            if s.spin_until(lambda k=key: s.node.rejected.get(k, 0) >= 1, timeout=0.5):
                break
            publisher.publish(msg)
    assert s.spin_until(lambda: s.node.rejected.get('plan', 0) >= 1
                        and s.node.rejected.get('joint_states', 0) >= 1
                        and s.node.rejected.get('odom', 0) >= 1
                        and s.node.rejected.get('estimated_wrench/left_2', 0) >= 1), \
        s.node.rejected
    assert s.node.phase is Phase.IDLE
    send_plan(s, plan_for('sphere'))
    assert s.spin_until(lambda: 'DESCEND' in s.phases, timeout=20.0)


def test_a_bad_parameter_is_refused_by_name(ros_context):
    with pytest.raises(ConfigurationError, match=r'parameter grasp_speed = 5.0 .*\[0.01, 2\]'):
        PhaseManager(context=ros_context, parameter_overrides=parameters(grasp_speed=5.0))


def test_docs_list_every_parameter_topic_and_service_of_the_node(documented_parameters):
    from pathlib import Path

    from umlm_ros.model.phases import PhaseSettings
    from umlm_ros.nodes import phase_manager
    from umlm_ros.nodes.parameters import settings_parameters

    docs = (Path(__file__).resolve().parents[2] / 'docs' / 'interfaces.md').read_text()
    section = docs.split('### `phase_manager`', 1)[1].split('\n### ', 1)[0]
    names = list(phase_manager.PARAMETERS) + [p.name for p in settings_parameters(PhaseSettings)]
    assert documented_parameters('phase_manager') == set(names)
    for key, value in vars(phase_manager).items():
        if key.endswith(('_TOPIC', '_SERVICE')):
            shown = value.replace('{name}', '{left,right}_{1,2,3}')
            assert f'| `{shown}` |' in section, value
