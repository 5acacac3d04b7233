"""The benchmarks still run (tiny sizes, no timing assertions: figures belong in bench/)."""

import os
import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[1] / "bench"


def test_kinematics_bench_runs_and_both_methods_agree():
    result = subprocess.run(
        [sys.executable, str(BENCH / "kinematics.py"), "--samples", "2000",
         "--fsolve-samples", "50", "--repeats", "1"],
        capture_output=True, text=True, timeout=120, check=True,
    )
    lines = result.stdout.splitlines()
    assert any(line.startswith("ratio ours / fsolve:") for line in lines)
    disagreement = float(lines[-1].split(":")[1].split()[0])
    assert disagreement < 1e-9


def test_pso_bench_runs_both_optimisers():
    result = subprocess.run(
        [sys.executable, str(BENCH / "pso.py"), "--particles", "20", "--iterations", "3",
         "--target-iterations", "3", "--repeats", "1"],
        capture_output=True, text=True, timeout=300, check=True,
    )
    assert "pyswarms GlobalBestPSO" in result.stdout
    assert "wall-time ratio ours / pyswarms" in result.stdout


def test_estimator_bench_runs_and_both_routes_agree():
    result = subprocess.run(
        [sys.executable, str(BENCH / "estimator.py"), "--samples", "20", "--repeats", "1"],
        capture_output=True, text=True, timeout=120, check=True,
    )
    lines = result.stdout.splitlines()
    assert any(line.startswith("ratio model functions / fast route:") for line in lines)
    difference = float(lines[-1].split(":")[1].split()[0])
    assert difference < 1e-9


def test_grasp_uniformity_bench_prints_its_header_and_one_row():
    result = subprocess.run(
        [sys.executable, str(BENCH / "grasp_uniformity.py"), "--objects", "sphere",
         "--groups", "B", "--hold-time", "0.3"],
        capture_output=True, text=True, timeout=120, check=True,
    )
    lines = result.stdout.splitlines()
    assert lines[0].startswith("Grasp uniformity in MuJoCo (paper Sec. 6)")
    assert any("held: lifted >= 50 mm, held 0.3 s" in line for line in lines)
    header = next(i for i, line in enumerate(lines) if line.startswith("object"))
    for column in ("spread", "largest", "total", "est. error GRASP", "est. error HOLD",
                   "held"):
        assert column in lines[header]
    rows = lines[header + 2:]
    assert len(rows) == 1
    cells = rows[0].split()
    assert cells[:2] == ["sphere", "B"]
    assert 0.0 <= float(cells[2]) < 3.0  # the spread at the end of GRASP
    assert cells[-1] == "yes"  # group B holds the sphere


def test_bag_bench_records_at_1_khz_and_rewrites_with_rosbags():
    result = subprocess.run(
        [sys.executable, str(BENCH / "bag.py"), "--duration", "0.5"],
        capture_output=True, text=True, timeout=120, check=True,
    )
    lines = result.stdout.splitlines()
    assert lines[0].startswith("bag_recorder: /umlm/joint_states at 1000 Hz")
    recorded = next(line for line in lines if line.strip().startswith("recorded "))
    assert int(recorded.split()[1]) > 500
    assert any(line.startswith("rosbags alone") for line in lines)
    assert lines[-1].startswith("a SIGKILL loses at most one chunk")


def test_pipeline_bench_prints_every_part_with_its_baseline():
    # Tiny streams and the real-time cycle only: the headers and the rows' shape, no figures
    # (timing belongs in the bench's output, not in a verdict here).
    result = subprocess.run(
        [sys.executable, str(BENCH / "pipeline.py"), "--quick", "--duration", "1",
         "--fast-duration", "1", "--in-process-duration", "0", "--hold-time", "0.3",
         "--layouts"],
        capture_output=True, text=True, timeout=180, check=True,
    )
    lines = result.stdout.splitlines()
    assert lines[0].startswith("UMLM node suite pipeline bench,")
    assert " cores, " in lines[0]
    streams = next(i for i, line in enumerate(lines) if line.startswith("node "))
    for column in ("rate Hz", "sent", "received", "dropped", "in a row", "median us", "p99 us"):
        assert column in lines[streams]
    expected = [("relay, own process", "100"), ("estimator, own process", "100"),
                ("relay, own process", "1000"), ("estimator, own process", "1000")]
    for row, (name, rate) in zip(lines[streams + 1:streams + 5], expected, strict=True):
        assert row.startswith(name)
        cells = row[len(name):].split()  # rate, sent/s, sent, received, dropped, median, p99
        assert cells[0] == rate
        sent, received, dropped = (int(cell) for cell in cells[2:5])
        assert received > 0  # the node under test answered
        assert sent == received + dropped
    assert any(line.startswith("added median latency, estimator - relay") for line in lines)
    # Part 5: the two-host rows beside one host, or why they were left out (not root).
    two = next(i for i, line in enumerate(lines) if line.startswith("Two hosts: joint_states"))
    if lines[two + 1].startswith("  skipped:"):
        assert os.geteuid() != 0, lines[two + 1]
    else:
        assert lines[two + 1].startswith("path ") and "p99 us" in lines[two + 1]
        rows = [line.split("  ")[0] for line in lines[two + 2:two + 6]]
        assert rows == ["joint_states, one host", "joint_states, two hosts"] * 2, rows
        for line in lines[two + 2:two + 6]:
            sent, received, dropped = (int(cell) for cell in line.split(",", 1)[1].split()[
                4:7])
            assert received > 0 and sent == received + dropped, line
    assert any(line.startswith("drops at 100 Hz over") for line in lines)
    assert any(line.startswith("drops at 1000 Hz over") for line in lines)
    assert any(line.startswith("the estimator's callbacks called directly") for line in lines)
    cycles = next(i for i, line in enumerate(lines) if line.startswith("suite "))
    for column in ("asked factor", "sim/wall", "lag ms", "not reached", "unanswered",
                   "loaded"):
        assert column in lines[cycles]
    assert lines[cycles + 1].startswith("composed, per-node")
    assert lines[cycles + 1].split()[-1] in ("yes", "NO")
    assert any(line.startswith("real time, composed per-node at real_time_factor 1")
               for line in lines)


def test_load_bench_prints_the_suite_beside_the_recorder_alone_and_the_sweep():
    # Short runs: the table's shape and the counts' bookkeeping, no verdict on the figures.
    result = subprocess.run(
        [sys.executable, str(BENCH / "load.py"), "--quick"],
        capture_output=True, text=True, timeout=300, check=True,
    )
    lines = result.stdout.splitlines()
    assert lines[0].startswith("UMLM suite load bench,")
    header = next(i for i, line in enumerate(lines) if line.startswith("run "))
    for column in ("samples", "est. drops", "in bag", "bag msgs", "bag drops", "sim/wall",
                   "growth %"):
        assert column in lines[header]
    assert lines[header + 1].startswith("whole suite")
    assert lines[header + 2].startswith("simulator + recorder alone")
    assert int(lines[header + 1].split()[2]) > 0  # joint states between two estimates
    per_topic = next(i for i, line in enumerate(lines) if line.startswith("per topic"))
    topics = lines[per_topic + 1:per_topic + 17]
    assert [line.split(":")[0].strip() for line in topics][:2] == ["/clock",
                                                                   "/umlm/joint_states"]
    for line in topics:
        published, recorded = (int(cell) for cell in line.split(":")[1].split("/"))
        assert 0 < recorded <= published, line
    assert any(line.startswith("estimator latency (joint_states published -> estimate")
               for line in lines)
    assert any(line.startswith("memory growth over 5 s:") for line in lines)
    sweep = next(i for i, line in enumerate(lines) if line.strip().startswith("rate Hz"))
    assert [line.split()[0] for line in lines[sweep + 1:sweep + 3]] == ["100", "1000"]
    assert lines[-2].startswith("highest publish_rate with zero drops in real time")


def test_grasp_envelope_bench_classifies_its_cases_and_draws_the_map(tmp_path):
    figure = tmp_path / "envelope.png"
    result = subprocess.run(
        [sys.executable, str(BENCH / "grasp_envelope.py"), "--seeds", "1", "--diameters",
         "table1", "--masses", "1", "--hold-time", "0.5", "--jobs", "1", "--figure",
         str(figure)],
        capture_output=True, text=True, timeout=300, check=True,
    )
    lines = result.stdout.splitlines()
    assert lines[0].startswith("Grasp envelope in MuJoCo, gripper group B: 8 cases")
    rows = {line.split("  ")[0]: line for line in lines[3:11]}
    assert set(rows) == {"irregular seed 0 0.65 kg", "sphere 100 mm 1 kg",
                         "cylinder 100 mm 1 kg", "sphere 0.52 kg", "cylinder 4.94 kg",
                         "prism 0.95 kg", "prism 1 kg", "irregular seed 0 1 kg"}
    assert " held " in rows["sphere 0.52 kg"]
    assert "irregular seeds: 1 of 1 held (100 %)" in lines
    assert figure.stat().st_size > 10_000


def test_gil_stepping_bench_runs_both_ways():
    result = subprocess.run(
        [sys.executable, str(BENCH / "gil_stepping.py"), "--periods", "5"],
        capture_output=True, text=True, timeout=120, check=True,
    )
    assert "per step (baseline)" in result.stdout
    assert "ratio per step / per period:" in result.stdout


def test_wakeups_bench_prints_every_way_with_its_ratio():
    result = subprocess.run(
        [sys.executable, str(BENCH / "wakeups.py"), "--duration", "1", "--topics", "3"],
        capture_output=True, text=True, timeout=300, check=True,
    )
    rows = [line for line in result.stdout.splitlines()
            if line.startswith(("executor (", "no event", "batch"))]
    assert [row.split()[0] for row in rows] == ["executor", "no", "batch,", "batch,"], rows
    for row in rows:
        heard, wakeups = (int(value) for value in row.split()[-7:-5])
        assert heard > 0 and 0 < wakeups <= heard, row
