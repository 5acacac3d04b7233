"""The phase machine without ROS or MuJoCo: guards, commands, timeouts, requests."""

import math
from dataclasses import dataclass, replace
from pathlib import Path

import pytest

from umlm_ros.model.phases import (
    CYCLE,
    TRANSITIONS,
    Measurement,
    Phase,
    PhaseError,
    PhaseMachine,
    PhaseSettings,
    diagram_markdown,
    phase_diagram,
)

STROKE = 0.02136
RELEASE_TOP = math.radians(153.6)


@dataclass(frozen=True)
class Plan:
    vehicle_x: float = 0.3
    theta0: float = math.radians(56.4)
    theta1_pregrasp: float = math.radians(153.8)
    theta1_lock: float = math.radians(136.8)
    theta1_lift: float = math.radians(96.0)


PLAN = Plan()
HOME = Measurement(time=0.0, theta1=math.radians(60.0), theta0=math.radians(85.9),
                   slider_travel=0.0, vehicle_x=0.0)


def machine(**settings):
    return PhaseMachine(PhaseSettings(**settings), STROKE, lambda theta0: RELEASE_TOP)


class Feed:
    """Feeds a machine measurements at 100 Hz and collects the phases it enters."""

    def __init__(self, m, start=HOME):
        self.m = m
        self.now = start
        self.entered = []
        self.steps = []

    def take(self, step):
        self.entered.extend(step.entered)
        self.steps.append(step)
        return step

    def hold(self, duration=0.3, **changes):
        """Keep the state ``changes`` for ``duration`` s; return the steps."""
        first = len(self.steps)
        end = self.now.time + duration
        while self.now.time < end - 1e-9:
            self.now = replace(self.now, time=round(self.now.time + 0.01, 6), **changes)
            self.take(self.m.update(self.now))
        return self.steps[first:]


def run_to_hold(m, grasp_force=None):
    feed = Feed(m)
    feed.take(m.start(PLAN, HOME))
    feed.hold(0.1, vehicle_x=PLAN.vehicle_x)
    feed.hold(0.5, theta1=PLAN.theta1_pregrasp, theta0=PLAN.theta0)
    feed.hold(0.5, theta1=math.radians(137.4), slider_travel=0.0205, grasp_force=grasp_force)
    feed.hold(0.2, theta0=PLAN.theta0 + math.radians(1.0))
    feed.hold(0.5, theta1=PLAN.theta1_lift + math.radians(1.0), theta0=math.radians(72.0))
    return feed


def test_a_measured_cycle_passes_every_phase_in_order_with_its_command():
    m = machine()
    feed = run_to_hold(m)
    assert feed.entered == list(CYCLE)
    motors = [step.motor for step in feed.steps if step.motor is not None]
    s = m.settings
    assert [(c.position, c.velocity, c.effort) for c in motors] == [
        (HOME.theta1, s.hold_speed, s.hold_torque),  # APPROACH: hold where it is
        (PLAN.theta1_pregrasp, s.descend_speed, s.descend_torque),
        (PLAN.theta1_lock - s.grasp_margin, s.grasp_speed, s.grasp_torque),
        (PLAN.theta1_lift, s.lift_speed, s.lift_torque),  # from LOCKED on
    ]
    feed.take(m.release(feed.now))
    feed.hold(0.5, theta1=RELEASE_TOP, slider_travel=0.0)
    feed.hold(0.5, theta1=s.retract_theta1, slider_travel=STROKE)
    assert feed.entered[len(CYCLE):] == [Phase.RELEASE, Phase.RETRACT, Phase.IDLE]
    release, retract = [step.motor for step in feed.steps[-101:] if step.motor is not None]
    assert release.position == pytest.approx(RELEASE_TOP + s.release_margin)
    assert retract.position == s.retract_theta1


def test_every_entered_phase_has_its_reason():
    feed = run_to_hold(machine())
    reasons = dict(
        (phase, reason) for step in feed.steps
        for phase, reason in zip(step.entered, step.reasons, strict=True))
    assert reasons[Phase.APPROACH].startswith("plan: vehicle_x 0.3000 m")
    assert "vehicle at x = 0.3000 m" in reasons[Phase.DESCEND]
    assert reasons[Phase.LOCKED].startswith("slider stopped held by the object at 20.50 mm")
    assert "kinematic guards alone" in reasons[Phase.LOCKED]


def test_a_phase_whose_guard_already_holds_is_entered_and_left_in_the_same_step():
    m = machine()
    at_target = replace(HOME, vehicle_x=PLAN.vehicle_x)
    step = m.start(PLAN, at_target)
    assert step.entered == (Phase.APPROACH, Phase.DESCEND)
    assert len(step.reasons) == 2 and step.vehicle_speed == 0.0
    assert step.motor.position == PLAN.theta1_pregrasp  # the last phase's command wins


def test_the_vehicle_speed_is_limited_and_reaches_the_target():
    m = machine(vehicle_speed_max=0.2, vehicle_accel_max=0.5)
    feed = Feed(m)
    feed.take(m.start(PLAN, HOME))
    speeds, x, v = [], 0.0, 0.0
    for _ in range(600):
        # A plant that follows the command exactly: x advances by the commanded speed.
        x += v * 0.01
        feed.now = replace(feed.now, time=round(feed.now.time + 0.01, 6), vehicle_x=x,
                           vehicle_velocity=v)
        step = feed.take(m.update(feed.now))
        v = step.vehicle_speed if step.vehicle_speed is not None else 0.0
        speeds.append(v)
        if m.phase is not Phase.APPROACH:
            break
    assert m.phase is Phase.DESCEND
    assert abs(x - PLAN.vehicle_x) <= m.settings.vehicle_tolerance
    assert max(speeds) <= 0.2 + 1e-12 and speeds[-1] == 0.0
    accelerations = [abs(b - a) / 0.01 for a, b in zip(speeds, speeds[1:-1], strict=False)]
    assert max(accelerations) <= 0.5 + 1e-9
    assert all(step.vehicle_speed is not None for step in feed.steps)  # sent every sample


def test_the_vehicle_drives_backwards_to_a_target_behind_it():
    m = machine()
    m.start(replace(PLAN, vehicle_x=-0.5), HOME)
    step = m.update(replace(HOME, time=0.1))
    assert step.vehicle_speed < 0.0


def test_a_timeout_leads_to_fault_with_what_was_missing():
    m = machine(descend_timeout=1.0)
    feed = Feed(m)
    feed.take(m.start(PLAN, replace(HOME, vehicle_x=PLAN.vehicle_x)))
    steps = feed.hold(1.2, vehicle_x=PLAN.vehicle_x, theta1=math.radians(120.0))
    assert m.phase is Phase.FAULT
    fault = next(step for step in steps if Phase.FAULT in step.entered)
    assert fault.reasons[-1].startswith("DESCEND timed out after 1.01 s (limit 1 s): theta0")
    assert fault.vehicle_speed == 0.0
    assert fault.motor.position == pytest.approx(math.radians(120.0))  # holds where it is


@pytest.mark.parametrize(("force", "locks"), [(None, True), (0.5, False), (5.0, True)])
def test_the_grasp_force_guards_the_lock_while_an_estimate_is_available(force, locks):
    m = machine(grasp_force_threshold=2.0)
    feed = Feed(m)
    feed.take(m.start(PLAN, replace(HOME, vehicle_x=PLAN.vehicle_x)))
    feed.hold(0.5, vehicle_x=PLAN.vehicle_x, theta1=PLAN.theta1_pregrasp, theta0=PLAN.theta0)
    assert m.phase is Phase.GRASP
    feed.hold(0.5, slider_travel=0.012, grasp_force=force)
    assert (m.phase is Phase.LOCKED) == locks
    assert m.degraded == (force is None)


def test_an_arm_rising_in_grasp_means_the_object_holds_the_slider():
    m = machine()
    feed = Feed(m)
    feed.take(m.start(PLAN, replace(HOME, vehicle_x=PLAN.vehicle_x)))
    feed.hold(0.5, vehicle_x=PLAN.vehicle_x, theta1=PLAN.theta1_pregrasp, theta0=PLAN.theta0)
    # The slider still creeps (no dwell), but theta0 rises: the fingers are stopped.
    feed.hold(0.02, slider_travel=0.0115, slider_velocity=0.01,
              theta0=PLAN.theta0 + math.radians(0.6))
    assert m.phase is Phase.LOCKED


def test_a_slider_stopped_before_min_travel_is_no_grasp():
    m = machine(grasp_timeout=1.0)
    feed = Feed(m)
    feed.take(m.start(PLAN, replace(HOME, vehicle_x=PLAN.vehicle_x)))
    feed.hold(0.5, vehicle_x=PLAN.vehicle_x, theta1=PLAN.theta1_pregrasp, theta0=PLAN.theta0)
    feed.hold(1.2, slider_travel=0.001)
    assert m.phase is Phase.FAULT and "GRASP timed out" in m.reason


def test_requests_in_the_wrong_phase_are_refused_with_why():
    m = machine()
    with pytest.raises(PhaseError, match="release is possible in HOLD only; the phase is IDLE"):
        m.release(HOME)
    with pytest.raises(PhaseError, match="reset_fault is possible in FAULT only"):
        m.reset_fault(HOME)
    m.start(PLAN, HOME)
    with pytest.raises(PhaseError, match="a cycle starts in IDLE only; the phase is APPROACH"):
        m.start(PLAN, HOME)


@pytest.mark.parametrize("phase_count", [0, 1, 3, 6])
def test_abort_from_any_phase_stops_the_vehicle_holds_the_motor_and_faults(phase_count):
    m = machine()
    feed = run_to_hold(m) if phase_count == 6 else Feed(m)
    if phase_count and phase_count < 6:
        feed.take(m.start(PLAN, HOME))
        if phase_count >= 3:
            feed.hold(0.1, vehicle_x=PLAN.vehicle_x)
            feed.hold(0.5, theta1=PLAN.theta1_pregrasp, theta0=PLAN.theta0)
    step = m.fault("abort requested", feed.now)
    assert m.phase is Phase.FAULT and step.entered == (Phase.FAULT,)
    assert step.vehicle_speed == 0.0 and step.motor.position == feed.now.theta1
    assert m.reason == "abort requested"
    step = m.reset_fault(feed.now)
    assert m.phase is Phase.IDLE and step.entered == (Phase.IDLE,) and m.plan is None


def test_fault_in_fault_stays_and_keeps_the_new_reason():
    m = machine()
    m.fault("first")
    step = m.fault("second")
    assert m.phase is Phase.FAULT and step.entered == (Phase.FAULT,) and m.reason == "second"


def test_topology_follows_the_measured_slider():
    m = machine()
    assert m.topology(0.0) == 1
    feed = Feed(m)
    feed.take(m.start(PLAN, replace(HOME, vehicle_x=PLAN.vehicle_x)))
    feed.hold(0.5, vehicle_x=PLAN.vehicle_x, theta1=PLAN.theta1_pregrasp, theta0=PLAN.theta0)
    assert m.phase is Phase.GRASP
    assert m.topology(0.0) == 1 and m.topology(0.01) == 2 and m.topology(STROKE) == 1
    feed.hold(0.5, slider_travel=0.012)
    assert m.phase is Phase.LOCKED and m.topology(0.012) == 1  # held by the object


def test_resting_phases_have_no_timeout_and_active_ones_do():
    settings = PhaseSettings()
    assert settings.timeout(Phase.HOLD) == math.inf
    assert settings.timeout(Phase.GRASP) == settings.grasp_timeout


def test_settings_out_of_range_are_refused_by_name():
    with pytest.raises(ValueError, match=r"grasp_speed = 5.0 rad/s is outside .*\[0.01, 2\]"):
        PhaseSettings(grasp_speed=5.0)


def test_the_diagram_is_generated_from_the_transitions():
    text = phase_diagram()
    assert text.lstrip("-\n ").startswith("phase_manager") and "stateDiagram-v2" in text
    for phase in Phase:
        assert f'state "{phase.value}"' in text
    for transition in TRANSITIONS:
        if transition["source"] != "*":
            assert f"{transition['source'].value} --> {transition['dest'].value}" in text


def test_docs_phases_md_is_the_generated_diagram():
    docs = Path(__file__).resolve().parents[2] / "docs" / "phases.md"
    assert docs.read_text() == diagram_markdown(), \
        "regenerate: python -m umlm_ros.model.phases > docs/phases.md"
