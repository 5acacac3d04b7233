"""bench/sim.py still runs (tiny sizes, no timing assertions: figures belong in bench/)."""

import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / 'bench'


def test_sim_bench_runs_bare_and_node_and_prints_the_ratio():
    result = subprocess.run(
        [sys.executable, str(BENCH / 'sim.py'), '--speed', '3.0', '--hold', '0.05',
         '--repeats', '1', '--timeout', '60'],
        capture_output=True, text=True, timeout=120, check=True,
    )
    out = result.stdout
    assert 'bare: UMLMScene.step' in out
    assert 'listened: /clock + joint_states' in out
    ratio = float(out.split('ratio node / bare: ')[1].split()[0])
    assert ratio > 0.0
    assert 'the grasp itself is checked by test/sim/test_cycle.py' in out
    assert 'node exit codes after SIGINT: 0, 0' in out
