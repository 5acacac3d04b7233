"""The composed chain theta1 -> slider -> gripper input -> fingers, and the Fig. 3b sweep."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from umlm_ros.model import KinematicsError, loading_cycle_sweep


def test_grasp_chain_maps_theta1_to_slider_h_and_fingers(kin, pregrasp_theta0):
    low, high = kin.arm.grasping_interval(pregrasp_theta0)
    state = kin.grasp(np.linspace(high, low, 101), pregrasp_theta0)
    assert state.slider_travel[0] == pytest.approx(0.0, abs=1e-12)
    assert state.slider_travel[-1] == pytest.approx(kin.arm.slider_stroke)
    assert np.all(np.diff(state.slider_travel) > 0.0)
    assert np.all(np.diff(state.alpha1_free) > 0.0)  # the fingers close


def test_grasp_input_ratio_matches_finite_differences(kin, pregrasp_theta0):
    low, high = kin.arm.grasping_interval(pregrasp_theta0)
    theta1 = np.linspace(low + 1e-3, high - 1e-3, 300)
    ratio = kin.grasp_input_ratio(kin.grasp(theta1, pregrasp_theta0))
    step = 1e-6
    plus = kin.grasp(theta1 + step, pregrasp_theta0).gripper.theta9
    minus = kin.grasp(theta1 - step, pregrasp_theta0).gripper.theta9
    fd = (plus - minus) / (2 * step)
    np.testing.assert_allclose(ratio, fd, rtol=1e-6)
    assert np.all(ratio < 0.0)  # theta1 falling closes the gripper


@pytest.fixture(scope="module")
def sweep(kin, pregrasp_theta1):
    """The demo's cycle: home 60 deg, pre-grasp 153.8 deg, lift to 90 deg."""
    return loading_cycle_sweep(kin, math.radians(60.0), pregrasp_theta1, math.radians(90.0))


def test_cycle_sweep_has_the_three_phases_of_fig_3b(sweep, kin, params):
    descend, grasp, lift = (sweep.phase == k for k in range(3))
    assert np.all(np.diff(sweep.theta0[descend]) < 0.0)  # i: the arm descends
    assert np.all(np.diff(sweep.theta1[descend]) > 0.0)  # motor counter-clockwise
    assert np.ptp(sweep.theta0[grasp]) == 0.0  # ii-iv: theta0 held
    assert np.all(np.diff(sweep.theta4[grasp]) < 0.0)  # theta4 falls: the slider moves
    assert np.all(np.diff(sweep.theta1[grasp]) < 0.0)  # motor clockwise
    assert np.all(np.diff(sweep.theta0[lift]) > 0.0)  # v: the arm lifts
    assert np.all(sweep.theta4[lift] == params.arm.theta4_right_stop)
    assert sweep.slider_travel[lift] == pytest.approx(kin.arm.slider_stroke)


def test_cycle_sweep_is_continuous_at_the_switches(sweep):
    for name in ("theta0", "theta1", "theta4", "slider_travel"):
        jumps = np.abs(np.diff(getattr(sweep, name)))
        assert np.max(jumps) < 0.02, name


def test_cycle_sweep_time_follows_constant_motor_speed(sweep):
    speed = np.abs(np.diff(sweep.theta1)) / np.maximum(np.diff(sweep.time), 1e-300)
    moving = np.diff(sweep.time) > 0
    np.testing.assert_allclose(speed[moving], 0.5)


def test_cycle_sweep_refuses_a_lift_that_does_not_start_below_the_lock(kin, pregrasp_theta1):
    with pytest.raises(KinematicsError, match="lift_theta1 = 140.000 deg must be below"):
        loading_cycle_sweep(kin, math.radians(60.0), pregrasp_theta1, math.radians(140.0))
    with pytest.raises(KinematicsError, match="descending needs theta1 to rise"):
        loading_cycle_sweep(kin, pregrasp_theta1, math.radians(60.0), math.radians(90.0))


# ---------------------------------------------------------------------- properties
@given(theta1=st.floats(0.99, 4.81), theta0=st.floats(0.6, 1.6),
       fraction=st.floats(-0.2, 1.2))
def test_property_the_chain_refuses_with_kinematics_errors_only_and_gives_no_nan(
        kin, theta1, theta0, fraction):
    """The lift at any motor angle of the servo range; the grasp at any held theta0 near the
    arm's range, the motor angle a fraction of its grasping interval there (beyond [0, 1]:
    outside it). A pose that cannot be assembled is a KinematicsError (the documented domain
    error); every pose that can be has finite values all along the chain."""
    try:
        lifting = kin.arm.solve_lifting(theta1)
    except KinematicsError:
        pass
    else:
        assert all(np.all(np.isfinite(getattr(lifting, name))) for name in
                   ('theta0', 'theta2', 'theta4')), lifting
    try:
        low, high = kin.arm.grasping_interval(theta0)
        state = kin.grasp(low + fraction * (high - low), theta0)
    except KinematicsError:
        return
    values = [state.arm.theta0, state.arm.theta2, state.arm.theta4, state.slider_travel,
              state.gripper.theta9, state.alpha1_free, kin.grasp_input_ratio(state)]
    assert all(np.all(np.isfinite(value)) for value in values), state
