"""Run a :class:`~umlm_ros.sim.scene.UMLMScene` on a thread of its own, paced or flat out (no ROS).

The ROS node ``hardware_sim`` is a thin adapter around :class:`SimulationRunner`: parameters,
topics and services there; the request queue, the pacing, pause and reset, divergence handling
and the throughput counters here, tested without rclpy (``test/sim/test_runner.py``).

Threading
---------
One *physics thread* owns the scene: it alone steps it, reads it and calls ``on_state`` (where
the node builds and publishes its messages). Other threads never touch the scene; they
:meth:`~SimulationRunner.post` a request, which the physics thread applies between two blocks
of at most ``max_block_s`` of simulation time, so commands land in a deterministic order and
MuJoCo is never entered from two threads. A request is done once it has been applied; its
``message`` then says what happened.

Why a thread rather than an executor timer: with ``real_time_factor`` 0 the physics must run
flat out. A timer would put the executor's own overhead into every block and would have to
bound its work by hand to keep services responsive. In a thread, ``mj_step`` releases the GIL,
so the executor thread wakes within microseconds of a message while the physics keeps one core
busy; there is no lock for the executor to wait on.

Pacing
------
With ``real_time_factor`` r > 0, before each block the thread waits until the wall clock has
caught up with ``t_sim / r`` since an anchor (set at start, on resume and when r changes), so
the simulation leads real time by at most one block. If it falls behind by more than
``MAX_LAG_S`` (r too high for the machine) it warns, re-anchors and does not try to catch up in
a burst. The waits are on an event that every request sets, so a pause or reset is served at
once even at a small r.

Time
----
:meth:`~SimulationRunner.sim_time_ns` keeps running across :meth:`~SimulationRunner.reset`
(the physics restarts from its keyframe, the clock never jumps back), so consumers of the
simulation time need no reset handling.

Command timeout
---------------
A vehicle commanded to move stops on its own when no vehicle command has come for
``cmd_vel_timeout`` of simulation time (as ros2_controllers' diff drive does with its
``cmd_vel_timeout``): whoever drives it may have died, or the link to it. The commanded speed
goes to 0 with a warning (``warn("cmd_vel_timeout", ...)``); the motor keeps its last target.
The block before the deadline is cut short so that the stop lands on the deadline, to one time
step, whatever ``max_block_s`` is. Simulation time, not wall time: a paused or slow simulation
does not time out, and the test is deterministic.
"""

from __future__ import annotations

import collections
import math
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass

from umlm_ros.model.commands import MotorCommand, MotorLimits
from umlm_ros.sim.errors import SimulationDivergedError
from umlm_ros.sim.scene import UMLMScene

MAX_BLOCK_S = 0.01  # longest stretch of sim time stepped between two looks at the queue, s
MAX_LAG_S = 0.5  # behind real time by more than this: warn and re-anchor the pacing, s
MAX_WAIT_S = 0.1  # longest single wait of the physics thread, s
CMD_VEL_TIMEOUT_S = 0.5  # a moving vehicle stops after this long without a command, sim s


def seconds_to_ns(seconds: float) -> int:
    """Round seconds to integer nanoseconds."""
    return int(round(seconds * 1e9))


# ---------------------------------------------------------------------- counters, requests
@dataclass(frozen=True)
class Throughput:
    """Simulated time and the wall time the physics thread spent on it, s."""

    simulated: float
    stepping: float  # in UMLMScene.step
    publishing: float  # in on_state: reading the scene, building and publishing messages

    @property
    def capacity(self) -> float:
        """Real-time factor the thread reaches flat out (simulated / busy wall time)."""
        busy = self.stepping + self.publishing
        return self.simulated / busy if busy > 0.0 else math.nan


class Request:
    """Work for the physics thread; ``done`` is set once it ran, with its answer."""

    def __init__(self, apply: Callable[[], str | None]) -> None:
        self.apply = apply
        self.done = threading.Event()
        self.success = False
        self.message = ""

    def wait(self, timeout: float) -> bool:
        """Wait until the request has been applied; return whether it was, in time."""
        return self.done.wait(timeout)


def _ignore(_kind: str, _text: str) -> None:
    pass


# ---------------------------------------------------------------------- the runner
class SimulationRunner:
    """A scene stepped on its own thread, with a request queue, pacing, pause and reset.

    Parameters
    ----------
    scene : UMLMScene
        The scene; from :meth:`start` on only the physics thread touches it.
    steps_per_state : int
        Time steps between two calls of ``on_state`` (the publish period).
    real_time_factor : float
        Simulated seconds per wall-clock second; 0: as fast as possible.
    on_state : callable(int), optional
        Called on the physics thread with the simulation time (ns) once at start and every
        ``steps_per_state`` steps: read the scene there (e.g. with ``SceneReadout``).
    warn, error : callable(kind, text), optional
        Where the runner reports a pacing shortfall (``warn``), a failed request or a
        divergence (``error``).
    on_failure : callable(BaseException), optional
        Called on the physics thread if it fails for good (an exception from ``on_state`` or
        the scene that is not a divergence); the thread then ends.
    max_block_s : float
        Longest stretch of simulation time stepped between two looks at the queue, s.
    cmd_vel_timeout : float, s
        A moving vehicle stops when no vehicle command came for this long (simulation time).
    """

    def __init__(
        self,
        scene: UMLMScene,
        *,
        steps_per_state: int,
        real_time_factor: float,
        on_state: Callable[[int], None] | None = None,
        warn: Callable[[str, str], None] = _ignore,
        error: Callable[[str, str], None] = _ignore,
        on_failure: Callable[[BaseException], None] | None = None,
        max_block_s: float = MAX_BLOCK_S,
        cmd_vel_timeout: float = CMD_VEL_TIMEOUT_S,
    ) -> None:
        if int(steps_per_state) != steps_per_state or steps_per_state < 1:
            raise ValueError(f"steps_per_state = {steps_per_state!r} must be an int >= 1")
        if not (math.isfinite(real_time_factor) and real_time_factor >= 0.0):
            raise ValueError(f"real_time_factor = {real_time_factor!r} must be >= 0")
        if not (math.isfinite(cmd_vel_timeout) and cmd_vel_timeout > 0.0):
            raise ValueError(f"cmd_vel_timeout = {cmd_vel_timeout!r} must be > 0 s")
        self.scene = scene
        low, high = scene.motor_range
        self.limits = MotorLimits(low, high, scene.peak_torque, scene.peak_speed,
                                  scene.vehicle_speed_limit)
        self._on_state = on_state or (lambda _stamp: None)
        self._warn = warn
        self._error = error
        self._on_failure = on_failure
        self._steps_per_state = int(steps_per_state)
        self._block_steps = max(1, min(self._steps_per_state,
                                       round(max_block_s / scene.timestep)))
        self._steps_left = self._steps_per_state
        self._real_time_factor = float(real_time_factor)
        self.cmd_vel_timeout = float(cmd_vel_timeout)
        self._timestep_ns = scene.timestep * 1e9
        self.failure: BaseException | None = None
        # Simulation times (ns) of the command timeouts that stopped the vehicle, in order.
        self.vehicle_timeouts: list[int] = []

        # Physics-thread state (touched by that thread only once it runs).
        self._time_offset_ns = 0
        self._vehicle_deadline_ns: int | None = None  # a moving vehicle stops then, sim ns
        self._vehicle_commanded_ns = 0  # sim time of the last vehicle command applied, ns
        self._paused = False
        self._anchor: tuple[float, int, float] | None = None
        self._stepped = 0
        self._wall_stepping = 0.0
        self._wall_publishing = 0.0
        self._requests: collections.deque[Request] = collections.deque()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="umlm_physics", daemon=True)

    # ------------------------------------------------------------------ life cycle
    def start(self) -> None:
        """Start the physics thread (once)."""
        if not self._thread.is_alive() and not self._stop.is_set():
            self._thread.start()

    @property
    def running(self) -> bool:
        """Whether the physics thread is alive."""
        return self._thread.is_alive()

    def stop(self, timeout: float = 5.0) -> None:
        """Stop the physics thread (idempotent); its pending requests are answered."""
        self._stop.set()
        self._wake.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout)

    # ------------------------------------------------------------------ read-outs
    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second in force (0: flat out)."""
        return self._real_time_factor

    def set_real_time_factor(self, factor: float) -> None:
        """Change the pacing; the thread re-anchors when it sees the new factor."""
        if not (math.isfinite(factor) and factor >= 0.0):
            raise ValueError(f"real_time_factor = {factor!r} must be >= 0")
        self._real_time_factor = float(factor)
        self._wake.set()

    @property
    def paused(self) -> bool:
        """Whether the physics is paused."""
        return self._paused

    @property
    def motor_target(self) -> float:
        """The target theta1 the servo moves towards, rad."""
        return self.scene.motor_target

    @property
    def motor_torque_limit(self) -> float:
        """The torque limit in force, N*m."""
        return self.scene.motor_torque_limit

    @property
    def vehicle_command(self) -> float:
        """The commanded vehicle speed, m/s."""
        return self.scene.vehicle_command

    def sim_time_ns(self) -> int:
        """Return the simulation time, integer ns; it keeps running across resets."""
        return self._time_offset_ns + seconds_to_ns(self.scene.time)

    @property
    def last_reset_ns(self) -> int:
        """Simulation time of the last reset (0: none), ns; later states are after it."""
        return self._time_offset_ns

    def throughput(self) -> Throughput:
        """Return the simulated time and the wall time spent on it, so far."""
        return Throughput(self._stepped * self.scene.timestep, self._wall_stepping,
                          self._wall_publishing)

    # ------------------------------------------------------------------ requests
    def post(self, apply: Callable[[], str | None]) -> Request:
        """Queue ``apply`` for the physics thread; it returns an optional message."""
        request = Request(apply)
        self._requests.append(request)
        self._wake.set()
        return request

    def command_motor(self, command: MotorCommand) -> Request:
        """Queue a motor command (already checked with :func:`check_motor_command`)."""
        return self.post(lambda: self.scene.command_motor(
            position=command.position, velocity=command.velocity, effort=command.effort))

    def command_vehicle(self, speed: float) -> Request:
        """Queue a vehicle speed, m/s (already checked with :func:`check_vehicle_speed`).

        A speed other than 0 holds for ``cmd_vel_timeout`` of simulation time from when it
        is applied; without a newer command the vehicle then stops.
        """
        return self.post(lambda: self._command_vehicle(speed))

    def reset(self) -> Request:
        """Queue a reset to the initial keyframe (the clock keeps running)."""
        return self.post(self._reset)

    def set_paused(self, pause: bool) -> Request:
        """Queue a pause (True) or a resume (False)."""
        return self.post(lambda: self._set_paused(pause))

    # ------------------------------------------------------------------ physics thread
    def _command_vehicle(self, speed: float) -> None:
        self.scene.command_vehicle(speed)
        self._vehicle_commanded_ns = self.sim_time_ns()
        moving = self.scene.vehicle_command != 0.0
        self._vehicle_deadline_ns = (
            self.sim_time_ns() + seconds_to_ns(self.cmd_vel_timeout) if moving else None)

    def _check_vehicle_deadline(self) -> int | None:
        """Stop the vehicle if its command timed out; return the steps left until it would."""
        deadline = self._vehicle_deadline_ns
        if deadline is None:
            return None
        now = self.sim_time_ns()
        if now < deadline:
            # Whole steps to the deadline (a hair under a step of float noise rounds down).
            return max(1, math.ceil((deadline - now) / self._timestep_ns - 1e-6))
        speed = self.scene.vehicle_command
        self.scene.command_vehicle(0.0)
        self._vehicle_deadline_ns = None
        self.vehicle_timeouts.append(now)
        self._warn("cmd_vel_timeout",
                   f"no vehicle command for {self.cmd_vel_timeout:g} s of simulation time: "
                   f"the vehicle stops (it was commanded {speed:.3f} m/s at sim time "
                   f"{self._vehicle_commanded_ns / 1e9:.4f} s) at sim time {now / 1e9:.4f} s; "
                   "the motor holds its target")
        return None

    def _reset(self) -> str:
        self._time_offset_ns = self.sim_time_ns()
        self._vehicle_deadline_ns = None  # the keyframe's vehicle command is 0
        self.scene.reset()
        self._steps_left = self._steps_per_state
        return f"reset to the initial keyframe at sim time {self.sim_time_ns() / 1e9:.4f} s"

    def _set_paused(self, pause: bool) -> str:
        was = self._paused
        self._paused = pause
        self._anchor = None
        state = "paused" if pause else "running"
        at = f"at sim time {self.sim_time_ns() / 1e9:.4f} s"
        return f"already {state} {at}" if was == pause else f"{state} {at}"

    def _drain_requests(self) -> None:
        while self._requests:
            request = self._requests.popleft()
            try:
                request.message = request.apply() or ""
                request.success = True
            except Exception as error:  # noqa: BLE001 - answered, reported, never fatal
                request.message = f"{type(error).__name__}: {error}"
                self._error("request", f"request failed: {request.message}")
            finally:
                request.done.set()

    def _pacing_delay(self) -> float:
        """Seconds to wait before the next block so that sim time keeps to real time."""
        factor = self._real_time_factor
        if factor <= 0.0:
            self._anchor = None
            return 0.0
        now = time.monotonic()
        sim_ns = self.sim_time_ns()
        if self._anchor is None or self._anchor[2] != factor:
            self._anchor = (now, sim_ns, factor)
            return 0.0
        wall, sim, _ = self._anchor
        delay = wall + (sim_ns - sim) / 1e9 / factor - now
        if delay < -MAX_LAG_S:
            self._warn("pacing", f"real_time_factor = {factor:g} is not reached: the "
                       f"simulation is {-delay:.2f} s behind; pacing restarts from now")
            self._anchor = (now, sim_ns, factor)
            return 0.0
        return delay

    def _run(self) -> None:
        try:
            self._on_state(self.sim_time_ns())
            while not self._stop.is_set():
                self._wake.clear()
                self._drain_requests()
                if self._paused:
                    self._wake.wait(MAX_WAIT_S)
                    continue
                delay = self._pacing_delay()
                if delay > 0.0:
                    self._wake.wait(min(delay, MAX_WAIT_S))
                    continue
                self._step_block()
        except Exception as error:  # noqa: BLE001 - reported through on_failure
            if self._stop.is_set():
                return  # shutting down: a failure in on_state is expected then
            self.failure = error
            self._error("failure", f"the physics thread failed: {error!r}\n"
                        f"{traceback.format_exc()}")
            if self._on_failure is not None:
                self._on_failure(error)
        finally:
            self._drain_requests()  # answer what is left

    def _step_block(self) -> None:
        count = min(self._block_steps, self._steps_left)
        to_deadline = self._check_vehicle_deadline()
        if to_deadline is not None:
            count = min(count, to_deadline)
        started = time.perf_counter()
        try:
            self.scene.step(count)
        except SimulationDivergedError as error:
            self._reset()
            self._paused = True
            self._anchor = None
            self._error("diverged", f"{error}; reset to the initial keyframe and paused: "
                        "resume to go on")
            return
        stepped = time.perf_counter()
        self._wall_stepping += stepped - started
        self._stepped += count
        self._steps_left -= count
        if self._steps_left == 0:
            self._steps_left = self._steps_per_state
            self._on_state(self.sim_time_ns())
            self._wall_publishing += time.perf_counter() - stepped
