"""Packaging tests: package.xml, setup.py metadata, and a real ``colcon build`` install tree."""

import os
import runpy
import shutil
import stat
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import setuptools

REPO_ROOT = Path(__file__).resolve().parents[1]
PACKAGE = 'umlm_ros'

REQUIRED_EXEC_DEPENDS = {
    'rclpy',
    'std_msgs',
    'sensor_msgs',
    'geometry_msgs',
    'nav_msgs',
    'std_srvs',
    'rosgraph_msgs',
    'diagnostic_msgs',
    'visualization_msgs',
    'python3-numpy',
    'python3-scipy',
    'python3-yaml',
    'python3-matplotlib',
}

# Never copied into the temporary colcon workspace.
COPY_IGNORE = shutil.ignore_patterns(
    '.venv', '.git', 'build', 'install', 'log', '__pycache__', '*.egg-info',
    '.pytest_cache', '.hypothesis', '.ruff_cache',
)

COLCON_TIMEOUT_S = 60


@pytest.fixture(scope='module')
def setup_kwargs():
    """Keyword arguments setup.py passes to ``setuptools.setup`` (captured, not run)."""
    captured = {}
    real_setup = setuptools.setup
    old_cwd = os.getcwd()
    setuptools.setup = lambda **kwargs: captured.update(kwargs)
    try:
        os.chdir(REPO_ROOT)  # setup.py globs config/*.yaml relative to the cwd
        runpy.run_path(str(REPO_ROOT / 'setup.py'), run_name='__main__')
    finally:
        setuptools.setup = real_setup
        os.chdir(old_cwd)
    assert captured, 'setup.py did not call setuptools.setup'
    return captured


@pytest.fixture(scope='module')
def console_scripts(setup_kwargs):
    """Map of executable name to entry point, from setup.py."""
    scripts = {}
    for spec in setup_kwargs['entry_points']['console_scripts']:
        name, _, target = spec.partition('=')
        scripts[name.strip()] = target.strip()
    assert scripts, 'setup.py declares no console_scripts'
    return scripts


@pytest.fixture(scope='module')
def package_xml():
    return ET.parse(REPO_ROOT / 'package.xml').getroot()


def test_package_xml_is_format_3_ament_python(package_xml, setup_kwargs):
    assert package_xml.tag == 'package'
    assert package_xml.get('format') == '3'
    assert package_xml.findtext('name') == PACKAGE
    assert package_xml.findtext('version') == setup_kwargs['version']
    assert package_xml.findtext('license') == 'Apache-2.0'
    assert package_xml.find('maintainer').get('email')
    assert package_xml.findtext('export/build_type') == 'ament_python'


def test_package_xml_lists_required_exec_depends(package_xml):
    exec_depends = {e.text.strip() for e in package_xml.iter('exec_depend')}
    missing = REQUIRED_EXEC_DEPENDS - exec_depends
    assert not missing, f'package.xml lacks exec_depend {sorted(missing)}'


def test_package_xml_keeps_pip_only_deps_out_of_rosdep(package_xml):
    # mujoco and rosbags have no rosdep key on every platform: declaring them would make
    # `rosdep install` fail; package.xml explains this in a comment instead.
    declared = {e.text.strip() for e in package_xml.iter() if e.tag.endswith('depend')}
    assert not {d for d in declared if 'mujoco' in d or 'rosbags' in d}
    assert 'pytest' in ' '.join(declared)


def test_setup_py_installs_marker_package_xml_and_config(setup_kwargs):
    data_files = {dest: list(files) for dest, files in setup_kwargs['data_files']}
    assert data_files['share/ament_index/resource_index/packages'] == ['resource/' + PACKAGE]
    assert 'package.xml' in data_files['share/' + PACKAGE]
    assert 'config/umlm.yaml' in data_files['share/' + PACKAGE + '/config']
    for files in data_files.values():
        for source in files:
            assert (REPO_ROOT / source).is_file(), f'data_files source {source} is missing'
    assert setup_kwargs['name'] == PACKAGE


def test_console_scripts_point_at_main_functions(console_scripts):
    for name, target in console_scripts.items():
        module, _, func = target.partition(':')
        assert func == 'main', f'{name}: entry point {target} should be a main(args=None)'
        module_file = REPO_ROOT.joinpath(*module.split('.')).with_suffix('.py')
        assert module_file.is_file(), f'{name}: {module_file} does not exist'


def _colcon_executable():
    candidate = Path(sys.executable).parent / 'colcon'
    if candidate.is_file():
        return str(candidate)
    found = shutil.which('colcon')
    assert found, 'colcon is not installed (make venv installs it)'
    return found


@pytest.fixture(scope='module')
def colcon_install(tmp_path_factory):
    """``colcon build`` a copy of this package into a temporary workspace; its install prefix."""
    workspace = tmp_path_factory.mktemp('colcon_ws')
    shutil.copytree(REPO_ROOT, workspace / 'src' / PACKAGE, ignore=COPY_IGNORE, symlinks=True)
    env = dict(os.environ, COLCON_HOME=str(workspace / 'colcon_home'))
    command = [
        _colcon_executable(), '--log-base', str(workspace / 'log'),
        'build',
        '--base-paths', str(workspace / 'src'),
        '--build-base', str(workspace / 'build'),
        '--install-base', str(workspace / 'install'),
        '--event-handlers', 'console_direct-',
    ]
    result = subprocess.run(
        command, cwd=workspace, env=env, capture_output=True, text=True,
        timeout=COLCON_TIMEOUT_S,
    )
    assert result.returncode == 0, f'colcon build failed:\n{result.stdout}\n{result.stderr}'
    return workspace / 'install' / PACKAGE


def _install_env(prefix):
    """Environment in which the install tree is importable, as after sourcing its setup.sh."""
    site_packages = sorted(prefix.glob('lib/python3*/site-packages'))
    assert len(site_packages) == 1, f'expected one site-packages under {prefix}: {site_packages}'
    python_path = [str(site_packages[0])]
    if os.environ.get('PYTHONPATH'):
        python_path.append(os.environ['PYTHONPATH'])
    return dict(os.environ, PYTHONPATH=os.pathsep.join(python_path), AMENT_PREFIX_PATH=str(prefix))


@pytest.mark.slow
def test_colcon_build_installs_ament_layout(colcon_install):
    share = colcon_install / 'share'
    assert (share / 'ament_index' / 'resource_index' / 'packages' / PACKAGE).is_file()
    assert (share / PACKAGE / 'package.xml').is_file()
    assert (share / PACKAGE / 'config' / 'umlm.yaml').is_file()
    assert (share / PACKAGE / 'launch' / 'suite.launch.py').is_file()


@pytest.mark.slow
def test_colcon_build_installs_every_console_script_where_ros2_run_looks(
    colcon_install, console_scripts
):
    for name in console_scripts:
        exe = colcon_install / 'lib' / PACKAGE / name
        assert exe.is_file(), f'{exe} was not installed'
        assert exe.stat().st_mode & stat.S_IXUSR, f'{exe} is not executable'


@pytest.mark.slow
def test_installed_package_is_found_by_ament_index_and_imported_from_install(colcon_install):
    # What `ros2 run umlm_ros <exe>` does: ament index -> <prefix>/lib/umlm_ros/<exe>.
    probe = (
        'import sys, umlm_ros\n'
        'from ament_index_python.packages import get_package_prefix\n'
        f'print(get_package_prefix({PACKAGE!r}))\n'
        'print(umlm_ros.__file__)\n'
    )
    result = subprocess.run(
        [sys.executable, '-c', probe], env=_install_env(colcon_install),
        cwd=colcon_install,  # not the source tree: `-c` puts the cwd first on sys.path
        capture_output=True, text=True, timeout=30,
    )
    assert result.returncode == 0, result.stderr
    prefix, module_file = result.stdout.split()
    assert Path(prefix) == colcon_install
    assert Path(module_file).is_relative_to(colcon_install), module_file


@pytest.mark.slow
def test_installed_kinematics_report_runs(colcon_install):
    exe = colcon_install / 'lib' / PACKAGE / 'kinematics_report'
    result = subprocess.run(
        [str(exe), '--help'], env=_install_env(colcon_install), cwd=colcon_install,
        capture_output=True, text=True, timeout=30,
    )
    assert result.returncode == 0, result.stderr
    assert '--output-dir' in result.stdout


LAUNCH_FILE = Path(__file__).resolve().parents[1] / 'launch' / 'suite.launch.py'


def test_the_launch_file_starts_every_node_of_bringup_as_an_installed_executable(
        console_scripts):
    """launch_ros is not installable here: check the file's node list against the suite."""
    import ast

    from umlm_ros.nodes.bringup import SUITE

    tree = ast.parse(LAUNCH_FILE.read_text())
    nodes = next(node for node in ast.walk(tree) if isinstance(node, ast.Assign)
                 and any(getattr(target, 'id', '') == 'NODES' for target in node.targets))
    names = [element.value for element in nodes.value.elts]
    assert names == [name for name, _ in SUITE.values()]
    assert set(names) <= set(console_scripts)


def test_the_launch_file_builds_its_description_where_launch_ros_is_installed():
    pytest.importorskip('launch_ros', reason='launch_ros is not on PyPI; a ROS install has it')
    import importlib.util

    spec = importlib.util.spec_from_file_location('suite_launch', LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    description = module.generate_launch_description()
    assert len(description.entities) == 6 + 5
