"""A recorded loading cycle reads back alike with rosbags' AnyReader and with mcap +
mcap-ros2-support: the suite's types per topic, every message, log times monotonic per topic,
the simulator's stamps non-decreasing, and the counts of metadata.yaml."""

import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from umlm_ros.nodes.bag_storage import jazzy_typestore

pytestmark = pytest.mark.slow

PHALANGES = [f'{side}_{index}' for side in ('left', 'right') for index in (1, 2, 3)]
CONTRACT = {
    '/clock': 'rosgraph_msgs/msg/Clock',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
    '/umlm/cmd_vel': 'geometry_msgs/msg/Twist',
    '/umlm/grasp_uniformity': 'std_msgs/msg/Float64',
    '/umlm/joint_states': 'sensor_msgs/msg/JointState',
    '/umlm/motor_command': 'sensor_msgs/msg/JointState',
    '/umlm/odom': 'nav_msgs/msg/Odometry',
    '/umlm/phase': 'std_msgs/msg/String',
    '/umlm/plan': 'sensor_msgs/msg/JointState',
    '/umlm/markers': 'visualization_msgs/msg/MarkerArray',
    '/umlm/planner/status': 'std_msgs/msg/String',
    '/umlm/sim/object_pose': 'geometry_msgs/msg/PoseStamped',
    '/umlm/target_pose': 'geometry_msgs/msg/PoseStamped',
    '/umlm/topology': 'std_msgs/msg/UInt8',
    **{f'/umlm/estimated_wrench/{name}': 'geometry_msgs/msg/WrenchStamped'
       for name in PHALANGES},
    **{f'/umlm/sim/contact_wrench/{name}': 'geometry_msgs/msg/WrenchStamped'
       for name in PHALANGES},
}
"""The suite's topics in a loading_cycle bag with their types (docs/interfaces.md)."""
SIM_STAMPED = ['/clock', '/umlm/joint_states', '/umlm/odom', '/umlm/sim/object_pose'] + [
    f'/umlm/{kind}/{name}' for kind in ('sim/contact_wrench', 'estimated_wrench')
    for name in PHALANGES]
"""Topics stamped with the simulation time of one step each (the estimates with their joint
state's), in the order the simulator steps."""


def stamp_ns(msg):
    """The simulation stamp of a message of either reader (``clock`` or ``header.stamp``)."""
    stamp = msg.clock if hasattr(msg, 'clock') else msg.header.stamp
    return stamp.sec * 10**9 + stamp.nanosec


def read_rosbags(bag):
    """{topic: type}, {topic: [(log time, stamp or None)]}, connection counts."""
    types, messages = {}, {}
    with AnyReader([bag], default_typestore=jazzy_typestore()) as reader:
        for connection in reader.connections:
            types[connection.topic] = connection.msgtype
            messages.setdefault(connection.topic, [])
        counts = {c.topic: c.msgcount for c in reader.connections}
        for connection, log_time, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            stamp = stamp_ns(msg) if connection.topic in SIM_STAMPED else None
            messages[connection.topic].append((log_time, stamp))
    return types, messages, counts


def read_mcap(bag):
    """As :func:`read_rosbags`, with mcap's reader and mcap_ros2's decoder."""
    path, = bag.glob('*.mcap')
    types, messages = {}, {}
    with path.open('rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        for channel in summary.channels.values():
            types[channel.topic] = summary.schemas[channel.schema_id].name
            messages.setdefault(channel.topic, [])
        counts = {summary.channels[channel_id].topic: count for channel_id, count
                  in summary.statistics.channel_message_counts.items()}
        for _, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
            stamp = stamp_ns(decoded) if channel.topic in SIM_STAMPED else None
            messages[channel.topic].append((message.log_time, stamp))
    return types, messages, counts


@pytest.fixture(scope='module')
def readers(cycle_bag):
    return {'rosbags': read_rosbags(cycle_bag), 'mcap': read_mcap(cycle_bag)}


@pytest.mark.parametrize('reader', ['rosbags', 'mcap'])
def test_each_reader_finds_the_suites_topics_with_their_types(readers, reader):
    types, messages, _ = readers[reader]
    assert types == CONTRACT
    for topic in CONTRACT:
        assert messages[topic], topic  # every topic has messages (target_pose: the one)
    assert len(messages['/umlm/target_pose']) == 1


@pytest.mark.parametrize('reader', ['rosbags', 'mcap'])
def test_log_times_are_monotonic_and_the_simulators_stamps_never_go_back(readers, reader):
    _, messages, _ = readers[reader]
    for topic, items in messages.items():
        times = [log_time for log_time, _ in items]
        assert times == sorted(times), topic
    for topic in SIM_STAMPED:
        stamps = [stamp for _, stamp in messages[topic]]
        assert all(b >= a for a, b in zip(stamps, stamps[1:], strict=False)), topic
        assert stamps[-1] - stamps[0] > 10 * 10**9, topic  # the whole cycle, > 10 s simulated


def test_both_readers_read_every_message_and_the_counts_of_metadata_yaml(readers, cycle_bag):
    (_, ours, our_counts), (_, theirs, their_counts) = readers['rosbags'], readers['mcap']
    info = yaml.safe_load((cycle_bag / 'metadata.yaml').read_text())[
        'rosbag2_bagfile_information']
    metadata = {item['topic_metadata']['name']: item['message_count']
                for item in info['topics_with_message_count']}
    read = {topic: len(items) for topic, items in ours.items()}
    assert read == {topic: len(items) for topic, items in theirs.items()}
    assert read == metadata == our_counts == their_counts
    assert sum(read.values()) == info['message_count']
    # The same messages (log time, stamp) topic by topic; equal log times in either order.
    for topic in ours:
        assert sorted(ours[topic], key=str) == sorted(theirs[topic], key=str), topic
