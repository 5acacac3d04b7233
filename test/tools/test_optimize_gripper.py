"""The optimize_gripper and gripper_force_figures tools."""

import io
import re

import pytest

from umlm_ros.model import UMLMKinematics, load_parameters
from umlm_ros.model.parameters import default_config_path
from umlm_ros.model.pso import Generation
from umlm_ros.tools import gripper_force_figures, optimize_gripper


def test_optimizer_writes_a_loadable_group_a_table_and_a_plot(tmp_path, capsys):
    code = optimize_gripper.main([
        "--particles", "40", "--max-iter", "8", "--restarts", "2", "--seed", "3",
        "--output-dir", str(tmp_path), "--quiet",
    ])
    assert code == 0
    out = capsys.readouterr().out
    assert "2 run(s) of 40 particles, objective robust" in out
    for column in ("A", "B", "best (seed", "worst (seed"):
        assert column in out
    assert re.search(r"Phi printed formulas \[N\]\s+138\.5\s+170\s", out)
    path = tmp_path / "pso_robust.yaml"
    assert "gripper_group:=pso_robust" in path.read_text()
    params = load_parameters([default_config_path(), path], gripper_group="pso_robust")
    UMLMKinematics(params)  # the written group assembles
    assert (tmp_path / "pso_robust_convergence.png").read_bytes()[:4] == b"\x89PNG"
    # Two restarts: the solution sets too (Fig. 13), a line per run over the seven variables.
    assert (tmp_path / "pso_robust_solutions.png").read_bytes()[:4] == b"\x89PNG"


def test_optimizer_paper_objective_and_group_name(tmp_path, capsys):
    code = optimize_gripper.main([
        "--objective", "paper", "--particles", "30", "--max-iter", "5", "--group-name", "mine",
        "--output-dir", str(tmp_path), "--quiet", "--no-plot",
    ])
    assert code == 0
    assert (tmp_path / "mine.yaml").is_file()
    assert not (tmp_path / "mine_convergence.png").exists()
    assert not (tmp_path / "mine_solutions.png").exists()
    assert "objective paper" in capsys.readouterr().out


def test_optimizer_one_run_has_no_solution_set_plot(tmp_path):
    code = optimize_gripper.main([
        "--particles", "20", "--max-iter", "3", "--output-dir", str(tmp_path), "--quiet"])
    assert code == 0
    assert (tmp_path / "pso_robust_convergence.png").is_file()
    assert not (tmp_path / "pso_robust_solutions.png").exists()


@pytest.mark.parametrize("argument", [["--particles", "1"], ["--restarts", "0"]])
def test_optimizer_refuses_bad_sizes(tmp_path, capsys, argument):
    assert optimize_gripper.main([*argument, "--output-dir", str(tmp_path)]) == 2
    assert "too small" in capsys.readouterr().err


def test_progress_bar_reports_every_tenth_when_not_a_terminal():
    stream = io.StringIO()
    progress = optimize_gripper.Progress(stream, total=20, label="run 1/1")
    for iteration in range(1, 21):
        progress(Generation(iteration, None, 1.0 / iteration, 0.0, 0))
    progress.close()
    lines = stream.getvalue().splitlines()
    assert len(lines) == 10
    assert lines[-1].startswith("run 1/1 [" + "#" * 30 + "]")


def test_force_figures_are_written(tmp_path, capsys):
    assert gripper_force_figures.main(["--output-dir", str(tmp_path)]) == 0
    for name in ("fig11_f1.png", "fig12_f2.png"):
        assert (tmp_path / name).read_bytes()[:4] == b"\x89PNG"
