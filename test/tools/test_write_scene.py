"""write_scene: the MJCF file for the viewer, from the parameters."""

import subprocess
import sys

import mujoco

from umlm_ros.tools.write_scene import main


def test_writer_writes_a_file_mujoco_loads(tmp_path):
    output = tmp_path / 'scene' / 'umlm_scene.xml'
    assert main(['--output', str(output), '--object', 'cylinder']) == 0
    model = mujoco.MjModel.from_xml_path(str(output))
    assert model.geom('object_geom').type == mujoco.mjtGeom.mjGEOM_CYLINDER


def test_writer_runs_as_a_module(tmp_path):
    output = tmp_path / 'umlm_scene.xml'
    result = subprocess.run(
        [sys.executable, '-m', 'umlm_ros.tools.write_scene', '--output', str(output)],
        capture_output=True, text=True, timeout=60, check=False,
    )
    assert result.returncode == 0, result.stderr
    mujoco.MjModel.from_xml_path(str(output))


def test_writer_reports_bad_arguments(tmp_path, capsys):
    assert main(['--output', str(tmp_path / 'x.xml'), '--gripper-group', 'Z']) == 2
    assert 'gripper_group' in capsys.readouterr().err
