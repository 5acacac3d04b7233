"""design/finger_linkage_search.py reproduces config/linkage_search.yaml (gripper_design.md)."""

import math
from pathlib import Path

import numpy as np
import pytest

from umlm_ros.model import load_parameters
from umlm_ros.model.gripper import FingerKinematics
from umlm_ros.model.gripper_design import DesignProblem, design_vector, robust_score
from umlm_ros.model.parameters import default_config_path

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / 'design' / 'finger_linkage_search.py'
CONFIG = ROOT / 'config' / 'linkage_search.yaml'
GROUP = 'linkage28'


@pytest.fixture(scope='module')
def search(load_script):
    return load_script(SCRIPT)


@pytest.fixture(scope='module')
def problem():
    return DesignProblem.from_parameters(load_parameters())


@pytest.fixture(scope='module')
def committed():
    return load_parameters([default_config_path(), CONFIG], gripper_group=GROUP)


def test_the_vectorised_evaluation_agrees_with_robust_score_for_groups_a_and_b(search, problem):
    params = load_parameters()
    x = np.stack([search.full_vector(params.with_group(name)) for name in ('A', 'B')])
    result = search.evaluate(x, problem)
    score = robust_score(x[:, :7], problem)
    np.testing.assert_allclose(result.pressing_fraction, 1.0 - score.ejecting_fraction)
    np.testing.assert_allclose(result.mean_shortfall, score.mean_shortfall)
    np.testing.assert_allclose(result.worst_spread, score.worst_spread)
    np.testing.assert_allclose(result.min_force, score.min_force)
    # The configured linkage's 19 deg (docs/gripper_design.md), group B.
    assert math.degrees(result.finger_angle[1]) == pytest.approx(19.24, abs=0.01)


def test_the_vectorised_evaluation_of_the_linkage_matches_one_design_at_a_time(search, problem):
    x = np.array([search.full_vector(load_parameters([default_config_path(), CONFIG],
                                                     gripper_group=GROUP))] * 2)
    x[1, 7:] = [0.030, 0.045, math.radians(75.0)]
    together = search.evaluate(x, problem)
    for row in range(2):
        alone = search.evaluate(x[row], problem)
        for field in ('finger_angle', 'pressing_fraction', 'worst_spread', 'min_force'):
            assert getattr(alone, field)[0] == pytest.approx(getattr(together, field)[row])


def test_the_committed_group_loads_beside_a_and_b_and_the_default_stays_b(committed):
    assert set(committed.gripper_groups) == {'A', 'B', GROUP}
    assert load_parameters([default_config_path(), CONFIG]).gripper_group == 'B'
    paper = load_parameters()
    for name in ('A', 'B'):
        assert committed.gripper_groups[name] == paper.gripper_groups[name]
    # Only the linkage lengths the paper leaves open change.
    for name in ('l18', 'l19', 'l24', 'alpha_max'):
        assert getattr(committed.finger, name) == getattr(paper.finger, name)


def test_the_committed_design_assembles_and_achieves_what_the_docs_state(search, committed):
    problem = DesignProblem.from_parameters(committed)
    assert problem.assembles(design_vector(committed.group))[0]
    FingerKinematics(committed.finger, committed.group)  # raises if it does not assemble
    x = search.full_vector(committed)
    result = search.evaluate(x, DesignProblem.from_parameters(load_parameters()))
    assert result.assembles[0]
    assert math.degrees(result.finger_angle[0]) == pytest.approx(28.0, abs=0.05)
    assert math.degrees(result.finger_angle[0]) >= 28.0
    assert math.degrees(result.drive_angle[0]) == pytest.approx(60.1, abs=0.05)
    assert round(100 * result.pressing_fraction[0], 1) == 45.7
    assert result.worst_spread[0] == pytest.approx(2.640, abs=5e-4)
    assert result.min_force[0] == pytest.approx(-83.3, abs=0.05)


def test_no_design_reaches_the_30_deg_floor_in_a_short_geometric_search(search, problem):
    result = search.largest_angle(problem, seed=0, n_particles=100, max_iter=40)
    assert 27.0 < -result.fun < 28.3  # the long search's 28.23 deg, not 30


def test_a_design_below_the_angle_floor_is_penalised_and_one_that_does_not_assemble_more(
        search, problem):
    params = load_parameters()
    b = search.full_vector(params.with_group('B'))
    broken = b.copy()
    broken[8] = 0.020  # l23 far too short to close loop 1
    score = search.evaluate(np.stack([b, broken]), problem).score()
    assert search.PENALTY < score[0] < search.PENALTY + 11.0  # 30 - 19.2 deg
    assert score[1] == search.INFEASIBLE


@pytest.mark.slow
def test_the_documented_run_returns_the_committed_vector(search, problem, committed):
    result = search.search(problem, seed=0, n_particles=300, max_iter=150,
                           angle_floor=math.radians(28.0))
    np.testing.assert_allclose(result.x, search.full_vector(committed), rtol=0, atol=1e-12)
    assert result.fun == pytest.approx(55.7333, abs=5e-5)


def test_the_script_exits_with_status_1_when_no_candidate_meets_30_deg(search, capsys):
    assert search.main(['--particles', '30', '--generations', '5']) == 1
    assert 'no candidate keeps every transmission angle >= 30 deg' in capsys.readouterr().out


def test_the_params_file_writer_round_trips_the_committed_group(search, committed, tmp_path):
    path = tmp_path / 'linkage.yaml'
    path.write_text(search.params_yaml(search.full_vector(committed), 'a comment', GROUP))
    again = load_parameters([default_config_path(), path], gripper_group=GROUP)
    assert again.group == committed.group
    assert again.finger == committed.finger
