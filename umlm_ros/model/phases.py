"""The metamorphic mode and phase state machine of a loading cycle (no ROS, no MuJoCo).

One motor drives everything, so a cycle is a sequence of motor targets, and which part of the
mechanism moves is decided by the mechanism itself (Sec. 2.1, Fig. 3b). The machine commands
each phase and advances on what is *measured*, never on timers alone:

========  ===========================================  ======================================
phase     command                                      leaves when (guard)
========  ===========================================  ======================================
IDLE      nothing                                      a plan arrives (``start``)
APPROACH  vehicle to ``plan.vehicle_x``; motor holds   within ``vehicle_tolerance``, stopped
DESCEND   theta1 up to ``theta1_pregrasp`` (top. 1)    theta0 within ``theta0_tolerance`` of
                                                       the plan, theta1 settled
GRASP     theta1 down to ``theta1_lock`` less         slider stopped (at its right stop or
          ``grasp_margin`` (topology 2: the slider     held by the object) or the arm rising,
          travels, the fingers close)                  and the estimated grasp force above
                                                       ``grasp_force_threshold`` if an
                                                       estimate is available
LOCKED    theta1 on to ``theta1_lift``                 theta0 risen by ``lift_detect_angle``
LIFT      (the same target: topology 1 again)          theta1 settled near ``theta1_lift``
HOLD      (holds)                                      ``release``; FAULT if the object is
                                                       lost (``object_lost``: the slider or
                                                       a finger moved from its HOLD value,
                                                       or the estimated grasp force fell
                                                       below ``hold_force_threshold``)
RELEASE   theta1 up to where the slider is back at     slider back at its left stop, theta1
          its left stop at this theta0 (topology 2:    settled
          the gripper opens where the arm is)
RETRACT   theta1 to ``retract_theta1``                 theta1 settled there -> IDLE
FAULT     vehicle stop, motor holds where it is        ``reset_fault`` -> IDLE
========  ===========================================  ======================================

Every active phase (APPROACH ... RETRACT) has a timeout that leads to FAULT with a reason;
IDLE, HOLD and FAULT wait for a request and have none. HOLD watches the grasp: the object held
keeps the slider and the fingers where they were on entering HOLD (the motor holds theta1), so
a slider or a finger that moves away from there, or an estimated grasp force that falls,
means the object slipped or was dropped (``object lost: ...``, FAULT). ``abort`` and
:meth:`PhaseMachine.fault` lead to FAULT from any phase.

Why RELEASE opens the gripper where the arm is: with theta1 increasing the slider spring wins
over the arm's weight (the brake at G holds theta0), so the mechanism runs the grasp backwards
first (topology 2) and only then lowers the arm (topology 1); it cannot put the object down
before it lets go. It is a *loading* manipulator: the object is let go at the lifted pose. For
the same reason RETRACT (theta1 decreasing) closes the empty gripper before the arm rises.

The machine is built on the ``transitions`` library (states and guarded transitions declared in
:data:`TRANSITIONS`, a Mermaid diagram from :func:`phase_diagram`). Its inputs are
:class:`Measurement` samples and requests; its output for each is a :class:`Step`: the phases
entered (all of them, even one left in the same step), the motor command to send and the
vehicle speed to send.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from enum import StrEnum
from typing import Any, Protocol

from transitions import EventData, Machine

from umlm_ros.model.commands import MotorCommand
from umlm_ros.model.errors import ModelError
from umlm_ros.model.parameters import Spec


class Phase(StrEnum):
    """The phases of a loading cycle; the value is the name published on ``phase``."""

    IDLE = "IDLE"
    APPROACH = "APPROACH"
    DESCEND = "DESCEND"
    GRASP = "GRASP"
    LOCKED = "LOCKED"
    LIFT = "LIFT"
    HOLD = "HOLD"
    RELEASE = "RELEASE"
    RETRACT = "RETRACT"
    FAULT = "FAULT"


CYCLE = (Phase.APPROACH, Phase.DESCEND, Phase.GRASP, Phase.LOCKED, Phase.LIFT, Phase.HOLD)
"""The phases from a plan to holding the object, in order."""

RESTING = frozenset({Phase.IDLE, Phase.HOLD, Phase.FAULT})
"""Phases that wait for a request; the others time out."""

WAITING = frozenset({Phase.IDLE, Phase.FAULT})
"""Phases that only a request leaves (HOLD also leaves on a lost object)."""

IN_HAND = frozenset({Phase.GRASP, Phase.LOCKED, Phase.LIFT, Phase.HOLD})
"""Phases from closing the grip to holding: the force estimate is wanted (a guard of GRASP and
of HOLD); without it the kinematic guards alone decide (degraded)."""

SLIDER_FREE = frozenset({Phase.GRASP, Phase.RELEASE})
"""Phases in which the slider may travel (topology 2)."""


FINGER_JOINTS = tuple(f"{side}_alpha{index}" for side in ("left", "right") for index in (1, 2, 3))
"""The ``joint_states`` names of :attr:`Measurement.finger_angles`, in that order."""


class PhaseError(ModelError):
    """A request the machine cannot take in its current phase; the message says why."""


def _param(default: float, unit: str, low: float, high: float, description: str) -> Any:
    return field(default=default, metadata={
        "spec": Spec(unit, low, high, "assumption (docs/interfaces.md)", description)})


@dataclass(frozen=True)
class PhaseSettings:
    """Speeds, limits, tolerances and timeouts of the phase machine (SI units).

    Each field's :class:`~umlm_ros.model.parameters.Spec` gives its unit and range; the
    ``phase_manager`` node declares one ROS parameter per field from them.
    """

    vehicle_speed_max: float = _param(0.3, "m/s", 0.01, 1.0, "largest vehicle speed")
    vehicle_accel_max: float = _param(0.5, "m/s^2", 0.01, 5.0, "largest vehicle acceleration")
    vehicle_gain: float = _param(
        2.0, "1/s", 0.1, 20.0, "vehicle speed per metre to go near the target")
    vehicle_tolerance: float = _param(
        0.005, "m", 0.0005, 0.05, "the vehicle is at x_veh within this")
    vehicle_settled_speed: float = _param(
        0.005, "m/s", 0.0001, 0.5, "the vehicle counts as stopped below this speed")
    theta0_tolerance: float = _param(
        math.radians(0.5), "rad", 1e-4, 0.2, "theta0 reached within this (DESCEND)")
    theta1_tolerance: float = _param(
        math.radians(2.0), "rad", 1e-4, 0.3,
        "theta1 reached within this; the servo sags up to 1.7 deg at its peak torque")
    motor_settled_speed: float = _param(
        0.02, "rad/s", 1e-4, 1.0, "theta1 counts as settled below this speed")
    slider_stopped_speed: float = _param(
        0.001, "m/s", 1e-5, 0.05, "the slider counts as stopped below this speed")
    settle_time: float = _param(
        0.2, "s", 0.0, 5.0, "a settled or stopped condition must hold this long")
    slider_tolerance: float = _param(
        0.0005, "m", 1e-5, 0.005, "the slider is at a stop within this")
    min_grasp_travel: float = _param(
        0.003, "m", 0.0, 0.05, "slider travel below which a stopped slider is no grasp")
    lift_detect_angle: float = _param(
        math.radians(0.5), "rad", 1e-4, 0.2, "theta0 rise that means the arm lifts")
    grasp_force_threshold: float = _param(
        2.0, "N", 0.0, 200.0,
        "estimated total grasp force needed to lock, while the estimator publishes")
    descend_speed: float = _param(0.5, "rad/s", 0.01, 2.0, "theta1 speed in DESCEND")
    descend_torque: float = _param(40.0, "N*m", 1.0, 60.0, "torque limit in DESCEND")
    grasp_speed: float = _param(0.3, "rad/s", 0.01, 2.0, "theta1 speed in GRASP")
    grasp_torque: float = _param(60.0, "N*m", 1.0, 60.0, "torque limit in GRASP")
    grasp_margin: float = _param(
        math.radians(2.0), "rad", 0.0, 0.2,
        "GRASP targets this far beyond theta1_lock, so that the servo's sag under load (about "
        "0.6 deg) does not stall the slider short of its stop")
    lift_speed: float = _param(0.3, "rad/s", 0.01, 2.0, "theta1 speed in LOCKED and LIFT")
    lift_torque: float = _param(60.0, "N*m", 1.0, 60.0, "torque limit in LOCKED and LIFT")
    release_speed: float = _param(0.3, "rad/s", 0.01, 2.0, "theta1 speed in RELEASE")
    release_margin: float = _param(
        math.radians(2.0), "rad", 0.0, 0.2,
        "RELEASE targets this far beyond the slider's left-stop theta1")
    retract_speed: float = _param(0.5, "rad/s", 0.01, 2.0, "theta1 speed in RETRACT")
    retract_theta1: float = _param(
        math.radians(60.0), "rad", 0.5, 5.0, "theta1 target of RETRACT (the home pose)")
    hold_torque: float = _param(60.0, "N*m", 1.0, 60.0, "torque limit in APPROACH and FAULT")
    hold_speed: float = _param(0.5, "rad/s", 0.01, 2.0, "speed limit in APPROACH and FAULT")
    approach_timeout: float = _param(30.0, "s", 0.1, 600.0, "APPROACH timeout")
    descend_timeout: float = _param(20.0, "s", 0.1, 600.0, "DESCEND timeout")
    grasp_timeout: float = _param(15.0, "s", 0.1, 600.0, "GRASP timeout")
    locked_timeout: float = _param(10.0, "s", 0.1, 600.0, "LOCKED timeout")
    lift_timeout: float = _param(20.0, "s", 0.1, 600.0, "LIFT timeout")
    release_timeout: float = _param(15.0, "s", 0.1, 600.0, "RELEASE timeout")
    retract_timeout: float = _param(20.0, "s", 0.1, 600.0, "RETRACT timeout")
    hold_travel_tolerance: float = _param(
        0.001, "m", 1e-5, 0.02,
        "in HOLD, slider travel moved this far from its value on entering HOLD (for "
        "settle_time) means the object is lost")
    hold_finger_tolerance: float = _param(
        math.radians(5.0), "rad", 1e-3, 1.0,
        "in HOLD, a finger joint angle moved this far from its value on entering HOLD (for "
        "settle_time) means the object is lost")
    hold_force_threshold: float = _param(
        2.0, "N", 0.0, 200.0,
        "in HOLD, while the estimator publishes, an estimated total grasp force below this "
        "(for settle_time) means the object is lost")

    def __post_init__(self) -> None:
        for item in fields(self):
            spec: Spec = item.metadata["spec"]
            value = getattr(self, item.name)
            if not (math.isfinite(value) and spec.low <= value <= spec.high):
                raise ValueError(
                    f"{item.name} = {value!r} {spec.unit} is outside the allowed range "
                    f"[{spec.low:g}, {spec.high:g}] {spec.unit}")

    def timeout(self, phase: Phase) -> float:
        """Return the timeout of an active phase, s (inf for IDLE, HOLD and FAULT)."""
        if phase in RESTING:
            return math.inf
        return float(getattr(self, f"{phase.value.lower()}_timeout"))


class CyclePlan(Protocol):
    """What the machine needs of a plan (``umlm_ros.model.planner.Plan`` has it); SI units."""

    vehicle_x: float
    theta0: float
    theta1_pregrasp: float
    theta1_lock: float
    theta1_lift: float


@dataclass(frozen=True)
class PlannedCycle:
    """A plan as the ``plan`` topic carries it (a :class:`CyclePlan`); m and rad."""

    vehicle_x: float
    theta0: float
    theta1_pregrasp: float
    theta1_lock: float
    theta1_lift: float


@dataclass(frozen=True)
class Measurement:
    """One sample of the machine's state (joint_states and odom); SI units, time in s.

    ``grasp_force`` is the estimator's total pressing force over the phalanges (N), or None
    when no fresh estimate is available (the guards then decide on kinematics alone).
    ``finger_angles`` are the finger joint angles (rad; ``joint_states``' ``left_alpha1`` ...
    ``right_alpha3``), or empty when they are not measured (HOLD then watches the slider and
    the estimate alone).
    """

    time: float
    theta1: float
    theta0: float
    slider_travel: float
    vehicle_x: float
    theta1_velocity: float = 0.0
    slider_velocity: float = 0.0
    vehicle_velocity: float = 0.0
    grasp_force: float | None = None
    finger_angles: tuple[float, ...] = ()


@dataclass(frozen=True)
class Step:
    """What one input produced: the phases entered, in order, and the commands to send.

    ``reasons[i]`` says why ``entered[i]`` was entered. ``motor`` is a new motor command
    (None: keep the last one); ``vehicle_speed`` a vehicle speed to send now (None: nothing to
    send).
    """

    entered: tuple[Phase, ...] = ()
    reasons: tuple[str, ...] = ()
    motor: MotorCommand | None = None
    vehicle_speed: float | None = None


TRANSITIONS: list[dict[str, Any]] = [
    {"trigger": "start", "source": Phase.IDLE, "dest": Phase.APPROACH},
    {"trigger": "advance", "source": Phase.APPROACH, "dest": Phase.DESCEND,
     "conditions": "at_vehicle_target"},
    {"trigger": "advance", "source": Phase.DESCEND, "dest": Phase.GRASP,
     "conditions": "at_pregrasp"},
    {"trigger": "advance", "source": Phase.GRASP, "dest": Phase.LOCKED,
     "conditions": "slider_locked"},
    {"trigger": "advance", "source": Phase.LOCKED, "dest": Phase.LIFT,
     "conditions": "arm_rising"},
    {"trigger": "advance", "source": Phase.LIFT, "dest": Phase.HOLD,
     "conditions": "at_lift_target"},
    {"trigger": "release", "source": Phase.HOLD, "dest": Phase.RELEASE},
    {"trigger": "advance", "source": Phase.HOLD, "dest": Phase.FAULT,
     "conditions": "object_lost"},
    {"trigger": "advance", "source": Phase.RELEASE, "dest": Phase.RETRACT,
     "conditions": "gripper_open"},
    {"trigger": "advance", "source": Phase.RETRACT, "dest": Phase.IDLE,
     "conditions": "at_retract_target"},
    {"trigger": "fault", "source": "*", "dest": Phase.FAULT},
    {"trigger": "reset_fault", "source": Phase.FAULT, "dest": Phase.IDLE},
]
"""The machine's transitions; ``advance`` is tried on every measurement."""


class _Guards:
    """The machine's model for ``transitions``: its state and the named guard predicates."""

    state: Phase

    def __init__(self, owner: PhaseMachine) -> None:
        self._owner = owner

    def at_vehicle_target(self, event: EventData) -> bool:
        return self._owner._at_vehicle_target(event.kwargs["measurement"])

    def at_pregrasp(self, event: EventData) -> bool:
        return self._owner._at_pregrasp(event.kwargs["measurement"])

    def slider_locked(self, event: EventData) -> bool:
        return self._owner._slider_locked(event.kwargs["measurement"])

    def arm_rising(self, event: EventData) -> bool:
        return self._owner._arm_rising(event.kwargs["measurement"])

    def at_lift_target(self, event: EventData) -> bool:
        return self._owner._settled_at(event.kwargs["measurement"], self._owner.plan.theta1_lift)

    def object_lost(self, event: EventData) -> bool:
        return self._owner._object_lost(event.kwargs["measurement"])

    def gripper_open(self, event: EventData) -> bool:
        return self._owner._gripper_open(event.kwargs["measurement"])

    def at_retract_target(self, event: EventData) -> bool:
        return self._owner._settled_at(event.kwargs["measurement"],
                                       self._owner.settings.retract_theta1)


class PhaseMachine:
    """The loading cycle's phase machine: measurements and requests in, commands out.

    Parameters
    ----------
    settings : PhaseSettings
        Speeds, tolerances and timeouts.
    slider_stroke : float, m
        Slider travel at its right stop (``slider_travel(theta4_right_stop)``).
    release_theta1 : callable(theta0) -> theta1, rad
        theta1 at which the slider is back at its left stop for an arm angle theta0 (the top
        of the grasping interval, ``ArmKinematics.grasping_interval(theta0)[1]``).
    """

    def __init__(
        self,
        settings: PhaseSettings,
        slider_stroke: float,
        release_theta1: Callable[[float], float],
    ) -> None:
        if not slider_stroke > 0.0:
            raise ValueError(f"slider_stroke = {slider_stroke!r} m must be > 0")
        self.settings = settings
        self.slider_stroke = float(slider_stroke)
        self._release_theta1 = release_theta1
        self.plan: CyclePlan | None = None
        self._guards = _Guards(self)
        self._machine = Machine(
            model=self._guards, states=Phase, transitions=TRANSITIONS, initial=Phase.IDLE,
            auto_transitions=False, send_event=True, after_state_change=self._entered,
        )
        self._entered_now: list[Phase] = []
        self._reasons_now: list[str] = []
        self._motor: MotorCommand | None = None
        self._vehicle: float | None = None
        self.reason = ""
        self.entered_at = 0.0
        self.degraded = False  # the last guard that wanted an estimate had none
        self._since: dict[str, float] = {}  # condition name -> time it became true
        self._last: Measurement | None = None
        self._vehicle_command = 0.0
        self._theta0_at_lock = 0.0
        self._theta0_at_grasp = 0.0
        self._release_target = 0.0
        self._held_grasp: Measurement | None = None  # the measurement HOLD was entered on
        self._loss = ""  # why the object counts as lost

    # ------------------------------------------------------------------ read-outs
    @property
    def phase(self) -> Phase:
        """The current phase."""
        return self._guards.state

    def topology(self, slider_travel: float) -> int:
        """Return the topology for a measured slider travel (m): 2 while the slider is free.

        The slider is held at either stop (topology 1), and also when the object stops the
        fingers first (LOCKED, LIFT, HOLD: the prism locks at 12 mm); it is free in between in
        GRASP and RELEASE.
        """
        tol = self.settings.slider_tolerance
        at_stop = slider_travel <= tol or slider_travel >= self.slider_stroke - tol
        return 2 if (self.phase in SLIDER_FREE and not at_stop) else 1

    @staticmethod
    def diagram() -> str:
        """Return the machine's Mermaid state diagram (generated from :data:`TRANSITIONS`)."""
        return phase_diagram()

    # ------------------------------------------------------------------ requests
    def start(self, plan: CyclePlan, measurement: Measurement) -> Step:
        """Start a cycle with ``plan`` (IDLE only) and evaluate the first measurement.

        Raises
        ------
        PhaseError
            Outside IDLE.
        """
        if self.phase is not Phase.IDLE:
            raise PhaseError(f"a cycle starts in IDLE only; the phase is {self.phase.value}")
        self._begin()
        self.plan = plan
        self._last = measurement
        self.reason = (f"plan: vehicle_x {plan.vehicle_x:.4f} m, theta0 "
                       f"{math.degrees(plan.theta0):.2f} deg")
        self._guards.start(measurement=measurement)
        return self._advance(measurement, started=True)

    def update(self, measurement: Measurement) -> Step:
        """Take one measurement: check the timeout, try the guards, return the commands."""
        self._begin()
        return self._advance(measurement)

    def release(self, measurement: Measurement) -> Step:
        """Release the object (HOLD only).

        Raises
        ------
        PhaseError
            Outside HOLD.
        """
        if self.phase is not Phase.HOLD:
            raise PhaseError(f"release is possible in HOLD only; the phase is {self.phase.value}")
        self._begin()
        self._last = measurement
        self.reason = "release requested"
        self._guards.release(measurement=measurement)
        return self._advance(measurement, started=True)

    def fault(self, reason: str, measurement: Measurement | None = None) -> Step:
        """Go to FAULT from any phase: vehicle stop, motor holds; ``reason`` is kept."""
        self._begin()
        if measurement is not None:
            self._last = measurement
        self.reason = reason
        self._guards.fault(measurement=measurement or self._last)
        return self._step()

    def reset_fault(self, measurement: Measurement | None = None) -> Step:
        """Back to IDLE from FAULT; the plan is forgotten.

        Raises
        ------
        PhaseError
            Outside FAULT.
        """
        if self.phase is not Phase.FAULT:
            raise PhaseError(f"reset_fault is possible in FAULT only; the phase is "
                             f"{self.phase.value}")
        self._begin()
        if measurement is not None:
            self._last = measurement
        self.reason = "fault reset"
        self.plan = None
        self._guards.reset_fault(measurement=measurement or self._last)
        return self._step()

    # ------------------------------------------------------------------ stepping
    def _begin(self) -> None:
        self._entered_now = []
        self._reasons_now = []
        self._motor = None
        self._vehicle = None

    def _step(self) -> Step:
        return Step(tuple(self._entered_now), tuple(self._reasons_now), self._motor,
                    self._vehicle)

    def _advance(self, measurement: Measurement, started: bool = False) -> Step:
        if not started:
            elapsed = measurement.time - self.entered_at
            limit = self.settings.timeout(self.phase)
            if elapsed > limit:
                return self.fault(
                    f"{self.phase.value} timed out after {elapsed:.2f} s (limit {limit:g} s): "
                    f"{self._waiting_for(measurement)}", measurement)
        previous = self._last
        self._last = measurement
        # Chain: a phase whose guard already holds is entered and left in the same step.
        for _ in range(len(Phase)):
            if self.phase in WAITING or not self._guards.advance(measurement=measurement):
                break
        if self.phase is Phase.APPROACH:
            self._vehicle = self._vehicle_speed(measurement, previous)
        return self._step()

    def _entered(self, event: EventData) -> None:
        """After every transition: record the phase and the commands it starts with."""
        phase = self.phase
        measurement: Measurement | None = event.kwargs.get("measurement")
        self._entered_now.append(phase)
        self._since.clear()
        if measurement is not None:
            self.entered_at = measurement.time
        s, plan = self.settings, self.plan
        if phase is not Phase.APPROACH:
            self._vehicle = 0.0  # every phase but APPROACH stands still
            self._vehicle_command = 0.0
        if phase is Phase.APPROACH:
            theta1 = measurement.theta1 if measurement is not None else s.retract_theta1
            self._motor = MotorCommand(theta1, s.hold_speed, s.hold_torque)
            self._vehicle_command = 0.0
        elif phase is Phase.DESCEND:
            self._motor = MotorCommand(plan.theta1_pregrasp, s.descend_speed, s.descend_torque)
        elif phase is Phase.GRASP:
            self._theta0_at_grasp = measurement.theta0
            self._motor = MotorCommand(plan.theta1_lock - s.grasp_margin, s.grasp_speed,
                                       s.grasp_torque)
        elif phase is Phase.LOCKED:
            self._theta0_at_lock = measurement.theta0
            self._motor = MotorCommand(plan.theta1_lift, s.lift_speed, s.lift_torque)
        elif phase is Phase.HOLD:
            self._held_grasp = measurement
        elif phase is Phase.RELEASE:
            self._release_target = self._release_theta1(measurement.theta0) + s.release_margin
            self._motor = MotorCommand(self._release_target, s.release_speed, s.lift_torque)
        elif phase is Phase.RETRACT:
            self._motor = MotorCommand(s.retract_theta1, s.retract_speed, s.lift_torque)
        elif phase is Phase.FAULT:
            if measurement is not None:
                self._motor = MotorCommand(measurement.theta1, s.hold_speed, s.hold_torque)
        if event.event.name == "advance":
            self.reason = self._why(phase, measurement)
        self._reasons_now.append(self.reason)

    # ------------------------------------------------------------------ guards
    def _held(self, name: str, condition: bool, now: float) -> bool:
        """Whether ``condition`` has held for ``settle_time`` (a dwell, per name)."""
        if not condition:
            self._since.pop(name, None)
            return False
        since = self._since.setdefault(name, now)
        return now - since >= self.settings.settle_time

    def _at_vehicle_target(self, m: Measurement) -> bool:
        s = self.settings
        near = abs(self.plan.vehicle_x - m.vehicle_x) <= s.vehicle_tolerance
        return near and abs(m.vehicle_velocity) <= s.vehicle_settled_speed

    def _settled(self, m: Measurement) -> bool:
        return self._held("theta1 settled",
                          abs(m.theta1_velocity) <= self.settings.motor_settled_speed, m.time)

    def _settled_at(self, m: Measurement, theta1: float) -> bool:
        near = abs(m.theta1 - theta1) <= self.settings.theta1_tolerance
        return self._held("theta1 settled at target", near and abs(m.theta1_velocity)
                          <= self.settings.motor_settled_speed, m.time)

    def _at_pregrasp(self, m: Measurement) -> bool:
        s = self.settings
        near = (abs(m.theta0 - self.plan.theta0) <= s.theta0_tolerance
                and abs(m.theta1 - self.plan.theta1_pregrasp) <= s.theta1_tolerance)
        return self._held("at pre-grasp", near and abs(m.theta1_velocity)
                          <= s.motor_settled_speed, m.time)

    def _slider_locked(self, m: Measurement) -> bool:
        s = self.settings
        stopped = self._held("slider stopped", abs(m.slider_velocity) <= s.slider_stopped_speed
                             and m.slider_travel >= s.min_grasp_travel, m.time)
        rising = m.theta0 - self._theta0_at_grasp >= s.lift_detect_angle
        if not (stopped or rising):
            return False
        self.degraded = m.grasp_force is None
        return m.grasp_force is None or m.grasp_force >= s.grasp_force_threshold

    def _arm_rising(self, m: Measurement) -> bool:
        return m.theta0 - self._theta0_at_lock >= self.settings.lift_detect_angle

    def _object_lost(self, m: Measurement) -> bool:
        """Whether the grasp taken on entering HOLD is gone (each sign held ``settle_time``).

        Held, the object keeps the slider travel and the finger angles where they were (the
        motor holds theta1; a dropped sphere lets the fingers close 44 deg further, an opened
        grip lets the slider run back), and the estimate keeps its force.
        """
        s, held = self.settings, self._held_grasp
        if held is None:
            return False
        signs = []
        moved = m.slider_travel - held.slider_travel
        if self._held("slider moved in HOLD", abs(moved) > s.hold_travel_tolerance, m.time):
            signs.append(f"slider travel {m.slider_travel * 1e3:.2f} mm moved "
                         f"{moved * 1e3:+.2f} mm from its {held.slider_travel * 1e3:.2f} mm "
                         f"in HOLD (tolerance {s.hold_travel_tolerance * 1e3:g} mm)")
        if len(m.finger_angles) == len(held.finger_angles) and m.finger_angles:
            turns = [now - then for now, then in zip(m.finger_angles, held.finger_angles,
                                                     strict=True)]
            worst = max(range(len(turns)), key=lambda i: abs(turns[i]))
            if self._held("finger moved in HOLD", abs(turns[worst]) > s.hold_finger_tolerance,
                          m.time):
                name = (FINGER_JOINTS[worst] if len(turns) == len(FINGER_JOINTS)
                        else f"{worst + 1} of {len(turns)}")
                signs.append(f"finger angle {name} moved "
                             f"{math.degrees(turns[worst]):+.1f} deg from its HOLD value "
                             f"(tolerance {math.degrees(s.hold_finger_tolerance):.1f} deg)")
        if m.grasp_force is None:
            self.degraded = True
            self._since.pop("grasp force low in HOLD", None)
        else:
            self.degraded = False
            if self._held("grasp force low in HOLD", m.grasp_force < s.hold_force_threshold,
                          m.time):
                signs.append(f"estimated grasp force {m.grasp_force:.1f} N below "
                             f"{s.hold_force_threshold:g} N")
        self._loss = "object lost: " + "; ".join(signs) if signs else ""
        return bool(signs)

    def _gripper_open(self, m: Measurement) -> bool:
        at_stop = m.slider_travel <= self.settings.slider_tolerance
        return self._held("gripper open", at_stop and abs(m.theta1_velocity)
                          <= self.settings.motor_settled_speed, m.time)

    # ------------------------------------------------------------------ texts and vehicle
    def _why(self, phase: Phase, m: Measurement) -> str:
        deg = math.degrees
        if phase is Phase.DESCEND:
            return f"vehicle at x = {m.vehicle_x:.4f} m (plan {self.plan.vehicle_x:.4f} m)"
        if phase is Phase.GRASP:
            return f"pre-grasp reached: theta0 {deg(m.theta0):.2f} deg, theta1 " \
                   f"{deg(m.theta1):.2f} deg"
        if phase is Phase.LOCKED:
            where = ("at its right stop" if m.slider_travel >= self.slider_stroke
                     - self.settings.slider_tolerance else "held by the object")
            force = ("no force estimate: kinematic guards alone" if m.grasp_force is None
                     else f"estimated grasp force {m.grasp_force:.1f} N")
            return f"slider stopped {where} at {m.slider_travel * 1e3:.2f} mm; {force}"
        if phase is Phase.LIFT:
            return f"arm rising: theta0 {deg(m.theta0):.2f} deg"
        if phase is Phase.HOLD:
            return f"lift reached: theta1 {deg(m.theta1):.2f} deg"
        if phase is Phase.RETRACT:
            return f"gripper open: slider at {m.slider_travel * 1e3:.2f} mm"
        if phase is Phase.IDLE:
            return f"retracted: theta1 {deg(m.theta1):.2f} deg"
        if phase is Phase.FAULT:
            return self._loss
        return ""

    def _waiting_for(self, m: Measurement) -> str:
        deg = math.degrees
        phase, plan = self.phase, self.plan
        if phase is Phase.APPROACH:
            return f"vehicle at {m.vehicle_x:.4f} m, target {plan.vehicle_x:.4f} m"
        if phase is Phase.DESCEND:
            return f"theta0 {deg(m.theta0):.2f} deg, target {deg(plan.theta0):.2f} deg"
        if phase is Phase.GRASP:
            force = "none" if m.grasp_force is None else f"{m.grasp_force:.1f} N"
            return (f"slider at {m.slider_travel * 1e3:.2f} mm moving "
                    f"{m.slider_velocity * 1e3:.2f} mm/s, estimated grasp force {force} "
                    f"(threshold {self.settings.grasp_force_threshold:g} N)")
        if phase is Phase.LOCKED:
            return f"theta0 {deg(m.theta0):.2f} deg has not risen (the arm does not lift)"
        if phase is Phase.LIFT:
            return f"theta1 {deg(m.theta1):.2f} deg, target {deg(plan.theta1_lift):.2f} deg"
        if phase is Phase.RELEASE:
            return f"slider at {m.slider_travel * 1e3:.2f} mm, not back at its left stop"
        return f"theta1 {deg(m.theta1):.2f} deg, target " \
               f"{deg(self.settings.retract_theta1):.2f} deg"

    def _vehicle_speed(self, m: Measurement, previous: Measurement | None) -> float:
        """Return the speed to command in APPROACH: trapezoidal, acceleration-limited, m/s."""
        s = self.settings
        remaining = self.plan.vehicle_x - m.vehicle_x
        if self.phase is not Phase.APPROACH:
            return 0.0
        wanted = math.copysign(min(s.vehicle_speed_max,
                                   math.sqrt(2.0 * s.vehicle_accel_max * abs(remaining)),
                                   s.vehicle_gain * abs(remaining)), remaining)
        dt = 0.0 if previous is None else max(0.0, m.time - previous.time)
        step = s.vehicle_accel_max * dt
        self._vehicle_command = min(max(wanted, self._vehicle_command - step),
                                    self._vehicle_command + step)
        return self._vehicle_command


def phase_diagram() -> str:
    """Return the phase machine as a Mermaid ``stateDiagram-v2`` (from :data:`TRANSITIONS`).

    Uses ``transitions``' own diagram export, so the docs cannot drift from the code.
    """
    from transitions.extensions.diagrams import GraphMachine

    class _Model:
        pass

    model = _Model()
    GraphMachine(model=model, states=[phase.value for phase in Phase],
                 transitions=[{**t, "source": t["source"] if t["source"] == "*" else
                               t["source"].value, "dest": t["dest"].value}
                              for t in TRANSITIONS],
                 initial=Phase.IDLE.value, auto_transitions=False, graph_engine="mermaid",
                 show_conditions=True, title="phase_manager")
    return model.get_graph().draw(None)


DIAGRAM_HEADER = """# The phase machine

Generated from `umlm_ros.model.phases.TRANSITIONS` by the `transitions` library's own Mermaid
export (`python -m umlm_ros.model.phases > docs/phases.md`); `test/model/test_phases.py` checks
that this file matches the machine. `advance` is tried on every measurement; its guard is in
brackets. The phases, their commands and guards are tabled in `umlm_ros/model/phases.py` and
in `docs/interfaces.md` (section `phase_manager`).
"""


def diagram_markdown() -> str:
    """Return ``docs/phases.md``: the header and the Mermaid diagram of the machine."""
    return f"{DIAGRAM_HEADER}\n```mermaid\n{phase_diagram().strip()}\n```\n"


if __name__ == "__main__":
    print(diagram_markdown(), end="")
