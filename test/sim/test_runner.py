"""SimulationRunner without ROS: requests, pacing, pause, reset, divergence, counters."""

import math
import threading
import time

import pytest

from umlm_ros.model.commands import MotorCommand
from umlm_ros.sim.runner import SimulationRunner
from umlm_ros.sim.scene import UMLMScene

WAIT_S = 10.0


@pytest.fixture(scope="module")
def scene_factory():
    # One compiled model for the module: building the MJCF takes about a second.
    template = UMLMScene.from_parameters()

    def make():
        template.reset()
        return template

    return make


class Recorder:
    """Collects what the runner reports, thread-safely."""

    def __init__(self):
        self.stamps = []
        self.messages = []
        self.failures = []
        self.lock = threading.Lock()

    def on_state(self, stamp):
        with self.lock:
            self.stamps.append(stamp)

    def report(self, kind, text):
        with self.lock:
            self.messages.append((kind, text))

    def wait_for(self, condition, timeout=WAIT_S):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                if condition(self):
                    return True
            time.sleep(0.005)
        return False


@pytest.fixture
def run(scene_factory):
    made = []

    def start(real_time_factor=0.0, steps_per_state=20, **kwargs):
        recorder = Recorder()
        runner = SimulationRunner(
            scene_factory(), steps_per_state=steps_per_state, real_time_factor=real_time_factor,
            on_state=recorder.on_state, warn=recorder.report, error=recorder.report,
            on_failure=recorder.failures.append, **kwargs)
        runner.start()
        made.append(runner)
        return runner, recorder

    yield start
    for runner in made:
        runner.stop()


def test_state_callbacks_come_every_period_with_increasing_stamps(run):
    runner, recorder = run(steps_per_state=20)  # 20 steps of 0.5 ms: every 10 ms
    assert recorder.wait_for(lambda r: len(r.stamps) >= 50)
    runner.stop()
    stamps = recorder.stamps
    assert stamps[0] == 0
    assert all(b - a == 10_000_000 for a, b in zip(stamps, stamps[1:], strict=False))
    done = runner.throughput()
    assert done.simulated == pytest.approx(stamps[-1] / 1e9, abs=0.011)
    assert done.stepping > 0.0 and done.capacity > 0.0


def test_requests_are_applied_in_order_and_answered(run):
    runner, _ = run()
    seen = []
    requests = [runner.post(lambda i=i: seen.append(i) or f"request {i}") for i in range(20)]
    assert all(request.wait(WAIT_S) for request in requests)
    assert seen == list(range(20))
    assert [request.message for request in requests] == [f"request {i}" for i in range(20)]
    assert all(request.success for request in requests)


def test_a_failing_request_is_answered_with_its_error_and_the_thread_goes_on(run):
    runner, recorder = run()

    def bad():
        raise ValueError("no such thing")

    request = runner.post(bad)
    assert request.wait(WAIT_S)
    assert not request.success and request.message == "ValueError: no such thing"
    assert ("request", "request failed: ValueError: no such thing") in recorder.messages
    assert runner.running and runner.command_vehicle(0.1).wait(WAIT_S)


def test_motor_commands_reach_the_scene(run):
    runner, _ = run()
    assert runner.command_motor(MotorCommand(position=2.0, velocity=1.0, effort=30.0)).wait(
        WAIT_S)
    assert runner.motor_target == 2.0 and runner.motor_torque_limit == 30.0
    assert runner.command_vehicle(0.3).wait(WAIT_S)
    assert runner.vehicle_command == pytest.approx(0.3)


def test_real_time_factor_paces_the_simulation(run):
    runner, recorder = run(real_time_factor=2.0)
    assert recorder.wait_for(lambda r: len(r.stamps) >= 2)
    start_wall, start_sim = time.monotonic(), runner.sim_time_ns()
    time.sleep(1.0)
    ratio = (runner.sim_time_ns() - start_sim) / 1e9 / (time.monotonic() - start_wall)
    assert ratio == pytest.approx(2.0, rel=0.2)
    runner.set_real_time_factor(0.0)
    start_wall, start_sim = time.monotonic(), runner.sim_time_ns()
    time.sleep(0.5)
    assert (runner.sim_time_ns() - start_sim) / 1e9 > 2.5 * (time.monotonic() - start_wall)


def test_pause_stops_time_and_resume_goes_on(run):
    runner, recorder = run()
    paused = runner.set_paused(True)
    assert paused.wait(WAIT_S) and paused.message.startswith("paused")
    stopped_at = runner.sim_time_ns()
    count = len(recorder.stamps)
    time.sleep(0.2)
    assert runner.sim_time_ns() == stopped_at and len(recorder.stamps) == count
    again = runner.set_paused(True)
    assert again.wait(WAIT_S) and again.message.startswith("already paused")
    assert runner.set_paused(False).wait(WAIT_S)
    assert recorder.wait_for(lambda r: r.stamps[-1] > stopped_at)


def test_reset_keeps_the_clock_running(run):
    runner, recorder = run()
    assert runner.command_motor(MotorCommand(position=2.0, velocity=2.0)).wait(WAIT_S)
    assert recorder.wait_for(lambda r: r.stamps[-1] > 200_000_000)
    before = runner.sim_time_ns()
    reset = runner.reset()
    assert reset.wait(WAIT_S) and reset.message.startswith("reset to the initial keyframe")
    assert runner.last_reset_ns >= before
    assert runner.motor_target == pytest.approx(math.radians(60.0))
    assert recorder.wait_for(lambda r: r.stamps[-1] > runner.last_reset_ns)
    assert all(b > a for a, b in zip(recorder.stamps, recorder.stamps[1:], strict=False))


def test_a_divergence_resets_pauses_and_reports(run):
    runner, recorder = run()

    def poison():
        runner.scene.command_motor(position=math.radians(90.0))
        runner.scene.data.qvel[:] = math.nan

    assert runner.post(poison).wait(WAIT_S)
    assert recorder.wait_for(lambda r: any(kind == "diverged" for kind, _ in r.messages))
    assert runner.paused and runner.failure is None and runner.running
    assert runner.motor_target == pytest.approx(math.radians(60.0))
    assert runner.set_paused(False).wait(WAIT_S)


def test_a_failure_in_the_state_callback_ends_the_thread_and_is_reported(scene_factory):
    failures = []

    def broken(_stamp):
        raise RuntimeError("publisher gone")

    runner = SimulationRunner(scene_factory(), steps_per_state=10, real_time_factor=0.0,
                              on_state=broken, on_failure=failures.append)
    runner.start()
    deadline = time.monotonic() + WAIT_S
    while runner.running and time.monotonic() < deadline:
        time.sleep(0.01)
    assert not runner.running
    assert isinstance(runner.failure, RuntimeError) and failures == [runner.failure]
    late = runner.post(lambda: None)
    assert not late.wait(0.1)  # nobody will apply it: a service must check `running` first
    runner.stop()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"steps_per_state": 0}, "steps_per_state = 0"),
        ({"real_time_factor": -1.0}, "real_time_factor = -1.0"),
        ({"real_time_factor": math.nan}, "real_time_factor = nan"),
        ({"cmd_vel_timeout": 0.0}, "cmd_vel_timeout = 0.0"),
        ({"cmd_vel_timeout": math.inf}, "cmd_vel_timeout = inf"),
    ],
)
def test_bad_arguments_are_refused_by_name(scene_factory, kwargs, message):
    arguments = {"steps_per_state": 10, "real_time_factor": 0.0} | kwargs
    with pytest.raises(ValueError, match=message):
        SimulationRunner(scene_factory(), **arguments)


def test_a_moving_vehicle_stops_on_its_own_after_cmd_vel_timeout_of_sim_time(run):
    runner, recorder = run(steps_per_state=20, cmd_vel_timeout=0.3)
    assert runner.set_paused(True).wait(WAIT_S)  # the commands land at a known sim time
    assert runner.command_vehicle(0.2).wait(WAIT_S)
    assert runner.command_motor(MotorCommand(position=2.0)).wait(WAIT_S)
    commanded_at = runner.sim_time_ns()
    assert runner.set_paused(False).wait(WAIT_S)
    assert recorder.wait_for(lambda r: runner.vehicle_timeouts)
    stopped_at, = runner.vehicle_timeouts
    # On the deadline to one time step, not at the end of a 10 ms block.
    assert stopped_at - commanded_at == pytest.approx(3e8, abs=runner.scene.timestep * 1e9)
    assert runner.vehicle_command == 0.0
    assert runner.motor_target == 2.0  # the motor holds its last target
    kind, text = next(item for item in recorder.messages if item[0] == 'cmd_vel_timeout')
    assert 'no vehicle command for 0.3 s of simulation time' in text
    assert f'(it was commanded 0.200 m/s at sim time {commanded_at / 1e9:.4f} s)' in text
    assert f'at sim time {stopped_at / 1e9:.4f} s; the motor holds' in text
    assert recorder.wait_for(lambda r: runner.sim_time_ns() >= stopped_at + 3e8)
    speed = runner.post(lambda: repr(runner.scene.joint_velocities()['vehicle_x']))
    assert speed.wait(WAIT_S) and float(speed.message) == pytest.approx(0.0, abs=1e-3)
    assert len(runner.vehicle_timeouts) == 1  # a stopped vehicle has nothing to time out


def test_commands_in_time_keep_the_vehicle_moving_and_a_stop_needs_no_timeout(run):
    runner, recorder = run(steps_per_state=20, cmd_vel_timeout=0.3)
    for _ in range(6):  # every 0.1 s of sim time for 0.6 s: twice the timeout
        start = runner.sim_time_ns()
        assert runner.command_vehicle(0.2).wait(WAIT_S)
        assert recorder.wait_for(lambda r, start=start: runner.sim_time_ns() >= start + 1e8)
    assert runner.vehicle_timeouts == [] and runner.vehicle_command == pytest.approx(0.2)
    assert runner.command_vehicle(0.0).wait(WAIT_S)
    later = runner.sim_time_ns()
    assert recorder.wait_for(lambda r: runner.sim_time_ns() >= later + 6e8)
    assert runner.vehicle_timeouts == [] and runner.vehicle_command == 0.0
    assert not any(kind == 'cmd_vel_timeout' for kind, _ in recorder.messages)


def test_the_command_timeout_runs_on_simulation_time_so_a_pause_does_not_stop_the_vehicle(run):
    runner, recorder = run(steps_per_state=20, cmd_vel_timeout=0.3)
    assert runner.set_paused(True).wait(WAIT_S)
    assert runner.command_vehicle(0.2).wait(WAIT_S)
    time.sleep(0.5)  # wall time: beyond the timeout
    assert runner.vehicle_timeouts == [] and runner.vehicle_command == pytest.approx(0.2)
    resumed_at = runner.sim_time_ns()
    assert runner.set_paused(False).wait(WAIT_S)
    assert recorder.wait_for(lambda r: runner.vehicle_timeouts)
    assert runner.vehicle_timeouts[0] - resumed_at == pytest.approx(3e8, abs=1e6)


def test_a_reset_clears_the_command_timeout(run):
    runner, recorder = run(steps_per_state=20, cmd_vel_timeout=0.3)
    assert runner.command_vehicle(0.2).wait(WAIT_S)
    assert runner.reset().wait(WAIT_S)
    assert runner.vehicle_command == 0.0
    reset_at = runner.sim_time_ns()
    assert recorder.wait_for(lambda r: runner.sim_time_ns() >= reset_at + 6e8)
    assert runner.vehicle_timeouts == []
