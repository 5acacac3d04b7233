"""The grasp envelope's cases and their classification (umlm_ros/sim/envelope.py, issue 11)."""

import math

import numpy as np
import pytest

from umlm_ros.model.parameters import default_config_path, load_parameters
from umlm_ros.model.phases import Phase
from umlm_ros.sim.cycle import CycleRecord
from umlm_ros.sim.envelope import (
    EJECTED_MOTION,
    LIFT_MIN,
    SLIP_MAX,
    EnvelopeCase,
    case_parameters,
    classify,
    run_case,
)

PARAMS = load_parameters(default_config_path())
LIMIT = 60.0


def record_of(phases, positions, in_palm=None):
    """A CycleRecord with the object's world positions and (default: fixed) palm positions."""
    record = CycleRecord(object_radius=0.05)
    in_palm = in_palm if in_palm is not None else [np.zeros(3)] * len(phases)
    for phase, position, palm in zip(phases, positions, in_palm, strict=True):
        record.phase.append(phase)
        record.object_position.append(np.asarray(position, dtype=float))
        record.object_in_palm.append(np.asarray(palm, dtype=float))
        record.object_rotation_in_palm.append(np.eye(3))
    return record


GRASP_THEN_LIFT = [Phase.DESCEND, Phase.GRASP, Phase.GRASP, Phase.LIFT, Phase.HOLD, Phase.HOLD]


def rises(*z):
    return [(0.0, 0.0, height) for height in z]


def test_a_lifted_object_that_stays_in_the_palm_is_held():
    record = record_of(GRASP_THEN_LIFT, rises(0, 0, 0, 0.03, 0.1, 0.1))
    outcome, detail = classify(record, [5.0] * 6, [False, True, True, True, True, True], LIMIT)
    assert outcome == "held" and "lifted 100 mm" in detail


def test_no_touch_before_the_lift_is_a_miss_even_if_a_phalanx_touches_later():
    record = record_of(GRASP_THEN_LIFT, rises(0, 0, 0, 0, 0, 0))
    assert classify(record, [5.0] * 6, [False, False, False, True, True, True], LIMIT)[0] == \
        "missed"


def test_an_object_caught_as_the_arm_lifts_and_held_counts_as_held():
    record = record_of(GRASP_THEN_LIFT, rises(0, 0, 0, 0.0, 0.06, 0.06))
    outcome, detail = classify(record, [5.0] * 6, [False, False, False, True, True, True], LIMIT)
    assert outcome == "held" and "caught as the arm lifted" in detail


def test_an_arm_that_never_lifts_is_an_overload():
    phases = [Phase.DESCEND, Phase.GRASP, Phase.GRASP, Phase.HOLD]
    record = record_of(phases, rises(0, 0, 0, 0))
    outcome, detail = classify(record, [5.0, 30.0, 60.0, 60.0], [False, True, True, True], LIMIT)
    assert outcome == "overload" and "never lifted" in detail


def test_an_object_pushed_away_before_the_lift_is_ejected():
    away = EJECTED_MOTION + 0.005
    positions = [(0, 0, 0), (away / 2, 0, 0), (away, 0, 0), (away, 0, -0.05), (away, 0, -0.1),
                 (away, 0, -0.1)]
    outcome, detail = classify(record_of(GRASP_THEN_LIFT, positions), [5.0] * 6,
                               [False, True, True, False, False, False], LIMIT)
    assert outcome == "ejected" and f"{away * 1e3:.0f} mm" in detail


def test_a_stalled_arm_with_the_object_in_hand_is_an_overload():
    record = record_of(GRASP_THEN_LIFT, rises(0, 0, 0, 0.01, 0.02, 0.02))
    outcome, _ = classify(record, [5, 40, 59.5, 60, 60, 60], [False] + [True] * 5, LIMIT)
    assert outcome == "overload"
    # Below the limit the same record is an object that left the hand... only if it left it.
    in_palm = [np.zeros(3)] * 4 + [np.array([0.0, 0.0, -0.1])] * 2
    record = record_of(GRASP_THEN_LIFT, rises(0, 0, 0, 0.03, 0.0, 0.0), in_palm)
    assert classify(record, [5, 20, 25, 25, 20, 20], [False] + [True] * 5, LIMIT)[0] == \
        "slid out"


@pytest.mark.parametrize("axis, where", [((0.0, 0.0, 1.0), "along the arm"),
                                         ((1.0, 0.0, 0.0), "between the fingers")])
def test_an_object_that_slid_out_says_where_it_left_the_hand(axis, where):
    in_palm = [np.zeros(3)] * 4 + [np.array([0.005, 0.0, -0.03]), np.array([0.01, 0.0, -0.2])]
    record = record_of(GRASP_THEN_LIFT, rises(0, 0, 0, 0.02, 0.0, -0.1), in_palm)
    outcome, detail = classify(record, [5.0] * 6, [False] + [True] * 5, LIMIT, axis)
    assert outcome == "slid out" and where in detail


def test_a_lifted_object_moving_in_the_palm_is_slipping():
    in_palm = [np.zeros(3)] * 5 + [np.array([SLIP_MAX + 1e-3, 0.0, 0.0])]
    record = record_of(GRASP_THEN_LIFT, rises(0, 0, 0, 0.03, LIFT_MIN + 0.01, LIFT_MIN + 0.01),
                       in_palm)
    outcome, detail = classify(record, [5.0] * 6, [False] + [True] * 5, LIMIT)
    assert outcome == "slipping" and "4.0 mm" in detail


def test_case_parameters_set_the_size_and_mass_of_the_case_only():
    sphere = case_parameters(PARAMS, EnvelopeCase("sphere", 3.0, 0.08)).objects
    assert (sphere.sphere_mass, sphere.sphere_diameter) == (3.0, 0.08)
    assert sphere.cylinder_mass == PARAMS.objects.cylinder_mass
    kept = case_parameters(PARAMS, EnvelopeCase("cylinder", 2.0)).objects
    assert kept.cylinder_diameter == PARAMS.objects.cylinder_diameter
    assert case_parameters(PARAMS, EnvelopeCase("irregular", 1.5, seed=4)).objects \
        .irregular_mass == 1.5
    with pytest.raises(ValueError, match="diameter applies to the sphere and the cylinder"):
        case_parameters(PARAMS, EnvelopeCase("prism", 1.0, 0.05))
    with pytest.raises(ValueError, match="object_name = 'cube'"):
        case_parameters(PARAMS, EnvelopeCase("cube", 1.0))


def test_the_table_1_sphere_is_held_in_the_simulator():
    outcome = run_case(PARAMS, EnvelopeCase("sphere", PARAMS.objects.sphere_mass))
    assert outcome.held, outcome
    assert outcome.lift > LIFT_MIN and outcome.slip < SLIP_MAX and outcome.touched
    assert outcome.torque_limit == LIMIT and 0 < outcome.peak_torque <= LIMIT * 1.001
    # It lifts with the slider on its stop (the paper's order: the arm after the lock).
    assert outcome.slider_at_lift == pytest.approx(outcome.stroke, abs=0.5e-3)
    assert outcome.stroke == pytest.approx(0.02136, abs=1e-5)
    assert outcome.case.label == "sphere 0.52 kg"


def test_a_sphere_the_open_hand_cannot_clear_is_not_placed():
    outcome = run_case(PARAMS, EnvelopeCase("sphere", 1.0, 0.4))
    assert outcome.outcome == "not placed" and not outcome.held
    assert math.isnan(outcome.lift) and outcome.detail
