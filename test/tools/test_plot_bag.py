"""plot_bag: the time series read from a recorded cycle, the figures, bad bags."""

import math

import matplotlib

matplotlib.use('Agg')

import matplotlib.image  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from umlm_ros.model import UMLMKinematics, load_parameters  # noqa: E402
from umlm_ros.model.estimator import (  # noqa: E402
    FORCE_EPSILON,
    GripperForceEstimator,
    grasp_uniformity,
)
from umlm_ros.model.phases import CYCLE  # noqa: E402
from umlm_ros.nodes.bag_storage import ChunkedBagWriter, jazzy_typestore  # noqa: E402
from umlm_ros.tools import plot_bag  # noqa: E402

RELEASED_CYCLE = ['IDLE', *[phase.value for phase in CYCLE], 'RELEASE', 'RETRACT', 'IDLE']
STROKE = UMLMKinematics(load_parameters()).arm.slider_stroke  # m, the same for A and B


@pytest.fixture(scope='module')
def series_b(cycle_bag):
    return plot_bag.read_bag(cycle_bag)


@pytest.fixture(scope='module')
def series_a(cycle_bag_group_a):
    return plot_bag.read_bag(cycle_bag_group_a)


def span(series, name):
    spans = [s for s in series.phases if s.phase == name]
    assert len(spans) == 1, series.phases
    return spans[0]


def value_at(series, time):
    return float(np.interp(time, series.time, series.values))


def test_phases_come_in_cycle_order_and_tile_the_recording(series_b):
    assert [s.phase for s in series_b.phases] == RELEASED_CYCLE
    starts = [s.start for s in series_b.phases]
    assert starts == sorted(starts)
    for before, after in zip(series_b.phases[:-1], series_b.phases[1:], strict=True):
        assert before.end == after.start
    # The last lasts to the end of the recording (its start may be after the last joint state
    # the recorder wrote: under load it closes with a backlog of them).
    last = series_b.phases[-1]
    assert last.end >= last.start and last.end >= series_b.joints['theta1'].time[-1]
    assert series_b.phase_at(span(series_b, 'HOLD').start + 0.01) == 'HOLD'


def test_phase_times_match_what_the_joints_did_then(series_b):
    """The phases' sim times (bag time through /clock) agree with the joint states' stamps."""
    slider, theta1 = series_b.joints['slider'], series_b.joints['theta1']
    grasp, locked = span(series_b, 'GRASP'), span(series_b, 'LOCKED')
    assert abs(value_at(slider, grasp.start)) < 1e-3  # still at the left stop
    assert value_at(slider, grasp.start + 0.3) > 1e-3  # and then travelling
    assert value_at(slider, locked.start) == pytest.approx(STROKE, abs=1e-3)  # at the right stop
    descend = span(series_b, 'DESCEND')
    assert value_at(theta1, descend.end) - value_at(theta1, descend.start) > math.radians(60)
    hold = span(series_b, 'HOLD')
    inside = (theta1.time > hold.start + 0.1) & (theta1.time < hold.end - 0.1)
    assert np.ptp(theta1.values[inside]) < math.radians(1.0)  # the motor holds still


@pytest.mark.parametrize('group', ['A', 'B'])
def test_hold_lasts_the_drivers_hold_time(group, series_a, series_b):
    """loading_cycle holds 2 simulated seconds, then asks for the release.

    The phases' bag times lag when the recorder falls behind on the 100 Hz topics; timed
    through /clock before the recorder wrote reception times, a HOLD of 0.9 s was read from a bag
    recorded under load; through the estimator's diagnostics, 1.3 s on a loaded CI machine.
    """
    hold = span({'A': series_a, 'B': series_b}[group], 'HOLD')
    assert 1.9 < hold.end - hold.start < 3.0, hold


def test_shaded_spans_are_the_phase_spans(series_b):
    figure, axis = plt.subplots()
    try:
        plot_bag._shade_phases(axis, series_b, label=True)
        extents = [(patch.get_x(), patch.get_x() + patch.get_width()) for patch in axis.patches]
        labels = [text.get_text() for text in axis.texts]
    finally:
        plt.close(figure)
    expected = [(s.start, s.end) for s in series_b.phases]
    assert np.allclose(extents, expected)
    assert labels == [s.phase.lower() for s in series_b.phases if s.end > s.start]


@pytest.mark.parametrize('group', ['A', 'B'])
def test_normals_read_from_the_bag_are_the_estimators(group, series_a, series_b):
    series = {'A': series_a, 'B': series_b}[group]
    normals = GripperForceEstimator(load_parameters(gripper_group=group)).normals
    for row, name in enumerate(plot_bag.PHALANX_NAMES):
        assert np.allclose(series.normals[name], normals[row], atol=1e-9), name


@pytest.mark.parametrize('group', ['A', 'B'])
def test_estimated_and_simulated_forces_are_both_there_in_hold(group, series_a, series_b):
    """How well they agree is the estimator's affair (test_force_estimator); not asserted here:
    under load one run estimated 4.6 N for B's proximal phalanges against 22.2 N simulated."""
    series = {'A': series_a, 'B': series_b}[group]
    hold = span(series, 'HOLD')
    for name in plot_bag.PHALANX_NAMES:
        estimated, simulated = series.estimated[name], series.simulated[name]
        for forces in (estimated, simulated):
            assert forces.values.size > 100 and np.all(np.isfinite(forces.values)), name
            assert np.all(np.diff(forces.time) > 0), name
        assert np.max(np.abs(estimated.values[estimated.time < span(series, 'GRASP').start])) \
            < 1e-9, name  # nothing touches before the grasp
        held = {}
        for label, forces in (('estimated', estimated), ('simulated', simulated)):
            inside = (forces.time > hold.start + 0.1) & (forces.time < hold.end - 0.1)
            held[label] = float(np.median(forces.values[inside]))
        assert held['simulated'] > 2.0 and held['estimated'] > 0.5, (name, held)  # touching


def test_plan_vehicle_and_uniformity_series(series_b):
    assert set(series_b.plan) >= {'vehicle_x', 'theta0'}
    descend = span(series_b, 'DESCEND')
    # The phase manager starts the descent once the vehicle is at the plan (its tolerance).
    assert value_at(series_b.vehicle_x, descend.start) == pytest.approx(
        series_b.plan['vehicle_x'], abs=0.01)
    assert value_at(series_b.joints['theta0'], span(series_b, 'GRASP').start) == \
        pytest.approx(series_b.plan['theta0'], abs=math.radians(1.0))
    hold = span(series_b, 'HOLD')
    for uniformity in (series_b.uniformity, series_b.simulated_uniformity):
        inside = (uniformity.time > hold.start + 0.1) & (uniformity.time < hold.end - 0.1)
        values = uniformity.values[inside]
        assert values.size > 50 and np.all(np.isfinite(values))  # six phalanges press
        assert np.all(values <= 1.0)  # 1 for equal forces; negative past a spread of the mean
    before = series_b.uniformity.values[series_b.uniformity.time < descend.start]
    assert before.size and np.all(np.isnan(before))  # nothing touches: undefined
    # Aligned with the estimate each message follows: its value is that estimate's uniformity.
    stamps, forces = plot_bag._common_forces(series_b.estimated)
    rows = forces[np.searchsorted(stamps, series_b.uniformity.time)]
    expected = np.array([grasp_uniformity(row[row > FORCE_EPSILON]) for row in rows])
    assert np.mean(np.isclose(expected, series_b.uniformity.values, rtol=1e-9, atol=1e-12)
                   | np.isnan(expected) & np.isnan(series_b.uniformity.values)) >= 0.99
    assert series_b.uniformity.values.size > 0.9 * series_b.estimated['left_1'].values.size


def _png(path):
    assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    image = matplotlib.image.imread(path)
    # Drawn: the shaded phases and the curves cover much of it (empty axes: about 2 %).
    assert np.mean(np.any(image[..., :3] < 0.95, axis=-1)) > 0.2
    return image


def test_one_bag_writes_every_figure(cycle_bag, tmp_path, capsys):
    assert plot_bag.main([str(cycle_bag), '--output-dir', str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert ' '.join(RELEASED_CYCLE) in out
    for name in plot_bag.FIGURE_NAMES:
        _png(tmp_path / name)
        assert f'wrote {tmp_path / name}' in out
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(plot_bag.FIGURE_NAMES)


def test_two_bags_are_side_by_side(cycle_bag, cycle_bag_group_a, tmp_path, capsys):
    one, two = tmp_path / 'one', tmp_path / 'two'
    assert plot_bag.main([str(cycle_bag), '--output-dir', str(one)]) == 0
    assert plot_bag.main([str(cycle_bag_group_a), str(cycle_bag), '--labels', 'group A',
                          'group B', '--output-dir', str(two)]) == 0
    assert 'group A: ' in capsys.readouterr().out
    for name in plot_bag.FIGURE_NAMES:
        single, double = _png(one / name), _png(two / name)
        assert double.shape[0] == single.shape[0]
        assert double.shape[1] == 2 * single.shape[1]


def test_labels_must_match_the_bags(cycle_bag, tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        plot_bag.main([str(cycle_bag), '--labels', 'A', 'B', '--output-dir', str(tmp_path)])
    assert exit_info.value.code == 2
    assert '--labels has 2 label(s) for 1 bag(s)' in capsys.readouterr().err


def test_a_bag_without_the_cycle_topics_exits_2_naming_them(tmp_path, capsys):
    bag = tmp_path / 'clock_only'
    store = jazzy_typestore()
    writer = ChunkedBagWriter(bag)
    writer.open()
    connection = writer.add_connection('/clock', 'rosgraph_msgs/msg/Clock', typestore=store)
    clock = store.types['rosgraph_msgs/msg/Clock'](
        clock=store.types['builtin_interfaces/msg/Time'](sec=1, nanosec=0))
    writer.write(connection, 1, store.serialize_cdr(clock, 'rosgraph_msgs/msg/Clock'))
    writer.close()
    with pytest.raises(plot_bag.BagReadError, match='/umlm/phase'):
        plot_bag.read_bag(bag)
    assert plot_bag.main([str(bag), '--output-dir', str(tmp_path / 'out')]) == 2
    err = capsys.readouterr().err
    assert 'lacks 18 topic(s)' in err and '/umlm/estimated_wrench/left_1' in err
    assert 'Traceback' not in err
    assert not (tmp_path / 'out').exists()


@pytest.mark.parametrize('make', ['missing', 'not a bag'])
def test_a_path_that_is_no_bag_exits_2(tmp_path, capsys, make):
    path = tmp_path / 'bag'
    if make == 'not a bag':
        path.mkdir()
        (path / 'notes.txt').write_text('no bag here')
    assert plot_bag.main([str(path), '--output-dir', str(tmp_path / 'out')]) == 2
    err = capsys.readouterr().err
    assert err.startswith('plot_bag: ') and str(path) in err
