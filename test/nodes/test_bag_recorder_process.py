"""bag_recorder as its own process: nothing lost at the suite's rates and at 1 kHz, the signals,
and what a SIGKILL leaves.

The children inherit the session's random ROS_DOMAIN_ID and LOCALHOST discovery
(test/conftest.py). "Nothing lost" is checked on the stamps: hardware_sim stamps every message
with its simulation time and publishes every topic that has a subscriber once per period, so
a topic's stamps in the bag must follow each other at exactly that period; and every message a
probe in this process received inside the bag's span must be in the bag.
"""

import signal
import subprocess
import sys
import time

import pytest
import rclpy
from geometry_msgs.msg import WrenchStamped
from rclpy.executors import SingleThreadedExecutor
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import JointState

from umlm_ros.nodes.bag_storage import jazzy_typestore, recover_bag, scan_mcap

PYTHON = [sys.executable, '-X', 'faulthandler', '-m']
STORE = jazzy_typestore()
START_TIMEOUT_S = 30.0
EXIT_TIMEOUT_S = 20.0
SIM_TOPICS = ['/clock', '/umlm/joint_states', '/umlm/odom', '/umlm/sim/object_pose'] + [
    f'/umlm/sim/contact_wrench/{side}_{index}' for side in ('left', 'right')
    for index in (1, 2, 3)]

pytestmark = pytest.mark.slow


def stamp_ns(connection, msg):
    """The message's own stamp (simulation time), ns; None for a type without one."""
    if connection.msgtype == 'rosgraph_msgs/msg/Clock':
        stamp = msg.clock
    elif hasattr(msg, 'header'):
        stamp = msg.header.stamp
    else:
        return None
    return stamp.sec * 10**9 + stamp.nanosec


def read_bag(path):
    """{topic: [stamp ns]}, {topic: type} of a closed bag, checking monotonic bag time."""
    stamps, types = {}, {}
    with AnyReader([path], default_typestore=STORE) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        counts = {c.topic: c.msgcount for c in reader.connections}
        last = 0
        for connection, bag_time, raw in reader.messages():
            assert bag_time >= last
            last = bag_time
            stamps.setdefault(connection.topic, []).append(
                stamp_ns(connection, reader.deserialize(raw, connection.msgtype)))
    assert counts == {topic: len(values) for topic, values in stamps.items()} | {
        topic: 0 for topic in counts if topic not in stamps}
    return stamps, types


def assert_every_period(stamps, period_ns, topic):
    gaps = sorted({b - a for a, b in zip(stamps, stamps[1:], strict=False)})
    assert gaps == [period_ns], (topic, len(stamps), gaps[:5], gaps[-5:])


class Probe:
    """A node in this process that counts the stamps of some topics."""

    def __init__(self, context, topics):
        self.node = rclpy.create_node('bag_probe', context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.stamps = {}
        for topic, msg_type in topics.items():
            received = self.stamps.setdefault(topic, [])
            self.node.create_subscription(
                msg_type, topic, lambda msg, received=received: received.append(
                    msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec), 100)

    def spin_until(self, condition, processes, timeout, what):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if condition():
                return
            for process in processes:
                assert process.poll() is None, (what, process.returncode, process.stderr.read())
            self.executor.spin_once(timeout_sec=0.02)
        raise AssertionError(f'no {what} within {timeout} s')

    def spin_for(self, seconds):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.02)

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()


def start(command):
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def stop(process, signum=signal.SIGINT):
    if process.poll() is None:
        process.send_signal(signum)
    try:
        _, stderr = process.communicate(timeout=EXIT_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        process.kill()
        _, stderr = process.communicate()
    return process.returncode, stderr


@pytest.fixture
def processes():
    made = []
    yield made
    for process in made:
        if process.poll() is None:
            process.kill()
            process.communicate()


def recorder_command(tmp_path, *extra):
    return PYTHON + ['umlm_ros.nodes.bag_recorder', '--ros-args', '-p',
                     f'output_dir:={tmp_path}', '-p', 'bag_name:=bag', *extra]


ESTIMATE_TOPICS = [f'/umlm/estimated_wrench/{side}_{index}' for side in ('left', 'right')
                   for index in (1, 2, 3)]


def test_the_composed_suite_at_its_rates_is_recorded_without_a_drop(ros_context, tmp_path,
                                                                     processes):
    """bringup --record, real time, about 10 s at 100 Hz: every topic of the suite, closed by
    SIGTERM; nothing lost by the recorder nor by the estimator (issue 10's load test, counts
    only: each joint state in the bag has its six estimates)."""
    probe = Probe(ros_context, {'/umlm/joint_states': JointState,
                                '/umlm/estimated_wrench/left_1': WrenchStamped})
    try:
        suite = start(PYTHON + ['umlm_ros.nodes.bringup', '--record', '--ros-args', '-p',
                                f'output_dir:={tmp_path}', '-p', 'bag_name:=bag'])
        processes.append(suite)
        probe.spin_until(lambda: all(len(s) > 50 for s in probe.stamps.values()), processes,
                         START_TIMEOUT_S, 'joint_states and estimates')
        # About 10 s of simulation, counted rather than timed: on a loaded machine the composed
        # suite runs below real time (a fresh-clone run recorded 667 /clock in 9 s of wall
        # time, every period there, none lost), and the counts below are per simulated period.
        probe.spin_until(lambda: len(probe.stamps['/umlm/joint_states']) > 1000, processes,
                         60.0, '10 s of joint states')
        code, stderr = stop(suite, signal.SIGTERM)
    finally:
        probe.close()
    assert code == 0, stderr
    assert 'Traceback' not in stderr, stderr
    assert f'to {tmp_path / "bag"}' in stderr
    stamps, types = read_bag(tmp_path / 'bag')
    # In IDLE: the latched phase and planner status, and everything published periodically.
    for topic in SIM_TOPICS + ['/diagnostics', '/umlm/grasp_uniformity', '/umlm/phase',
                               '/umlm/planner/status', '/umlm/markers'] + [
            *ESTIMATE_TOPICS]:
        assert topic in stamps, (topic, sorted(stamps))
    for topic in SIM_TOPICS:
        assert len(stamps[topic]) > 800, (topic, len(stamps[topic]))
        assert_every_period(stamps[topic], 10**7, topic)  # 100 Hz, no gap
    assert types['/umlm/phase'] == 'std_msgs/msg/String'
    # The 3-D view (markers, on in bringup) replays from the bag: about 10 arrays a second.
    assert types['/umlm/markers'] == 'visualization_msgs/msg/MarkerArray'
    assert len(stamps['/umlm/markers']) > 30
    for topic, received in probe.stamps.items():
        recorded = stamps[topic]
        inside = [s for s in received if recorded[0] <= s <= recorded[-1]]
        assert len(inside) > 800 and set(inside) <= set(recorded), topic
    # The estimator dropped nothing: over the span where the bag holds both joint states and
    # estimates (the recorder and the estimator subscribe at their own moments, and stop
    # with the process), every joint state has its six estimates, once each.
    joint_states = stamps['/umlm/joint_states']
    first = max(joint_states[0], *(stamps[topic][0] for topic in ESTIMATE_TOPICS))
    last = min(joint_states[-1], *(stamps[topic][-1] for topic in ESTIMATE_TOPICS))
    estimated = [s for s in joint_states if first <= s <= last]
    assert len(estimated) > 800, len(estimated)
    for topic in ESTIMATE_TOPICS:
        inside = [s for s in stamps[topic] if first <= s <= last]
        assert inside == estimated, (topic, len(inside), len(estimated))
    # The per-topic counts logged on the way out are the bag's.
    for topic in SIM_TOPICS:
        assert f'  {topic}: {len(stamps[topic])}\n' in stderr + '\n', topic


def test_one_joint_state_topic_at_1_khz_is_recorded_without_a_drop(ros_context, tmp_path,
                                                                  processes):
    sim = start(PYTHON + ['umlm_ros.nodes.hardware_sim', '--ros-args', '-p',
                          'publish_rate:=1000.0', '-p', 'real_time_factor:=1.0'])
    recorder = start(recorder_command(tmp_path, '-p', 'topics:=[joint_states]'))
    processes.extend([sim, recorder])
    probe = Probe(ros_context, {'/umlm/joint_states': JointState})
    try:
        probe.spin_until(lambda: (tmp_path / 'bag' / 'bag.mcap').exists(), processes,
                         START_TIMEOUT_S, 'the bag')
        # Counted, not timed: below real time (a CI run published 816 in 5 s) the count
        # asked for below takes longer. The probe hears fewer than were published, if any.
        heard = len(probe.stamps.get('/umlm/joint_states', []))
        probe.spin_until(lambda: len(probe.stamps['/umlm/joint_states']) > heard + 3000,
                         processes, 60.0, '3 s of joint states at 1 kHz')
        code, stderr = stop(recorder)
    finally:
        probe.close()
        stop(sim)
    assert code == 0, stderr
    stamps, _ = read_bag(tmp_path / 'bag')
    assert list(stamps) == ['/umlm/joint_states']
    assert len(stamps['/umlm/joint_states']) > 2500
    assert_every_period(stamps['/umlm/joint_states'], 10**6, 'joint_states at 1 kHz')


def test_a_killed_recording_keeps_its_complete_chunks_and_is_recovered(ros_context, tmp_path,
                                                                       processes):
    chunk_size = 65536
    sim = start(PYTHON + ['umlm_ros.nodes.hardware_sim', '--ros-args', '-p',
                          'real_time_factor:=1.0'])
    recorder = start(recorder_command(tmp_path, '-p', f'chunk_size:={chunk_size}'))
    processes.extend([sim, recorder])
    probe = Probe(ros_context, {'/umlm/joint_states': JointState})
    mcap = tmp_path / 'bag' / 'bag.mcap'
    try:
        probe.spin_until(lambda: mcap.exists() and mcap.stat().st_size > 10 * chunk_size,
                         processes, START_TIMEOUT_S, 'ten chunks')
        recorder.kill()
        recorder.communicate(timeout=EXIT_TIMEOUT_S)
        killed_at = probe.stamps['/umlm/joint_states'][-1]
        probe.spin_for(0.2)
    finally:
        probe.close()
        stop(sim)
    assert not (tmp_path / 'bag' / 'metadata.yaml').exists()
    scan = scan_mcap(mcap)
    assert not scan.complete
    stamps = {}
    for channel_id, _, data in scan.messages:
        channel = scan.channels[channel_id]
        msg = STORE.deserialize_cdr(data, channel.msgtype)
        stamps.setdefault(channel.topic, []).append(stamp_ns(channel, msg))
    # The simulator's topics, and /diagnostics (hardware_sim's and the recorder's own health).
    assert sorted(stamps) == sorted(SIM_TOPICS + ['/diagnostics'])
    for topic in SIM_TOPICS:
        assert_every_period(stamps[topic], 10**7, topic)
    # What the kill lost: at most the chunk in memory, seconds at these rates.
    rate = mcap.stat().st_size / ((stamps['/clock'][-1] - stamps['/clock'][0]) / 1e9)
    lost_s = (killed_at - stamps['/umlm/joint_states'][-1]) / 1e9
    assert 0.0 <= lost_s <= chunk_size / rate + 0.5, (lost_s, rate)
    counts = recover_bag(tmp_path / 'bag', tmp_path / 'recovered')
    recovered, _ = read_bag(tmp_path / 'recovered')
    assert counts == {topic: len(values) for topic, values in recovered.items()}
    assert recovered == stamps


def test_an_existing_bag_is_refused_with_exit_code_2(tmp_path):
    (tmp_path / 'bag').mkdir()
    result = subprocess.run(recorder_command(tmp_path), capture_output=True, text=True,
                            timeout=START_TIMEOUT_S)
    assert result.returncode == 2, result.stderr
    assert 'exists already; not overwriting' in result.stderr
    assert 'Traceback' not in result.stderr
