"""design/grasp_branches.py: the figure of docs/model.md agrees with the arm model."""

import math
from pathlib import Path

import numpy as np
import pytest

from umlm_ros.model import ArmKinematics, load_parameters

SCRIPT = Path(__file__).resolve().parents[2] / 'design' / 'grasp_branches.py'


@pytest.fixture(scope='module')
def script(load_script):
    return load_script(SCRIPT)


@pytest.fixture(scope='module')
def arm():
    return ArmKinematics(load_parameters().arm)


@pytest.fixture(scope='module')
def branches(script, arm):
    return script.descent_branches(arm, 121)


def test_the_arm_grasps_on_the_branch_the_figure_solves_independently(arm, branches):
    """Where the arm grasps, its branch reaches both stops; the fixed branch -1 is the arm's
    own branch exactly where it gives the left stop at the pre-grasp theta1."""
    left, right = arm.geometry.theta4_left_stop, arm.geometry.theta4_right_stop
    grasps = np.isfinite(branches.grasp_interval[:, 0])
    assert 90 < np.count_nonzero(grasps) < branches.theta0.size
    rows = np.where(branches.branch == 1, 0, 1)
    index = np.arange(branches.theta0.size)
    low, high = branches.reach_low[rows, index], branches.reach_high[rows, index]
    assert np.all(low[grasps] <= right) and np.all(high[grasps] >= left)
    old_is_the_pose = np.abs(branches.old_theta4 - left) < 1e-9
    np.testing.assert_array_equal(old_is_the_pose, branches.branch == -1)
    np.testing.assert_allclose(branches.reach_theta4[grasps], right, atol=1e-9)
    assert np.all(branches.reach_theta4[~grasps] > right)


def test_the_fixed_branch_gave_another_assembly_only_at_the_bottom(script, arm, branches):
    summary = script.summarise(arm, branches)
    low, _ = summary.grasp_theta0
    assert math.degrees(low) == pytest.approx(41.636, abs=1e-3)
    wrong = summary.old_wrong_pregrasp_theta1
    assert arm.pregrasp_theta1(low) <= wrong[0] < wrong[1] < arm.lifting_interval()[1]
    theta4 = summary.old_wrong_theta4
    assert arm.geometry.theta4_right_stop <= theta4[0] < theta4[1] < arm.geometry.theta4_left_stop
    assert summary.bottom_best_theta4 > arm.geometry.theta4_right_stop


def test_main_writes_the_figure(script, tmp_path, capsys):
    path = tmp_path / 'grasp_branches.png'
    assert script.main(['--output', str(path), '--samples', '61']) == 0
    assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert 'grasp for theta0 in [41.64, 81.67] deg' in capsys.readouterr().out
