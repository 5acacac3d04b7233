"""force_estimator as its own process: the entry point, SIGINT and SIGTERM, the exit codes.

The child inherits the session's random ROS_DOMAIN_ID and LOCALHOST discovery (test/conftest.py).
"""

import signal
import subprocess
import sys
import time

import pytest
import rclpy
from geometry_msgs.msg import WrenchStamped
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState
from test_force_estimator import THREE_CONTACTS, joint_state

COMMAND = [sys.executable, '-X', 'faulthandler', '-m', 'umlm_ros.nodes.force_estimator',
           '--ros-args']
START_TIMEOUT_S = 30.0
EXIT_TIMEOUT_S = 15.0


@pytest.mark.parametrize('stop', [signal.SIGINT, signal.SIGTERM])
def test_the_process_estimates_and_exits_cleanly_on_a_signal(ros_context, stop):
    namespace = f'/process_{stop.name.lower()}'
    process = subprocess.Popen(
        COMMAND + ['-r', f'__ns:={namespace}', '-p', 'contact_model:=midpoint'],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    probe = rclpy.create_node('process_probe', context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    try:
        executor.add_node(probe)
        received = []
        probe.create_subscription(WrenchStamped, f'{namespace}/estimated_wrench/left_1',
                                  received.append, 10)
        publisher = probe.create_publisher(JointState, f'{namespace}/joint_states', 10)
        deadline = time.monotonic() + START_TIMEOUT_S
        while not received and process.poll() is None and time.monotonic() < deadline:
            if publisher.get_subscription_count():
                publisher.publish(joint_state(THREE_CONTACTS, 77))
            executor.spin_once(timeout_sec=0.1)
        assert received, f'no estimate from the process (exit code {process.poll()})'
        assert received[0].header.frame_id == 'left_proximal'
        assert received[0].header.stamp.nanosec == 77
        process.send_signal(stop)
        _, stderr = process.communicate(timeout=EXIT_TIMEOUT_S)
        assert process.returncode == 0, stderr
        assert 'Traceback' not in stderr, stderr
        assert 'estimates; dropped none' in stderr  # main() reports on the way out
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
        executor.shutdown()
        probe.destroy_node()


def test_a_refused_parameter_makes_the_process_exit_2_with_one_line_naming_it():
    result = subprocess.run(
        COMMAND + ['-p', 'contact_model:=fingertips'],
        capture_output=True, text=True, timeout=START_TIMEOUT_S,
    )
    assert result.returncode == 2, result.stderr
    lines = [line for line in result.stderr.splitlines() if 'contact_model' in line]
    assert len(lines) == 1, result.stderr
    assert "parameter contact_model = 'fingertips' is refused: allowed one of object, " \
           "midpoint" in lines[0]
    assert 'Traceback' not in result.stderr
