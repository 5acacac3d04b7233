"""Benchmark: the node suite's latency, drops and real-time factor, each beside a baseline.

Everything is measured in one run, on one machine, so read the ratios rather than the absolute
figures (issue 8). Four parts:

1. Estimator latency: ``joint_states`` published here -> ``estimated_wrench/right_3`` (the
   last of the twelve wrenches the estimator publishes per sample) received here, matched by
   stamp (an estimate carries its input's stamp). Beside it, a bare rclpy relay node
   (:func:`make_relay`: subscribes to ``JointState``, republishes it) measured the same way:
   the difference of the medians is what the estimator adds (target <= 1 ms). Each runs in its
   own process, as the suite is deployed; then the same two nodes each on an executor and a
   thread of their own in this process (as ``bringup`` composes them). The two take turns in
   blocks of ``--block`` s, so that the machine's other load falls on both alike. The feed is
   a recorded grasp: :func:`umlm_ros.sim.cycle.run_loading_cycle` of the sphere sampled every
   10 ms with :class:`~umlm_ros.sim.readout.SceneReadout`, from the first contact to the end of
   the hold, so the estimator solves real contacts; every sample's object pose goes out as
   ``target_pose`` just before its ``joint_states`` (the estimator follows the object, as in
   ``loading_cycle``; the relay does not listen to it). Published from this process at a fixed
   rate; latency is the DDS reception time of the output here minus the wall time just before
   the input was published (one host, one clock). For reference, the estimator's two
   callbacks are also timed called directly, without DDS.
2. Drops: joint_states sent against outputs received, and the most in a row, at the
   simulator's 100 Hz for ``--duration`` s (target: none) and at 1 kHz for
   ``--fast-duration`` s, relay and estimator.
3. Real time: one loading cycle of the composed suite (``bringup``, per-node executors) at
   ``real_time_factor`` 1: sim time against wall time over the whole cycle, from the ``/clock``
   stamps and their arrival times here (target: within 2 %), and the largest lag of sim time
   behind wall time. The cycle's driver is ``loading_cycle``'s
   :class:`~umlm_ros.tools.loading_cycle.CycleDriver`, in this process: it sends the target
   once it hears the suite, so the cycle begins after discovery and /clock covers all of it.
4. The highest real-time factor: the same cycle flat out (``real_time_factor`` 0), composed
   under each executor (``per-node``, ``single``, ``multi``) and as four separate node
   processes, the fastest of ``--repeats``; then each again at 80 % of what it reached, which
   counts the simulator's "real_time_factor ... is not reached" warnings (sustained: loaded,
   none, and sim/wall within 2 % of the factor).

5. Two hosts: ``joint_states`` across a network link beside one host, in the same run. Two
   network namespaces joined by a veth pair stand for the vehicle's and the control computer
   (as ``test/nodes/test_two_hosts.py``; needs root, else the part says why it is skipped). A
   sender on the vehicle host publishes a message of ``hardware_sim``'s shape (12 joints, its
   QoS), stamped with the wall time just before it goes out, at 100 Hz for ``--duration`` s
   and 1 kHz for ``--fast-duration`` s; two receivers take every message at once, one on the
   same host and one on the other side of the link (``SUBNET`` discovery), and note its DDS
   reception time. One clock (one machine), so the latency is one way. Fast DDS picks its
   transports itself, as in the suite (UDP, and shared memory where it finds the peer on its
   own host: not across the namespaces, where taking the link down stops every message).

In the cycles this process also listens to ``joint_states`` and ``estimated_wrench/right_3``
(raw, only their stamps read) and counts the samples the estimator left unanswered between its
first and last answer. Every child process runs in a random ``ROS_DOMAIN_ID`` on this host only
and is ended on the way out. Run: ``python bench/pipeline.py [--quick]`` or ``make bench``.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import os
import random
import re
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

NAMESPACE = "/umlm"
RELAY_NAMESPACE = "/umlm_relay"  # its own joint_states: the estimator must not hear that feed
RELAY_OUTPUT = "joint_states_relayed"
ESTIMATE_TOPIC = "estimated_wrench/right_3"  # the last wrench of a sample
SIM_RATE_HZ = 100.0
FAST_RATE_HZ = 1000.0
TARGET_ADDED_MEDIAN_US = 1000.0
TARGET_REAL_TIME = 0.02  # sim / wall within 2 % over a cycle at real_time_factor 1
SUSTAIN_SHARE = 0.8  # the check runs at this share of the flat-out factor
DRAIN_S = 1.0  # waited for late outputs after a stream
START_TIMEOUT_S = 60.0
LAYOUTS = ("per-node", "single", "multi", "processes")
NOT_REACHED = re.compile(r"real_time_factor = \S+ is not reached")
CAPACITY = re.compile(r"capacity ([0-9.]+)x real time")
LISTEN_DEPTH = 1000  # queue of this process's subscriptions
STAMP = struct.Struct("<iI")  # builtin_interfaces/Time after the 4-byte CDR header


def _stamp_of_raw(raw: bytes) -> int:
    """Stamp (ns) of a serialised message that begins with a Time (Header, Clock)."""
    sec, nanosec = STAMP.unpack_from(raw, 4)
    return sec * 1_000_000_000 + nanosec


# ---------------------------------------------------------------------- the feed
@dataclass(frozen=True)
class Sample:
    """One recorded sample: joint arrays in ``SceneReadout.names`` order (SI), object pose."""

    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray
    object_position: np.ndarray  # m, world
    object_quat_wxyz: np.ndarray


def record_grasp(object_name: str = "sphere", period_s: float = 0.01) -> list[Sample]:
    """Sample a simulated loading cycle every ``period_s``, first contact to end of the hold."""
    from umlm_ros.model.phases import Phase
    from umlm_ros.sim.cycle import CycleCommands, run_loading_cycle
    from umlm_ros.sim.readout import SceneReadout
    from umlm_ros.sim.scene import UMLMScene

    scene = UMLMScene.from_parameters(object_name=object_name)
    readout = SceneReadout(scene)
    samples: list[Sample] = []

    def on_sample(_scene: object, phase: Phase) -> None:
        if not samples and (phase is Phase.DESCEND
                            or readout.phalanx_wrenches().contacts.sum() == 0):
            return
        joints = readout.joints()
        position, quat_wxyz = readout.body_pose(readout.object_body)
        samples.append(Sample(joints.position, joints.velocity, joints.effort, position,
                              quat_wxyz))

    run_loading_cycle(scene, CycleCommands(sample_period=period_s), on_sample=on_sample)
    return samples


class Feed:
    """The recorded samples as messages (built once, reused), cycled; stamped by the caller."""

    def __init__(self, samples: Sequence[Sample]) -> None:
        from umlm_ros.nodes.conversions import joint_state_message, pose_stamped_message
        from umlm_ros.sim.readout import SceneReadout

        names = SceneReadout.names
        self.joint_states = [joint_state_message(0, names, s.position, s.velocity, s.effort)
                             for s in samples]
        self.poses = [pose_stamped_message(0, "world", s.object_position, s.object_quat_wxyz)
                      for s in samples]
        self.index = 0

    def cursor(self) -> Feed:
        """Return a reader of the same messages from the first sample, with its own position.

        Each node gets its own, so that it hears the grasp contiguously: the estimator must
        see the slider reach its stop, or it withholds the estimates on the stop (its input
        torque unknown, docs/model.md "A missed lock").
        """
        reader = Feed.__new__(Feed)
        reader.joint_states, reader.poses, reader.index = self.joint_states, self.poses, 0
        return reader

    def next(self, stamp_ns: int) -> tuple[object, object]:
        """Return the next (target_pose, joint_states), stamped ``stamp_ns``."""
        from umlm_ros.nodes.conversions import time_message

        pose, joints = self.poses[self.index], self.joint_states[self.index]
        self.index = (self.index + 1) % len(self.joint_states)
        time_message(stamp_ns, pose.header.stamp)
        time_message(stamp_ns, joints.header.stamp)
        return pose, joints


# ---------------------------------------------------------------------- the baseline node
def make_relay(**kwargs: object):  # -> JointStateRelay (rclpy is imported lazily)
    """Return the baseline node: republishes every ``joint_states`` on ``joint_states_relayed``.

    The same QoS as the estimator's (reliable, volatile, keep last 10); nothing else.
    """
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    class JointStateRelay(Node):
        def __init__(self, **node_kwargs: object) -> None:
            node_kwargs.setdefault("namespace", RELAY_NAMESPACE)
            super().__init__("joint_state_relay", **node_kwargs)
            qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)
            publisher = self.create_publisher(JointState, RELAY_OUTPUT, qos)
            self.create_subscription(JointState, "joint_states", publisher.publish, qos)

    return JointStateRelay(**kwargs)


def relay_main() -> int:
    """Spin the relay alone, as a bare rclpy node does (demo_nodes_py's shutdown)."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    rclpy.init()
    node = make_relay()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


# ---------------------------------------------------------------------- child processes
class Children:
    """Child processes with their output in temporary files; all ended in :meth:`close`."""

    def __init__(self) -> None:
        self.processes: list[tuple[subprocess.Popen, object]] = []

    def start(self, command: Sequence[str]) -> subprocess.Popen:
        """Start ``command`` (stdout and stderr to one temporary file)."""
        log = tempfile.TemporaryFile(mode="w+")
        process = subprocess.Popen(list(command), stdout=log, stderr=subprocess.STDOUT,
                                   text=True)
        self.processes.append((process, log))
        return process

    def output(self, process: subprocess.Popen) -> str:
        """Everything ``process`` printed so far."""
        for each, log in self.processes:
            if each is process:
                log.flush()
                log.seek(0)
                text = log.read()
                log.seek(0, io.SEEK_END)
                return text
        raise ValueError("not one of these children")

    def stop(self, process: subprocess.Popen, timeout: float = 10.0) -> int:
        """SIGINT, wait up to ``timeout`` s, then kill; return the exit code."""
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
            try:
                process.wait(timeout)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        return process.returncode

    def close(self) -> None:
        """End every child still running (SIGINT, then kill) and close the logs."""
        for process, _ in self.processes:
            if process.poll() is None:
                process.send_signal(signal.SIGINT)
        for process, log in self.processes:
            try:
                process.wait(10.0)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
            log.close()
        self.processes.clear()


def _node_command(module: str, *ros_args: str) -> list[str]:
    return [sys.executable, "-m", module, "--ros-args", *ros_args]


# ---------------------------------------------------------------------- ROS helpers
class Probe:
    """A node of this process, on a context and a SingleThreadedExecutor of its own."""

    def __init__(self, name: str) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.guests: list[tuple[object, object, threading.Thread]] = []

    def spin_until(self, condition: Callable[[], bool], what: str,
                   timeout: float = START_TIMEOUT_S,
                   alive: Sequence[subprocess.Popen] = ()) -> None:
        """Spin until ``condition()``; RuntimeError after ``timeout`` s or if a child ended."""
        deadline = time.monotonic() + timeout
        while not condition():
            for process in alive:
                if process.poll() is not None:
                    raise RuntimeError(f"a child ended ({process.returncode}) while waiting "
                                       f"for {what}")
            if time.monotonic() > deadline:
                raise RuntimeError(f"gave up waiting for {what} after {timeout:g} s")
            self.executor.spin_once(timeout_sec=0.01)

    def spin_for(self, seconds: float) -> None:
        """Spin for ``seconds`` of wall time."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.01, max(0.0, end - time.monotonic())))

    def host(self, factory: Callable[..., object]) -> object:
        """Create a node on this context, spun by an executor and thread of its own (per-node)."""
        from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

        node = factory(context=self.context)
        executor = SingleThreadedExecutor(context=self.context)
        executor.add_node(node)

        def spin() -> None:
            with contextlib.suppress(ExternalShutdownException):
                executor.spin()

        thread = threading.Thread(target=spin, daemon=True, name="bench_guest")
        thread.start()
        self.guests.append((node, executor, thread))
        return node

    def close(self) -> None:
        """Shut the guests, the executor and the context down."""
        import rclpy

        for node, executor, thread in self.guests:
            executor.shutdown(timeout_sec=1.0)
            thread.join(2.0)
            node.destroy_node()
        self.guests.clear()
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def _reliable(depth: int = 10):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


# ---------------------------------------------------------------------- parts 1 and 2
@dataclass
class StreamResult:
    """One measured stream: how many were sent and answered, and the latencies (ns)."""

    name: str
    rate_hz: float
    sent: int
    received: int
    wall_s: float
    latencies_ns: np.ndarray
    longest_gap: int = 0  # most consecutive inputs without an output

    @property
    def dropped(self) -> int:
        """Inputs without an output."""
        return self.sent - self.received

    def percentile_us(self, q: float) -> float:
        """Latency percentile, us (NaN without outputs)."""
        if self.latencies_ns.size == 0:
            return math.nan
        return float(np.percentile(self.latencies_ns, q)) / 1e3

    @property
    def send_rate_hz(self) -> float:
        """The rate this process reached publishing."""
        return self.sent / self.wall_s if self.wall_s > 0 else math.nan


class Endpoint:
    """Where a stream goes in (``joint_states``, ``target_pose``) and comes out (stamped)."""

    def __init__(self, probe: Probe, namespace: str, output_type: type, output: str,
                 alive: Sequence[subprocess.Popen] = ()) -> None:
        from geometry_msgs.msg import PoseStamped
        from sensor_msgs.msg import JointState

        self.probe = probe
        self.alive = alive
        node = probe.node
        self.joints_pub = node.create_publisher(JointState, f"{namespace}/joint_states",
                                                _reliable())
        self.pose_pub = node.create_publisher(PoseStamped, f"{namespace}/target_pose",
                                              _reliable())
        self.received: dict[int, int] = {}  # stamp ns -> DDS reception time ns (wall clock)
        # The node under test keeps its own QoS (depth 10 in, 10 out); this end listens with a
        # deep queue, so that a pause of this process is not counted as the node's drop.
        self.subscription = node.create_subscription(
            output_type, f"{namespace}/{output}", self._on_output, _reliable(LISTEN_DEPTH))

    def _on_output(self, msg: object, info: dict) -> None:
        from umlm_ros.nodes.conversions import stamp_ns_of

        received = info.get("received_timestamp") or time.time_ns()
        self.received.setdefault(stamp_ns_of(msg.header.stamp), received)

    def close(self) -> None:
        """Destroy the publishers and the subscription."""
        node = self.probe.node
        node.destroy_publisher(self.joints_pub)
        node.destroy_publisher(self.pose_pub)
        node.destroy_subscription(self.subscription)

    def wait_matched(self) -> None:
        """Until the node under test listens and its output is matched."""
        self.probe.spin_until(
            lambda: (self.joints_pub.get_subscription_count() >= 1
                     and self.subscription.get_publisher_count() >= 1),
            "the node under test", alive=self.alive)


def stream(endpoint: Endpoint, feed: Feed, name: str, rate_hz: float, duration_s: float,
           first_stamp_ns: int, warm_up_s: float) -> tuple[StreamResult, int]:
    """Publish ``feed`` at ``rate_hz`` for ``duration_s`` (after a warm-up); measure.

    Returns the result and the next unused stamp. A publication that falls more than one
    period behind its schedule moves the schedule (no burst to catch up: a burst would overflow
    the queues and count as drops that the rate did not cause).
    """
    endpoint.wait_matched()
    probe = endpoint.probe
    period_ns = round(1e9 / rate_hz)
    stamp = first_stamp_ns
    sent: dict[int, int] = {}

    def publish_for(seconds: float, record: bool) -> float:
        nonlocal stamp
        period = 1.0 / rate_hz
        started = time.perf_counter()
        end = started + seconds
        due = started
        while due < end:
            while (remaining := due - time.perf_counter()) > 0:
                probe.executor.spin_once(timeout_sec=remaining)
            pose, joints = feed.next(stamp)
            endpoint.pose_pub.publish(pose)
            published = time.time_ns()
            endpoint.joints_pub.publish(joints)
            if record:
                sent[stamp] = published
            stamp += period_ns
            due = max(due + period, time.perf_counter() - period)
        return time.perf_counter() - started

    if warm_up_s > 0:
        publish_for(warm_up_s, record=False)
        probe.spin_for(0.2)
    wall_s = publish_for(duration_s, record=True)
    last = stamp - period_ns
    drain_end = time.monotonic() + DRAIN_S
    while last not in endpoint.received and time.monotonic() < drain_end:
        probe.executor.spin_once(timeout_sec=0.01)
    probe.spin_for(0.1)
    latencies = np.array([endpoint.received[s] - t for s, t in sent.items()
                          if s in endpoint.received], dtype=np.int64)
    gap = longest = 0
    for each in sent:  # in publishing order
        gap = 0 if each in endpoint.received else gap + 1
        longest = max(longest, gap)
    result = StreamResult(name, rate_hz, len(sent), int(latencies.size), wall_s, latencies,
                          longest)
    return result, stamp


def merge(name: str, blocks: Sequence[StreamResult]) -> StreamResult:
    """One result of several blocks of the same stream."""
    return StreamResult(name, blocks[0].rate_hz, sum(b.sent for b in blocks),
                        sum(b.received for b in blocks), sum(b.wall_s for b in blocks),
                        np.concatenate([b.latencies_ns for b in blocks]),
                        max(b.longest_gap for b in blocks))


def interleaved(ends: dict[str, Endpoint], feed: Feed, where: str, rate_hz: float,
                duration_s: float, options: argparse.Namespace,
                stamp: int) -> tuple[list[StreamResult], int]:
    """Each endpoint in turn, ``options.block`` s at a time, until each had ``duration_s``.

    Taking turns in short blocks gives every node the same share of whatever else the machine
    does meanwhile (other sessions' load comes and goes in bursts of seconds). Each endpoint
    warms up (``options.warm_up`` s, not counted) before its first block.
    """
    blocks: dict[str, list[StreamResult]] = {name: [] for name in ends}
    readers = {name: feed.cursor() for name in ends}  # each hears the grasp in order
    count = max(1, math.ceil(duration_s / options.block - 1e-9))
    for index in range(count):
        length = min(options.block, duration_s - index * options.block)
        for name, endpoint in ends.items():
            result, stamp = stream(endpoint, readers[name], name, rate_hz, length, stamp,
                                   options.warm_up if index == 0 else 0.0)
            blocks[name].append(result)
    return [merge(f"{name}, {where}", parts) for name, parts in blocks.items()], stamp


def callback_cost(feed: Feed, passes: int = 2) -> np.ndarray:
    """Wall time (s) of the estimator's two callbacks per sample, called directly (no DDS).

    ``target_pose`` then ``joint_states`` (the estimate and its 13 publications) on a
    ``ForceEstimator`` of a context of its own, over ``passes`` passes of the feed.
    """
    from umlm_ros.nodes.force_estimator import ForceEstimator

    probe = Probe("pipeline_bench_direct")
    node = ForceEstimator(context=probe.context,
                          parameter_overrides=_overrides(object="sphere", gripper_group="B"))
    times = []
    try:
        stamp = 1_000_000_000
        for _ in range(passes * len(feed.joint_states)):
            pose, joints = feed.next(stamp)
            started = time.perf_counter()
            node._on_target_pose(pose)  # the node's own callbacks, as its executor calls them
            node._on_joint_states(joints)
            times.append(time.perf_counter() - started)
            stamp += 10_000_000
    finally:
        node.destroy_node()
        probe.close()
    return np.array(times)


def latency_runs(options: argparse.Namespace, feed: Feed) -> list[StreamResult]:
    """Relay and estimator, each in its own process, then both in this process."""
    from geometry_msgs.msg import WrenchStamped
    from sensor_msgs.msg import JointState

    from umlm_ros.nodes.force_estimator import ForceEstimator

    results: list[StreamResult] = []
    stamp = 1_000_000_000
    children = Children()
    probe = Probe("pipeline_bench")
    try:
        relay = children.start([sys.executable, str(Path(__file__).resolve()), "--relay-node"])
        estimator = children.start(_node_command("umlm_ros.nodes.force_estimator",
                                                 "-p", "object:=sphere",
                                                 "-p", "gripper_group:=B"))
        alive = (relay, estimator)
        ends = {
            "relay": Endpoint(probe, RELAY_NAMESPACE, JointState, RELAY_OUTPUT, alive),
            "estimator": Endpoint(probe, NAMESPACE, WrenchStamped, ESTIMATE_TOPIC, alive),
        }
        for rate, duration in ((SIM_RATE_HZ, options.duration),
                               (FAST_RATE_HZ, options.fast_duration)):
            measured, stamp = interleaved(ends, feed, "own process", rate, duration, options,
                                          stamp)
            results += measured
        for endpoint in ends.values():
            endpoint.close()
        children.close()
        if options.in_process_duration > 0:
            # The same nodes, each on an executor and a thread of its own in this process (as
            # bringup's per-node default), once the children are gone.
            probe.host(make_relay)
            probe.host(lambda **kw: ForceEstimator(
                parameter_overrides=_overrides(object="sphere", gripper_group="B"), **kw))
            ends = {
                "relay": Endpoint(probe, RELAY_NAMESPACE, JointState, RELAY_OUTPUT),
                "estimator": Endpoint(probe, NAMESPACE, WrenchStamped, ESTIMATE_TOPIC),
            }
            measured, stamp = interleaved(ends, feed, "in this process", SIM_RATE_HZ,
                                          options.in_process_duration, options, stamp)
            results += measured
    finally:
        children.close()
        probe.close()
    return results


def _overrides(**values: object) -> list:
    from rclpy.parameter import Parameter

    return [Parameter(name, value=value) for name, value in values.items()]


# ---------------------------------------------------------------------- parts 3 and 4
@dataclass
class CycleResult:
    """One loading cycle: /clock stamps against arrival, the estimator's answers, the verdict."""

    layout: str
    real_time_factor: float
    clocks: list[tuple[int, int]] = field(default_factory=list)  # (stamp ns, arrival ns)
    joint_stamps: set[int] = field(default_factory=set)
    estimate_stamps: set[int] = field(default_factory=set)
    not_reached: int = 0
    capacity: float = math.nan
    loaded: bool = False
    verdict: str = ""
    printed: str = ""
    reason: str = ""

    @property
    def sim_over_wall(self) -> float:
        """Sim time over wall time, first to last /clock received."""
        if len(self.clocks) < 2:
            return math.nan
        (s0, a0), (s1, a1) = self.clocks[0], self.clocks[-1]
        return (s1 - s0) / (a1 - a0)

    @property
    def sim_seconds(self) -> float:
        """Sim time covered by the /clock messages received, s."""
        return (self.clocks[-1][0] - self.clocks[0][0]) / 1e9 if len(self.clocks) > 1 else 0.0

    @property
    def largest_lag_ms(self) -> float:
        """Largest lag of sim time behind wall time x the asked factor, ms (NaN flat out)."""
        if self.real_time_factor <= 0 or len(self.clocks) < 2:
            return math.nan
        stamps = np.array(self.clocks, dtype=np.int64)
        sim = (stamps[:, 0] - stamps[0, 0]) / 1e9
        wall = (stamps[:, 1] - stamps[0, 1]) / 1e9
        return float(np.max(wall * self.real_time_factor - sim)) * 1e3

    @property
    def unanswered(self) -> int:
        """joint_states heard here without an estimate, between the first and last estimate."""
        if not self.estimate_stamps:
            return len(self.joint_stamps)
        low, high = min(self.estimate_stamps), max(self.estimate_stamps)
        return sum(1 for s in self.joint_stamps
                   if low <= s <= high and s not in self.estimate_stamps)

    @property
    def sustained(self) -> bool:
        """Loaded, no "not reached" warning, and sim/wall within 2 % of the asked factor."""
        return (self.loaded and self.not_reached == 0
                and abs(self.sim_over_wall / self.real_time_factor - 1.0) <= TARGET_REAL_TIME)

    @property
    def answered(self) -> int:
        """Estimates heard here."""
        return len(self.estimate_stamps)


def _listen(probe: Probe, result: CycleResult) -> None:
    from geometry_msgs.msg import WrenchStamped
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    node = probe.node

    def on_clock(raw: bytes, info: dict) -> None:
        result.clocks.append((_stamp_of_raw(raw), info.get("received_timestamp")
                              or time.time_ns()))

    # Deep queues: what this process misses must not count as the suite's.
    node.create_subscription(Clock, "/clock", on_clock, _reliable(LISTEN_DEPTH), raw=True)
    node.create_subscription(JointState, f"{NAMESPACE}/joint_states",
                             lambda raw: result.joint_stamps.add(_stamp_of_raw(raw)),
                             _reliable(LISTEN_DEPTH), raw=True)
    node.create_subscription(WrenchStamped, f"{NAMESPACE}/{ESTIMATE_TOPIC}",
                             lambda raw: result.estimate_stamps.add(_stamp_of_raw(raw)),
                             _reliable(LISTEN_DEPTH), raw=True)


def suite_commands(layout: str, real_time_factor: float) -> list[list[str]]:
    """Return the suite's command lines: ``bringup`` (executor ``layout``) or four processes.

    The sphere, group B; the estimator's ``target_pose`` is ``sim/object_pose`` (perception
    tracking the object, as in ``loading_cycle``), the planner's the driver's one target.
    """
    common = ("-p", "object:=sphere", "-p", "gripper_group:=B")
    rate = ("-p", f"real_time_factor:={real_time_factor:g}")
    tracking = "target_pose:=sim/object_pose"
    if layout != "processes":
        return [[sys.executable, "-m", "umlm_ros.nodes.bringup", "--executor", layout,
                 "--ros-args", *common, *rate, "-r", f"force_estimator:{tracking}"]]
    return [
        _node_command("umlm_ros.nodes.hardware_sim", *common, *rate),
        _node_command("umlm_ros.nodes.vehicle_arm_planner", *common),
        _node_command("umlm_ros.nodes.force_estimator", *common, "-r", tracking),
        _node_command("umlm_ros.nodes.phase_manager", *common),
    ]


def cycle_run(layout: str, real_time_factor: float, hold_time: float,
              timeout: float) -> CycleResult:
    """One loading cycle of the sphere: the suite as ``layout``, the driver in this process.

    The driver is ``loading_cycle``'s :class:`~umlm_ros.tools.loading_cycle.CycleDriver`
    (its printing kept out of this output): it sends the target once it hears the suite, so
    the cycle starts after this process has discovered the suite and its /clock covers all of
    it.
    """
    from umlm_ros.tools.loading_cycle import CycleDriver

    result = CycleResult(layout, real_time_factor)
    children = Children()
    probe = Probe("pipeline_bench_cycle")
    _listen(probe, result)
    driver = None
    try:
        processes = [children.start(command)
                     for command in suite_commands(layout, real_time_factor)]
        options = argparse.Namespace(object="sphere", gripper_group="B", release=False,
                                     hold_time=hold_time, min_lift=0.05, timeout=timeout,
                                     no_record=True)  # no recorder: the planner alone listens
        driver = CycleDriver(options, context=probe.context)
        probe.executor.add_node(driver)
        started = time.monotonic()
        verdict: list[int] = []
        printed = io.StringIO()
        with contextlib.redirect_stdout(printed):
            def done() -> bool:
                code = driver.verdict(started)
                if code is not None:
                    verdict.append(code)
                return bool(verdict)

            probe.spin_until(done, "the end of the cycle", timeout=timeout + 30.0,
                             alive=processes)
        result.loaded = verdict == [0]
        if not result.loaded:  # the phase manager's reason comes on /diagnostics, later
            probe.spin_for(1.0)
            result.reason = driver.log.reason
        result.printed = printed.getvalue()
        result.verdict = next((line for line in printed.getvalue().splitlines()
                               if line.startswith(("loading_cycle: the object",
                                                   "loading_cycle failed"))), "no verdict")
        for process in processes:
            children.stop(process)
        text = "\n".join(children.output(process) for process in processes)
    finally:
        if driver is not None:
            probe.executor.remove_node(driver)
            driver.destroy_node()
        children.close()
        probe.close()
    result.not_reached = len(NOT_REACHED.findall(text))
    capacity = CAPACITY.findall(text)
    result.capacity = float(capacity[-1]) if capacity else math.nan
    return result


# ---------------------------------------------------------------------- part 5: two hosts
LINK_SUBNET = "10.232.0"  # inside the bench's own namespaces: no clash with a real network


def _link_message():  # -> JointState of hardware_sim's shape
    from umlm_ros.nodes.conversions import joint_state_message
    from umlm_ros.sim.readout import SceneReadout

    names = SceneReadout.names
    values = np.linspace(0.1, 1.2, len(names))
    return joint_state_message(0, names, values, values, values)


def link_send_main(rates: Sequence[float], durations: Sequence[float], warm_up_s: float,
                   subscribers: int) -> int:
    """Publish ``joint_states`` at each rate for its duration; print the stamps sent (JSON).

    Each message's stamp is the wall time (ns) just before it is published, so it names the
    message and tells a receiver on this machine its one-way latency. The warm-up's messages
    are not listed.
    """
    import rclpy
    from sensor_msgs.msg import JointState

    from umlm_ros.nodes.conversions import time_message

    rclpy.init()
    node = rclpy.create_node("link_sender", namespace=NAMESPACE)
    publisher = node.create_publisher(JointState, "joint_states", _reliable())
    deadline = time.monotonic() + START_TIMEOUT_S
    while publisher.get_subscription_count() < subscribers:
        if time.monotonic() > deadline:
            print(json.dumps({"error": f"fewer than {subscribers} receivers after "
                                       f"{START_TIMEOUT_S:g} s"}), flush=True)
            return 1
        time.sleep(0.05)
    msg = _link_message()
    segments = []
    for rate, duration in zip(rates, durations, strict=True):
        period = 1.0 / rate
        for seconds, record in ((warm_up_s, False), (duration, True)):
            stamps: list[int] = []
            started = time.perf_counter()
            due = started
            while due < started + seconds:
                delay = due - time.perf_counter()
                if delay > 0:
                    time.sleep(delay)
                stamp = time.time_ns()
                time_message(stamp, msg.header.stamp)
                publisher.publish(msg)
                stamps.append(stamp)
                due = max(due + period, time.perf_counter() - period)  # no catch-up burst
            if record:
                segments.append({"rate": rate, "wall_s": time.perf_counter() - started,
                                 "stamps": stamps})
        time.sleep(DRAIN_S)
    print(json.dumps({"segments": segments}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def link_receive_main() -> int:
    """Note the DDS reception time of every ``joint_states`` until stdin closes; print them."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState

    from umlm_ros.nodes.conversions import stamp_ns_of

    rclpy.init()
    node = rclpy.create_node("link_receiver", namespace=NAMESPACE)
    received: dict[int, int] = {}

    def on_message(msg: JointState, info: dict) -> None:
        received.setdefault(stamp_ns_of(msg.header.stamp),
                            info.get("received_timestamp") or time.time_ns())

    node.create_subscription(JointState, "joint_states", on_message, _reliable(LISTEN_DEPTH))
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    done = threading.Event()

    def wait_for_eof() -> None:
        sys.stdin.read()
        done.set()

    threading.Thread(target=wait_for_eof, daemon=True).start()
    while not done.is_set():
        executor.spin_once(timeout_sec=0.05)
    print(json.dumps({"received": list(received.items())}), flush=True)
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


class BenchHosts:
    """Two network namespaces joined by a veth pair, deleted on the way out."""

    def __init__(self) -> None:
        tag = f"{os.getpid() % 100000}"
        self.names = (f"umlmb{tag}v", f"umlmb{tag}c")
        self.devices = (f"ubv{tag}", f"ubc{tag}")
        self.addresses = (f"{LINK_SUBNET}.1", f"{LINK_SUBNET}.2")
        self.made: list[str] = []

    @staticmethod
    def _ip(*args: str) -> None:
        result = subprocess.run(["ip", *args], capture_output=True, text=True, timeout=30)
        if result.returncode != 0:
            raise OSError(f"ip {' '.join(args)}: {result.stderr.strip()}")

    def __enter__(self) -> BenchHosts:
        if os.geteuid() != 0:
            raise OSError("network namespaces need root (ip netns add)")
        if shutil.which("ip") is None:
            raise OSError("the ip tool (iproute2) is not installed")
        try:
            for name in self.names:
                self._ip("netns", "add", name)
                self.made.append(name)
            self._ip("link", "add", self.devices[0], "netns", self.names[0], "type", "veth",
                     "peer", "name", self.devices[1], "netns", self.names[1])
            for name, device, address in zip(self.names, self.devices, self.addresses,
                                             strict=True):
                self._ip("-n", name, "addr", "add", f"{address}/24", "dev", device)
                self._ip("-n", name, "link", "set", "lo", "up")
                self._ip("-n", name, "link", "set", device, "up")
            self._wait_until_running()
        except BaseException:
            self.__exit__()
            raise
        return self

    def _wait_until_running(self, timeout: float = 10.0) -> None:
        """Wait until both ends of the link are RUNNING (``ip link``: "state UP").

        The end brought up last turns RUNNING up to a second later, and Fast DDS lists the
        interfaces once, when a participant is created, leaving out those not RUNNING: a
        process started in that second stays on the loopback (test/nodes/test_two_hosts.py).
        """
        deadline = time.monotonic() + timeout
        for name, device in zip(self.names, self.devices, strict=True):
            while True:
                result = subprocess.run(["ip", "-n", name, "-o", "link", "show", "dev", device],
                                        capture_output=True, text=True, timeout=30)
                if re.search(r"\bstate UP\b", result.stdout):
                    break
                if time.monotonic() > deadline:
                    raise OSError(f"{device} on {name} not RUNNING within {timeout} s")
                time.sleep(0.05)

    def __exit__(self, *_exc: object) -> None:
        for name in self.made:
            subprocess.run(["ip", "netns", "delete", name], capture_output=True, timeout=30)
        self.made.clear()

    def command(self, host: int, args: Sequence[str]) -> list[str]:
        """``args`` run on host 0 (the vehicle) or 1 (the control computer)."""
        return ["ip", "netns", "exec", self.names[host], *args]


def two_host_runs(options: argparse.Namespace) -> list[StreamResult] | str:
    """joint_states on one host and across the veth link, one stream to both; or why not."""
    rates = [SIM_RATE_HZ, FAST_RATE_HZ]
    durations = [options.duration, options.fast_duration]
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET")
    env.pop("ROS_STATIC_PEERS", None)
    me = [sys.executable, str(Path(__file__).resolve())]
    try:
        hosts = BenchHosts().__enter__()
    except OSError as error:
        return f"skipped: {error}"
    receivers: dict[str, subprocess.Popen] = {}
    try:
        for where, host in (("one host", 0), ("two hosts", 1)):
            receivers[where] = subprocess.Popen(
                hosts.command(host, [*me, "--link-receive"]), stdin=subprocess.PIPE,
                stdout=subprocess.PIPE, text=True, env=env)
        sender = subprocess.run(
            hosts.command(0, [*me, "--link-send", "--link-subscribers", "2",
                              "--warm-up", str(options.warm_up),
                              "--link-durations", *map(str, durations)]),
            capture_output=True, text=True, env=env,
            timeout=START_TIMEOUT_S + sum(durations) + 2 * options.warm_up + 30)
        sent = json.loads(sender.stdout.strip().splitlines()[-1]) if sender.stdout else {}
        outputs = {where: process.communicate(timeout=30)[0]
                   for where, process in receivers.items()}
    except (subprocess.TimeoutExpired, json.JSONDecodeError) as error:
        return f"failed: {error!r}"
    finally:
        for process in receivers.values():
            if process.poll() is None:
                process.kill()
                process.wait()
        hosts.__exit__()
    if "segments" not in sent:
        return f"failed: the sender said {sent or sender.stderr.strip()[-300:]!r}"
    results = []
    for segment, rate in zip(sent["segments"], rates, strict=True):
        for where, output in outputs.items():
            received = dict(json.loads(output.strip().splitlines()[-1])["received"])
            stamps = segment["stamps"]
            latencies = np.array([received[s] - s for s in stamps if s in received],
                                 dtype=np.int64)
            gap = longest = 0
            for stamp in stamps:
                gap = 0 if stamp in received else gap + 1
                longest = max(longest, gap)
            results.append(StreamResult(f"joint_states, {where}", rate, len(stamps),
                                        int(latencies.size), segment["wall_s"], latencies,
                                        longest))
    return results


def _print_two_hosts(results: list[StreamResult] | str) -> None:
    print("Two hosts: joint_states (hardware_sim's shape and QoS) from the vehicle's host to a "
          "receiver on the same host and one across the veth link, one stream to both")
    if isinstance(results, str):
        print(f"  {results}")
        return
    print(f"{'path':26s} {'rate Hz':>8s} {'sent/s':>7s} {'sent':>7s} {'received':>9s} "
          f"{'dropped':>8s} {'in a row':>9s} {'median us':>10s} {'p99 us':>8s}")
    for r in results:
        print(f"{r.name:26s} {r.rate_hz:8.0f} {r.send_rate_hz:7.0f} {r.sent:7d} "
              f"{r.received:9d} {r.dropped:8d} {r.longest_gap:9d} {r.percentile_us(50):10.0f} "
              f"{r.percentile_us(99):8.0f}")


# ---------------------------------------------------------------------- output
def _print_streams(results: list[StreamResult]) -> None:
    print("Estimator latency and drops: joint_states published here -> output received here, "
          "matched by stamp")
    print(f"  output: the relay's {RELAY_OUTPUT}; the estimator's {ESTIMATE_TOPIC} (the last "
          "of its 12 wrenches). Feed: a recorded grasp of the sphere (target_pose + "
          "joint_states per sample)")
    print(f"{'node':26s} {'rate Hz':>8s} {'sent/s':>7s} {'sent':>7s} {'received':>9s} "
          f"{'dropped':>8s} {'in a row':>9s} {'median us':>10s} {'p99 us':>8s}")
    for r in results:
        print(f"{r.name:26s} {r.rate_hz:8.0f} {r.send_rate_hz:7.0f} {r.sent:7d} "
              f"{r.received:9d} {r.dropped:8d} {r.longest_gap:9d} {r.percentile_us(50):10.0f} "
              f"{r.percentile_us(99):8.0f}")

    def pick(name: str, rate: float) -> StreamResult | None:
        return next((r for r in results if r.name.startswith(name) and r.rate_hz == rate
                     and "own process" in r.name), None)

    relay, estimator = pick("relay", SIM_RATE_HZ), pick("estimator", SIM_RATE_HZ)
    added = estimator.percentile_us(50) - relay.percentile_us(50)
    print(f"added median latency, estimator - relay, own processes, {SIM_RATE_HZ:g} Hz: "
          f"{added:.0f} us (target <= {TARGET_ADDED_MEDIAN_US:.0f} us: "
          f"{'yes' if added <= TARGET_ADDED_MEDIAN_US else 'NO'}); ratio of the medians "
          f"{estimator.percentile_us(50) / relay.percentile_us(50):.1f}")
    print(f"drops at {SIM_RATE_HZ:g} Hz over {relay.wall_s:.0f} s: relay {relay.dropped}, "
          f"estimator {estimator.dropped} (target 0: "
          f"{'yes' if estimator.dropped == 0 else 'NO'})")
    fast_relay, fast_estimator = pick("relay", FAST_RATE_HZ), pick("estimator", FAST_RATE_HZ)
    print(f"drops at {FAST_RATE_HZ:g} Hz over {fast_relay.wall_s:.0f} s: relay "
          f"{fast_relay.dropped} ({100 * fast_relay.dropped / max(fast_relay.sent, 1):.1f} %), "
          f"estimator {fast_estimator.dropped} "
          f"({100 * fast_estimator.dropped / max(fast_estimator.sent, 1):.1f} %)")


def _row(label: str, run: CycleResult) -> str:
    asked = "0 (flat out)" if run.real_time_factor <= 0 else f"{run.real_time_factor:g}"
    return (f"{label:26s} {asked:>13s} {run.sim_over_wall:9.3f} {run.sim_seconds:7.1f} "
            f"{run.largest_lag_ms:8.0f} {run.not_reached:12d} {run.answered:9d} "
            f"{run.unanswered:11d} {run.capacity:9.2f} {'yes' if run.loaded else 'NO':>6s}")


def _print_cycles_header() -> None:
    print(f"{'suite':26s} {'asked factor':>13s} {'sim/wall':>9s} {'sim s':>7s} "
          f"{'lag ms':>8s} {'not reached':>12s} {'estimates':>9s} {'unanswered':>11s} "
          f"{'capacity':>9s} {'loaded':>6s}")


def _label(layout: str) -> str:
    return "separate processes" if layout == "processes" else f"composed, {layout}"


DEFAULTS = {"duration": 60.0, "fast_duration": 20.0, "in_process_duration": 10.0,
            "hold_time": 2.0, "warm_up": 1.0}
QUICK = {"duration": 3.0, "fast_duration": 2.0, "in_process_duration": 2.0, "hold_time": 0.5,
         "warm_up": 0.5}


def _options(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float,
                        help=f"s of each {SIM_RATE_HZ:g} Hz stream (default 60)")
    parser.add_argument("--fast-duration", type=float,
                        help=f"s of each {FAST_RATE_HZ:g} Hz stream (default 20)")
    parser.add_argument("--in-process-duration", type=float,
                        help=f"s of each in-process {SIM_RATE_HZ:g} Hz stream, 0: none "
                             "(default 10)")
    parser.add_argument("--warm-up", type=float,
                        help="s published before each stream, not counted (default 1)")
    parser.add_argument("--block", type=float, default=5.0,
                        help="s of one turn: relay and estimator take turns (default 5)")
    parser.add_argument("--hold-time", type=float,
                        help="simulated s of HOLD in each loading cycle (default 2)")
    parser.add_argument("--layouts", nargs="*", choices=LAYOUTS, default=list(LAYOUTS),
                        help="suites run flat out, then at 80 %% of what they reached "
                             "(default: all; none: only the real-time cycle)")
    parser.add_argument("--repeats", type=int, default=2,
                        help="flat-out cycles of each layout; the fastest loaded one is kept "
                             "(default 2)")
    parser.add_argument("--timeout", type=float, default=180.0,
                        help="wall s allowed to each loading cycle (default 180)")
    parser.add_argument("--quick", action="store_true",
                        help="a few seconds each: streams 3, 2 and 2 s, warm-up 0.5 s, "
                             "hold 0.5 s (options given still count)")
    parser.add_argument("--no-two-hosts", action="store_true",
                        help="leave out part 5 (joint_states across a veth link; needs root)")
    parser.add_argument("--relay-node", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--link-send", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--link-receive", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--link-subscribers", type=int, default=2, help=argparse.SUPPRESS)
    parser.add_argument("--link-durations", type=float, nargs=2, help=argparse.SUPPRESS)
    options = parser.parse_args(argv)
    for name, value in (QUICK if options.quick else DEFAULTS).items():
        if getattr(options, name) is None:
            setattr(options, name, value)
    return options


def main(argv: Sequence[str] | None = None) -> None:
    """Run every part and print the figures side by side."""
    options = _options(argv)
    if options.relay_node:
        sys.exit(relay_main())
    if options.link_send:
        sys.exit(link_send_main([SIM_RATE_HZ, FAST_RATE_HZ], options.link_durations,
                                options.warm_up, options.link_subscribers))
    if options.link_receive:
        sys.exit(link_receive_main())
    # A DDS domain of our own on this host only, whatever the shell says: the bench must not
    # talk to a running system. The children inherit it.
    os.environ["ROS_DOMAIN_ID"] = str(random.SystemRandom().randint(1, 101))
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    print(f"UMLM node suite pipeline bench, {time.strftime('%Y-%m-%d')}, {os.cpu_count()} "
          f"cores, load average {os.getloadavg()[0]:.1f} before, ROS_DOMAIN_ID "
          f"{os.environ['ROS_DOMAIN_ID']}; compare the rows of one run, not runs on different "
          "machines", flush=True)

    samples = record_grasp()
    print(f"feed: {len(samples)} samples of a simulated grasp of the sphere, 10 ms apart "
          "(first contact to the end of the hold), cycled", flush=True)
    feed = Feed(samples)
    _print_streams(latency_runs(options, feed))
    cost = callback_cost(feed) * 1e6
    print(f"the estimator's callbacks called directly (target_pose + joint_states, no DDS): "
          f"median {np.median(cost):.0f} us, p99 {np.percentile(cost, 99):.0f} us per sample "
          f"({1e6 / np.median(cost):.0f} samples/s on one core)")
    if not options.no_two_hosts:
        print()
        _print_two_hosts(two_host_runs(options))

    print()
    print("Loading cycles of the sphere, group B, the driver (loading_cycle's) in this "
          "process: sim time / wall time from /clock stamps against their arrival here",
          flush=True)
    _print_cycles_header()
    runs = [cycle_run("per-node", 1.0, options.hold_time, options.timeout)]
    print(_row(_label("per-node"), runs[0]), flush=True)
    real_time = runs[0]
    flat: dict[str, CycleResult] = {}
    for layout in options.layouts:
        tries = [cycle_run(layout, 0.0, options.hold_time, options.timeout)
                 for _ in range(options.repeats)]
        loaded = [run for run in tries if run.loaded] or tries
        flat[layout] = max(loaded, key=lambda run: run.sim_over_wall)
        runs.append(flat[layout])
        print(_row(_label(layout), flat[layout])
              + (f"  (best of {options.repeats})" if options.repeats > 1 else ""), flush=True)
    sustained: dict[str, CycleResult] = {}
    for layout, run in flat.items():
        factor = math.floor(10 * SUSTAIN_SHARE * run.sim_over_wall) / 10
        if not factor > 0:
            continue
        sustained[layout] = cycle_run(layout, factor, options.hold_time, options.timeout)
        runs.append(sustained[layout])
        print(_row(_label(layout), sustained[layout]), flush=True)
    for run in runs:
        if not run.loaded:
            print(f"  {_label(run.layout)} at {run.real_time_factor:g}: {run.verdict}"
                  + (f" ({run.reason})" if run.reason else ""))
    error = real_time.sim_over_wall - 1.0
    print(f"real time, composed per-node at real_time_factor 1: sim/wall "
          f"{real_time.sim_over_wall:.4f} over {real_time.sim_seconds:.1f} s of sim time, "
          f"largest lag {real_time.largest_lag_ms:.0f} ms (target within "
          f"{100 * TARGET_REAL_TIME:g} %: {'yes' if abs(error) <= TARGET_REAL_TIME else 'NO'})")
    print("highest real-time factor, flat out: " + ", ".join(
        f"{_label(layout)} {run.sim_over_wall:.2f}" for layout, run in flat.items()))
    print(f"at {100 * SUSTAIN_SHARE:g} % of it (sustained: loaded, no 'not reached' warning, "
          f"sim/wall within {100 * TARGET_REAL_TIME:g} % of the factor; estimator keeping up: "
          "every sample answered): " + "; ".join(
              f"{_label(layout)} {run.real_time_factor:g}: sustained "
              f"{'yes' if run.sustained else 'NO'}, keeping up "
              f"{'yes' if run.unanswered == 0 else 'NO'}"
              for layout, run in sustained.items()))
    print(f"load average {os.getloadavg()[0]:.1f} after")


if __name__ == "__main__":
    main()
