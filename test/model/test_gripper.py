"""Gripper input (Eqs. 9-19) and finger loops (Eqs. 20-26): closure, rates, errors."""

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from umlm_ros.model import (
    FingerKinematics,
    GripperInputKinematics,
    KinematicsError,
    OutOfReachError,
    link_direction,
)

STEP = 1e-7


@pytest.fixture(scope="module", params=["A", "B"])
def group_params(request, params):
    """Parameters with gripper group A or B."""
    return params.with_group(request.param)


@pytest.fixture(scope="module")
def gripper_input(group_params, arm):
    """Slider-input kinematics of the group."""
    return GripperInputKinematics(
        group_params.gripper_input, group_params.group, arm.slider_stroke
    )


@pytest.fixture(scope="module")
def finger(group_params):
    """Finger kinematics of the group."""
    return FingerKinematics(group_params.finger, group_params.group)


def _relative_error(actual, expected):
    return np.max(np.abs(actual - expected) / np.maximum(np.abs(expected), 1.0))


# --------------------------------------------------------------------------- gripper input
def _input_residuals(gripper_input, state):
    """Eq. 10 and Eq. 17 (pusher form) rebuilt from the solved angles, m."""
    g = gripper_input.geometry
    eq10_x = g.l11 * np.cos(state.theta5 - math.pi / 2) - state.l9 - g.l12 * np.cos(
        math.pi - state.theta6
    )
    eq10_y = g.l10 + g.l11 * np.sin(state.theta5 - math.pi / 2) - g.l12 * np.sin(
        math.pi - state.theta6
    )
    # pin + l15 (-sin t8, -cos t8) - (l16 / 2) e(t9) = MCP
    l15 = g.l15 * np.stack([-np.sin(state.theta8), -np.cos(state.theta8)], axis=-1)
    half = 0.5 * gripper_input.group.l16 * link_direction(state.theta9)
    eq17 = state.drive_pin + l15 - half - gripper_input.left_mcp
    return np.stack([eq10_x, eq10_y], axis=-1), eq17


def test_gripper_input_closes_over_the_stroke(gripper_input):
    state = gripper_input.solve(np.linspace(0.0, gripper_input.slider_stroke, 5001))
    eq10, eq17 = _input_residuals(gripper_input, state)
    assert np.max(np.abs(eq10)) <= 1e-9
    assert np.max(np.abs(eq17)) <= 1e-9
    assert state.h == pytest.approx(
        gripper_input.geometry.l13 * np.sin(math.pi - state.theta6 - gripper_input.geometry.alpha)
    )


def test_slider_travel_closes_the_finger_input_monotonically(gripper_input):
    state = gripper_input.solve(np.linspace(0.0, gripper_input.slider_stroke, 2001))
    assert np.all(np.diff(state.theta9) > 0.0)
    assert np.all(np.diff(state.h) > 0.0)  # the pusher rises as the slider moves right
    # The gripper rides on the arm, not on the slider: l6 + l9 stays constant.
    assert np.allclose(state.l9 + state.slider_travel, gripper_input.geometry.l9_open)


def test_gripper_input_rates_match_finite_differences(gripper_input):
    travel = np.linspace(1e-4, gripper_input.slider_stroke - 1e-4, 400)
    state = gripper_input.solve(travel)
    rates = gripper_input.rates(state, 1.0)
    plus, minus = gripper_input.solve(travel + STEP), gripper_input.solve(travel - STEP)
    for name, rate in (
        ("theta5", rates.omega5), ("theta6", rates.omega6), ("h", rates.h_dot),
        ("theta9", rates.omega9),
    ):
        fd = (getattr(plus, name) - getattr(minus, name)) / (2 * STEP)
        assert _relative_error(rate, fd) <= 1e-6, name


def test_mirrored_fingers_share_the_pusher(gripper_input):
    points = gripper_input.pusher_points(gripper_input.solve(0.01))
    assert points["left_mcp"][0] == pytest.approx(-points["right_mcp"][0])
    assert points["drive_pin"][0] == 0.0


def test_travel_beyond_the_stops_raises_with_the_stroke(gripper_input):
    stroke = f"{gripper_input.slider_stroke:.6g}".replace(".", r"\.")
    with pytest.raises(OutOfReachError, match=rf"slider_travel = 0\.05 m .* \[0, {stroke}\]"):
        gripper_input.solve(0.05)
    with pytest.raises(OutOfReachError, match="slider_travel = -0.001"):
        gripper_input.solve(np.array([0.0, -0.001]))


def test_unassemblable_gripper_input_is_refused(params, arm):
    geometry = replace(params.gripper_input, l15=0.02)
    with pytest.raises(KinematicsError, match="gripper input cannot be assembled"):
        GripperInputKinematics(geometry, params.group, arm.slider_stroke)


# --------------------------------------------------------------------------- fingers
def _grid(finger, n=61):
    angles = np.linspace(0.0, finger.geometry.alpha_max, n)
    return np.meshgrid(angles, angles, indexing="ij")


def test_finger_loops_close_on_a_dense_grid(finger):
    alpha2, alpha3 = _grid(finger)
    loop1, loop2 = finger.loop_residuals(finger.solve(alpha2, alpha3))
    assert np.max(np.abs(loop1)) <= 1e-9
    assert np.max(np.abs(loop2)) <= 1e-9


def test_link_lengths_are_kept(finger):
    alpha2, alpha3 = _grid(finger, 21)
    p = finger.solve(alpha2, alpha3).points
    f, g = finger.geometry, finger.group
    for a, b, length in (("K", "N", f.l23), ("N", "S", f.l24), ("M", "N", g.l21),
                         ("R", "S", g.l22), ("O", "K", g.l16), ("S", "tip", finger.l25)):
        np.testing.assert_allclose(np.linalg.norm(p[a] - p[b], axis=-1), length, atol=1e-12)


def test_distal_triangle_obeys_eq_26(finger):
    f, g = finger.geometry, finger.group
    cosine = (f.l20**2 + g.l22**2 - finger.l25**2) / (2 * f.l20 * g.l22)
    assert cosine == pytest.approx(math.cos(f.distal_link_angle))


def test_transmission_ratios_match_finite_differences(finger):
    alpha2, alpha3 = _grid(finger, 25)
    inner = (slice(1, -1), slice(1, -1))
    alpha2, alpha3 = alpha2[inner], alpha3[inner]
    d2, d3 = finger.transmission_ratios(finger.solve(alpha2, alpha3))
    step = 1e-6
    fd2 = (finger.solve(alpha2 + step, alpha3).psi1 - finger.solve(alpha2 - step, alpha3).psi1)
    fd3 = (finger.solve(alpha2, alpha3 + step).psi1 - finger.solve(alpha2, alpha3 - step).psi1)
    assert _relative_error(d2, fd2 / (2 * step)) <= 1e-6
    assert _relative_error(d3, fd3 / (2 * step)) <= 1e-6


def test_pushing_the_input_closes_both_joints(finger):
    """With the proximal phalanx held, the input link drives PIP and DIP closed (T > 0)."""
    d2, d3 = finger.transmission_ratios(finger.solve(*_grid(finger)))
    assert np.all(d2 > 0.0) and np.all(d3 > 0.0)


def test_transmission_matrix_structure(finger):
    linkage = finger.solve(np.radians([45.0, 30.0]), np.radians([45.0, 10.0]))
    matrix = finger.transmission_matrix(linkage)
    d2, d3 = finger.transmission_ratios(linkage)
    assert matrix.shape == (2, 3, 3)
    np.testing.assert_allclose(matrix[:, 0, 1:], np.stack([d2, d3], axis=-1))
    np.testing.assert_allclose(matrix[:, 1:, 1:], np.broadcast_to(np.eye(2), (2, 2, 2)))


def test_free_finger_angle_inverts_the_input_angle(finger):
    alpha1 = np.radians(np.linspace(40.0, 150.0, 12))
    theta9 = finger.input_angle(alpha1, 0.0, 0.0)
    np.testing.assert_allclose(finger.free_alpha1(theta9), alpha1, atol=1e-12)


def test_phalanx_points_follow_the_paper_convention(finger):
    """Sec. 4: P1 = -d1 (cos alpha1, sin alpha1); the finger is l18 + l19 + l20 long straight."""
    f = finger.geometry
    points = finger.phalanx_points(math.radians(45.0), 0.0, 0.0)
    direction = -np.array([math.cos(math.radians(45.0)), math.sin(math.radians(45.0))])
    np.testing.assert_allclose(points["pip"], f.l18 * direction, atol=1e-15)
    np.testing.assert_allclose(points["tip"], (f.l18 + f.l19 + f.l20) * direction, atol=1e-15)


def test_finger_angles_outside_the_working_range_raise(finger):
    with pytest.raises(OutOfReachError, match=r"alpha3 = .* outside the reachable interval"):
        finger.solve(0.1, math.radians(75.0))
    with pytest.raises(OutOfReachError, match="alpha2 = -0.1"):
        finger.solve(-0.1, 0.0)


def test_unassemblable_finger_is_refused(params):
    geometry = replace(params.finger, l23=0.01)
    with pytest.raises(KinematicsError, match=r"finger loops cannot be assembled .* finger\.l23"):
        FingerKinematics(geometry, params.group)


def test_finger_whose_input_opens_a_joint_is_refused(params):
    geometry = replace(params.finger, distal_link_angle=math.radians(-162.5), l23=0.046)
    with pytest.raises(KinematicsError, match="must close both the PIP and DIP joints"):
        FingerKinematics(geometry, params.group)


@settings(deadline=None)
@given(alpha2=st.floats(0.01, 1.0), alpha3=st.floats(0.01, 1.0))
def test_property_finger_closure_and_transmission(params, alpha2, alpha3):
    finger = FingerKinematics(params.finger, params.group)
    linkage = finger.solve(alpha2, alpha3)
    loop1, loop2 = finger.loop_residuals(linkage)
    assert max(np.max(np.abs(loop1)), np.max(np.abs(loop2))) <= 1e-9
    d2, d3 = finger.transmission_ratios(linkage)
    step = 1e-6
    fd3 = (finger.solve(alpha2, alpha3 + step).psi1 - finger.solve(alpha2, alpha3 - step).psi1)
    assert float(d3) == pytest.approx(float(fd3) / (2 * step), rel=1e-5)
    assert d2 > 0.0 and d3 > 0.0


def test_gripper_input_transmits_well_over_the_stroke(gripper_input):
    """docs/model.md states: bell crank >= 62.6 deg, drive coupler >= 54.5 deg for A and B."""
    state = gripper_input.solve(np.linspace(0.0, gripper_input.slider_stroke, 2001))
    angles = gripper_input.transmission_angles(state)
    assert np.degrees(angles["bell_crank"].min()) >= 62.65
    assert np.degrees(angles["drive"].min()) >= 54.55


def test_pusher_nears_its_dead_point_at_the_right_stop(gripper_input):
    """docs/model.md: theta6 + alpha = 88.3 deg at the stop, the dead point at 1.04 x stroke.

    Near the dead point h barely moves with the slider, so the fingers' loads, which reach
    the slider through dh/ds, can hardly push it back off its stop.
    """
    stroke = gripper_input.slider_stroke
    state = gripper_input.solve(np.linspace(0.0, stroke, 401))
    end = math.degrees(state.theta6[-1] + gripper_input.geometry.alpha)
    assert end == pytest.approx(88.3, abs=0.05)
    rates = gripper_input.rates(state, 1.0)
    assert np.all(rates.h_dot > 0.0)  # h still rises: the dead point lies beyond the stop
    assert rates.h_dot[-1] < 0.1 * rates.h_dot[0]
    assert np.all(np.diff(state.theta9) > 0.0)


def test_finger_transmission_angles_stay_away_from_dead_points(finger):
    """docs/model.md states >= 19 deg on [0, 60 deg]^2 and >= 36 deg on [0, 45 deg]^2 except
    at N between l21 and l24 (>= 19 deg everywhere)."""
    alpha2, alpha3 = _grid(finger, 121)
    angles = finger.transmission_angles(finger.solve(alpha2, alpha3))
    for name, value in angles.items():
        assert np.degrees(value.min()) >= 19.0, name
    inner = (alpha2 <= math.radians(45.0) + 1e-9) & (alpha3 <= math.radians(45.0) + 1e-9)
    for name in ("K", "N_loop1", "S"):
        assert np.degrees(angles[name][inner].min()) >= 36.0, name


def test_batched_loops_match_one_group_at_a_time(params):
    """solve_finger_loops broadcasts design lengths (PSO particles) against poses."""
    from umlm_ros.model.gripper import finger_transmission_ratios, solve_finger_loops

    groups = [params.gripper_groups[name] for name in ("A", "B")]
    l16 = np.array([[g.l16] for g in groups])
    l21 = np.array([[g.l21] for g in groups])
    l22 = np.array([[g.l22] for g in groups])
    alpha = np.radians([10.0, 30.0, 45.0, 60.0])
    linkage, valid = solve_finger_loops(params.finger, l16, l21, l22, alpha, alpha[::-1])
    assert valid.shape == (2, 4) and np.all(valid)
    ratios = finger_transmission_ratios(params.finger, l16, l21, l22, linkage)
    for row, group in enumerate(groups):
        single = FingerKinematics(params.finger, group)
        one = single.solve(alpha, alpha[::-1])
        np.testing.assert_allclose(linkage.psi1[row], one.psi1, atol=1e-14)
        for batched, alone in zip(ratios, single.transmission_ratios(one), strict=True):
            np.testing.assert_allclose(batched[row], alone, rtol=1e-13)
