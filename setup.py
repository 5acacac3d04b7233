"""Build script for the umlm_ros ament_python package.

On a ROS install the run-time dependencies come from package.xml (rosdep), so
``install_requires`` holds only setuptools, as in the ROS 2 package templates.
"""

from glob import glob

from setuptools import find_packages, setup

PACKAGE_NAME = 'umlm_ros'

# The one list of executables: ``ros2 run umlm_ros <name>`` finds each under
# lib/umlm_ros (see setup.cfg). Add a new executable with one line here.
CONSOLE_SCRIPTS = [
    'kinematics_report = umlm_ros.tools.kinematics_report:main',
    'optimize_gripper = umlm_ros.tools.optimize_gripper:main',
    'gripper_force_figures = umlm_ros.tools.gripper_force_figures:main',
    'write_scene = umlm_ros.tools.write_scene:main',
    'render_cycle = umlm_ros.tools.render_cycle:main',
    'hardware_sim = umlm_ros.nodes.hardware_sim:main',
    'phase_manager = umlm_ros.nodes.phase_manager:main',
    'vehicle_arm_planner = umlm_ros.nodes.vehicle_arm_planner:main',
    'force_estimator = umlm_ros.nodes.force_estimator:main',
    'markers = umlm_ros.nodes.markers:main',
    'bringup = umlm_ros.nodes.bringup:main',
    'loading_cycle = umlm_ros.tools.loading_cycle:main',
    'bag_recorder = umlm_ros.nodes.bag_recorder:main',
    'bag_recover = umlm_ros.tools.bag_recover:main',
    'replay_estimator = umlm_ros.tools.replay_estimator:main',
    'plot_bag = umlm_ros.tools.plot_bag:main',
]

setup(
    name=PACKAGE_NAME,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE_NAME]),
        ('share/' + PACKAGE_NAME, ['package.xml']),
        ('share/' + PACKAGE_NAME + '/config', sorted(glob('config/*.yaml'))),
        ('share/' + PACKAGE_NAME + '/launch', sorted(glob('launch/*.launch.py'))),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='umlm_ros maintainers',
    maintainer_email='umlm@example.com',
    description='Kinematics, planning and simulation of the UMLM mechanism for ROS 2.',
    license='Apache-2.0',
    # Not tests_require: setuptools >= 72 dropped it and warns on every colcon build.
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': CONSOLE_SCRIPTS,
    },
)
