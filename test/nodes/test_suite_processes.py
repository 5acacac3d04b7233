"""The node suite as a user runs it: separate processes, bringup in one, loading_cycle.

Only a target is published (the object's simulated pose, as perception would give it); the
rest happens between the executables over DDS. The children inherit the session's random
ROS_DOMAIN_ID and LOCALHOST discovery (test/conftest.py).
"""

import signal
import subprocess
import sys
import time

import pytest
import rclpy
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger

from umlm_ros.model import load_parameters
from umlm_ros.model.phases import CYCLE
from umlm_ros.nodes.conversions import plan_values
from umlm_ros.sim.placement import scene_object_shape, support_top
from umlm_ros.sim.scene import UMLMScene
from umlm_ros.sim.scene_options import scene_options

LISTEN = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL)
PYTHON = [sys.executable, '-X', 'faulthandler', '-m']
CYCLE_NAMES = ['IDLE', *[phase.value for phase in CYCLE]]
RELEASE_NAMES = ['RELEASE', 'RETRACT', 'IDLE']
WAIT_S = 60.0
RATE = '3.0'  # real_time_factor: a cycle of about 10 simulated s in a few wall seconds
# The watchdog (steady clock, 0.5 s by default) is tested in process by test_phase_manager.py;
# here, on a loaded 2-core machine, a child starved of the CPU for half a second must not end
# the cycle in FAULT.
WATCHDOG = ['-p', 'watchdog_timeout:=3.0']

pytestmark = pytest.mark.slow


class Suite:
    """Child processes and a probe node that watches and talks to them."""

    def __init__(self, context, commands):
        self.processes = [subprocess.Popen(command, stdout=subprocess.PIPE,
                                           stderr=subprocess.STDOUT, text=True)
                          for command in commands]
        self.probe = rclpy.create_node('suite_probe', context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.probe)
        self.phases, self.poses, self.odom, self.plans = [], [], [], []
        self.probe.create_subscription(String, '/umlm/phase',
                                       lambda m: self.phases.append(m.data), LISTEN)
        self.probe.create_subscription(PoseStamped, '/umlm/sim/object_pose',
                                       self.poses.append, 10)
        self.probe.create_subscription(Odometry, '/umlm/odom', self.odom.append, 10)
        self.probe.create_subscription(JointState, '/umlm/plan', self.plans.append, LISTEN)
        self.target = self.probe.create_publisher(PoseStamped, '/umlm/target_pose', 10)

    def spin_until(self, condition, timeout=WAIT_S, what='the condition'):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if condition():
                return
            for process in self.processes:
                assert process.poll() is None, \
                    f'a process ended ({process.returncode}) waiting for {what}: ' \
                    f'{process.stdout.read()}'
            self.executor.spin_once(timeout_sec=0.05)
        raise AssertionError(f'no {what} within {timeout} s; phases {self.phases}')

    def spin_for(self, seconds):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)

    def send_target(self):
        """Publish the object's pose as the target, once the planner listens."""
        self.spin_until(lambda: self.poses and self.phases and
                        self.target.get_subscription_count() >= 1, what='the suite up')
        self.target.publish(self.poses[-1])

    def call(self, name):
        client = self.probe.create_client(Trigger, name)
        self.spin_until(client.service_is_ready, what=f'service {name}')
        future = client.call_async(Trigger.Request())
        self.spin_until(future.done, what=f'an answer from {name}')
        return future.result()

    def get_parameters(self, node, names):
        """Values of ``names`` on ``node`` (what ``ros2 param get`` asks)."""
        from rcl_interfaces.srv import GetParameters

        client = self.probe.create_client(GetParameters, f'{node}/get_parameters')
        self.spin_until(client.service_is_ready, what=f'{node}/get_parameters')
        future = client.call_async(GetParameters.Request(names=list(names)))
        self.spin_until(future.done, what=f'the parameters of {node}')
        return future.result().values

    def close(self):
        """SIGINT each process in turn, the last started first; return (code, output) each.

        One at a time: with all five torn down at once, one process in about 60 such closes
        hung in rclpy's node teardown (a busy wait under Node.destroy_node, py-spy) until it
        was killed 20 s later, in hardware_sim (unchanged for days) as in phase_manager.
        """
        outputs = {}
        for process in reversed(self.processes):
            if process.poll() is None:
                process.send_signal(signal.SIGINT)
            try:
                output, _ = process.communicate(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()
                output, _ = process.communicate()
            outputs[id(process)] = (process.returncode, output)
        outputs = [outputs[id(process)] for process in self.processes]
        self.executor.shutdown()
        self.probe.destroy_node()
        return outputs


@pytest.fixture
def run_suite(ros_context):
    made = []

    def start(commands):
        suite = Suite(ros_context, commands)
        made.append(suite)
        return suite

    yield start
    for suite in made:
        if suite.processes:
            suite.close()


def separate_processes(object_name, extra_sim=()):
    common = ['--ros-args', '-p', f'object:={object_name}']
    return [
        PYTHON + ['umlm_ros.nodes.hardware_sim', *common, '-p', f'real_time_factor:={RATE}',
                  *extra_sim],
        PYTHON + ['umlm_ros.nodes.vehicle_arm_planner', *common],
        PYTHON + ['umlm_ros.nodes.force_estimator', *common, '-r',
                  'target_pose:=sim/object_pose'],
        PYTHON + ['umlm_ros.nodes.phase_manager', *common, *WATCHDOG],
    ]


def moved_placement(object_name, shift=0.3):
    """The object's default pose and pedestal, moved ``shift`` m along x: APPROACH drives."""
    params = load_parameters()
    options = scene_options(object_name=object_name)
    height = support_top(params, options, scene_object_shape(params, options))
    position = UMLMScene.from_parameters(object_name=object_name).data.body('object').xpos
    return [float(position[0] + shift), 0.0, float(position[2])], height


def lifted_and_held(suite):
    """Object lifted >= 50 mm and held 2 simulated s: its height over the hold."""
    z0 = suite.poses[0].pose.position.z
    suite.spin_until(lambda: 'HOLD' in suite.phases, what='HOLD')
    # The probe's executor may hand over the latched phase before poses that came earlier (a
    # run took a pose 22 mm below the hold, still lifting, as the hold's first): spin on first.
    suite.spin_for(0.3)
    held_from = suite.poses[-1].header.stamp.sec + suite.poses[-1].header.stamp.nanosec * 1e-9

    def stamp(msg):
        return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9

    suite.spin_until(lambda: stamp(suite.poses[-1]) >= held_from + 2.0, what='2 s of HOLD')
    during = [msg.pose.position.z for msg in suite.poses if stamp(msg) >= held_from]
    assert min(during) - z0 >= 0.05, (z0, min(during))
    assert max(during) - min(during) < 2e-3  # held: no drop, little creep
    assert suite.phases[-1] == 'HOLD'


@pytest.mark.parametrize('object_name', ['sphere', 'cylinder'])
def test_separate_processes_load_the_object_from_a_target_alone(run_suite, object_name):
    extra = []
    if object_name == 'sphere':  # the object 0.3 m further along x: the vehicle drives there
        position, height = moved_placement('sphere')
        extra = ['-p', f'object_position:={position}', '-p', f'support_height:={height}']
    suite = run_suite(separate_processes(object_name, extra))
    suite.send_target()
    lifted_and_held(suite)
    assert suite.phases == CYCLE_NAMES
    plan = plan_values(suite.plans[-1])
    vehicle = suite.odom[-1].pose.pose.position.x
    assert abs(vehicle - plan['vehicle_x']) <= 0.005
    if object_name == 'sphere':
        assert plan['vehicle_x'] == pytest.approx(0.3, abs=2e-3)
    answer = suite.call('/umlm/release')
    assert answer.success, answer.message
    suite.spin_until(lambda: suite.phases[-3:] == RELEASE_NAMES, what='RETRACT to IDLE')
    for code, output in suite.close():
        assert code == 0, output
        assert 'Traceback' not in output, output
    suite.processes = []


def test_bringup_in_one_process_with_sim_time_loads_the_sphere(run_suite, tmp_path):
    shared = tmp_path / 'shared.yaml'
    shared.write_text('/**:\n  ros__parameters:\n    objects:\n      sphere_mass: 0.55\n')
    suite = run_suite([PYTHON + ['umlm_ros.nodes.bringup', '--ros-args', '-p',
                                 'use_sim_time:=true', '-p', f'real_time_factor:={RATE}',
                                 '-p', 'object:=sphere', '--params-file', str(shared),
                                 *WATCHDOG,
                                 '-r', 'force_estimator:target_pose:=sim/object_pose']])
    # One -p and one /** file reach every node that declares the parameter.
    for node in ('hardware_sim', 'vehicle_arm_planner', 'force_estimator'):
        mass, name = suite.get_parameters(f'/umlm/{node}', ['objects.sphere_mass', 'object'])
        assert (mass.double_value, name.string_value) == (0.55, 'sphere'), node
    sim_time = suite.get_parameters('/umlm/phase_manager', ['use_sim_time'])[0]
    assert sim_time.bool_value
    assert not suite.get_parameters('/umlm/hardware_sim', ['use_sim_time'])[0].bool_value
    l7 = suite.get_parameters('/umlm/hardware_sim', ['arm.l7'])[0]
    assert l7.double_value == pytest.approx(0.2)  # ros2 param get /umlm/hardware_sim arm.l7
    suite.send_target()
    lifted_and_held(suite)
    assert suite.phases == CYCLE_NAMES
    (code, output), = suite.close()
    suite.processes = []
    assert code == 0, output
    assert 'use_sim_time ignored: hardware_sim publishes /clock' in output
    assert 'not used by any node' not in output, output


def test_an_unreachable_target_is_refused_and_nothing_moves(run_suite):
    suite = run_suite(separate_processes('sphere')[:2] + separate_processes('sphere')[3:])
    status = []
    suite.probe.create_subscription(String, '/umlm/planner/status',
                                    lambda m: status.append(m.data), LISTEN)
    suite.spin_until(lambda: suite.poses and suite.phases and
                     suite.target.get_subscription_count() >= 1, what='the suite up')
    far = PoseStamped()
    far.header.frame_id = 'world'
    far.pose.position.x, far.pose.position.z = 0.4, 0.9
    far.pose.orientation.w = 1.0
    suite.target.publish(far)
    suite.spin_until(lambda: any(line.startswith('refused:') for line in status),
                     what='the refusal')
    refusal = next(line for line in status if line.startswith('refused:'))
    assert 'target z = 0.9 m, above' in refusal or 'theta0' in refusal, refusal
    start = suite.odom[-1].pose.pose.position.x
    suite.spin_for(1.0)
    assert suite.phases == ['IDLE'] and suite.plans == []
    assert suite.odom[-1].pose.pose.position.x == pytest.approx(start, abs=1e-4)


def test_loading_cycle_prints_every_phase_and_a_summary_and_exits_0(tmp_path):
    result = subprocess.run(
        PYTHON + ['umlm_ros.tools.loading_cycle', '--real-time-factor', RATE, '--release',
                  '--bag-dir', str(tmp_path / 'bags'), '--ros-args', *WATCHDOG],
        capture_output=True, text=True, timeout=180)
    assert result.returncode == 0, result.stdout + result.stderr
    lines = result.stdout.splitlines()
    # The cycle is recorded: every phase it printed, and the one target, are in the bag.
    bag, = (tmp_path / 'bags').iterdir()
    assert f'loading_cycle: recording to {bag}' in lines
    from rosbags.highlevel import AnyReader

    from umlm_ros.nodes.bag_storage import jazzy_typestore

    with AnyReader([bag], default_typestore=jazzy_typestore()) as reader:
        phase = [c for c in reader.connections if c.topic == '/umlm/phase']
        recorded = [reader.deserialize(raw, 'std_msgs/msg/String').data
                    for _, _, raw in reader.messages(connections=phase)]
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert recorded == [*CYCLE_NAMES, *RELEASE_NAMES]
    assert counts['/umlm/target_pose'] == 1 and counts['/umlm/plan'] == 1
    for name in [*CYCLE_NAMES, *RELEASE_NAMES]:
        assert any(line.endswith(f'] {name}') for line in lines), (name, result.stdout)
    assert 'summary' in lines
    lift = next(line for line in lines if 'lift height' in line)
    assert float(lift.split(':')[1].split()[0]) >= 50.0
    assert result.stdout.rstrip().endswith('loading_cycle: the object was loaded and released')


def test_loading_cycle_fails_with_the_reason_for_a_bad_argument():
    result = subprocess.run(PYTHON + ['umlm_ros.tools.loading_cycle', '--object', 'cube'],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and 'cube' in result.stderr
