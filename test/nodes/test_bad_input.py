"""Bad input, one table over every node of the suite (issue 10).

The whole suite runs once for the module, as ``bringup --record`` composes it: hardware_sim,
vehicle_arm_planner, force_estimator, phase_manager and bag_recorder on one fresh context, each
on an executor and a thread of its own; a probe node on the test's thread sends the bad input
and listens. The suite has a namespace of its own (no cross-talk with another session on this
host), hardware_sim publishes at 25 Hz at real_time_factor 1, and the phase manager waits for
``start`` (so that the planner's liveness checks start no cycle). Each row of :data:`CASES`
sends one bad message, parameter change or request and asserts

- the warning: a line on ``/rosout`` from each node named in the row, at level WARN, that
  names the field and the value (what an operator reads; the nodes' throttles are opened for
  the suite so that every case gets its own line),
- the refusal: the message, parameter or request has no effect on what the node does,
- the node alive and still publishing at its rate after it (:func:`assert_alive`),
- nothing lost from the bag: the recorder has every message the probe saw on the case's
  topic, and at the end (:func:`test_the_bag_holds_every_message_of_the_run`) the bag holds
  exactly the messages the probe received on every recorded topic, the bad ones included.

After the table: a target mid-cycle (its plan ignored with a log line, no jump), every node's
/diagnostics counting what the table sent it, and the bag.

Start-up cases (a refused parameter or params file) run the executable as a process: exit
code 2 and one line that names it, no traceback. ``test_hardware_sim_process.py`` covers the
command lines rcl refuses for hardware_sim and phase_manager; the rows here cover the others.
"""

from __future__ import annotations

import copy
import math
import os
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, Twist, WrenchStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import Log, ParameterType, ParameterValue
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.srv import SetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import SetBool, Trigger

from umlm_ros.model.phases import Phase
from umlm_ros.nodes.bag_recorder import BagRecorder
from umlm_ros.nodes.bag_storage import jazzy_typestore
from umlm_ros.nodes.conversions import PLAN_NAMES, plan_message, plan_values, stamp_ns_of
from umlm_ros.nodes.force_estimator import ForceEstimator
from umlm_ros.nodes.hardware_sim import HardwareSim
from umlm_ros.nodes.phase_manager import PhaseManager
from umlm_ros.nodes.throttle import WarningThrottle
from umlm_ros.nodes.vehicle_arm_planner import VehicleArmPlannerNode

# A namespace of this process's own: another test session that drew the same random
# ROS_DOMAIN_ID on this host (seven share it) cannot cross-talk with the suite's topics,
# warnings or diagnostics (seen: a second hardware_sim's joint_states, 10 ms apart).
NS = f'/bad_input_{os.getpid()}'
DIAGNOSTICS = f'{NS}/diagnostics'
REMAP_DIAGNOSTICS = ['--ros-args', '-r', f'/diagnostics:={DIAGNOSTICS}']
PUBLISH_RATE = 25.0  # Hz of sim time: hardware_sim's rate here, a quarter of its default
PERIOD_NS = round(1e9 / PUBLISH_RATE)
WAIT_S = 15.0  # the most a case waits for anything (a loaded 2-core machine)
MARK = 'bad_input'  # header.frame_id of the probe's bad messages (where the type has one)
WARN = Log.WARN  # 30, rcl_interfaces/Log's level

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
DEEP = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
DEEP_LATCHED = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)

# The recorded topics (what the cases send to and what the nodes answer with), their types and
# whether they are latched. The probe listens to each as the recorder does, to count them.
TOPICS: dict[str, tuple[type, bool]] = {
    f'{NS}/joint_states': (JointState, False),
    f'{NS}/odom': (Odometry, False),
    f'{NS}/motor_command': (JointState, False),
    f'{NS}/cmd_vel': (Twist, False),
    f'{NS}/target_pose': (PoseStamped, False),
    f'{NS}/plan': (JointState, True),
    f'{NS}/planner/status': (String, True),
    f'{NS}/estimated_wrench/left_2': (WrenchStamped, False),
    f'{NS}/phase': (String, True),
}
NODE_CLASSES = {
    'hardware_sim': HardwareSim,
    'vehicle_arm_planner': VehicleArmPlannerNode,
    'force_estimator': ForceEstimator,
    'phase_manager': PhaseManager,
    'bag_recorder': BagRecorder,
}


# ---------------------------------------------------------------------- the suite
class Suite:
    """The five nodes on threads of their own, and the probe on the test's thread."""

    def __init__(self, bag_dir):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        values = {
            'hardware_sim': {'real_time_factor': 1.0, 'publish_rate': PUBLISH_RATE},
            # A plan waits for start (the planner's liveness check plans again and again);
            # the watchdog is generous because the planner's thread shares 2 loaded cores.
            'phase_manager': {'auto_start': False, 'watchdog_timeout': 5.0},
            'bag_recorder': {'output_dir': str(bag_dir), 'bag_name': 'bad_input',
                             'topics': list(TOPICS), 'discovery_period': 0.05},
        }
        self.nodes = {}
        self.executors = []
        self.threads = []
        # The recorder first, so that it subscribes before anything is published.
        for name in ('bag_recorder', 'hardware_sim', 'vehicle_arm_planner', 'force_estimator',
                     'phase_manager'):
            extra = {'autostart': False} if name == 'hardware_sim' else {}
            node = NODE_CLASSES[name](
                **extra,
                context=self.context, namespace=NS, cli_args=REMAP_DIAGNOSTICS,
                parameter_overrides=[Parameter(key, value=value)
                                     for key, value in values.get(name, {}).items()])
            # Every case gets its own warning line: the throttle (tested in test_throttle.py)
            # would hold back a second one of the same kind within 2 s.
            node._warn = WarningThrottle(node.get_logger(), period_s=0.0)
            self.nodes[name] = node
        self.probe = rclpy.create_node('bad_input_probe', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.probe)
        self.logs: list[Log] = []
        self.probe.create_subscription(Log, '/rosout', self.logs.append, 1000)
        self.received: dict[str, list] = {}
        for topic, (msg_type, latched) in TOPICS.items():
            messages = self.received.setdefault(topic, [])
            self.probe.create_subscription(msg_type, topic, messages.append,
                                           DEEP_LATCHED if latched else DEEP)
        self.diagnostics: list[DiagnosticArray] = []
        self.probe.create_subscription(DiagnosticArray, DIAGNOSTICS,
                                       self.diagnostics.append, DEEP)
        self.publishers = {}
        self.sent: dict[str, int] = {}
        self.done: list[Case] = []  # the rows that passed, for the diagnostics' counts
        for node in self.nodes.values():
            executor = SingleThreadedExecutor(context=self.context)
            executor.add_node(node)
            thread = threading.Thread(target=self._spin, args=(executor,), daemon=True)
            self.executors.append(executor)
            self.threads.append(thread)
            thread.start()
        # The simulator starts once the recorder and the probe listen to every topic that has
        # a publisher, so that the bag and the probe's counts start with the same message.
        published = [topic for topic in TOPICS if topic != f'{NS}/target_pose']
        pairs = [(self.sim._joint_pub, 4), (self.sim._odom_pub, 3),
                 (self.manager._motor_pub, 3), (self.manager._cmd_vel_pub, 3),
                 (self.estimator._wrench_pubs[1], 3)]
        assert self.spin_until(lambda: all(t in self.recorder.recorded for t in published)
                               and all(p.get_subscription_count() >= n for p, n in pairs)), \
            (sorted(self.recorder.recorded), [p.get_subscription_count() for p, _ in pairs])
        self.sim.start()

    @staticmethod
    def _spin(executor):
        try:
            executor.spin()
        except Exception:  # noqa: BLE001 - the context shut down under it
            pass

    @property
    def sim(self) -> HardwareSim:
        return self.nodes['hardware_sim']

    @property
    def manager(self) -> PhaseManager:
        return self.nodes['phase_manager']

    @property
    def estimator(self) -> ForceEstimator:
        return self.nodes['force_estimator']

    @property
    def planner(self) -> VehicleArmPlannerNode:
        return self.nodes['vehicle_arm_planner']

    @property
    def recorder(self) -> BagRecorder:
        return self.nodes['bag_recorder']

    def close(self):
        for executor in self.executors:
            executor.shutdown(timeout_sec=2.0)
        self.executor.shutdown()
        for thread in self.threads:
            thread.join(2.0)
        self.probe.destroy_node()
        for node in reversed(list(self.nodes.values())):
            node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    # ------------------------------------------------------------------ spinning
    def spin_until(self, condition, timeout=WAIT_S):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if condition():
                return True
            self.executor.spin_once(timeout_sec=0.01)
        return bool(condition())

    def spin_for(self, seconds):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.01)

    # ------------------------------------------------------------------ talking
    def publisher(self, topic):
        """The probe's publisher on ``topic``, once every subscriber of the suite matches."""
        if topic not in self.publishers:
            msg_type, latched = TOPICS[topic]
            publisher = self.probe.create_publisher(msg_type, topic,
                                                    LATCHED if latched else 10)
            # The recorder's subscription and the probe's own count, the nodes' beside them.
            assert self.spin_until(lambda: topic in self.recorder.recorded
                                   and publisher.get_subscription_count() >= max(
                                       2, self.probe.count_subscribers(topic))), \
                f'{topic}: {publisher.get_subscription_count()} subscribers'
            self.publishers[topic] = publisher
        return self.publishers[topic]

    def publish(self, topic, msg):
        self.publisher(topic).publish(msg)
        self.sent[topic] = self.sent.get(topic, 0) + 1

    def call(self, srv_type, name, request):
        client = self.probe.create_client(srv_type, name)
        try:
            assert self.spin_until(client.service_is_ready), f'no service {name}'
            future = client.call_async(request)
            assert self.spin_until(future.done), f'{name} did not answer'
            return future.result()
        finally:
            self.probe.destroy_client(client)

    def set_parameter(self, node, name, value):
        """``ros2 param set /umlm/NODE NAME VALUE``: the node's answer (SetParametersResult)."""
        request = SetParameters.Request(parameters=[parameter_msg(name, value)])
        return self.call(SetParameters, f'{NS}/{node}/set_parameters', request).results[0]

    def latest(self, topic, condition=lambda msg: True):
        """The newest message on ``topic`` that satisfies ``condition`` (waits for one)."""
        messages = self.received[topic]
        found = []

        def check():
            for msg in reversed(messages):
                if condition(msg):
                    found.append(msg)
                    return True
            return False

        assert self.spin_until(check), f'no message on {topic}'
        return found[0]

    def sim_state(self):
        """The newest joint_states of hardware_sim (not one of the probe's)."""
        return self.latest(f'{NS}/joint_states', lambda m: m.header.frame_id != MARK)

    def warnings_from(self, node, since):
        return [log.msg for log in self.logs[since:]
                if log.name == f'{NS[1:]}.{node}' and log.level == WARN]


def parameter_msg(name, value):
    kinds = {bool: (ParameterType.PARAMETER_BOOL, 'bool_value'),
             int: (ParameterType.PARAMETER_INTEGER, 'integer_value'),
             float: (ParameterType.PARAMETER_DOUBLE, 'double_value'),
             str: (ParameterType.PARAMETER_STRING, 'string_value')}
    kind, attribute = kinds[type(value)]
    return ParameterMsg(name=name, value=ParameterValue(type=kind, **{attribute: value}))


@pytest.fixture(scope='module')
def suite(tmp_path_factory):
    made = Suite(tmp_path_factory.mktemp('bad_input'))
    try:
        # Up: the simulator publishes, the estimator estimates, the recorder records, the
        # planner has planned the object's pose once (later the same target is answered at
        # once), and the phase manager is in IDLE with a measurement.
        assert made.spin_until(lambda: made.received[f'{NS}/joint_states']
                               and made.received[f'{NS}/estimated_wrench/left_2']
                               and made.manager._last is not None), 'the suite did not start'
        made.good_target = object_target(made)
        made.publish(f'{NS}/target_pose', made.good_target)
        assert made.spin_until(lambda: made.planner.last_plan is not None), \
            made.received[f'{NS}/planner/status']
        yield made
    finally:
        made.close()


def object_target(suite) -> PoseStamped:
    """The object's pose as perception would give it (hardware_sim's sim/object_pose)."""
    poses = []
    subscription = suite.probe.create_subscription(PoseStamped, f'{NS}/sim/object_pose',
                                                   poses.append, 10)
    try:
        assert suite.spin_until(lambda: poses), 'no sim/object_pose'
    finally:
        suite.probe.destroy_subscription(subscription)
    target = copy.deepcopy(poses[-1])
    target.header.stamp.sec, target.header.stamp.nanosec = 0, 0
    return target


# ---------------------------------------------------------------------- what "alive" means
def assert_alive(suite, node, since_ns):
    """``node`` still does its work at its rate after the case (sim time ``since_ns``)."""
    if node == 'hardware_sim':
        # Three more joint states, each one period of sim time after the one before.
        # (From the second one on: the first may have left before a reset of the case.)
        mine = [m for m in suite.received[f'{NS}/joint_states'] if m.header.frame_id != MARK]
        start = len(mine) + 1

        def fresh():
            return [stamp_ns_of(m.header.stamp) for m in suite.received[f'{NS}/joint_states']
                    if m.header.frame_id != MARK][start:]

        assert suite.spin_until(lambda: len(fresh()) >= 4), 'hardware_sim stopped publishing'
        stamps = fresh()
        gaps = {b - a for a, b in zip(stamps, stamps[1:], strict=False)}
        assert gaps == {PERIOD_NS}, f'joint_states not every {PERIOD_NS} ns: gaps {gaps}'
    elif node == 'force_estimator':
        # Every joint state of the simulator after the case is answered with its stamp.
        def answered():
            sim = {stamp_ns_of(m.header.stamp) for m in suite.received[f'{NS}/joint_states']
                   if m.header.frame_id != MARK and stamp_ns_of(m.header.stamp) > since_ns}
            estimated = {stamp_ns_of(m.header.stamp)
                         for m in suite.received[f'{NS}/estimated_wrench/left_2']
                         if m.header.frame_id != MARK}
            return len(sim) >= 3 and sorted(sim)[:3] == sorted(sim & estimated)[:3]

        assert suite.spin_until(answered), 'force_estimator stopped answering joint_states'
    elif node == 'phase_manager':
        # It takes the measurements (its last stamp follows the simulator's), and its next
        # /diagnostics (every 1 s) says it receives joint_states.
        assert suite.spin_until(lambda: (suite.manager._last_stamp_ns or 0)
                                > since_ns + 2 * PERIOD_NS), 'phase_manager stopped measuring'
        assert_diagnostics_rate(suite, 'phase_manager: phase', 'rate_joint_states_Hz')
    elif node == 'vehicle_arm_planner':
        # A good target after the bad one is planned (the same target: answered at once).
        plans = len(suite.received[f'{NS}/plan'])
        suite.publish(f'{NS}/target_pose', suite.good_target)
        assert suite.spin_until(lambda: len(suite.received[f'{NS}/plan']) > plans), \
            'vehicle_arm_planner stopped planning'
    elif node == 'bag_recorder':
        count = suite.recorder.counts().get(f'{NS}/joint_states', 0)
        assert suite.spin_until(
            lambda: suite.recorder.counts().get(f'{NS}/joint_states', 0) >= count + 3), \
            'bag_recorder stopped recording'
    else:
        raise AssertionError(node)


def assert_diagnostics_rate(suite, status_name, key):
    """The next /diagnostics status ``status_name`` comes and reports a rate ``key`` > 0."""
    start = len(suite.diagnostics)
    found = []

    def check():
        for array in suite.diagnostics[start:]:
            for status in array.status:
                if status.name == status_name:
                    found.append({item.key: item.value for item in status.values})
                    return True
        return False

    assert suite.spin_until(check, timeout=5.0), f'no {status_name} on /diagnostics'
    # A wall-clock rate: on a loaded machine the simulator lags and catches up, so over one
    # second it varies (5 to 33 Hz seen at 25 Hz); the stamps check the rate itself.
    assert float(found[0][key]) > 0.0, found[0]


def assert_recorded(suite, topic):
    """The recorder has recorded every message the probe has seen on ``topic`` so far."""
    seen = len(suite.received[topic])
    assert suite.spin_until(lambda: suite.recorder.counts().get(topic, 0) >= seen), \
        f'{topic}: recorded {suite.recorder.counts().get(topic, 0)} of {seen}'


# ---------------------------------------------------------------------- bad messages
def joint_states(suite, change, back_s=0.0):
    """A copy of the simulator's newest joint state, marked, with ``change`` applied to it.

    Its stamp is the simulator's (minus ``back_s``): never ahead, so that the simulator's
    next message does not go back for the nodes.
    """
    msg = copy.deepcopy(suite.sim_state())
    msg.header.frame_id = MARK
    stamp = stamp_ns_of(msg.header.stamp) - round(back_s * 1e9)
    if back_s == 0.0:
        # No older than what the estimator has already estimated: this probe's newest joint
        # state can be a period or two behind it under load, and a stamp that goes back is
        # dropped before the fields the case is about are looked at (two CI runs: 17.88 s
        # against 17.92 s). Still never ahead of the simulator: the estimator's stamps are its.
        last = suite.nodes['force_estimator'].stamped._last_estimate
        stamp = max(stamp, 0 if last is None else last[0])
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 10**9)
    # The fields as lists (a message keeps its doubles in array.array), changed, put back.
    fields = {name: list(getattr(msg, name)) for name in ('name', 'position', 'velocity',
                                                           'effort')}
    change(fields)
    for name, values in fields.items():
        setattr(msg, name, values)
    return msg


def set_value(field_name, joint, value):
    def change(fields):
        fields[field_name][fields['name'].index(joint)] = value
    return change


def drop_last(field_name):
    def change(fields):
        fields[field_name].pop()
    return change


def without(joint):
    def change(fields):
        index = fields['name'].index(joint)
        for values in fields.values():
            del values[index]
    return change


def extra_joint(fields):
    fields['name'].append('wrist')
    for name in ('position', 'velocity', 'effort'):
        fields[name].append(0.0)


def repeated_joint(fields):
    fields['name'][fields['name'].index('theta2')] = 'theta0'


def empty_arrays(fields):
    for name in ('position', 'velocity', 'effort'):
        fields[name].clear()


def nothing(fields):
    for values in fields.values():
        values.clear()


def motor_command(name=('theta1',), position=(), velocity=(), effort=()):
    def make(_suite):
        msg = JointState(name=list(name), position=list(position), velocity=list(velocity),
                         effort=list(effort))
        msg.header.frame_id = MARK
        return msg
    return make


def twist(**components):
    def make(_suite):
        msg = Twist()
        for key, value in components.items():
            part, axis = key.split('_')
            setattr(getattr(msg, part), axis, value)
        return msg
    return make


def target(dx=0.0, dy=0.0, dz=0.0, frame='world', position=None, quat_xyzw=None):
    def make(suite):
        msg = copy.deepcopy(suite.good_target)
        msg.header.frame_id = frame
        p = msg.pose.position
        p.x, p.y, p.z = p.x + dx, p.y + dy, p.z + dz
        if position is not None:
            p.x, p.y, p.z = position
        if quat_xyzw is not None:
            o = msg.pose.orientation
            o.x, o.y, o.z, o.w = quat_xyzw
        return msg
    return make


def bad_plan(names=None, index=None, value=None):
    def make(suite):
        plan = suite.planner.last_plan
        msg = plan_message(0, [getattr(plan, name) for name in PLAN_NAMES])
        msg.header.frame_id = MARK
        msg.name = list(msg.name)
        msg.position = list(msg.position)
        if names is not None:
            msg.name = list(names)
        if index is not None:
            msg.position[index] = value
        return msg
    return make


def odom(x=0.0, speed=0.0):
    def make(_suite):
        msg = Odometry()
        msg.header.frame_id = MARK
        msg.pose.pose.position.x = x
        msg.twist.twist.linear.x = speed
        return msg
    return make


def wrench(fx):
    def make(_suite):
        msg = WrenchStamped()
        msg.header.frame_id = MARK
        msg.wrench.force.x = fx
        return msg
    return make


# ---------------------------------------------------------------------- the table
@dataclass(frozen=True)
class Case:
    """One row: what is sent where, and what each node named must warn.

    ``channel`` is ``topic`` (``send`` builds the message for ``target``, a topic), ``param``
    (``target`` is ``NODE NAME``, ``value`` the new value) or ``service`` (``target`` the
    service, ``value`` its type). ``warns`` maps a node to the fragments its one warning line
    holds; ``expect`` is checked after the warning (the message refused, or clamped).
    """

    id: str
    node: str
    channel: str
    target: str
    send: Callable | None = None
    value: object = None
    warns: dict[str, tuple[str, ...]] = field(default_factory=dict)
    expect: Callable | None = None
    resets_sim: bool = False


def unchanged_motor(suite, before):
    assert (suite.sim.motor_target, suite.sim.motor_torque_limit) == before['motor']


def unchanged_vehicle(suite, before):
    assert suite.sim.vehicle_command == before['vehicle']


def estimator_dropped(topic):
    def check(suite, before):
        assert suite.estimator.rejected[topic] == before['estimator'].get(topic, 0) + 1
        if topic == 'target_pose':
            assert suite.estimator.target is before['target']
    return check


def manager_dropped(topic):
    def check(suite, before):
        assert suite.manager.rejected.get(topic, 0) == before['manager'].get(topic, 0) + 1
        assert suite.manager.phase is Phase.IDLE
    return check


def both_dropped(suite, before):
    estimator_dropped('joint_states')(suite, before)
    manager_dropped('joint_states')(suite, before)


def planner_said(prefix, counter):
    def check(suite, before):
        assert getattr(suite.planner, counter) == before['planner'][counter] + 1
        statuses = suite.received[f'{NS}/planner/status']
        assert suite.spin_until(lambda: statuses[-1].data.startswith(prefix)), statuses[-1]
        assert len(suite.received[f'{NS}/plan']) == before['plans']  # no plan
    return check


def both(*checks):
    def check(suite, before):
        for each in checks:
            each(suite, before)
    return check


def clamped(attribute, value):
    def check(suite, _before):
        expected = value(suite) if callable(value) else value
        assert suite.spin_until(lambda: getattr(suite.sim, attribute) == pytest.approx(
            expected)), (attribute, getattr(suite.sim, attribute), expected)
    return check


def param_unchanged(suite, before, node, name):
    assert suite.nodes[node].get_parameter(name).value == before['param']


JS = f'{NS}/joint_states'
MC = f'{NS}/motor_command'
CV = f'{NS}/cmd_vel'
TP = f'{NS}/target_pose'

CASES = [
    # -- hardware_sim: motor_command ----------------------------------------------------
    Case('motor_position_nan', 'hardware_sim', 'topic', MC, motor_command(position=[math.nan]),
         warns={'hardware_sim': ('motor_command dropped', 'position = nan')},
         expect=unchanged_motor),
    Case('motor_effort_inf', 'hardware_sim', 'topic', MC,
         motor_command(position=[1.2], effort=[math.inf]),
         warns={'hardware_sim': ('motor_command dropped', 'effort = inf')},
         expect=unchanged_motor),
    Case('motor_velocity_minus_inf', 'hardware_sim', 'topic', MC,
         motor_command(velocity=[-math.inf]),
         warns={'hardware_sim': ('motor_command dropped', 'velocity = -inf')},
         expect=unchanged_motor),
    Case('motor_wrong_name', 'hardware_sim', 'topic', MC,
         motor_command(name=['theta2'], position=[1.2]),
         warns={'hardware_sim': ('motor_command dropped', "names ['theta2']")},
         expect=unchanged_motor),
    Case('motor_two_names', 'hardware_sim', 'topic', MC,
         motor_command(name=['theta1', 'theta0'], position=[1.2, 0.5]),
         warns={'hardware_sim': ('motor_command dropped', "names ['theta1', 'theta0']")},
         expect=unchanged_motor),
    Case('motor_no_name', 'hardware_sim', 'topic', MC, motor_command(name=[], position=[1.2]),
         warns={'hardware_sim': ('motor_command dropped', 'names []')},
         expect=unchanged_motor),
    Case('motor_two_positions', 'hardware_sim', 'topic', MC,
         motor_command(position=[1.2, 1.3]),
         warns={'hardware_sim': ('motor_command dropped', 'position has 2 values')},
         expect=unchanged_motor),
    Case('motor_speed_limit_zero', 'hardware_sim', 'topic', MC,
         motor_command(position=[1.2], velocity=[0.0]),
         warns={'hardware_sim': ('motor_command dropped', 'velocity (speed limit) = 0.0')},
         expect=unchanged_motor),
    Case('motor_negative_torque', 'hardware_sim', 'topic', MC, motor_command(effort=[-5.0]),
         warns={'hardware_sim': ('motor_command dropped', 'effort (torque limit) = -5.0')},
         expect=unchanged_motor),
    Case('motor_torque_beyond_limit', 'hardware_sim', 'topic', MC,
         motor_command(effort=[100.0]),
         warns={'hardware_sim': ('effort = 100.0 N*m', 'clamped to 60 N*m')},
         expect=clamped('motor_torque_limit', 60.0)),
    Case('motor_position_below_servo', 'hardware_sim', 'topic', MC,
         motor_command(position=[0.5], velocity=[5.0]),
         warns={'hardware_sim': ('position = 0.5 rad', 'clamped to 0.99',
                                 'velocity = 5.0 rad/s', 'clamped to 2 rad/s')},
         expect=clamped('motor_target', lambda s: s.sim.limits.position_low),
         resets_sim=True),
    # -- hardware_sim: cmd_vel ------------------------------------------------------------
    Case('cmd_vel_linear_x_nan', 'hardware_sim', 'topic', CV, twist(linear_x=math.nan),
         warns={'hardware_sim': ('cmd_vel dropped', 'linear.x = nan')},
         expect=unchanged_vehicle),
    Case('cmd_vel_angular_z_inf', 'hardware_sim', 'topic', CV,
         twist(linear_x=0.2, angular_z=math.inf),
         warns={'hardware_sim': ('cmd_vel dropped', 'angular.z = inf')},
         expect=unchanged_vehicle),
    Case('cmd_vel_linear_z_nan', 'hardware_sim', 'topic', CV,
         twist(linear_x=0.2, linear_z=math.nan),
         warns={'hardware_sim': ('cmd_vel dropped', 'linear.z = nan')},
         expect=unchanged_vehicle),
    Case('cmd_vel_beyond_limit', 'hardware_sim', 'topic', CV, twist(linear_x=-5.0),
         warns={'hardware_sim': ('vehicle speed = -5.0 m/s', 'clamped to -1 m/s')},
         expect=clamped('vehicle_command', -1.0), resets_sim=True),
    Case('cmd_vel_wrong_component', 'hardware_sim', 'topic', CV,
         twist(linear_x=0.0, linear_y=0.3),
         warns={'hardware_sim': ('moves along x only', 'linear.y = 0.3')},
         expect=unchanged_vehicle),
    # -- hardware_sim: parameters at run time ---------------------------------------------
    Case('sim_rate_negative', 'hardware_sim', 'param', 'hardware_sim real_time_factor', value=-1.0,
         warns={'hardware_sim': ('real_time_factor = -1.0', 'out of range')}),
    Case('sim_rate_nan', 'hardware_sim', 'param', 'hardware_sim real_time_factor',
         value=math.nan, warns={'hardware_sim': ('real_time_factor = nan', 'out of range')}),
    Case('sim_rate_string', 'hardware_sim', 'param', 'hardware_sim real_time_factor',
         value='fast',
         warns={'hardware_sim': ("real_time_factor = 'fast'", 'Wrong parameter type')}),
    Case('sim_publish_rate_read_only', 'hardware_sim', 'param', 'hardware_sim publish_rate',
         value=50.0, warns={'hardware_sim': ('publish_rate = 50.0', 'read-only')}),
    Case('sim_umlm_parameter_read_only', 'hardware_sim', 'param', 'hardware_sim arm.l7',
         value=0.3, warns={'hardware_sim': ('arm.l7 = 0.3', 'read-only')}),
    Case('sim_undeclared_parameter', 'hardware_sim', 'param', 'hardware_sim arm.l77',
         value=0.3, warns={'hardware_sim': ('arm.l77 = 0.3', 'not declared')}),
    # -- force_estimator and phase_manager: joint_states -----------------------------------
    Case('joint_position_short', 'force_estimator', 'topic', JS,
         lambda s: joint_states(s, drop_last('position')),
         warns={'force_estimator': ('position has 11 values for 12 names',),
                'phase_manager': ('position has 11 values for 12 names',)},
         expect=both_dropped),
    Case('joint_effort_short', 'force_estimator', 'topic', JS,
         lambda s: joint_states(s, drop_last('effort')),
         warns={'force_estimator': ('effort has 11 values for 12 names',),
                'phase_manager': ('effort has 11 values for 12 names',)},
         expect=both_dropped),
    Case('joint_velocity_short', 'phase_manager', 'topic', JS,
         lambda s: joint_states(s, drop_last('velocity')),
         warns={'force_estimator': ('velocity has 11 values for 12 names',),
                'phase_manager': ('velocity has 11 values for 12 names',)},
         expect=both_dropped),
    Case('joint_unknown_name', 'force_estimator', 'topic', JS,
         lambda s: joint_states(s, extra_joint),
         warns={'force_estimator': ("unknown joint(s) 'wrist'",),
                'phase_manager': ("unknown name(s) ['wrist']",)},
         expect=both_dropped),
    Case('joint_missing_name', 'force_estimator', 'topic', JS,
         lambda s: joint_states(s, without('right_alpha3')),
         warns={'force_estimator': ("lacks 'right_alpha3'",)},
         expect=estimator_dropped('joint_states')),
    Case('joint_missing_measured_name', 'phase_manager', 'topic', JS,
         lambda s: joint_states(s, without('theta1')),
         warns={'force_estimator': ("lacks 'theta1'",), 'phase_manager': ("lacks ['theta1']",)},
         expect=both_dropped),
    Case('joint_repeated_name', 'force_estimator', 'topic', JS,
         lambda s: joint_states(s, repeated_joint),
         warns={'force_estimator': ("repeats 'theta0'",),
                'phase_manager': ('are not unique',)},
         expect=both_dropped),
    Case('joint_position_nan', 'force_estimator', 'topic', JS,
         lambda s: joint_states(s, set_value('position', 'left_alpha2', math.nan)),
         warns={'force_estimator': ('position of left_alpha2 = nan',),
                'phase_manager': ('left_alpha2 position = nan',)},
         expect=both_dropped),
    Case('joint_effort_inf', 'force_estimator', 'topic', JS,
         lambda s: joint_states(s, set_value('effort', 'theta1', math.inf)),
         warns={'force_estimator': ('effort of theta1 = inf',),
                'phase_manager': ('theta1 effort = inf',)},
         expect=both_dropped),
    Case('joint_velocity_nan', 'phase_manager', 'topic', JS,
         lambda s: joint_states(s, set_value('velocity', 'slider', math.nan)),
         warns={'force_estimator': ('velocity of slider = nan',),
                'phase_manager': ('slider velocity = nan',)},
         expect=both_dropped),
    Case('joint_theta0_position_minus_inf', 'phase_manager', 'topic', JS,
         lambda s: joint_states(s, set_value('position', 'theta0', -math.inf)),
         warns={'force_estimator': ('position of theta0 = -inf',),
                'phase_manager': ('theta0 position = -inf',)},
         expect=both_dropped),
    Case('joint_empty_arrays', 'force_estimator', 'topic', JS,
         lambda s: joint_states(s, empty_arrays),
         warns={'force_estimator': ('position has 0 values for 12 names',),
                'phase_manager': ('position has 0 values for 12 names',)},
         expect=both_dropped),
    Case('joint_empty_message', 'phase_manager', 'topic', JS,
         lambda s: joint_states(s, nothing),
         warns={'force_estimator': ('name is empty',), 'phase_manager': ('has no names',)},
         expect=both_dropped),
    Case('joint_stamp_back', 'phase_manager', 'topic', JS,
         lambda s: joint_states(s, lambda fields: None, back_s=1.0),
         warns={'force_estimator': ('stamp', 'goes back from'),
                'phase_manager': ('stamp', 'goes back from')},
         expect=both_dropped),
    Case('joint_alpha2_beyond_its_range', 'force_estimator', 'topic', JS,
         lambda s: joint_states(s, set_value('position', 'right_alpha2', 2.0)),
         warns={'force_estimator': ('right_alpha2 = 2.0 rad',)},
         expect=estimator_dropped('joint_states')),
    Case('joint_slider_effort_pushing', 'force_estimator', 'topic', JS,
         lambda s: joint_states(s, set_value('effort', 'slider', 50.0)),
         warns={'force_estimator': ('slider', '50.0')},
         expect=estimator_dropped('joint_states')),
    # -- force_estimator and vehicle_arm_planner: target_pose ------------------------------
    Case('target_position_nan', 'vehicle_arm_planner', 'topic', TP,
         target(position=(math.nan, 0.0, 0.3)),
         warns={'vehicle_arm_planner': ('target_pose dropped', 'position [nan, 0.0, 0.3]'),
                'force_estimator': ('target_pose dropped', 'pose.position = [nan, 0.0, 0.3]')},
         expect=both(planner_said('dropped:', 'rejected'), estimator_dropped('target_pose'))),
    Case('target_orientation_inf', 'force_estimator', 'topic', TP,
         target(quat_xyzw=(0.0, 0.0, math.inf, 1.0)),
         warns={'vehicle_arm_planner': ('orientation', 'inf', 'is not a rotation'),
                'force_estimator': ('pose.orientation = [1.0, 0.0, 0.0, inf]',)},
         expect=both(planner_said('dropped:', 'rejected'), estimator_dropped('target_pose'))),
    Case('target_zero_quaternion', 'force_estimator', 'topic', TP,
         target(quat_xyzw=(0.0, 0.0, 0.0, 0.0)),
         warns={'vehicle_arm_planner': ('orientation [0.0, 0.0, 0.0, 0.0]',),
                'force_estimator': ('pose.orientation = [0.0, 0.0, 0.0, 0.0] has zero length',)},
         expect=both(planner_said('dropped:', 'rejected'), estimator_dropped('target_pose'))),
    Case('target_wrong_frame', 'vehicle_arm_planner', 'topic', TP, target(frame='map'),
         warns={'vehicle_arm_planner': ("frame_id 'map'", "expected 'world'"),
                'force_estimator': ("header.frame_id = 'map'", "expected 'world'")},
         expect=both(planner_said('dropped:', 'rejected'), estimator_dropped('target_pose'))),
    Case('target_beyond_reach', 'vehicle_arm_planner', 'topic', TP, target(dz=0.5),
         warns={'vehicle_arm_planner': ('target refused', 'theta0 = ',
                                        "above the arm's pre-grasp range")},
         expect=planner_said('refused:', 'refused')),
    Case('target_beyond_vehicle_travel', 'vehicle_arm_planner', 'topic', TP, target(dx=3.5),
         warns={'vehicle_arm_planner': ('target refused', 'vehicle_x = ',
                                        'above vehicle.travel_max = 2.5 m')},
         expect=planner_said('refused:', 'refused')),
    Case('target_off_the_arm_plane', 'vehicle_arm_planner', 'topic', TP, target(dy=0.2),
         warns={'vehicle_arm_planner': ('target refused', 'target |y| = 0.2',
                                        'above the finger clearance = 0.001 m')},
         expect=planner_said('refused:', 'refused')),
    # -- phase_manager: plan, odom, estimated_wrench ---------------------------------------
    Case('plan_theta0_nan', 'phase_manager', 'topic', f'{NS}/plan',
         bad_plan(index=1, value=math.nan),
         warns={'phase_manager': ('plan dropped', 'theta0 = nan')},
         expect=manager_dropped('plan')),
    Case('plan_wrong_names', 'phase_manager', 'topic', f'{NS}/plan',
         bad_plan(names=['x', 'theta0', 'theta1_pregrasp', 'theta1_lock', 'theta1_lift']),
         warns={'phase_manager': ('plan dropped', "plan names ['x', 'theta0'")},
         expect=manager_dropped('plan')),
    Case('odom_x_nan', 'phase_manager', 'topic', f'{NS}/odom', odom(x=math.nan),
         warns={'phase_manager': ('odom dropped', 'position.x = nan')},
         expect=manager_dropped('odom')),
    Case('odom_speed_inf', 'phase_manager', 'topic', f'{NS}/odom', odom(speed=math.inf),
         warns={'phase_manager': ('odom dropped', 'linear.x = inf')},
         expect=manager_dropped('odom')),
    Case('wrench_force_inf', 'phase_manager', 'topic', f'{NS}/estimated_wrench/left_2',
         wrench(math.inf),
         warns={'phase_manager': ('estimated_wrench/left_2 dropped', 'wrench.force = [inf')},
         expect=manager_dropped('estimated_wrench/left_2')),
    # -- phase_manager: services in the wrong phase ----------------------------------------
    Case('release_in_idle', 'phase_manager', 'service', f'{NS}/release', value=Trigger,
         warns={'phase_manager': ('request refused', 'HOLD only', 'IDLE')}),
    Case('reset_fault_in_idle', 'phase_manager', 'service', f'{NS}/reset_fault', value=Trigger,
         warns={'phase_manager': ('request refused', 'FAULT only', 'IDLE')}),
    # -- parameters at run time of the other nodes -----------------------------------------
    Case('manager_watchdog_read_only', 'phase_manager', 'param', 'phase_manager watchdog_timeout',
         value=0.1, warns={'phase_manager': ('watchdog_timeout = 0.1', 'read-only')}),
    Case('estimator_period_read_only', 'force_estimator', 'param',
         'force_estimator diagnostics_period', value=math.inf,
         warns={'force_estimator': ('diagnostics_period = inf', 'read-only')}),
    Case('planner_lift_height_read_only', 'vehicle_arm_planner', 'param',
         'vehicle_arm_planner lift_height', value=0.9,
         warns={'vehicle_arm_planner': ('lift_height = 0.9', 'read-only')}),
    Case('recorder_chunk_size_read_only', 'bag_recorder', 'param', 'bag_recorder chunk_size',
         value=10, warns={'bag_recorder': ('chunk_size = 10', 'read-only')}),
]


def snapshot(suite, case):
    before = {
        'motor': (suite.sim.motor_target, suite.sim.motor_torque_limit),
        'vehicle': suite.sim.vehicle_command,
        'estimator': dict(suite.estimator.rejected),
        'target': suite.estimator.target,
        'manager': dict(suite.manager.rejected),
        'planner': {'rejected': suite.planner.rejected, 'refused': suite.planner.refused},
        'plans': len(suite.received[f'{NS}/plan']),
        'phase': suite.manager.phase,
    }
    if case.channel == 'param':
        node, name = case.target.split()
        node_obj = suite.nodes[node]
        before['param'] = node_obj.get_parameter(name).value if node_obj.has_parameter(name) \
            else None
    return before


def restore(suite):
    """Undo what a clamped command did: the simulator back to its keyframe and commands."""
    answer = suite.call(Trigger, f'{NS}/sim/reset', Trigger.Request())
    assert answer.success, answer.message
    assert suite.sim.vehicle_command == 0.0


@pytest.mark.parametrize('case', CASES, ids=[case.id for case in CASES])
def test_bad_input_is_refused_with_a_warning_and_the_suite_goes_on(suite, case):
    before = snapshot(suite, case)
    mark = len(suite.logs)
    since_ns = stamp_ns_of(suite.sim_state().header.stamp)
    if case.channel == 'topic':
        msg = case.send(suite)
        suite.publish(case.target, msg)
    elif case.channel == 'param':
        node, name = case.target.split()
        result = suite.set_parameter(node, name, case.value)
        assert not result.successful
        assert name in result.reason, result.reason
        if before['param'] is not None:
            value = suite.nodes[node].get_parameter(name).value
            assert value == before['param'] or (math.isnan(value) and math.isnan(before['param']))
    elif case.channel == 'service':
        answer = suite.call(case.value, case.target, case.value.Request())
        assert not answer.success
        for fragment in case.warns[case.node][1:]:
            assert fragment in answer.message, answer.message
        assert suite.manager.phase is before['phase']
    # The warning: one line per node named, holding every fragment.
    for node, fragments in case.warns.items():
        assert suite.spin_until(lambda node=node, fragments=fragments: any(
            all(f in line for f in fragments) for line in suite.warnings_from(node, mark))), \
            f'{node}: no warning with {fragments}; it said {suite.warnings_from(node, mark)}'
    if case.expect is not None:
        case.expect(suite, before)
    if case.resets_sim:
        restore(suite)
    for node in {case.node, *case.warns}:
        assert_alive(suite, node, since_ns)
    if case.channel == 'topic':
        assert_recorded(suite, case.target)
    suite.done.append(case)


# ---------------------------------------------------------------------- mid-cycle
def test_a_target_arriving_mid_cycle_is_ignored_with_a_log_line_never_a_jump(suite):
    """A new target while a cycle runs: planned, but its plan is ignored; requests that the
    phase does not allow answer false with why; the cycle goes on without a jump."""
    cmd_vel = suite.received[CV]
    commands = suite.received[MC]
    plans = len(suite.received[f'{NS}/plan'])
    first = len(cmd_vel)
    suite.publish(TP, target(dx=0.6)(suite))  # the vehicle has 0.6 m to go: a few seconds
    assert suite.spin_until(lambda: len(suite.received[f'{NS}/plan']) > plans)
    planned = plan_values(suite.received[f'{NS}/plan'][-1])
    answer = suite.call(Trigger, f'{NS}/start', Trigger.Request())
    assert answer.success, answer.message
    assert suite.manager.phase is Phase.APPROACH
    assert suite.spin_until(lambda: len(cmd_vel) >= 3)
    sent = len(commands)
    mark = len(suite.logs)
    plans = len(suite.received[f'{NS}/plan'])
    suite.publish(TP, target(dx=0.3)(suite))
    assert suite.spin_until(lambda: len(suite.received[f'{NS}/plan']) > plans)
    other = plan_values(suite.received[f'{NS}/plan'][-1])
    assert suite.spin_until(lambda: any(
        'plan ignored' in line and f"vehicle_x = {other['vehicle_x']:.4f} m" in line
        and 'the phase is APPROACH' in line
        for line in suite.warnings_from('phase_manager', mark))), \
        suite.warnings_from('phase_manager', mark)
    assert suite.manager.phase is Phase.APPROACH
    assert suite.manager.machine.plan.vehicle_x == pytest.approx(planned['vehicle_x'])
    # Wrong-phase requests mid-cycle.
    for service, fragment in (('start', 'a cycle starts in IDLE only; the phase is APPROACH'),
                              ('release', 'HOLD only; the phase is APPROACH'),
                              ('reset_fault', 'FAULT only; the phase is APPROACH')):
        answer = suite.call(Trigger, f'{NS}/{service}', Trigger.Request())
        assert not answer.success and fragment in answer.message, (service, answer.message)
        assert suite.spin_until(lambda fragment=fragment: any(
            fragment in line for line in suite.warnings_from('phase_manager', mark)))
    assert suite.manager.phase is Phase.APPROACH
    # Never a jump: no new motor command, and the vehicle speed keeps within the acceleration
    # limit from one command to the next (cmd_vel goes with every joint_states).
    start = len(cmd_vel)
    assert suite.spin_until(lambda: len(cmd_vel) >= start + 5)
    assert len(commands) == sent
    step = suite.manager.settings.vehicle_accel_max / PUBLISH_RATE
    speeds = [msg.linear.x for msg in cmd_vel[first:]]
    jumps = [abs(b - a) for a, b in zip(speeds, speeds[1:], strict=False)]
    assert max(jumps) <= step + 1e-9, speeds
    assert all(speed > 0.0 for speed in speeds[-5:])  # still on its way to the first plan
    assert_alive(suite, 'phase_manager', stamp_ns_of(suite.sim_state().header.stamp))
    # Out of the cycle: abort, reset_fault (in FAULT now: accepted), the simulator reset.
    assert suite.call(Trigger, f'{NS}/abort', Trigger.Request()).success
    assert suite.manager.phase is Phase.FAULT
    answer = suite.call(Trigger, f'{NS}/release', Trigger.Request())
    assert not answer.success and 'HOLD only; the phase is FAULT' in answer.message
    assert suite.call(Trigger, f'{NS}/reset_fault', Trigger.Request()).success
    assert suite.manager.phase is Phase.IDLE
    restore(suite)
    assert_recorded(suite, CV)
    assert_recorded(suite, TP)


# ---------------------------------------------------------------------- start-up
@dataclass(frozen=True)
class StartUp:
    """A start-up row: the executable, its --ros-args, the fragment its one line names."""

    id: str
    module: str
    arguments: tuple[str, ...]
    named: str


STARTUP_CASES = [
    StartUp('planner_lift_height_out_of_range', 'vehicle_arm_planner',
            ('-p', 'lift_height:=0.9'), 'parameter lift_height = 0.9 is outside the allowed '
            'range [0, 0.5] m'),
    StartUp('planner_malformed_params_file', 'vehicle_arm_planner',
            ('--params-file', '{malformed}'), 'not YAML'),
    StartUp('manager_watchdog_nan', 'phase_manager', ('-p', 'watchdog_timeout:=nan'),
            'parameter watchdog_timeout = nan is outside the allowed range [0.05, 10] s'),
    StartUp('estimator_unknown_object', 'force_estimator', ('-p', 'object:=cube'),
            "parameter object = 'cube' is refused: allowed one of"),
    StartUp('estimator_missing_params_file', 'force_estimator',
            ('--params-file', '/nonexistent/umlm.yaml'),
            '--params-file /nonexistent/umlm.yaml: No such'),
    StartUp('sim_umlm_parameter_out_of_range_in_file', 'hardware_sim',
            ('--params-file', '{l7_too_long}'), 'parameter arm.l7 = 5.0 is outside'),
    StartUp('sim_wrong_type', 'hardware_sim', ('-p', 'publish_rate:=fast'),
            "parameter publish_rate = 'fast' (STRING) has the wrong type: expected DOUBLE"),
    StartUp('recorder_chunk_size_too_small', 'bag_recorder',
            ('-p', 'chunk_size:=10', '-p', 'output_dir:={tmp}'),
            'parameter chunk_size = 10 is outside the allowed range [4096, 1048576]'),
    StartUp('recorder_wrong_type_in_params_file', 'bag_recorder',
            ('--params-file', '{chunk_size_text}', '-p', 'output_dir:={tmp}'),
            "parameter chunk_size = 'big' (STRING) has the wrong type"),
]
# Covered elsewhere, not repeated here: hardware_sim and phase_manager with a missing,
# malformed or non-params --params-file and -p without a value
# (test_hardware_sim_process.py::test_a_command_line_rcl_refuses_is_one_line_and_exit_code_2),
# hardware_sim's real_time_factor out of range (test_hardware_sim_process.py), an existing bag
# directory (test_bag_recorder_process.py).


@pytest.fixture(scope='module')
def startup_results(tmp_path_factory):
    """Run every start-up row at once (they only start and stop); id -> CompletedProcess."""
    tmp = tmp_path_factory.mktemp('startup')
    files = {
        'malformed': ('malformed.yaml', 'a: [b\n'),
        'l7_too_long': ('l7.yaml', '/**:\n  ros__parameters:\n    arm:\n      l7: 5.0\n'),
        'chunk_size_text': ('chunk.yaml',
                            '/**:\n  ros__parameters:\n    chunk_size: big\n'),
    }
    paths = {}
    for key, (name, text) in files.items():
        paths[key] = tmp / name
        paths[key].write_text(text)
    running = {}
    for case in STARTUP_CASES:
        arguments = [item.format(tmp=tmp / case.id, **paths) for item in case.arguments]
        running[case.id] = subprocess.Popen(
            [sys.executable, '-m', f'umlm_ros.nodes.{case.module}', '--ros-args', *arguments],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    results = {}
    for key, process in running.items():
        try:
            stdout, stderr = process.communicate(timeout=120)
        except subprocess.TimeoutExpired:
            process.kill()
            stdout, stderr = process.communicate()
        results[key] = (process.returncode, stdout, stderr)
    return results


@pytest.mark.parametrize('case', STARTUP_CASES, ids=[case.id for case in STARTUP_CASES])
def test_a_refused_start_up_is_one_line_and_exit_code_2(startup_results, case):
    code, stdout, stderr = startup_results[case.id]
    assert code == 2, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and case.named in lines[0], stderr
    assert 'Traceback' not in stderr + stdout


# ---------------------------------------------------------------------- diagnostics
def test_every_node_reports_its_health_on_diagnostics(suite):
    """After the table: each node's status counts the bad input it dropped, and names the
    last error."""
    names = {'hardware_sim': 'hardware_sim: simulation',
             'force_estimator': 'force_estimator: estimator',
             'phase_manager': 'phase_manager: phase',
             'vehicle_arm_planner': 'vehicle_arm_planner: planner',
             'bag_recorder': 'bag_recorder: recording'}
    start = len(suite.diagnostics)
    latest = {}

    def collect():
        for array in suite.diagnostics[start:]:
            for status in array.status:
                if status.name in names.values():
                    latest[status.name] = (status, {v.key: v.value for v in status.values})
        return len(latest) == len(names)

    assert suite.spin_until(collect, timeout=5.0), sorted(latest)

    def rows(topic, node, fragment=''):
        return sum(1 for case in suite.done if case.channel == 'topic' and case.target == topic
                   and node in case.warns and any(fragment in f for f in case.warns[node]))

    sim = latest[names['hardware_sim']][1]
    assert sim['dropped_motor_command'] == str(rows(MC, 'hardware_sim', 'dropped')), sim
    assert sim['dropped_cmd_vel'] == str(rows(CV, 'hardware_sim', 'dropped')), sim
    assert int(sim['clamped_motor_command']) == rows(MC, 'hardware_sim', 'clamped'), sim
    assert int(sim['clamped_cmd_vel']) == rows(CV, 'hardware_sim', 'clamped'), sim
    assert sim['real_time_factor'] == '1' and sim['divergence_resets'] == '0'
    assert sim['last_error'] != 'none' and float(sim['rate_published_Hz']) > 0.0
    estimator = latest[names['force_estimator']][1]
    assert estimator['dropped_joint_states'] == str(rows(JS, 'force_estimator')), estimator
    assert estimator['dropped_target_pose'] == str(rows(TP, 'force_estimator')), estimator
    assert float(estimator['rate_joint_states_Hz']) > 0.0 and estimator['last_error'] != 'none'
    manager = latest[names['phase_manager']][1]
    # (at least: a copy the estimator alone refuses may reach the manager a stamp late)
    assert int(manager['dropped_joint_states']) >= rows(JS, 'phase_manager'), manager
    assert manager['dropped_odom'] == str(rows(f'{NS}/odom', 'phase_manager')), manager
    assert manager['dropped_plan'] == str(rows(f'{NS}/plan', 'phase_manager')), manager
    assert manager['dropped_estimated_wrench'] == str(
        rows(f'{NS}/estimated_wrench/left_2', 'phase_manager')), manager
    planner = latest[names['vehicle_arm_planner']][1]
    refused = rows(TP, 'vehicle_arm_planner', 'target refused')
    assert planner['dropped_target_pose'] == str(rows(TP, 'vehicle_arm_planner') - refused), \
        planner
    assert planner['refused'] == str(refused), planner
    recorder_status, recorder = latest[names['bag_recorder']]
    assert recorder_status.level == DiagnosticStatus.OK and recorder['not_recorded'] == 'none'
    assert int(recorder['messages']) > 0 and recorder['topics'] == str(len(TOPICS))


# ---------------------------------------------------------------------- the bag
def test_the_bag_holds_every_message_of_the_run(suite):
    """Last: the recorder closed, the bag holds exactly what the probe received per topic,
    every bad message among them (the probe's own are marked or, for cmd_vel, counted)."""
    assert suite.call(SetBool, f'{NS}/sim/pause', SetBool.Request(data=True)).success
    # Quiet: nothing publishes on the recorded topics with the simulator paused and the
    # phase manager in IDLE; what is in flight arrives.
    quiet = {topic: -1 for topic in TOPICS}

    def settled():
        now = {topic: len(suite.received[topic]) for topic in TOPICS}
        done = now == quiet and all(suite.recorder.counts().get(topic, 0) == count
                                    for topic, count in now.items() if count)
        quiet.update(now)
        return done

    assert suite.spin_until(lambda: (suite.spin_for(0.3), settled())[1]), \
        (suite.recorder.counts(), {topic: len(m) for topic, m in suite.received.items()})
    suite.recorder.close()
    recorded = {}
    with AnyReader([suite.recorder.bag_path], default_typestore=jazzy_typestore()) as reader:
        for connection, _stamp, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            header = getattr(msg, 'header', None)
            marked = header is not None and header.frame_id == MARK
            entry = recorded.setdefault(connection.topic, [0, 0])
            entry[marked] += 1
    for topic in TOPICS:
        received = suite.received[topic]
        marked = sum(1 for msg in received
                     if getattr(getattr(msg, 'header', None), 'frame_id', None) == MARK)
        assert recorded.get(topic, [0, 0]) == [len(received) - marked, marked], topic
        if topic in suite.sent and topic != CV:  # the probe's own, every one of them
            assert marked == suite.sent[topic] or topic == TP, (topic, marked, suite.sent)
    assert len(suite.received[CV]) >= suite.sent.get(CV, 0)
    assert suite.call(SetBool, f'{NS}/sim/pause', SetBool.Request(data=False)).success
