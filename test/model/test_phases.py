"""The phase machine without ROS or MuJoCo: guards, commands, timeouts, requests."""

import math
import random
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


# ---------------------------------------------------------------------- HOLD: a lost object
FINGERS = tuple(math.radians(angle) for angle in (70.0, 35.0, 36.0, 70.0, 35.0, 36.0))


def held(m, grasp_force=None, finger_angles=FINGERS):
    """A machine in HOLD with the object held: slider 20.5 mm, the fingers at FINGERS."""
    feed = Feed(m, start=replace(HOME, finger_angles=finger_angles))
    feed.take(m.start(PLAN, feed.now))
    feed.hold(0.1, vehicle_x=PLAN.vehicle_x)
    feed.hold(0.5, theta1=PLAN.theta1_pregrasp, theta0=PLAN.theta0)
    feed.hold(0.5, theta1=math.radians(137.4), slider_travel=0.0205, grasp_force=grasp_force)
    feed.hold(0.2, theta0=PLAN.theta0 + math.radians(1.0))
    feed.hold(0.5, theta1=PLAN.theta1_lift + math.radians(1.0), theta0=math.radians(72.0))
    assert m.phase is Phase.HOLD
    return feed


def lost_step(steps):
    return next(step for step in steps if Phase.FAULT in step.entered)


def test_a_held_object_stays_in_hold_for_as_long_as_nothing_moves():
    m = machine()
    feed = held(m, grasp_force=90.0)
    feed.hold(30.0, slider_travel=0.0205 + 0.0009, grasp_force=85.0,
              finger_angles=tuple(a + math.radians(4.9) for a in FINGERS))
    assert m.phase is Phase.HOLD and not m.degraded


@pytest.mark.parametrize(("changes", "reason"), [
    ({"slider_travel": 0.0205 - 0.004}, "object lost: slider travel 16.50 mm moved -4.00 mm "
                                        "from its 20.50 mm in HOLD (tolerance 1 mm)"),
    ({"finger_angles": (*FINGERS[:3], FINGERS[3] + math.radians(44.0), *FINGERS[4:])},
     "object lost: finger angle right_alpha1 moved +44.0 deg from its HOLD value "
     "(tolerance 5.0 deg)"),
    ({"grasp_force": 0.4}, "object lost: estimated grasp force 0.4 N below 2 N"),
])
def test_a_lost_object_in_hold_faults_with_the_reason(changes, reason):
    m = machine()
    feed = held(m, grasp_force=90.0)
    steps = feed.hold(0.5, **changes)
    assert m.phase is Phase.FAULT and m.reason == reason
    fault = lost_step(steps)
    assert fault.entered == (Phase.FAULT,) and fault.reasons == (reason,)
    assert fault.vehicle_speed == 0.0
    assert fault.motor.position == feed.now.theta1 and fault.motor.effort == m.settings.hold_torque
    # Each sign must last settle_time: FAULT 0.2 s after the change, not at once.
    assert steps.index(fault) == pytest.approx(m.settings.settle_time / 0.01, abs=1)


def test_a_blip_shorter_than_settle_time_is_no_loss():
    m = machine()
    feed = held(m, grasp_force=90.0)
    feed.hold(0.15, slider_travel=0.010, grasp_force=0.0,
              finger_angles=tuple(a + 0.5 for a in FINGERS))
    feed.hold(1.0, slider_travel=0.0205, grasp_force=90.0, finger_angles=FINGERS)
    assert m.phase is Phase.HOLD


def test_without_an_estimate_or_finger_angles_hold_watches_what_is_measured():
    m = machine()
    feed = held(m, grasp_force=None, finger_angles=())
    feed.hold(2.0, grasp_force=None)  # no estimate: nothing to say about the force
    assert m.phase is Phase.HOLD and m.degraded
    feed.hold(0.5, grasp_force=50.0)  # the estimator is back: it is used again
    assert m.phase is Phase.HOLD and not m.degraded
    feed.hold(0.5, grasp_force=1.0)
    assert m.phase is Phase.FAULT and "estimated grasp force 1.0 N" in m.reason


def test_release_from_hold_is_not_a_lost_object():
    m = machine()
    feed = held(m, grasp_force=90.0)
    feed.take(m.release(feed.now))
    feed.hold(0.5, theta1=RELEASE_TOP, slider_travel=0.0, grasp_force=0.0)
    assert Phase.FAULT not in feed.entered and m.phase is Phase.RETRACT


# ---------------------------------------------------------------------- safety properties
from hypothesis import given  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

MOTOR_PEAK_SPEED = 2.0  # rad/s, the motor's no-load speed (config/umlm.yaml)
MOTOR_PEAK_TORQUE = 60.0  # N*m, its peak torque
ACTIVE = [phase for phase in Phase if phase not in (Phase.IDLE, Phase.HOLD, Phase.FAULT)]


# The states of a measured cycle, in order (as held() feeds them): a random walk over them,
# with random values mixed in, reaches every phase and every guard.
SCRIPT = [
    {},  # home
    {"vehicle_x": PLAN.vehicle_x},
    {"theta1": PLAN.theta1_pregrasp, "theta0": PLAN.theta0},
    {"theta1": math.radians(137.4), "slider_travel": 0.0205},
    {"theta0": PLAN.theta0 + math.radians(1.0)},
    {"theta1": PLAN.theta1_lift + math.radians(1.0), "theta0": math.radians(72.0)},
    {"theta1": RELEASE_TOP, "slider_travel": 0.0},
    {"theta1": math.radians(60.0), "slider_travel": STROKE},
]
RANDOM_FIELDS = {"theta1": (0.0, 6.3), "theta0": (0.0, 3.2), "slider_travel": (-0.005, 0.03),
                 "vehicle_x": (-2.0, 2.0), "theta1_velocity": (-3.0, 3.0),
                 "slider_velocity": (-0.1, 0.1), "vehicle_velocity": (-1.5, 1.5)}
SETTINGS = st.fixed_dictionaries({
    "vehicle_speed_max": st.floats(0.01, 1.0), "vehicle_accel_max": st.floats(0.01, 5.0),
    "descend_speed": st.floats(0.01, 2.0), "grasp_torque": st.floats(1.0, 60.0),
    "settle_time": st.sampled_from([0.0, 0.05, 0.2]),
    "descend_timeout": st.sampled_from([0.1, 1.0, 20.0]),
    "grasp_timeout": st.sampled_from([0.1, 1.0, 15.0]),
    "lift_timeout": st.sampled_from([0.1, 20.0]),
})
PHASE_REQUESTS = {Phase.IDLE: ("start", 0.3), Phase.HOLD: ("release", 0.05),
                  Phase.FAULT: ("reset_fault", 0.2)}


def run_random(settings, seed, count=60):
    """Feed a machine ``count`` random states; yield (machine, request or None, phase before,
    entered_at before, measurement, step) for every input it took.

    A random walk over SCRIPT from each start, each state held for 1-30 samples of 10 ms,
    some fields random, some gaps past any timeout, the requests of the phase (start, release,
    reset_fault) now and then, rarely an abort or a request in the wrong phase.
    """
    rng = random.Random(seed)
    m = machine(**settings)
    now, stage, script = HOME, 0, {}
    yield m, "start", Phase.IDLE, 0.0, now, m.start(PLAN, now)
    for _ in range(count):
        stage = min(max(stage + rng.choices([-1, 0, 1, 2], [0.1, 0.35, 0.5, 0.05])[0], 0),
                    len(SCRIPT) - 1)
        script.update(SCRIPT[stage])
        values = dict(script)
        for name, (low, high) in RANDOM_FIELDS.items():
            if rng.random() < 0.05:
                values[name] = rng.uniform(low, high)
        values["grasp_force"] = rng.choice([None, 90.0, 90.0, 5.0, 1.0, 0.0,
                                            rng.uniform(0.0, 300.0)])
        values["finger_angles"] = rng.choice([(), FINGERS, FINGERS, tuple(
            rng.uniform(-0.5, 2.5) for _ in FINGERS)])
        dt = 0.01 if rng.random() < 0.85 else rng.choice([0.0, 0.3, 25.0, rng.uniform(0, 40)])
        for index in range(rng.randint(1, 30)):
            now = replace(now, time=now.time + (dt if index == 0 else 0.01), **values)
            request, chance = PHASE_REQUESTS.get(m.phase, (None, 0.0))
            if rng.random() >= chance:
                request = None
            if rng.random() < 0.01:
                request = rng.choice(["abort", "start", "release", "reset_fault"])
            before, entered_at = m.phase, m.entered_at
            try:
                step = (m.update(now) if request is None
                        else m.start(PLAN, now) if request == "start"
                        else m.release(now) if request == "release"
                        else m.fault("abort requested", now) if request == "abort"
                        else m.reset_fault(now))
            except PhaseError:
                continue
            if request == "start":
                stage, script = 0, {}
            yield m, request, before, entered_at, now, step


@given(SETTINGS, st.integers(0, 2**32 - 1))
def test_no_command_above_its_limit_and_no_timeout_without_fault(settings, seed):
    """Safety over random measurement sequences and requests: every motor command within the
    phase's and the motor's limits, every vehicle speed within the speed and acceleration
    limits (0 outside APPROACH), and a measurement past an active phase's timeout always
    leads to FAULT, so that no active phase outlives its timeout."""
    s = PhaseSettings(**settings)
    speeds = {s.hold_speed, s.descend_speed, s.grasp_speed, s.lift_speed, s.release_speed,
              s.retract_speed}
    torques = {s.hold_torque, s.descend_torque, s.grasp_torque, s.lift_torque}
    sent, sent_at = 0.0, HOME.time  # the last vehicle speed sent, and the sample it was on
    for m, request, before, entered_at, now, step in run_random(settings, seed):
        if step.motor is not None:
            command = step.motor
            assert math.isfinite(command.position)
            assert command.velocity in speeds and 0.0 < command.velocity <= MOTOR_PEAK_SPEED
            assert command.effort in torques and 0.0 < command.effort <= MOTOR_PEAK_TORQUE
        if step.vehicle_speed is not None:
            speed = step.vehicle_speed
            assert math.isfinite(speed) and abs(speed) <= s.vehicle_speed_max + 1e-12
            if m.phase is not Phase.APPROACH:
                assert speed == 0.0  # every other phase stands still
            else:  # never faster than the acceleration limit allows since the last command
                limit = s.vehicle_accel_max * (now.time - sent_at)
                assert abs(speed - sent) <= limit + 1e-9, (speed, sent, limit)
            sent = speed
        if m.phase is not Phase.APPROACH:
            sent = 0.0  # the machine's own command restarts from standing
        sent_at = now.time
        if before in ACTIVE and now.time - entered_at > s.timeout(before):
            assert step.entered == (Phase.FAULT,), (before, step)
            if request is None:  # (an abort is FAULT too, with its own reason)
                assert step.reasons[0].startswith(f"{before.value} timed out after"), step
        if m.phase in ACTIVE:
            assert now.time - m.entered_at <= s.timeout(m.phase)
