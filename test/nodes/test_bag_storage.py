"""The rosbags side of the recorder: chunk size, a killed file read back, recovery (no ROS)."""

import shutil

import numpy as np
import pytest
import yaml
from rosbags.highlevel import AnyReader
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)

from umlm_ros.nodes.bag_storage import (
    BAG_VERSION,
    MIN_CHUNK_SIZE,
    ROSBAGS_CHUNK_SIZE,
    ChunkedBagWriter,
    jazzy_typestore,
    recover_bag,
    scan_mcap,
)

STORE = jazzy_typestore()
JOINTS = 'sensor_msgs/msg/JointState'
STRING = 'std_msgs/msg/String'
INFINITE = QosTime(9223372036, 854775807)
LATCHED = Qos(QosHistory.UNKNOWN, 0, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL,
              INFINITE, INFINITE, QosLiveliness.AUTOMATIC, INFINITE, False)


def joint_state_cdr(index):
    """The CDR bytes of a 12-joint JointState stamped ``index`` ms."""
    header, time, joint_state = (STORE.types[name] for name in (
        'std_msgs/msg/Header', 'builtin_interfaces/msg/Time', JOINTS))
    msg = joint_state(
        header=header(stamp=time(sec=index // 1000, nanosec=(index % 1000) * 10**6),
                      frame_id=''),
        name=[f'joint_{k}' for k in range(12)],
        position=np.full(12, 0.001 * index), velocity=np.zeros(12), effort=np.zeros(12))
    return bytes(STORE.serialize_cdr(msg, JOINTS))


def write_bag(path, count, chunk_size, *, close=True):
    writer = ChunkedBagWriter(path, chunk_size=chunk_size)
    writer.open()
    joints = writer.add_connection('/umlm/joint_states', JOINTS, typestore=STORE)
    phase = writer.add_connection('/umlm/phase', STRING, typestore=STORE,
                                  offered_qos_profiles=[LATCHED])
    writer.write(phase, 1, bytes(STORE.serialize_cdr(STORE.types[STRING](data='IDLE'), STRING)))
    for index in range(count):
        writer.write(joints, 10 + index, joint_state_cdr(index))
    if close:
        writer.close()
    return writer


def test_chunk_size_is_refused_outside_its_range(tmp_path):
    with pytest.raises(ValueError, match='chunk_size = 100 is outside'):
        ChunkedBagWriter(tmp_path / 'a', chunk_size=100)
    with pytest.raises(ValueError, match=str(ROSBAGS_CHUNK_SIZE)):
        ChunkedBagWriter(tmp_path / 'b', chunk_size=ROSBAGS_CHUNK_SIZE + 1)


def test_a_closed_bag_reads_back_with_its_types_counts_and_qos(tmp_path):
    write_bag(tmp_path / 'bag', 500, 16384)
    with AnyReader([tmp_path / 'bag'], default_typestore=STORE) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert counts == {'/umlm/joint_states': 500, '/umlm/phase': 1}
        phase = next(c for c in reader.connections if c.topic == '/umlm/phase')
        assert phase.ext.offered_qos_profiles == [LATCHED]
        stamps = [t for c, t, _ in reader.messages() if c.topic == '/umlm/joint_states']
        assert stamps == list(range(10, 510))
        last = list(reader.messages())[-1]
        assert reader.deserialize(last[2], JOINTS).position[0] == pytest.approx(0.499)
    info = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())
    info = info['rosbag2_bagfile_information']
    assert info['version'] == BAG_VERSION and info['storage_identifier'] == 'mcap'
    hashes = {t['topic_metadata']['type']: t['topic_metadata']['type_description_hash']
              for t in info['topics_with_message_count']}
    assert hashes == {JOINTS: STORE.hash_rihs01(JOINTS), STRING: STORE.hash_rihs01(STRING)}


def test_chunks_of_the_given_size_are_on_disk_while_the_bag_is_open(tmp_path):
    size = len(joint_state_cdr(0)) + 31  # a message record in a chunk
    writer = write_bag(tmp_path / 'bag', 1000, 16384, close=False)
    per_chunk = 16384 // size + 1
    assert writer.chunks_written == 1000 // per_chunk  # the first chunk also has the schemas
    assert 0 < writer.pending_bytes() <= 16384
    scan = scan_mcap(writer.mcap_path)  # what a kill now would leave
    assert not scan.complete and scan.error
    recorded = scan.counts()['/umlm/joint_states']
    assert recorded == 1000 - (writer.pending_bytes() // size)
    writer.close()
    assert scan_mcap(writer.mcap_path).complete


def test_a_chunk_older_than_max_age_is_written(tmp_path):
    writer = write_bag(tmp_path / 'bag', 10, ROSBAGS_CHUNK_SIZE, close=False)
    assert writer.chunks_written == 0
    assert not writer.close_chunk_if_older(3600.0)
    assert writer.close_chunk_if_older(0.0)
    assert writer.chunks_written == 1 and writer.pending_bytes() == 0
    assert not writer.close_chunk_if_older(0.0)  # nothing in memory
    assert scan_mcap(writer.mcap_path).counts() == {'/umlm/joint_states': 10, '/umlm/phase': 1}
    writer.close()


@pytest.mark.parametrize('fraction', [0.3, 0.61, 0.95])
def test_a_cut_file_keeps_its_complete_chunks_and_recovers(tmp_path, fraction):
    chunk_size = MIN_CHUNK_SIZE * 4
    write_bag(tmp_path / 'bag', 2000, chunk_size)
    mcap = tmp_path / 'bag' / 'bag.mcap'
    whole = scan_mcap(mcap)
    assert whole.complete and len(whole.messages) == 2001
    killed = tmp_path / 'killed'
    killed.mkdir()
    data = mcap.read_bytes()
    # Cut inside the data section (the summary is the last 3 %): the summary, the footer and
    # the tail of the data are gone, as after a kill.
    end = int(fraction * len(data))
    (killed / 'killed.mcap').write_bytes(data[:end])
    scan = scan_mcap(killed / 'killed.mcap')
    assert not scan.complete
    kept = len(scan.messages)
    size = len(joint_state_cdr(0)) + 31 + 16  # a message record and its index entry on disk
    assert end - 2 * chunk_size <= kept * size <= end  # at most the cut chunk is lost
    assert scan.messages == whole.messages[:kept]  # a prefix, byte for byte
    counts = recover_bag(killed, tmp_path / 'recovered')
    assert sum(counts.values()) == kept
    with AnyReader([tmp_path / 'recovered'], default_typestore=STORE) as reader:
        assert sum(c.msgcount for c in reader.connections) == kept
        phase = next(c for c in reader.connections if c.topic == '/umlm/phase')
        assert phase.ext.offered_qos_profiles == [LATCHED]
        assert phase.digest == STORE.hash_rihs01(STRING)
        for connection, _, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)


def test_recover_refuses_a_directory_without_one_mcap_file(tmp_path):
    write_bag(tmp_path / 'bag', 3, MIN_CHUNK_SIZE)
    shutil.copy(tmp_path / 'bag' / 'bag.mcap', tmp_path / 'bag' / 'other.mcap')
    with pytest.raises(FileNotFoundError, match='2 .mcap files'):
        recover_bag(tmp_path / 'bag', tmp_path / 'out')


def test_bag_recover_writes_a_new_bag_and_refuses_an_existing_output(tmp_path, capsys):
    from umlm_ros.tools.bag_recover import main

    write_bag(tmp_path / 'bag', 300, MIN_CHUNK_SIZE)
    data = (tmp_path / 'bag' / 'bag.mcap').read_bytes()
    killed = tmp_path / 'killed'
    killed.mkdir()
    (killed / 'killed.mcap').write_bytes(data[:len(data) // 2])
    assert main([str(killed)]) == 0
    out = capsys.readouterr().out
    assert 'ends in an incomplete record' in out
    with AnyReader([tmp_path / 'killed_recovered'], default_typestore=STORE) as reader:
        recovered = sum(c.msgcount for c in reader.connections)
    assert 0 < recovered < 301 and f'{recovered} messages on 2 topics' in out
    assert main([str(killed)]) == 2
    assert 'exists already' in capsys.readouterr().err
    assert main([str(tmp_path / 'nothing')]) == 2
