"""Calibration against Table 1: the torque ramp at the pre-grasp pose (issue 4).

With the default SceneOptions (slider preload 170 N, 4 kg on the arm, 55 N m of dry friction
at G) and the slider's right stop at theta4 = 27 deg (config/umlm.yaml; docs/simulation.md),
a slow clockwise torque ramp at the pre-grasp pose must move the slider first (Table 1:
12.6 N m), lock it at the right stop, and only then lift the loaded arm (Table 1: 30.5 N m);
each threshold within 15 %.
"""

import math

import numpy as np
import pytest

SLIDER_START_TORQUE = 12.6  # N m, Table 1 "compression torque of the spring"
LIFT_TORQUE = 30.5  # N m, Table 1 "torque required to lift the robotic arm"
TOLERANCE = 0.15
# theta0 rise that counts as lifting: the same 1 deg as the loading cycle's phase detection
# (umlm_ros/sim/cycle.py). In topology 1 the lift is quasi-static under the ramp: the torque
# it needs grows by about 1.7 % per degree of theta1 (r1 = |d theta0 / d theta1| grows), so the
# arm rises with the ramp rather than jumping; 1 deg is well clear of the 0.006 deg that the
# arm moves while it is held.
LIFT_ANGLE = math.radians(1.0)


def _first(condition):
    indices = np.flatnonzero(condition)
    return int(indices[0]) if indices.size else None


@pytest.fixture(scope="module")
def thresholds(torque_ramp):
    slider = np.array([q["slider"] for q in torque_ramp.states])
    theta0 = np.array([q["theta0"] for q in torque_ramp.states])
    start = _first(slider > 0.5e-3)
    lock = _first(slider > torque_ramp.stroke - 0.5e-3)
    lift = _first(theta0 - torque_ramp.theta0_pregrasp > LIFT_ANGLE)
    torque = torque_ramp.torque
    return {
        "start": None if start is None else torque[start],
        "lock": None if lock is None else torque[lock],
        "lift": None if lift is None else torque[lift],
        "lock_index": lock, "theta0": theta0, "slider": slider,
    }


def test_slider_starts_near_the_table_1_compression_torque(thresholds):
    assert thresholds["start"] == pytest.approx(SLIDER_START_TORQUE, rel=TOLERANCE)


def test_slider_locks_before_the_arm_lifts(thresholds):
    assert thresholds["start"] < thresholds["lock"] < thresholds["lift"]


def test_theta0_is_held_while_the_slider_travels(thresholds):
    """Topology 2 emerges: the arm stays put (within 0.05 deg) until the slider locks."""
    before_lock = thresholds["theta0"][: thresholds["lock_index"]]
    pregrasp = before_lock[0]
    assert np.max(np.abs(before_lock - pregrasp)) < math.radians(0.05)


def test_loaded_arm_lifts_near_the_table_1_lift_torque(thresholds):
    assert thresholds["lift"] == pytest.approx(LIFT_TORQUE, rel=TOLERANCE)


def test_lift_stays_within_the_motor(thresholds):
    assert thresholds["lift"] < 40.0


def test_the_fingers_wrap_the_sphere_at_the_lock(torque_ramp, thresholds):
    q = torque_ramp.states[thresholds["lock_index"]]
    for side in ("left", "right"):
        assert q[f"{side}_alpha2"] > math.radians(20.0)
        assert q[f"{side}_alpha3"] > math.radians(20.0)


def test_loops_stay_closed_over_descend_grasp_and_lift(torque_ramp):
    """Issue 4: loop-closure error <= 0.5 mm (max) over a full descend-grasp-lift cycle."""
    assert torque_ramp.descent_loop_error <= 0.5e-3
    assert np.max(torque_ramp.loop_error) <= 0.5e-3
