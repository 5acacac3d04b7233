"""bag_recorder in-process: what it records, QoS matching, late topics, its bag read back."""

import datetime
import re
import time

import pytest
import rclpy
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosDurability, QosReliability
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from umlm_ros.nodes.bag_recorder import BagRecorder, default_bag_name
from umlm_ros.nodes.bag_storage import jazzy_typestore
from umlm_ros.nodes.errors import ConfigurationError

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
BEST_EFFORT = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
STORE = jazzy_typestore()


class Recording:
    """A recorder and a probe that publishes, on one executor of a fresh context."""

    def __init__(self, harness_type, context, recorder, probe):
        self.recorder = recorder
        self.probe = probe
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(recorder)
        executor.add_node(probe)
        self.harness = harness_type(context, recorder, probe, executor)

    def publish(self, msg_type, topic, messages, qos=10, matched=True):
        """Publish ``messages`` once the recorder's subscription matches (or at once if not
        ``matched``: a topic not to be recorded); return the publisher."""
        publisher = self.probe.create_publisher(msg_type, topic, qos)
        if matched:
            assert self.harness.spin_until(lambda: publisher.get_subscription_count() >= 1), \
                topic
        for msg in messages:
            publisher.publish(msg)
        return publisher

    def wait_for_counts(self, expected):
        assert self.harness.spin_until(
            lambda: all(self.recorder.counts().get(t, 0) >= n for t, n in expected.items())), \
            self.recorder.counts()

    def read(self):
        """Close the bag and return {topic: [(bag time, message)]} and the connections."""
        self.recorder.close()
        out = {}
        with AnyReader([self.recorder.bag_path], default_typestore=STORE) as reader:
            last = 0
            for connection, stamp, raw in reader.messages():
                assert stamp >= last  # monotonic bag time
                last = stamp
                out.setdefault(connection.topic, []).append(
                    (stamp, reader.deserialize(raw, connection.msgtype)))
            return out, {c.topic: c for c in reader.connections}


@pytest.fixture
def recording(harness_type, tmp_path):
    made = []

    def make(before=None, **values):
        """Start a recorder (after ``before(probe)`` ran) with the given parameters."""
        context = rclpy.Context()
        rclpy.init(context=context)
        probe = rclpy.create_node('probe', context=context)
        if before is not None:
            before(probe)
        values.setdefault('output_dir', str(tmp_path))
        values.setdefault('bag_name', 'bag')
        values.setdefault('discovery_period', 0.05)
        try:
            recorder = BagRecorder(context=context, parameter_overrides=[
                Parameter(name, value=value) for name, value in values.items()])
        except BaseException:
            probe.destroy_node()
            rclpy.try_shutdown(context=context)
            raise
        made.append((context, Recording(harness_type, context, recorder, probe)))
        return made[-1][1]

    yield make
    for context, item in made:
        item.harness.executor.shutdown()
        item.probe.destroy_node()
        item.recorder.destroy_node()
        rclpy.try_shutdown(context=context)


def strings(*texts):
    return [String(data=text) for text in texts]


def test_by_default_the_namespace_clock_and_diagnostics_are_recorded(recording):
    rec = recording()
    rec.publish(String, '/umlm/a', strings('a0', 'a1', 'a2'))
    rec.publish(String, '/umlm/deep/b', strings('b0'))
    clock = [Clock() for _ in range(4)]
    for index, msg in enumerate(clock):
        msg.clock.sec = index
    rec.publish(Clock, '/clock', clock)
    rec.publish(DiagnosticArray, '/diagnostics',
                [DiagnosticArray(status=[DiagnosticStatus(name='x', message='ok')])])
    others = [rec.publish(String, topic, strings('never'), matched=False)
              for topic in ('/other/c', '/umlmx')]
    rec.wait_for_counts({'/umlm/a': 3, '/umlm/deep/b': 1, '/clock': 4, '/diagnostics': 1})
    rec.harness.spin_for(0.3)  # six discovery polls
    assert [publisher.get_subscription_count() for publisher in others] == [0, 0]
    messages, connections = rec.read()
    assert set(messages) == {'/umlm/a', '/umlm/deep/b', '/clock', '/diagnostics'}
    assert [m.data for _, m in messages['/umlm/a']] == ['a0', 'a1', 'a2']
    assert [m.clock.sec for _, m in messages['/clock']] == [0, 1, 2, 3]
    # The probe's, beside the recorder's own (every second).
    ours = [m for _, m in messages['/diagnostics'] if m.status[0].name == 'x']
    assert [m.status[0].message for m in ours] == ['ok']
    assert connections['/clock'].msgtype == 'rosgraph_msgs/msg/Clock'
    assert connections['/diagnostics'].msgtype == 'diagnostic_msgs/msg/DiagnosticArray'
    assert rec.recorder.counts() == {t: len(m) for t, m in messages.items()}


def test_a_latched_topic_is_recorded_with_its_offered_qos_and_type_hash(recording):
    latched = []

    def publish_first(probe):
        latched.append(probe.create_publisher(String, '/umlm/phase', LATCHED))
        latched[0].publish(String(data='IDLE'))  # before the recorder exists

    rec = recording(before=publish_first)
    rec.publish(String, '/umlm/fast', strings('f0', 'f1'), qos=BEST_EFFORT)
    rec.wait_for_counts({'/umlm/phase': 1, '/umlm/fast': 2})
    entry = rec.recorder.recorded['/umlm/phase']
    assert entry.qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert entry.qos.reliability == ReliabilityPolicy.RELIABLE
    fast = rec.recorder.recorded['/umlm/fast']
    assert fast.qos.reliability == ReliabilityPolicy.BEST_EFFORT
    assert fast.qos.durability == DurabilityPolicy.VOLATILE
    endpoint_hash = rec.probe.get_publishers_info_by_topic('/umlm/phase')[0].topic_type_hash
    messages, connections = rec.read()
    assert [m.data for _, m in messages['/umlm/phase']] == ['IDLE']
    offered = connections['/umlm/phase'].ext.offered_qos_profiles
    assert [(q.reliability, q.durability) for q in offered] == [
        (QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL)]
    assert connections['/umlm/fast'].ext.offered_qos_profiles[0].reliability == \
        QosReliability.BEST_EFFORT
    assert connections['/umlm/phase'].digest == str(endpoint_hash)
    info = yaml.safe_load((rec.recorder.bag_path / 'metadata.yaml').read_text())
    topics = {t['topic_metadata']['name']: t for t in
              info['rosbag2_bagfile_information']['topics_with_message_count']}
    assert 'durability: 1' in topics['/umlm/phase']['topic_metadata']['offered_qos_profiles']
    assert topics['/umlm/phase']['message_count'] == 1


def test_a_topic_that_appears_later_is_picked_up(recording):
    rec = recording()
    rec.harness.spin_for(0.5)
    assert set(rec.recorder.recorded) <= {'/diagnostics'}  # its own, every second
    rec.publish(String, '/umlm/late', strings('l0', 'l1'))
    rec.wait_for_counts({'/umlm/late': 2})
    messages, _ = rec.read()
    assert [m.data for _, m in messages['/umlm/late']] == ['l0', 'l1']


def test_the_topics_parameter_records_exactly_those(recording):
    rec = recording(topics=['a', '/other/c'])
    assert rec.recorder.config.topics == ('/umlm/a', '/other/c')
    rec.publish(String, '/umlm/a', strings('a0'))
    rec.publish(String, '/other/c', strings('c0'))
    other = rec.publish(String, '/umlm/b', strings('never'), matched=False)
    rec.wait_for_counts({'/umlm/a': 1, '/other/c': 1})
    rec.harness.spin_for(0.3)
    assert other.get_subscription_count() == 0
    messages, _ = rec.read()
    assert set(messages) == {'/umlm/a', '/other/c'}


def test_an_existing_bag_directory_is_refused(recording, tmp_path):
    (tmp_path / 'taken').mkdir()
    with pytest.raises(ConfigurationError, match='taken exists already; not overwriting'):
        recording(bag_name='taken')


@pytest.mark.parametrize(('name', 'value', 'match'), [
    ('bag_name', 'a/b', "bag_name = 'a/b' is refused: allowed a directory name, without /"),
    ('bag_name', '..', "bag_name = '..' is refused"),
    ('output_dir', '', "output_dir = '' is refused: allowed a path, not empty"),
    ('topics', [''], r"topics = \[''\] is refused: allowed one or more topic names"),
])
def test_a_refused_parameter_is_named(recording, name, value, match):
    with pytest.raises(ConfigurationError, match=match):
        recording(**{name: value})


def test_the_default_bag_name_is_the_start_time(recording, tmp_path):
    assert default_bag_name(datetime.datetime(2026, 1, 2, 3, 4, 5)) == '2026-01-02_03-04-05'
    before = default_bag_name()
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        recorder = BagRecorder(context=context, parameter_overrides=[
            Parameter('output_dir', value=str(tmp_path / 'bags'))])
        try:
            name = recorder.bag_path.name
            assert re.fullmatch(r'\d{4}-\d\d-\d\d_\d\d-\d\d-\d\d', name)
            assert before <= name <= default_bag_name()
            assert recorder.bag_path.parent == (tmp_path / 'bags').resolve()
        finally:
            recorder.destroy_node()
        assert (tmp_path / 'bags' / name / 'metadata.yaml').exists()
    finally:
        rclpy.try_shutdown(context=context)


def test_docs_list_every_parameter_with_its_default_and_range():
    from pathlib import Path

    from umlm_ros.nodes.bag_recorder import PARAMETERS

    docs = (Path(__file__).resolve().parents[2] / 'docs' / 'interfaces.md').read_text()
    section = docs.split('### `bag_recorder`', 1)[1].split('\n### ', 1)[0]
    rows = {line.split(' | ')[0][3:-1]: line.split(' | ') for line in section.splitlines()
            if line.startswith('| `')}
    assert set(rows) == set(PARAMETERS)
    for name, spec in PARAMETERS.items():
        default, allowed = rows[name][2].strip('`'), rows[name][3]
        if isinstance(spec.default, float):
            assert default == f'{spec.default:g}', name
        elif isinstance(spec.default, int | str):
            assert default == str(spec.default), name
        if spec.low is not None:
            assert allowed.startswith(spec.range_text()), name


def test_max_chunk_age_writes_the_chunk_while_recording(recording):
    rec = recording(max_chunk_age=0.1)
    rec.publish(String, '/umlm/a', strings('a0', 'a1'))
    rec.wait_for_counts({'/umlm/a': 2})
    assert rec.harness.spin_until(lambda: rec.recorder.writer.chunks_written >= 1)
    assert rec.recorder.writer.pending_bytes() == 0
    from umlm_ros.nodes.bag_storage import scan_mcap

    on_disk = scan_mcap(rec.recorder.writer.mcap_path).counts()
    on_disk.pop('/diagnostics', None)  # the recorder's own, every second
    assert on_disk == {'/umlm/a': 2}


def test_a_write_error_is_the_node_failure_and_shuts_the_context_down(recording):
    rec = recording()

    def refuse(*_):
        raise OSError(28, 'No space left on device')

    rec.recorder.writer.write = refuse
    rec.publish(String, '/umlm/a', strings('a0'))
    assert rec.harness.spin_until(lambda: rec.recorder.failure is not None)
    assert isinstance(rec.recorder.failure, OSError)
    assert not rec.recorder.context.ok()


def test_a_later_publisher_the_subscription_cannot_match_gets_a_warning(recording):
    rec = recording()
    rec.publish(String, '/umlm/a', strings('a0'))
    rec.wait_for_counts({'/umlm/a': 1})
    warnings = []
    rec.recorder.get_logger().warning = warnings.append
    rec.probe.create_publisher(String, '/umlm/a', BEST_EFFORT)
    assert rec.harness.spin_until(lambda: warnings), 'no warning'
    assert warnings[0].startswith('/umlm/a: the publisher /probe offers best_effort, volatile')
    assert 'misses its messages' in warnings[0]


def test_diagnostics_give_the_counts_the_rate_and_what_is_not_recorded(recording):
    import time

    from std_msgs.msg import Float64

    other = rclpy.Context()  # Fast DDS refuses a second type for a topic in one participant
    rclpy.init(context=other)
    stranger = rclpy.create_node('stranger', context=other)

    def two_types_first(probe):
        # /umlm/b with two types before the recorder looks: not recorded, one warning, WARN.
        probe.create_publisher(String, '/umlm/b', 10)
        stranger.create_publisher(Float64, '/umlm/b', 10)
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline and len(
                dict(probe.get_topic_names_and_types()).get('/umlm/b', [])) < 2:
            time.sleep(0.01)

    try:
        rec = recording(before=two_types_first, topics=['a', 'b'])
        statuses = []
        rec.probe.create_subscription(
            DiagnosticArray, '/diagnostics', lambda array: statuses.extend(
                s for s in array.status if s.name == 'bag_recorder: recording'), 10)
        rec.publish(String, '/umlm/a', strings('a0', 'a1'))

        def values(status):
            return {item.key: item.value for item in status.values}

        assert rec.harness.spin_until(lambda: statuses and values(statuses[-1])[
            'not_recorded'] == '/umlm/b' and values(statuses[-1]).get('recorded_/umlm/a') == '2',
            timeout=5.0), [values(s) for s in statuses]
    finally:
        stranger.destroy_node()
        rclpy.try_shutdown(context=other)
    last = statuses[-1]
    assert last.level == DiagnosticStatus.WARN and last.hardware_id == 'umlm'
    assert values(last)['messages'] == '2' and values(last)['topics'] == '1'
    assert values(last)['last_error'].startswith('not recording /umlm/b: it has several types')
    assert values(last)['bag'] == str(rec.recorder.bag_path)
    assert float(values(last)['rate_messages_Hz']) >= 0.0


@pytest.mark.parametrize('take_period', [0.05, 0.0])
def test_one_take_writes_every_message_waiting_on_every_topic(recording, take_period):
    """Every take_period (or, with 0, at the first arrival) the recorder takes every message
    waiting on every topic in one go, each topic in order (issue 10: composed with the
    simulator, one message per wake-up lost the end of the cycle)."""
    rec = recording(topics=['/umlm/a', '/umlm/b'], take_period=take_period)
    first = rec.publish(String, '/umlm/a', strings('a0'))
    rec.wait_for_counts({'/umlm/a': 1})
    second = rec.publish(String, '/umlm/b', strings('b0'))
    rec.wait_for_counts({'/umlm/b': 1})
    for index in range(1, 51):
        first.publish(String(data=f'a{index}'))
        if index <= 30:
            second.publish(String(data=f'b{index}'))
    time.sleep(0.5)  # delivered into the subscriptions' queues (depth 1000)
    while sum(rec.recorder.counts().values()) == 2:
        rec.harness.executor.spin_once(timeout_sec=0.1)
    assert rec.recorder.counts() == {'/umlm/a': 51, '/umlm/b': 31}
    assert rec.recorder._inputs.takes <= 4  # the two first messages, then one take (or two)
    assert (rec.recorder._inputs.period is None) == (take_period == 0.0)
    messages, _ = rec.read()
    assert [m.data for _, m in messages['/umlm/a']] == [f'a{i}' for i in range(51)]
    assert [m.data for _, m in messages['/umlm/b']] == [f'b{i}' for i in range(31)]


@pytest.mark.parametrize('take_period', [0.05, 1.0])
def test_drain_writes_what_is_still_queued_before_the_bag_closes(recording, take_period):
    """On the way out (run_nodes calls it before destroy_node) the recorder spins alone and
    writes its queues until they stay empty, whatever its take_period; a closed recorder
    drains nothing."""
    rec = recording(topics=['/umlm/a'], take_period=take_period)
    publisher = rec.publish(String, '/umlm/a', strings('a0'))
    rec.wait_for_counts({'/umlm/a': 1})
    for index in range(1, 41):
        publisher.publish(String(data=f'a{index}'))
    time.sleep(0.5)
    assert rec.recorder.counts() == {'/umlm/a': 1}
    assert rec.recorder.drain() == 40
    messages, _ = rec.read()
    assert [m.data for _, m in messages['/umlm/a']] == [f'a{i}' for i in range(41)]
    assert rec.recorder.drain() == 0


def test_with_sim_time_each_arrival_is_taken(recording):
    """A message's bag time is /clock when the recorder takes it under use_sim_time, so it does
    not wait for a take_period then."""
    assert recording(topics=['/umlm/a'], use_sim_time=True).recorder._inputs.period is None
