"""In-process harness for node tests: a fresh Context, the node and a probe on one executor.

test/conftest.py has already set a random ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE.
"""

import re
import time
from pathlib import Path

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from umlm_ros.nodes.force_estimator import ForceEstimator
from umlm_ros.nodes.hardware_sim import HardwareSim
from umlm_ros.nodes.markers import Markers
from umlm_ros.nodes.phase_manager import PhaseManager

SPIN_TIMEOUT_S = 10.0


class Harness:
    """The node under test, a probe node and their executor, all on one fresh context."""

    def __init__(self, context, node, probe, executor):
        self.context = context
        self.node = node
        self.probe = probe
        self.executor = executor
        self.received = {}  # topic -> list of messages (probe subscriptions)

    def spin_until(self, condition, timeout=SPIN_TIMEOUT_S):
        """Spin until ``condition()`` is true; return whether it became true in time."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if condition():
                return True
            self.executor.spin_once(timeout_sec=0.02)
        return bool(condition())

    def spin_for(self, seconds):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.01)

    def listen(self, msg_type, topic):
        """Subscribe the probe to ``topic``; messages land in ``self.received[topic]``."""
        messages = self.received.setdefault(topic, [])
        self.probe.create_subscription(msg_type, topic, messages.append, 10)
        return messages

    def wait_for_message(self, msg_type, topic, condition=lambda msg: True,
                         timeout=SPIN_TIMEOUT_S):
        """Return the first message on ``topic`` (from now) that satisfies ``condition``."""
        messages = self.received.get(topic)
        if messages is None:
            messages = self.listen(msg_type, topic)
        start = len(messages)
        found = []

        def check():
            for msg in messages[start:]:
                if condition(msg):
                    found.append(msg)
                    return True
            return False

        messages_ok = self.spin_until(check, timeout)
        assert messages_ok, f'no matching message on {topic} within {timeout} s'
        return found[0]

    def call(self, srv_type, name, request, timeout=SPIN_TIMEOUT_S):
        client = self.probe.create_client(srv_type, name)
        try:
            assert self.spin_until(lambda: client.service_is_ready(), timeout), \
                f'service {name} did not appear'
            future = client.call_async(request)
            self.executor.spin_until_future_complete(future, timeout_sec=timeout)
            assert future.done(), f'service {name} did not answer within {timeout} s'
            return future.result()
        finally:
            self.probe.destroy_client(client)

    def publish(self, msg_type, topic, msg, subscribers=1):
        """Publish once the node's subscription is matched (so that the message is not lost)."""
        publisher = self.probe.create_publisher(msg_type, topic, 10)
        assert self.spin_until(lambda: publisher.get_subscription_count() >= subscribers), \
            f'no subscriber on {topic}'
        publisher.publish(msg)
        return publisher


@pytest.fixture
def harness_type():
    """The :class:`Harness` class, for a test that assembles its own nodes."""
    return Harness


def parameters(**values):
    return [Parameter(name, value=value) for name, value in values.items()]


def _node_factory(node_class):
    """A fixture body: ``make(cli_args=None, **parameters)`` starts ``node_class`` and a probe
    on one executor of a fresh context; everything is shut down after the test."""
    made = []

    def make(cli_args=None, **values):
        context = rclpy.Context()
        rclpy.init(context=context)
        executor = SingleThreadedExecutor(context=context)
        node = probe = None
        try:
            node = node_class(context=context, parameter_overrides=parameters(**values),
                              cli_args=cli_args)
            probe = rclpy.create_node('probe', context=context)
            executor.add_node(node)
            executor.add_node(probe)
        except BaseException:
            for item in (probe, node):
                if item is not None:
                    item.destroy_node()
            executor.shutdown()
            rclpy.try_shutdown(context=context)
            raise
        harness = Harness(context, node, probe, executor)
        made.append(harness)
        return harness

    try:
        yield make
    finally:
        for harness in made:
            harness.executor.shutdown()
            harness.probe.destroy_node()
            harness.node.destroy_node()
            rclpy.try_shutdown(context=harness.context)


@pytest.fixture
def make_sim():
    """Start a HardwareSim (``make_sim(real_time_factor=0.0, ...)``) on a fresh context."""
    yield from _node_factory(HardwareSim)


@pytest.fixture
def make_estimator():
    """Start a ForceEstimator (``make_estimator(contact_model='midpoint', ...)``)."""
    yield from _node_factory(ForceEstimator)


@pytest.fixture
def make_markers():
    """Start a Markers node (``make_markers(marker_rate=0.0, ...)``) on a fresh context."""
    yield from _node_factory(Markers)


@pytest.fixture
def ros_context():
    """A fresh initialised Context, shut down after the test."""
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
# A subscriber to a latched topic: the newest message on joining, then every one (depth 10).
LATCHED_LISTENER = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.TRANSIENT_LOCAL)


@pytest.fixture
def suite():
    """hardware_sim and phase_manager on one fresh context, with a probe recording phases."""
    made = []

    def make(sim_values=None, manager_values=None):
        context = rclpy.Context()
        rclpy.init(context=context)
        executor = SingleThreadedExecutor(context=context)
        nodes = []
        try:
            nodes.append(HardwareSim(context=context, parameter_overrides=parameters(
                **({'real_time_factor': 3.0} | (sim_values or {})))))
            nodes.append(PhaseManager(context=context, parameter_overrides=parameters(
                **(manager_values or {}))))
            probe = rclpy.create_node('probe', context=context)
            nodes.append(probe)
        except BaseException:
            for node in nodes:
                node.destroy_node()
            rclpy.try_shutdown(context=context)
            raise
        for node in nodes:
            executor.add_node(node)
        harness = Harness(context, nodes[1], probe, executor)
        harness.sim = nodes[0]
        harness.phases = []
        probe.create_subscription(String, '/umlm/phase', lambda m: harness.phases.append(m.data),
                                  LATCHED_LISTENER)
        made.append((harness, nodes))
        return harness

    try:
        yield make
    finally:
        for harness, nodes in made:
            harness.executor.shutdown()
            for node in reversed(nodes):
                node.destroy_node()
            rclpy.try_shutdown(context=harness.context)


@pytest.fixture
def planner_harness(ros_context):
    """The vehicle_arm_planner and a probe that records its plans and status lines."""
    from sensor_msgs.msg import JointState

    from umlm_ros.nodes.vehicle_arm_planner import VehicleArmPlannerNode

    node = VehicleArmPlannerNode(context=ros_context)
    probe = rclpy.create_node('planner_probe', context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    executor.add_node(probe)
    harness = Harness(ros_context, node, probe, executor)
    harness.plans, harness.status = [], []
    probe.create_subscription(JointState, '/umlm/plan', harness.plans.append, LATCHED_LISTENER)
    probe.create_subscription(String, '/umlm/planner/status',
                              lambda m: harness.status.append(m.data), LATCHED_LISTENER)
    try:
        yield harness
    finally:
        executor.shutdown()
        probe.destroy_node()
        node.destroy_node()


# A parameter row of docs/interfaces.md: | `name` | type | default | allowed | meaning |
_PARAMETER_ROW = re.compile(
    r'^\| `([^`]+)` \| (?:double|integer|string|bool)(?:\[\d*\])? \|', re.MULTILINE)


@pytest.fixture
def documented_parameters():
    """The parameter names in a node's section of docs/interfaces.md, to compare both ways with
    what the node declares (a row the node no longer declares is an error too)."""
    docs = (Path(__file__).resolve().parents[2] / 'docs' / 'interfaces.md').read_text()

    def of(node_name: str) -> set[str]:
        section = docs.split(f'### `{node_name}`', 1)[1].split('\n### ', 1)[0]
        return set(_PARAMETER_ROW.findall(section))

    return of
