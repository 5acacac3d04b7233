"""hardware_sim as its own process: the entry point, SIGINT and the exit codes.

The child inherits the session's random ROS_DOMAIN_ID and LOCALHOST discovery (test/conftest.py).
"""

import signal
import subprocess
import sys
import time

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState

from umlm_ros.model.parameters import default_config_path

COMMAND = [sys.executable, '-X', 'faulthandler', '-m', 'umlm_ros.nodes.hardware_sim', '--ros-args']
START_TIMEOUT_S = 30.0
EXIT_TIMEOUT_S = 15.0


def test_the_node_process_publishes_and_exits_cleanly_on_sigint(ros_context):
    received, stderr = _run_until_first_joint_states([], ros_context, '/process_test')
    assert 'theta1' in received[0].name
    assert 'Traceback' not in stderr, stderr
    assert 'capacity' in stderr  # main() reports on the way out


def test_a_refused_parameter_makes_the_process_exit_non_zero_naming_it():
    result = subprocess.run(
        COMMAND + ['-p', 'real_time_factor:=-2.0'],
        capture_output=True, text=True, timeout=START_TIMEOUT_S,
    )
    assert result.returncode == 2, result.stderr
    assert 'parameter real_time_factor = -2.0' in result.stderr
    assert '[0, 100]' in result.stderr


def _run_until_first_joint_states(extra_args, ros_context, namespace):
    """Start the node with ``extra_args``, wait for joint_states, SIGINT it.

    Returns the joint_states received and the process's stderr.
    """
    process = subprocess.Popen(
        COMMAND + ['-r', f'__ns:={namespace}', '-p', 'real_time_factor:=1.0'] + extra_args,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    probe = rclpy.create_node('params_probe', context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    try:
        executor.add_node(probe)
        received = []
        probe.create_subscription(JointState, f'{namespace}/joint_states', received.append, 10)
        deadline = time.monotonic() + START_TIMEOUT_S
        while not received and process.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        process.send_signal(signal.SIGINT)
        _, stderr = process.communicate(timeout=EXIT_TIMEOUT_S)
        assert received, f'no joint_states (exit code {process.returncode}): {stderr}'
        assert process.returncode == 0, stderr
        return received, stderr
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
        executor.shutdown()
        probe.destroy_node()


def test_params_file_is_used_and_an_unused_override_is_one_warning(ros_context, tmp_path):
    typo = tmp_path / 'typo.yaml'
    typo.write_text('/**:\n  ros__parameters:\n    arm:\n      l77: 0.2\n'
                    '    objects:\n      sphere_mass: 0.61\n')
    _, stderr = _run_until_first_joint_states(
        ['--params-file', str(default_config_path()), '--params-file', str(typo)],
        ros_context, '/params_test')
    warnings = [line for line in stderr.splitlines() if 'not used by any node' in line]
    assert len(warnings) == 1, stderr
    assert warnings[0].endswith(': arm.l77'), warnings[0]
    assert 'Traceback' not in stderr


def test_the_packaged_params_file_leaves_nothing_unused(ros_context):
    _, stderr = _run_until_first_joint_states(
        ['--params-file', str(default_config_path())], ros_context, '/packaged_test')
    assert 'not used by any node' not in stderr, stderr


@pytest.mark.parametrize(('arguments', 'named'), [
    (['--params-file', '/nonexistent/umlm.yaml'], '--params-file /nonexistent/umlm.yaml: No such'),
    (['--params-file', '{bad}'], 'not YAML'),
    (['--params-file', '{not_params}'], 'not a ROS 2 params file'),
    (['-p', 'object:='], '-p object:=: expected NAME:=VALUE'),
    (['-p', 'object'], '-p object: expected NAME:=VALUE'),
])
@pytest.mark.parametrize('module', ['umlm_ros.nodes.hardware_sim', 'umlm_ros.nodes.phase_manager'])
def test_a_command_line_rcl_refuses_is_one_line_and_exit_code_2(tmp_path, arguments, named,
                                                                 module):
    """Issue 10: these ended in a traceback and exit code 1 (rclpy.init outside main's care)."""
    bad = tmp_path / 'bad.yaml'
    bad.write_text('a: [b\n')
    not_params = tmp_path / 'not_params.yaml'
    not_params.write_text('just: text\n')
    arguments = [item.format(bad=bad, not_params=not_params) for item in arguments]
    result = subprocess.run([sys.executable, '-m', module, '--ros-args', *arguments],
                            capture_output=True, text=True, timeout=START_TIMEOUT_S)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and named in lines[0], result.stderr
