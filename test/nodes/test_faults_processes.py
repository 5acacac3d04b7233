"""Faults of the node suite as separate processes, started and killed (issue 10).

The suite of test_suite_processes.py (its Suite harness, RATE and WATCHDOG): one process per
node, a probe in this process that watches and talks to them. Here the processes are killed
and started again mid-cycle:

- the simulator killed in GRASP: the watchdog's FAULT, the vehicle stopped, the motor held;
  a new simulator, ``reset_fault``, and a new cycle runs to the end;
- the planner restarted in DESCEND and the estimator killed in LIFT: the cycle goes on to
  HOLD undisturbed, degraded without the estimate; the estimator started again is used again;
  then the object taken out of the gripper in HOLD is a FAULT that says so.

The recorder's SIGTERM (a closed bag with its metadata) and SIGKILL (an MCAP readable up to its
last chunk, and recovered) are test_bag_recorder_process.py's
``test_the_composed_suite_at_its_rates_is_recorded_without_a_drop`` and
``test_a_killed_recording_keeps_its_complete_chunks_and_is_recovered``.
"""

import re
import subprocess
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Twist
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from test_suite_processes import (  # noqa: F401 - run_suite is a fixture
    CYCLE_NAMES,
    LISTEN,
    RELEASE_NAMES,
    WATCHDOG,
    run_suite,
    separate_processes,
)

from umlm_ros.model.phases import PhaseSettings

pytestmark = pytest.mark.slow

SIM, PLANNER, ESTIMATOR, MANAGER = range(4)  # separate_processes' order
WATCHDOG_TIMEOUT_S = float(WATCHDOG[1].split(':=')[1])
SETTINGS = PhaseSettings()


class Watch:
    """What the probe hears besides the Suite's own: commands, joint states, diagnostics."""

    def __init__(self, suite):
        probe = suite.probe
        self.cmd_vel, self.motor, self.joints, self.status, self.planner = [], [], [], [], []
        self.fingers = []  # force_estimator's left finger statuses
        probe.create_subscription(Twist, '/umlm/cmd_vel', self.cmd_vel.append, 10)
        probe.create_subscription(JointState, '/umlm/motor_command', self.motor.append, 10)
        # Deep too: a restarted simulator at real_time_factor 3 passes the killed one's last
        # stamp within about 2 s of wall time, and a probe starved that long under load must
        # still have its first, earlier-stamped joint states.
        probe.create_subscription(JointState, '/umlm/joint_states', self.joints.append, 1000)
        probe.create_subscription(String, '/umlm/planner/status',
                                  lambda msg: self.planner.append(msg.data), LISTEN)
        # Deep: /diagnostics carries every node's statuses, and a probe that falls behind under
        # load must not lose the one it waits for (a full run lost the restarted estimator's
        # for 60 s behind a depth of 10).
        probe.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, 1000)

    def _on_diagnostics(self, msg):
        for status in msg.status:
            if status.name.endswith('phase_manager: phase'):
                values = {item.key: item.value for item in status.values}
                self.status.append((time.monotonic(), status.level, status.message, values))
            elif status.name.endswith('force_estimator: left finger'):
                values = {item.key: item.value for item in status.values}
                self.fingers.append((time.monotonic(), status.level, status.message, values))


def kill(suite, index):
    """SIGKILL the process started as ``index``; return its command line and its output."""
    process = suite.started[index]
    process.kill()
    output, _ = process.communicate(timeout=20)
    suite.processes.remove(process)
    return process.args, output


def restart(suite, index, command):
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               text=True)
    suite.processes.append(process)
    suite.started[index] = process
    return process


def start_suite(run_suite):  # noqa: F811 - the fixture, passed on
    suite = run_suite(separate_processes('sphere'))
    suite.started = list(suite.processes)
    return suite, Watch(suite)


def close_cleanly(suite):
    for code, output in suite.close():
        assert code == 0, output
        assert 'Traceback' not in output, output
    suite.processes = []


def test_a_simulator_killed_mid_grasp_trips_the_watchdog_and_a_restarted_one_runs_a_cycle(
        run_suite):  # noqa: F811
    suite, watch = start_suite(run_suite)
    suite.send_target()
    suite.spin_until(lambda: 'GRASP' in suite.phases, what='GRASP')
    suite.spin_for(0.3)  # the slider travelling
    assert suite.phases[-1] == 'GRASP'
    sim_command, _ = kill(suite, SIM)
    killed_at = time.monotonic()
    cmd_vel_before, motor_before = len(watch.cmd_vel), len(watch.motor)
    suite.spin_until(lambda: suite.phases[-1] == 'FAULT', what='FAULT after the kill')
    to_fault = time.monotonic() - killed_at
    # Everything the killed simulator sent has arrived by now (reliable, and 3 s ago).
    theta1 = [msg.position[list(msg.name).index('theta1')] for msg in watch.joints]
    suite.spin_until(lambda: any(level == DiagnosticStatus.ERROR for _, level, _, _ in
                                 watch.status), what='the FAULT on /diagnostics')
    _, _, message, values = next(s for s in watch.status if s[1] == DiagnosticStatus.ERROR)
    assert message.startswith('FAULT: watchdog: no joint_states for'), message
    silent = float(message.split('for ')[1].split(' s')[0])
    # FAULT once the silence passes watchdog_timeout, not before, and promptly after (its timer
    # looks every 50 ms; a generous bound for a loaded machine).
    # The message rounds the silence to 0.01 s: 3.001 s reads 3.00.
    assert WATCHDOG_TIMEOUT_S <= silent < WATCHDOG_TIMEOUT_S + 1.0, message
    assert to_fault > WATCHDOG_TIMEOUT_S - 0.1, to_fault
    print(f'simulator killed in GRASP: FAULT {to_fault:.2f} s later ({message})')
    # The vehicle stopped and the motor holding where it was.
    suite.spin_until(lambda: len(watch.cmd_vel) > cmd_vel_before
                     and len(watch.motor) > motor_before, what='the commands of FAULT')
    assert watch.cmd_vel[-1].linear.x == 0.0
    hold = watch.motor[-1]
    # The last theta1 phase_manager measured. A SIGKILL can cut the simulator between its writes
    # to two readers, so phase_manager may have one or two samples more than this watch (a CI
    # run held at the sample after the watch's last): measured values move one step per sample.
    step = max(abs(a - b) for a, b in zip(theta1[-4:-1], theta1[-3:], strict=True))
    assert (hold.position[0] in theta1[-3:]
            or abs(hold.position[0] - theta1[-1]) <= 2 * step + 1e-9), (hold.position[0],
                                                                        theta1[-3:])
    assert (hold.velocity[0], hold.effort[0]) == (SETTINGS.hold_speed, SETTINGS.hold_torque)

    # A new simulator: its clock starts again; reset_fault, then a new cycle to the end.
    heard_before_restart = len(watch.joints)
    restart(suite, SIM, sim_command)
    # Every joint state heard since then is the new simulator's: the killed one's all arrived
    # before the FAULT, seconds ago. (Not told by its stamps, although its clock starts again:
    # at real_time_factor 3 it passes the killed one's last stamp before this probe may have
    # discovered it, and volatile joint states from before the match never arrive; a fresh
    # clone's run failed that way. The phase manager's 'joint_states restarted' is checked
    # at the end.)
    suite.spin_until(lambda: len(watch.joints) > heard_before_restart,
                     what='joint_states of the new simulator')
    suite.spin_for(0.5)
    assert suite.phases[-1] == 'FAULT'
    # The phase manager has the new simulator too (it may discover it later than the probe):
    # until then reset_fault is refused, as the watchdog would trip again at once.
    restarted_at = time.monotonic()
    suite.spin_until(lambda: any(
        at > restarted_at and float(values['joint_states'].split()[0]) < 1.0
        for at, _, _, values in watch.status), what='the phase manager hearing the new one')
    answer = suite.call('/umlm/reset_fault')
    assert answer.success, answer.message
    suite.spin_until(lambda: suite.phases[-1] == 'IDLE', what='IDLE after reset_fault')
    mark = len(suite.phases) - 1
    suite.poses.clear()
    suite.send_target()
    suite.spin_until(lambda: suite.phases[-1] == 'HOLD', what='HOLD on the new simulator')
    assert suite.call('/umlm/release').success
    suite.spin_until(lambda: suite.phases[-3:] == RELEASE_NAMES, what='RETRACT to IDLE')
    assert suite.phases[mark:] == CYCLE_NAMES + RELEASE_NAMES, suite.phases
    outputs = [output for _, output in suite.close()]
    suite.processes = []
    manager = next(output for output in outputs if 'phase_manager' in output)
    assert 'joint_states restarted' in manager, manager


def test_restarted_planner_and_estimator_leave_the_cycle_undisturbed_and_a_drop_faults(
        run_suite):  # noqa: F811
    suite, watch = start_suite(run_suite)
    suite.send_target()
    target = suite.poses[-1]
    suite.spin_until(lambda: 'DESCEND' in suite.phases, what='DESCEND')
    # The planner killed and started again mid-cycle; it plans the same target once more.
    planner_command, _ = kill(suite, PLANNER)
    restart(suite, PLANNER, planner_command)
    suite.spin_until(lambda: sum(line.startswith('ready:') for line in watch.planner) >= 2
                     and suite.target.get_subscription_count() >= 1, what='the new planner')
    plans = len(suite.plans)
    suite.target.publish(target)
    suite.spin_until(lambda: len(suite.plans) > plans, what='the new plan')
    assert suite.phases[-1] not in ('IDLE', 'FAULT'), suite.phases
    # The estimator killed in LIFT: the kinematic guards alone take the cycle to HOLD.
    suite.spin_until(lambda: 'LIFT' in suite.phases, what='LIFT')
    estimator_command, _ = kill(suite, ESTIMATOR)
    killed_at = time.monotonic()
    suite.spin_until(lambda: 'HOLD' in suite.phases, what='HOLD without the estimator')

    def degraded_after(moment):
        return [s for s in watch.status if s[0] > moment and s[1] == DiagnosticStatus.WARN]

    suite.spin_until(lambda: degraded_after(killed_at), what='degraded on /diagnostics')
    at, _, message, values = degraded_after(killed_at)[0]
    assert 'degraded: no force estimate, kinematic guards alone' in message, message
    assert values['phase'] in ('LIFT', 'HOLD') and values['force_estimate'] == 'absent'
    assert values['grasp_force'] == 'none'
    print(f'estimator killed in LIFT: degraded on /diagnostics {at - killed_at:.2f} s later '
          f'({values["phase"]})')
    assert suite.phases == CYCLE_NAMES  # nothing else happened: no FAULT, no second cycle
    # The estimator started again in HOLD has not seen the slider reach its stop: the input
    # torque is unknown there, so it says so and publishes no estimate (before, it began from
    # tau1 = 0 and the cycle used about 64 N against 97 N simulated); the cycle stays
    # degraded, on the kinematic guards.
    restarted_at = time.monotonic()
    restart(suite, ESTIMATOR, estimator_command)

    def not_observed():
        return [s for s in watch.fingers if s[0] > restarted_at
                and s[2].startswith('input torque unknown: lock not observed')]

    def used_again():
        return [s for s in watch.status if s[0] > restarted_at and s[1] == DiagnosticStatus.OK
                and s[3].get('force_estimate') == 'available']

    suite.spin_until(not_observed, what="the restarted estimator's 'lock not observed'")
    at, level, message, values = not_observed()[0]
    print(f'estimator restarted in HOLD: {message} ({at - restarted_at:.2f} s later)')
    assert level == DiagnosticStatus.WARN and values['input_torque_source'] == 'unknown'
    suite.spin_for(1.0)
    assert not used_again(), used_again()[0]
    assert suite.phases == CYCLE_NAMES
    # The object taken out of the gripper in HOLD: FAULT with the reason.
    answer = suite.call('/umlm/sim/drop_object')
    assert answer.success, answer.message
    dropped_at = time.monotonic()
    suite.spin_until(lambda: suite.phases[-1] == 'FAULT', what='FAULT after the drop')
    print(f'object dropped in HOLD: FAULT {time.monotonic() - dropped_at:.2f} s later')
    suite.spin_until(lambda: any(s[1] == DiagnosticStatus.ERROR for s in watch.status),
                     what='the FAULT on /diagnostics')
    _, _, message, values = next(s for s in watch.status if s[1] == DiagnosticStatus.ERROR)
    assert message.startswith('FAULT: object lost: '), message
    print(message)
    assert suite.phases == [*CYCLE_NAMES, 'FAULT']
    assert len(suite.plans) > plans  # the restarted planner's plan came mid-cycle, ignored
    outputs = [output for _, output in suite.close()]
    suite.processes = []
    manager = next(output for output in outputs if 'phase_manager' in output)
    assert re.search(r'plan ignored \(.*\): the phase is', manager), manager
