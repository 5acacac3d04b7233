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

from umlm_ros.sim.calibration import ramp_thresholds

SLIDER_START_TORQUE = 12.6  # N m, Table 1 "compression torque of the spring"
LIFT_TORQUE = 30.5  # N m, Table 1 "torque required to lift the robotic arm"
TOLERANCE = 0.15


@pytest.fixture(scope="module")
def thresholds(torque_ramp):
    """The ramp's thresholds (umlm_ros.sim.calibration.ramp_thresholds: the slider starts
    0.5 mm from its left stop, locks within 0.5 mm of its right stop, and the arm lifts at
    theta0 up by 1 deg, the loading cycle's criterion). In topology 1 the lift is
    quasi-static under the ramp: the torque it needs grows by about 1.7 % per degree of
    theta1 (r1 = |d theta0 / d theta1| grows), so the arm rises with the ramp rather than
    jumping; 1 deg is well clear of the 0.006 deg that the arm moves while it is held."""
    found = ramp_thresholds(torque_ramp)
    return {
        "start": found.start_torque, "lock": found.lock_torque, "lift": found.lift_torque,
        "lock_index": found.lock_index, "lock_at_stop": found.lock_at_stop,
        "theta0": torque_ramp.series("theta0"), "slider": torque_ramp.series("slider"),
    }


def test_slider_starts_near_the_table_1_compression_torque(thresholds):
    assert thresholds["start"] == pytest.approx(SLIDER_START_TORQUE, rel=TOLERANCE)


def test_slider_locks_before_the_arm_lifts(thresholds):
    assert thresholds["lock_at_stop"]  # at the right stop, not short of it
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
