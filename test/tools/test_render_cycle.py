"""Offscreen snapshots of a cycle (render_cycle), in a child process: the GL backend is chosen
when mujoco is imported."""

import os
import subprocess
import sys


def test_render_cycle_writes_a_png_of_the_phases(tmp_path):
    output = tmp_path / "cycle.png"
    environment = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    result = subprocess.run(
        [sys.executable, "-m", "umlm_ros.tools.render_cycle", "--output", str(output),
         "--width", "160", "--height", "120"],
        capture_output=True, text=True, timeout=300, env=environment,
    )
    assert result.returncode == 0, result.stderr
    assert output.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "wrote" in result.stdout


def test_render_cycle_refuses_an_unknown_object(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "umlm_ros.tools.render_cycle", "--object", "cube", "--output",
         str(tmp_path / "x.png")],
        capture_output=True, text=True, timeout=120,
    )
    assert result.returncode == 2 and "invalid choice" in result.stderr
