"""replay_estimator on a recorded cycle: every recorded estimate reproduced bit for bit, the
error table; a bag with one estimate changed by one ulp, or other settings, is caught."""

import math
import re
import struct

import pytest
import yaml

from umlm_ros.nodes.bag_storage import ChunkedBagWriter, jazzy_typestore, scan_mcap
from umlm_ros.nodes.errors import ConfigurationError
from umlm_ros.tools import replay_estimator
from umlm_ros.tools.replay_estimator import estimator_values

NODE = '/umlm/force_estimator'


def run(capsys, *args):
    code = replay_estimator.main([str(arg) for arg in args])
    return code, capsys.readouterr().out


def counts(out):
    """The reproduction line's numbers: reproduced, differing, without joint state, outside."""
    found = re.search(r'(\d+) reproduced exactly, (\d+) differ .*?, (\d+) without their joint '
                      r'state, (\d+) outside', out)
    return tuple(int(value) for value in found.groups())


@pytest.mark.slow
def test_every_recorded_estimate_is_reproduced_and_the_error_table_printed(cycle_bag, capsys):
    code, out = run(capsys, cycle_bag)
    assert code == 0, out
    reproduced, differing, unmatched, _ = counts(out)
    assert (differing, unmatched) == (0, 0)
    assert reproduced > 1000  # the whole cycle: about 15 s at 100 Hz
    assert 'every recorded estimate reproduced exactly' in out
    assert re.search(r"the node's last diagnostics: \d+ target", out)
    rows = re.findall(r'^  (GRASP|LOCKED|LIFT|HOLD)\s+(\w+)\s+(\d+)\s+([\d.]+)\s+([\d.]+)\s+'
                      r'([\d.]+)\s+([\d.]+)', out, re.M)
    assert len(rows) == 24  # 4 phases x 6 phalanges
    hold = {name: (float(median), float(relative))
            for phase, name, samples, median, _, relative, _ in rows
            if phase == 'HOLD' and int(samples) > 50}
    assert set(hold) == {f'{side}_{i}' for side in ('left', 'right') for i in (1, 2, 3)}
    # The estimator's error in HOLD as docs/interfaces.md quotes it: within 25 % of the force.
    assert all(rel < 25.0 for _, rel in hold.values()), hold


def tampered_copy(bag, output):
    """Copy ``bag`` with one estimate changed by one ulp: the x force of the left proximal
    phalanx's estimate in the middle of the recording's estimates with contact."""
    path, = bag.glob('*.mcap')
    scan = scan_mcap(path)
    topic = '/umlm/estimated_wrench/left_1'
    ids = [cid for cid, channel in scan.channels.items() if channel.topic == topic]
    pressing = [index for index, (cid, _, data) in enumerate(scan.messages)
                if cid in ids and struct.unpack('<d', data[-48:-40])[0] != 0.0]
    chosen = pressing[len(pressing) // 2]
    store = jazzy_typestore()
    writer = ChunkedBagWriter(output)
    writer.open()
    try:
        connections = {cid: writer.add_connection(
            channel.topic, channel.msgtype, msgdef=channel.msgdef,
            rihs01=store.hash_rihs01(channel.msgtype),
            offered_qos_profiles=list(channel.offered_qos_profiles))
            for cid, channel in scan.channels.items()}
        for index, (cid, timestamp, data) in enumerate(scan.messages):
            if index == chosen:
                value = struct.unpack('<d', data[-48:-40])[0]
                data = data[:-48] + struct.pack('<d', math.nextafter(value, math.inf)) \
                    + data[-40:]
            writer.write(connections[cid], timestamp, data)
    finally:
        writer.close()
    return output


@pytest.mark.slow
def test_one_estimate_changed_by_one_ulp_is_caught(cycle_bag, tmp_path, capsys):
    code, out = run(capsys, tampered_copy(cycle_bag, tmp_path / 'tampered'))
    assert code == 1, out
    _, differing, unmatched, _ = counts(out)
    assert (differing, unmatched) == (1, 0)
    largest = float(re.search(r'largest difference ([\d.e+-]+) N', out).group(1))
    assert 0.0 < largest < 1e-12
    assert 'not every recorded estimate was reproduced' in out


@pytest.mark.slow
def test_other_estimator_settings_do_not_reproduce_the_recording(cycle_bag, tmp_path, capsys):
    params = tmp_path / 'estimator.yaml'
    params.write_text(yaml.safe_dump(
        {NODE: {'ros__parameters': {'free_closing_torque': -0.25}}}))
    code, out = run(capsys, cycle_bag, '--params-file', params)
    assert code == 1
    assert counts(out)[1] > 0


def test_the_estimators_parameters_come_from_the_params_files_as_ros_applies_them(tmp_path):
    first = tmp_path / 'first.yaml'
    first.write_text(yaml.safe_dump({
        NODE: {'ros__parameters': {'contact_tolerance': 0.0003}},
        '/**': {'ros__parameters': {'contact_tolerance': 0.0002, 'free_closing_torque': -1,
                                    'arm': {'l7': 0.5}}},
        '/other/force_estimator': {'ros__parameters': {'object': 'prism'}},
    }))
    second = tmp_path / 'second.yaml'
    second.write_text(yaml.safe_dump({'/**/force_estimator': {'ros__parameters': {
        'slider_stop_margin': 0.001}}}))
    values = estimator_values([first, second], NODE)
    assert values['contact_tolerance'] == 0.0003  # the node's own entry over /**
    assert values['free_closing_torque'] == -1.0 and isinstance(
        values['free_closing_torque'], float)
    assert values['slider_stop_margin'] == 0.001
    assert values['object'] == 'sphere'  # another node's entry is not read
    assert estimator_values([first], NODE, 'cylinder')['object'] == 'cylinder'
    bad = tmp_path / 'bad.yaml'
    bad.write_text(yaml.safe_dump({'/**': {'ros__parameters': {'contact_tolerance': 0.5}}}))
    with pytest.raises(ConfigurationError, match='contact_tolerance'):
        estimator_values([bad], NODE)


def test_refused_input_exits_with_2(tmp_path, capsys):
    assert run(capsys, tmp_path / 'missing')[0] == 2
    assert run(capsys, tmp_path, '--object', 'teapot')[0] == 2
    assert run(capsys, tmp_path, '--gripper-group', 'Z')[0] == 2
    assert run(capsys, tmp_path)[0] == 2  # a directory that is no bag
