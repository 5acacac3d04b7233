"""The kinematics_report tool (what `make report` runs)."""

import csv
import math

import pytest

from umlm_ros.model.arm import ArmKinematics
from umlm_ros.model.parameters import default_config_path, load_parameters
from umlm_ros.tools.kinematics_report import main

STROKE = ArmKinematics(load_parameters(default_config_path()).arm).slider_stroke


def test_report_prints_the_cycle_and_writes_csv_and_png(tmp_path, capsys):
    assert main(["--output-dir", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "topology 1 (slider at left stop): theta1 in [   55.91,   276.69] deg" in out
    assert f"slider stroke {STROKE * 1e3:.2f} mm" in out
    assert "arm.l7" in out and "assumption" not in out.split("Reachable")[1]
    png = tmp_path / "fig3b_angles.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with (tmp_path / "cycle.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    phases = [int(float(row["phase"])) for row in rows]
    assert phases[0] == 0 and phases[-1] == 2 and sorted(set(phases)) == [0, 1, 2]
    first, last = rows[0], rows[-1]
    assert math.degrees(float(first["theta1_rad"])) == pytest.approx(60.0)
    assert math.degrees(float(last["theta1_rad"])) == pytest.approx(90.0)
    assert float(last["slider_travel_m"]) == pytest.approx(STROKE, abs=1e-5)


def test_report_refuses_an_unreachable_pose_with_the_interval(tmp_path, capsys):
    assert main(["--output-dir", str(tmp_path), "--theta1-pregrasp", "300", "--no-plot"]) == 2
    assert "reachable interval" in capsys.readouterr().err


def test_report_accepts_group_a(tmp_path, capsys):
    assert main(["--output-dir", str(tmp_path), "--gripper-group", "A", "--no-plot"]) == 0
    assert "gripper group A" in capsys.readouterr().out
