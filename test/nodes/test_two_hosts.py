"""Two hosts on one machine: the simulator on the "vehicle", the suite on the "control" host.

Two network namespaces joined by a veth pair stand for the two computers and the vehicle's
network (addresses on one /24, a loopback in each). hardware_sim runs alone in the vehicle's
namespace; bringup without the simulator (``--no-sim``, with the recorder where the test
wants it) and a probe in the control host's. Nothing but DDS over the veth link joins them:
the namespaces share no loopback, and Fast DDS's shared-memory transport does not carry the
data across them (taking the link down stops every message; checked by the link test). No
process starts before both ends of the link are RUNNING: one that did never met the other host.

Discovery both ways Jazzy offers: ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` (multicast over
the link; the veth pair passes 239.255.0.1 with no route), and ``LOCALHOST`` with
``ROS_STATIC_PEERS`` set to the other host (unicast only: with ``LOCALHOST`` alone the hosts
do not find each other; ``OFF`` would ignore the static peers, as the ROS docs say). And a
Fast DDS discovery server on the control host (the wheel's ``fast-discovery-server``), with
``ROS_DISCOVERY_SERVER`` and ``SYSTEM_DEFAULT`` on both, and ``ROS_SUPER_CLIENT`` on the
control host, whose recorder must learn of every topic.

The test process stays in the machine's namespace and cannot reach DDS in the others: it talks
to ``two_hosts_probe.py`` in a namespace through its standard streams. Needs root (``ip netns
add``); skipped with the reason where the namespaces cannot be made. The namespaces have
names unique to this test session and are deleted after the module, also on a failure.
"""

import json
import os
import queue
import re
import shutil
import signal
import site
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader
from test_suite_processes import CYCLE_NAMES, RELEASE_NAMES, moved_placement

from umlm_ros.nodes import force_estimator, hardware_sim, phase_manager, vehicle_arm_planner
from umlm_ros.nodes.bag_storage import jazzy_typestore

PYTHON = [sys.executable, '-X', 'faulthandler']
PROBE = Path(__file__).with_name('two_hosts_probe.py')
WAIT_S = 90.0
RATE = '3.0'  # real_time_factor, as in test_suite_processes.py
WATCHDOG_S = 3.0  # as in test_suite_processes.py: a starved child must not end the cycle
LINK_WATCHDOG_S = 1.0  # the link test: FAULT within its 2 s outage
OUTAGE_S = 2.0
RECORDER_CATCH_UP_S = 1.0  # wall time the recorder gets for the last phase before SIGINT
CMD_VEL_TIMEOUT_S = 0.5  # hardware_sim's default
SUBNET = '10.231.0'
MODES = ('subnet', 'static_peers', 'discovery_server')
DISCOVERY_PORT = 11811
# The Fast DDS wheel's discovery server; its binary does not find the wheels' libraries alone.
DISCOVERY_SERVER = Path(sys.executable).parent / 'fast-discovery-server'
WHEEL_LIBRARIES = [Path(sys.prefix) / 'lib', *(
    Path(path) / 'ros_fastrtps.libs' for path in site.getsitepackages())]

pytestmark = pytest.mark.slow


# ---------------------------------------------------------------------- the two hosts
def ip(*args):
    return subprocess.run(['ip', *args], capture_output=True, text=True, timeout=30)


@dataclass
class Host:
    netns: str
    device: str
    address: str


@dataclass
class TwoHosts:
    vehicle: Host
    control: Host

    def link(self, up):
        """Take the link down (both ends lose the carrier) or bring it back up."""
        state = 'up' if up else 'down'
        result = ip('-n', self.vehicle.netns, 'link', 'set', self.vehicle.device, state)
        assert result.returncode == 0, result.stderr

    def env(self, host, mode):
        """The child's environment on ``host``: the session's domain, this discovery mode."""
        env = dict(os.environ)
        env.pop('ROS_STATIC_PEERS', None)
        env.pop('ROS_DISCOVERY_SERVER', None)
        env.pop('ROS_SUPER_CLIENT', None)
        if mode == 'subnet':
            env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SUBNET'
        elif mode == 'discovery_server':
            env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SYSTEM_DEFAULT'
            env['ROS_DISCOVERY_SERVER'] = f'{self.control.address}:{DISCOVERY_PORT}'
            if host is self.control:
                # A plain client learns only of the topics it uses itself: the recorder would
                # miss sim/contact_wrench/*, which nothing on the control host reads.
                env['ROS_SUPER_CLIENT'] = 'TRUE'
        else:
            other = self.control if host is self.vehicle else self.vehicle
            env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
            env['ROS_STATIC_PEERS'] = other.address
        return env

    def command(self, host, args):
        return ['ip', 'netns', 'exec', host.netns, *args]

    def wait_until_running(self, timeout=10.0):
        """Wait until both ends of the link are RUNNING (``ip link``: "state UP").

        The kernel marks the end of a veth pair brought up last as operational (RUNNING) up to
        a second later (its link watch). Fast DDS lists the interfaces once, when a
        participant is created, and leaves out those not RUNNING: a process that started in
        that second stayed on the loopback for its whole life (no multicast group joined on
        the link, no locator on it) and never met the other host (SUBNET and static peers checked).
        """
        deadline = time.monotonic() + timeout
        for host in (self.vehicle, self.control):
            while True:
                result = ip('-n', host.netns, '-o', 'link', 'show', 'dev', host.device)
                if re.search(r'\bstate UP\b', result.stdout):
                    break
                assert time.monotonic() < deadline, \
                    f'{host.device} on {host.netns} not RUNNING within {timeout} s: ' \
                    f'{result.stdout} {result.stderr}'
                time.sleep(0.05)


@pytest.fixture(scope='module')
def hosts():
    if os.geteuid() != 0:
        pytest.skip('network namespaces need root (ip netns add)')
    if shutil.which('ip') is None:
        pytest.skip('the ip tool (iproute2) is not installed')
    tag = f'{os.getpid() % 100000}'
    vehicle = Host(f'umlm{tag}veh', f'umv{tag}', f'{SUBNET}.1')
    control = Host(f'umlm{tag}ctl', f'umc{tag}', f'{SUBNET}.2')
    made = []
    try:
        for host in (vehicle, control):
            result = ip('netns', 'add', host.netns)
            if result.returncode != 0:
                pytest.skip(f'cannot create a network namespace: {result.stderr.strip()}')
            made.append(host.netns)
        steps = [
            ('link', 'add', vehicle.device, 'netns', vehicle.netns, 'type', 'veth', 'peer',
             'name', control.device, 'netns', control.netns),
            *[step for host in (vehicle, control) for step in (
                ('-n', host.netns, 'addr', 'add', f'{host.address}/24', 'dev', host.device),
                ('-n', host.netns, 'link', 'set', 'lo', 'up'),
                ('-n', host.netns, 'link', 'set', host.device, 'up'),
            )],
        ]
        for step in steps:
            result = ip(*step)
            if result.returncode != 0:
                pytest.skip(f'cannot set up the veth link (ip {" ".join(step)}): '
                            f'{result.stderr.strip()}')
        two_hosts = TwoHosts(vehicle, control)
        two_hosts.wait_until_running()
        yield two_hosts
    finally:
        for name in made:
            ip('netns', 'delete', name)  # its end of the veth pair goes with it


# ---------------------------------------------------------------------- processes
class Probe:
    """two_hosts_probe.py on one host: commands in, JSON events out."""

    def __init__(self, command, env):
        self.process = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                        stderr=subprocess.STDOUT, text=True, env=env,
                                        bufsize=1)
        self.events, self.other = [], []
        self._queue = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.process.stdout:
            try:
                self._queue.put(json.loads(line))
            except json.JSONDecodeError:
                self.other.append(line)

    def send(self, line):
        self.process.stdin.write(line + '\n')
        self.process.stdin.flush()

    def wait_until(self, condition, suite, timeout=WAIT_S, what='the condition'):
        """Collect events until ``condition(events)``; return the newest event then."""
        deadline = time.monotonic() + timeout
        while not condition(self.events):
            assert time.monotonic() < deadline, \
                f'no {what} within {timeout} s: {self.events[-20:]} {self.other[-20:]}\n' \
                f'{suite.tails()}'
            suite.check_alive(what)
            try:
                self.events.append(self._queue.get(timeout=0.05))
            except queue.Empty:
                pass
        return self.events[-1] if self.events else None

    def wait_for(self, event, suite, timeout=WAIT_S, what=None, **values):
        """Return the first ``event`` from now whose fields have ``values``."""
        start = len(self.events)

        def seen(events):
            return any(item['event'] == event and all(item.get(k) == v for k, v in
                                                      values.items())
                       for item in events[start:])

        self.wait_until(seen, suite, timeout, what or f'{event} {values or ""}')
        return next(item for item in self.events[start:] if item['event'] == event and all(
            item.get(k) == v for k, v in values.items()))

    def phases(self):
        return [item['phase'] for item in self.events if item['event'] == 'phase']

    def close(self):
        if self.process.poll() is None:
            try:
                self.send('quit')
                self.process.wait(timeout=10)
            except (BrokenPipeError, subprocess.TimeoutExpired):
                self.process.kill()
                self.process.wait()


class Suite:
    """Child processes on the two hosts; their output goes to files in tmp_path."""

    def __init__(self, hosts, mode, tmp_path):
        self.hosts, self.mode, self.tmp_path = hosts, mode, tmp_path
        self.processes, self.probes = {}, []

    def start(self, name, host, args, env=None):
        log = (self.tmp_path / f'{name}.log').open('w')
        self.processes[name] = (subprocess.Popen(
            self.hosts.command(host, PYTHON + args if env is None else args), stdout=log,
            stderr=subprocess.STDOUT, env=env or self.hosts.env(host, self.mode)), log)

    def start_discovery_server(self):
        """The Fast DDS discovery server on the control host, once it says it runs."""
        if not DISCOVERY_SERVER.exists():
            pytest.skip(f'no Fast DDS discovery server at {DISCOVERY_SERVER}')
        libraries = os.pathsep.join(str(path) for path in WHEEL_LIBRARIES if path.is_dir())
        self.start('discovery_server', self.hosts.control, [
            str(DISCOVERY_SERVER), '-i', '0', '-l', self.hosts.control.address,
            '-p', str(DISCOVERY_PORT)], env=dict(os.environ, LD_LIBRARY_PATH=libraries))
        deadline = time.monotonic() + 30.0
        while 'Server is running' not in self.output('discovery_server'):
            self.check_alive('the discovery server')
            assert time.monotonic() < deadline, self.output('discovery_server')
            time.sleep(0.1)

    def probe(self, host, role, *args):
        probe = Probe(self.hosts.command(host, PYTHON + [str(PROBE), role, *args]),
                      self.hosts.env(host, self.mode))
        self.probes.append(probe)
        return probe

    def output(self, name):
        return (self.tmp_path / f'{name}.log').read_text()

    def tails(self, lines=15):
        """The last lines of every process's output (for a failure message)."""
        return '\n'.join(f'--- {name}:\n' + '\n'.join(self.output(name).splitlines()[-lines:])
                         for name in self.processes)

    def check_alive(self, what):
        for name, (process, _) in self.processes.items():
            assert process.poll() is None, \
                f'{name} ended ({process.returncode}) waiting for {what}: {self.output(name)}'

    def stop(self, name):
        """SIGINT one process; return its exit code and output."""
        process, log = self.processes.pop(name)
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
        log.close()
        return process.returncode, self.output(name)

    def close(self):
        for probe in self.probes:
            probe.close()
        for name in list(self.processes):
            self.stop(name)


@pytest.fixture
def suite_on(hosts, tmp_path):
    hosts.wait_until_running()  # the test before may have just brought the link back up
    made = []

    def start(mode):
        suite = Suite(hosts, mode, tmp_path)
        made.append(suite)
        return suite

    yield start
    hosts.link(up=True)  # whatever happened
    for suite in made:
        suite.close()


def control_suite(*extra):
    """bringup without the simulator, following the vehicle's /clock."""
    return ['-m', 'umlm_ros.nodes.bringup', '--no-sim', *extra, '--ros-args', '-p',
            'use_sim_time:=true', '-p', 'object:=sphere',
            '-r', 'force_estimator:target_pose:=sim/object_pose']


def suite_topics():
    """Every topic a node of the suite publishes or subscribes, as the bag names it."""
    names = set()
    for module in (hardware_sim, force_estimator, phase_manager, vehicle_arm_planner):
        for key, value in vars(module).items():
            if key.endswith('_TOPIC'):
                for name in ([value.format(name=f'{side}_{index}') for side in ('left', 'right')
                              for index in (1, 2, 3)] if '{name}' in value else [value]):
                    names.add(name if name.startswith('/') else f'/umlm/{name}')
    return names


# ---------------------------------------------------------------------- tests
@pytest.mark.parametrize('mode', MODES)
def test_the_loading_cycle_runs_across_the_link_and_the_control_host_records_it(
        suite_on, hosts, tmp_path, mode):
    suite = suite_on(mode)
    if mode == 'discovery_server':
        suite.start_discovery_server()
    suite.start('hardware_sim', hosts.vehicle, [
        '-m', 'umlm_ros.nodes.hardware_sim', '--ros-args', '-p', 'object:=sphere',
        '-p', f'real_time_factor:={RATE}'])
    suite.start('bringup', hosts.control, control_suite('--record') + [
        '-p', f'watchdog_timeout:={WATCHDOG_S}', '-p', f'output_dir:={tmp_path}',
        '-p', 'bag_name:=bag'])
    control = suite.probe(hosts.control, 'control', '2')  # the planner and the recorder
    control.wait_for('ready', suite, what='the suite up across the link')
    control.send('target')
    sent = control.wait_for('target_sent', suite)
    control.wait_for('phase', suite, phase='HOLD')
    held = control.events[-1]
    control.send('lift')
    assert control.wait_for('lift', suite)['rise'] >= 0.05
    control.send('call /umlm/release')
    answer = control.wait_for('answer', suite)
    assert answer['success'], answer
    control.wait_until(lambda events: control.phases()[-3:] == RELEASE_NAMES, suite,
                       what='RETRACT to IDLE')
    assert control.phases() == CYCLE_NAMES + RELEASE_NAMES
    print(f'{mode}: target to HOLD {held["wall"] - sent["wall"]:.2f} s wall, to IDLE '
          f'{control.events[-1]["wall"] - sent["wall"]:.2f} s')
    # The recorder takes the last phase on its own thread: from outside there is nothing to
    # wait on (loading_cycle, in process, waits for its count), so give it a moment.
    time.sleep(RECORDER_CATCH_UP_S)
    code, output = suite.stop('bringup')
    assert code == 0, output
    assert 'Traceback' not in output, output
    # The bag on the control host holds every topic of the suite, the simulator's too.
    with AnyReader([tmp_path / 'bag'], default_typestore=jazzy_typestore()) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        phase = [c for c in reader.connections if c.topic == '/umlm/phase']
        recorded = [reader.deserialize(raw, 'std_msgs/msg/String').data
                    for _, _, raw in reader.messages(connections=phase)]
    missing = {topic for topic in suite_topics() | {'/diagnostics'} if not counts.get(topic)}
    assert not missing, (missing, counts)
    assert recorded == CYCLE_NAMES + RELEASE_NAMES
    code, output = suite.stop('hardware_sim')
    assert code == 0 and 'Traceback' not in output, output
    assert 'cmd_vel timeout' not in output  # phase_manager kept the vehicle's commands coming


def sim_time_at(speeds, wall_ns):
    """The stamp (sim ns) of the last joint_states published before ``wall_ns`` (wall)."""
    return max(stamp for stamp, _, sent in speeds if sent <= wall_ns)


def test_a_lost_link_stops_the_vehicle_faults_the_control_side_and_a_new_cycle_runs_after(
        suite_on, hosts):
    suite = suite_on('static_peers')
    position, height = moved_placement('sphere')  # 0.3 m further: APPROACH drives
    suite.start('hardware_sim', hosts.vehicle, [
        '-m', 'umlm_ros.nodes.hardware_sim', '--ros-args', '-p', 'object:=sphere',
        '-p', f'real_time_factor:={RATE}', '-p', f'object_position:={position}',
        '-p', f'support_height:={height}'])
    vehicle = suite.probe(hosts.vehicle, 'vehicle')
    suite.start('bringup', hosts.control, control_suite() + [
        '-p', f'watchdog_timeout:={LINK_WATCHDOG_S}'])
    control = suite.probe(hosts.control, 'control', '1')
    control.wait_for('ready', suite, what='the suite up across the link')
    control.send('watch_motion')
    control.send('target')
    control.wait_for('moving', suite, what='the vehicle moving')
    down, down_wall_ns = time.monotonic(), time.time_ns()
    hosts.link(up=False)
    # `ip link set down` takes its time (tens of ms under load): the link is down for sure
    # once it has returned, and may carry messages until then.
    down_done_ns = time.time_ns()
    try:
        fault = control.wait_for('phase', suite, timeout=OUTAGE_S + 5.0, phase='FAULT')
        assert control.phases() == ['IDLE', 'APPROACH', 'FAULT']
        time.sleep(max(0.0, down + OUTAGE_S - time.monotonic()))
    finally:
        up, up_wall_ns = time.monotonic(), time.time_ns()  # just before: it is up at once
        hosts.link(up=True)
    control.send('watch_joint_states')
    back = control.wait_for('joint_states', suite, what='joint_states after the link is up')
    print(f'link down {up - down:.2f} s; FAULT {fault["wall"] - down:.2f} s after it went '
          f'down; joint_states back {back["wall"] - up:.2f} s after it came up')
    control.send('call /umlm/reset_fault')
    answer = control.wait_for('answer', suite)
    assert answer['success'], answer
    control.send('target')
    control.wait_for('phase', suite, phase='HOLD')
    assert control.phases() == ['IDLE', 'APPROACH', 'FAULT', *CYCLE_NAMES]
    vehicle.send('report')
    report = vehicle.wait_for('report', suite)
    code, output = suite.stop('hardware_sim')
    assert code == 0, output
    # The vehicle stopped on its own, cmd_vel_timeout after the last command it applied.
    stops = [tuple(float(value) for value in stop) for stop in re.findall(
        r'cmd_vel timeout: .*?commanded ([0-9.]+) m/s at sim time ([0-9.]+) s\)'
        r' at sim time ([0-9.]+) s', output)]
    # The stop of the outage: its last command came before the link went down, and the
    # vehicle stood until the link was back. (On a starved machine phase_manager can miss the
    # 0.17 s of wall time the timeout is at factor 3 during a cycle, and the vehicle stops
    # then too, as it must: test_the_loading_cycle_runs_... asserts none on a cycle.)
    speeds = report['speeds']
    link_lost = sim_time_at(speeds, down_wall_ns) / 1e9
    link_back = sim_time_at(speeds, up_wall_ns) / 1e9
    outage = [stop for stop in stops if stop[1] <= link_lost + 0.15 and stop[2] <= link_back
              and stop[2] >= link_lost]
    assert len(outage) == 1, output
    speed, commanded, stopped = outage[0]
    assert speed > 0.0  # it was moving on the last command it got
    assert stopped - commanded == pytest.approx(CMD_VEL_TIMEOUT_S, abs=1e-3)
    # No cmd_vel reached the vehicle's host while the link was down (the DDS reception times:
    # no shared memory or loopback joins the namespaces).
    during = [wall for wall, _ in report['cmd_vel'] if down_done_ns < wall < up_wall_ns]
    assert not during, ([(wall - down_wall_ns) / 1e9 for wall in during],
                        (down_done_ns - down_wall_ns) / 1e9, (up_wall_ns - down_wall_ns) / 1e9)
    print(f'vehicle stop {stopped - link_lost:.3f} s of sim time after the link went down, '
          f'{stopped - commanded:.3f} s after its last command ({speed:.3f} m/s)')
    # Within the timeout of the loss, but for the last command's way through the simulator's
    # executor (received before the loss, applied after it): 0.15 s of sim time is 50 ms.
    assert stopped - link_lost <= CMD_VEL_TIMEOUT_S + 0.15
    # And it stood still (the drive slows with 22 ms) until the link was back.
    after = [value for stamp, value, _ in speeds
             if stopped + 0.15 <= stamp / 1e9 <= link_back]
    assert after and max(abs(value) for value in after) < 2e-3
    code, output = suite.stop('bringup')
    assert code == 0, output
    # The first FAULT is the watchdog's (steady clock), as for a dead simulator.
    reasons = re.findall(r'phase FAULT: (.*)', output)
    assert reasons and reasons[0].startswith('watchdog: no joint_states for'), output
