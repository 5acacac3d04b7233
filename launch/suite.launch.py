"""The umlm_ros suite, every node its own process: ``ros2 launch umlm_ros suite.launch.py``.

The same nodes and parameters as ``ros2 run umlm_ros bringup``, one process each (a real ROS 2
install has launch_ros; the PyPI wheels this project's venv uses do not, so the tests check this
file's node list against the executables without running it). Arguments:

- ``object`` (sphere): every node's ``object``;
- ``gripper_group`` (B): every node's ``gripper_group``;
- ``params_file`` (the packaged config/umlm.yaml): a params file for every node;
- ``use_sim_time`` (true): every node but the simulator follows ``/clock``;
- ``sim`` (true): start ``hardware_sim``; false when hardware or a simulator on another host
  publishes the same topics;
- ``namespace`` (/umlm).
"""

from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription

PACKAGE = 'umlm_ros'
NODES = ('hardware_sim', 'vehicle_arm_planner', 'force_estimator', 'phase_manager', 'markers')


def generate_launch_description():
    """Return the suite: hardware_sim (unless sim:=false), planner, estimator, phases, markers."""
    config = Path(get_package_share_directory(PACKAGE)) / 'config' / 'umlm.yaml'
    arguments = [
        DeclareLaunchArgument('object', default_value='sphere'),
        DeclareLaunchArgument('gripper_group', default_value='B'),
        DeclareLaunchArgument('params_file', default_value=str(config)),
        DeclareLaunchArgument('use_sim_time', default_value='true'),
        DeclareLaunchArgument('sim', default_value='true'),
        DeclareLaunchArgument('namespace', default_value='/umlm'),
    ]
    shared = [
        LaunchConfiguration('params_file'),
        {'object': LaunchConfiguration('object'),
         'gripper_group': LaunchConfiguration('gripper_group')},
    ]
    nodes = []
    for name in NODES:
        parameters = list(shared)
        if name != 'hardware_sim':  # the simulator is the clock
            parameters.append({'use_sim_time': LaunchConfiguration('use_sim_time')})
        remappings = [('target_pose', 'sim/object_pose')] if name == 'force_estimator' else []
        nodes.append(Node(
            package=PACKAGE, executable=name, name=name,
            namespace=LaunchConfiguration('namespace'), parameters=parameters,
            remappings=remappings, output='screen', emulate_tty=True,
            condition=IfCondition(LaunchConfiguration('sim')) if name == 'hardware_sim'
            else None,
        ))
    return LaunchDescription(arguments + nodes)
