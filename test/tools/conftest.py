"""Recorded loading cycles for the tools that read bags (plot_bag, replay_estimator, readers).

One ``loading_cycle`` run per gripper group and session, as a user makes one (``make demo``
records the same way): separate process, the suite composed by bringup, the recorder on.
"""

import subprocess
import sys
from pathlib import Path

import pytest

# Real time, the suite's default and make demo's. At 3x real time, composed on this 2-core
# machine, bags lost most messages in 2 of 4 runs (a 24 s cycle's bag held 302 joint states and
# 378 of its /clock), and the replay and figure tests failed on them; at real time too, until
# the recorder took every waiting message per callback (docs/interfaces.md, bag_recorder).
REAL_TIME_FACTOR = '1.0'
# Under a loaded CI machine the 0.5 s default watchdog can trip between two joint states.
WATCHDOG = ['-p', 'watchdog_timeout:=3.0']


def record_cycle(bag_dir: Path, gripper_group: str = 'B', object_name: str = 'sphere') -> Path:
    """Run one loading cycle (with release) into ``bag_dir``; return the bag directory."""
    result = subprocess.run(
        [sys.executable, '-m', 'umlm_ros.tools.loading_cycle', '--object', object_name,
         '--gripper-group', gripper_group, '--real-time-factor', REAL_TIME_FACTOR, '--release',
         '--bag-dir', str(bag_dir), '--ros-args', *WATCHDOG],
        capture_output=True, text=True, timeout=240)
    assert result.returncode == 0, result.stdout + result.stderr
    bag, = bag_dir.iterdir()
    return bag


@pytest.fixture(scope='session')
def cycle_bag(tmp_path_factory) -> Path:
    """A recorded sphere cycle with group B (the default), released and retracted."""
    return record_cycle(tmp_path_factory.mktemp('bags_B'), 'B')


@pytest.fixture(scope='session')
def cycle_bag_group_a(tmp_path_factory) -> Path:
    """The same cycle with gripper group A, for the side-by-side figures (Figs. 16-19)."""
    return record_cycle(tmp_path_factory.mktemp('bags_A'), 'A')
