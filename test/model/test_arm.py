"""Arm kinematics (Eqs. 2-8): closure, rates against finite differences, Fig. 3b, errors."""

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from umlm_ros.model import (
    ArmKinematics,
    GraspEnd,
    KinematicsError,
    OutOfReachError,
    Topology,
    arm_direction,
)
from umlm_ros.model.arm import SERVO_END_MARGIN, SERVO_MAX_LEVER
from umlm_ros.model.planar import circle_intersection, cross

STEP = 1e-6  # rad (or s) for central differences
RTOL = 1e-6


def _inner(interval, n, margin=1e-3):
    low, high = interval
    return np.linspace(low + margin, high - margin, n)


def _lifting_grid(arm, n=20001):
    return arm.solve_lifting(_inner(arm.lifting_interval(), n))


def _grasp_poses(arm, n=2001):
    """Topology 2 at several held theta0 across the part of the descent that can grasp."""
    low, high = arm.grasping_theta0_interval()
    theta0s = np.linspace(low, high, 11)[1:-1]
    return [(t0, arm.solve_grasping(_inner(arm.grasping_interval(t0), n), t0)) for t0 in theta0s]


def _grasp_by_continuation(arm, pregrasp_theta1, samples=1001):
    """Lock theta1 of topology 2 (NaN where none), found without the solver's branch logic.

    The slider's own motion is followed: theta4 steps from the left stop to the right stop,
    which puts C = P + l7 u(theta0 - theta4); B, on the circles of radius l2 about A and l3
    about C, is taken as the solution nearer to the previous B, starting at the descent pose
    (topology 1, left stop) at ``pregrasp_theta1``. The grasp exists if the loop closes all
    the way, theta2 stays in (0, pi) and theta1 never rises (by more than 1e-13 rad) above
    the lowest value it had: the motor turns one way. The lock is theta1 at the right stop.
    Unlike stepping theta1, this stays well defined at a dead point of topology 2 (B, C, P
    aligned), where theta1 turns back. The first steps grow geometrically from 1e-12 rad, so
    a dead point just past the descent pose is seen too; it is missed only within about
    2e-7 rad of theta1 from the descent pose where that dead point sits exactly.
    """
    g = arm.geometry
    span = g.theta4_left_stop - g.theta4_right_stop
    offsets = np.concatenate([np.geomspace(1e-12, 1e-3, 100), np.linspace(1e-3, span, samples)])
    pregrasp = np.atleast_1d(np.asarray(pregrasp_theta1, dtype=float))
    descent = arm.solve_lifting(pregrasp)
    theta0 = descent.theta0
    p = arm.pivot_g + g.l8 * arm_direction(theta0)
    b = arm.points(descent)["B"]
    theta1 = pregrasp.copy()
    lowest = pregrasp.copy()
    grasps = np.ones(pregrasp.shape, dtype=bool)
    origin = np.zeros_like(b)
    for offset in offsets:
        c = p + g.l7 * arm_direction(theta0 - (g.theta4_left_stop - offset))
        left, _ = circle_intersection(origin, g.l2, c, g.l3, 1)
        right, _ = circle_intersection(origin, g.l2, c, g.l3, -1)
        nearer_left = np.linalg.norm(left - b, axis=-1) <= np.linalg.norm(right - b, axis=-1)
        b = np.where(nearer_left[:, None], left, right)
        theta1 = theta1 + np.mod(np.arctan2(b[:, 1], b[:, 0]) - theta1 + math.pi,
                                 2 * math.pi) - math.pi
        coupler = c - b  # along theta1 + theta2 + pi
        theta2 = np.mod(np.arctan2(-coupler[:, 1], -coupler[:, 0]) - theta1, 2 * math.pi)
        grasps &= np.all(np.isfinite(b), axis=-1) & (theta2 > 0) & (theta2 < math.pi)
        grasps &= theta1 <= lowest + 1e-13
        lowest = np.minimum(lowest, theta1)
    return np.where(grasps, theta1, np.nan)


def _close(actual, expected):
    scale = np.maximum(np.abs(expected), 1.0)
    return np.max(np.abs(actual - expected) / scale)


# --------------------------------------------------------------------------- closure
def test_lifting_loop_closes_on_a_dense_grid(arm):
    pose = _lifting_grid(arm)
    assert np.max(np.abs(arm.loop_residual(pose))) <= 1e-9


def test_lifting_loop_closes_with_the_slider_at_its_right_stop(arm, params):
    theta4 = params.arm.theta4_right_stop
    pose = arm.solve_lifting(_inner(arm.lifting_interval(theta4), 20001), theta4)
    assert np.max(np.abs(arm.loop_residual(pose))) <= 1e-9


def test_grasping_loop_closes_on_dense_grids(arm):
    for _, pose in _grasp_poses(arm):
        assert np.max(np.abs(arm.loop_residual(pose))) <= 1e-9


def test_scalar_input_gives_scalar_output(arm):
    pose = arm.solve_lifting(2.0)
    assert np.ndim(pose.theta0) == 0 and np.ndim(pose.theta2) == 0


def test_theta1_is_wrapped_into_the_interval(arm):
    theta1 = np.array([1.5, 2.5, 3.5])
    np.testing.assert_allclose(
        arm.solve_lifting(theta1 + 2 * math.pi).theta0, arm.solve_lifting(theta1).theta0
    )


# --------------------------------------------------------------------------- rates
def _fd_lifting(arm, theta1, theta4=None):
    plus = arm.solve_lifting(theta1 + STEP, theta4)
    minus = arm.solve_lifting(theta1 - STEP, theta4)
    return (plus.theta0 - minus.theta0) / (2 * STEP), (plus.theta2 - minus.theta2) / (2 * STEP)


def test_lifting_velocities_match_finite_differences(arm):
    theta1 = _inner(arm.lifting_interval(), 500, 1e-2)
    rates = arm.velocities(arm.solve_lifting(theta1), 1.0, Topology.LIFTING)
    d_theta0, d_theta2 = _fd_lifting(arm, theta1)
    assert _close(rates.omega0, d_theta0) <= RTOL
    assert _close(rates.omega2, d_theta2) <= RTOL
    assert np.all(rates.omega4 == 0.0)


def test_grasping_velocities_match_finite_differences(arm):
    for theta0, _ in _grasp_poses(arm, 3):
        theta1 = _inner(arm.grasping_interval(theta0), 300, 1e-2)
        rates = arm.velocities(arm.solve_grasping(theta1, theta0), 1.0, Topology.GRASPING)
        plus = arm.solve_grasping(theta1 + STEP, theta0)
        minus = arm.solve_grasping(theta1 - STEP, theta0)
        assert _close(rates.omega4, (plus.theta4 - minus.theta4) / (2 * STEP)) <= RTOL
        assert _close(rates.omega2, (plus.theta2 - minus.theta2) / (2 * STEP)) <= RTOL
        assert np.all(rates.omega0 == 0.0)


def test_velocities_scale_with_omega1(arm):
    pose = arm.solve_lifting(_inner(arm.lifting_interval(), 50))
    one = arm.velocities(pose, 1.0, Topology.LIFTING)
    three = arm.velocities(pose, -3.0, Topology.LIFTING)
    np.testing.assert_allclose(three.omega0, -3.0 * one.omega0)


def second_derivative(function, step=2e-3):
    """Central second difference of function(t) at t = 0, Richardson-extrapolated (O(h^4))."""

    def central(h):
        return (function(h) - 2 * function(0.0) + function(-h)) / h**2

    return (4 * central(step / 2) - central(step)) / 3


def _acceleration_fd(arm, topology, theta1, omega1, beta1, theta0=None):
    """Second time derivative of the solved angles along theta1(t) = t1 + w1 t + b1 t^2/2."""

    def solve(t):
        angle = theta1 + omega1 * t + 0.5 * beta1 * t**2
        if topology == Topology.LIFTING:
            return arm.solve_lifting(angle)
        return arm.solve_grasping(angle, theta0)

    first = "theta0" if topology == Topology.LIFTING else "theta4"
    return (
        second_derivative(lambda t: getattr(solve(t), first)),
        second_derivative(lambda t: solve(t).theta2),
    )


@pytest.mark.parametrize("beta1", [0.0, 0.7])
def test_lifting_accelerations_match_finite_differences(arm, beta1):
    theta1 = _inner(arm.lifting_interval(), 200, 5e-2)
    omega1 = 0.8
    pose = arm.solve_lifting(theta1)
    rates = arm.velocities(pose, omega1, Topology.LIFTING)
    acc = arm.accelerations(pose, rates, Topology.LIFTING, beta1)
    fd0, fd2 = _acceleration_fd(arm, Topology.LIFTING, theta1, omega1, beta1)
    assert _close(acc.beta0, fd0) <= RTOL
    assert _close(acc.beta2, fd2) <= RTOL


@pytest.mark.parametrize("beta1", [0.0, -0.4])
def test_grasping_accelerations_match_finite_differences(arm, pregrasp_theta0, beta1):
    theta1 = _inner(arm.grasping_interval(pregrasp_theta0), 200, 5e-2)
    omega1 = -1.2
    pose = arm.solve_grasping(theta1, pregrasp_theta0)
    rates = arm.velocities(pose, omega1, Topology.GRASPING)
    acc = arm.accelerations(pose, rates, Topology.GRASPING, beta1)
    fd4, fd2 = _acceleration_fd(arm, Topology.GRASPING, theta1, omega1, beta1, pregrasp_theta0)
    assert _close(acc.beta4, fd4) <= RTOL
    assert _close(acc.beta2, fd2) <= RTOL


def test_slider_velocity_and_acceleration_match_finite_differences(arm, params):
    theta4 = np.linspace(params.arm.theta4_right_stop, params.arm.theta4_left_stop, 300)
    omega4, beta4 = -0.9, 0.3

    def l6(t):
        return arm.slider_position(theta4 + omega4 * t + 0.5 * beta4 * t**2)

    velocity = arm.slider_velocity(theta4, omega4)
    acceleration = arm.slider_acceleration(theta4, omega4, beta4)
    fd_velocity = (l6(STEP) - l6(-STEP)) / (2 * STEP)
    assert _close(velocity, fd_velocity) <= RTOL
    assert _close(acceleration, second_derivative(l6)) <= RTOL


def test_slider_travel_inverse_round_trips(arm, params):
    theta4 = np.linspace(params.arm.theta4_right_stop, params.arm.theta4_left_stop, 101)
    back = arm.theta4_from_slider_travel(arm.slider_travel(theta4))
    np.testing.assert_allclose(back, theta4, atol=1e-9)


# --------------------------------------------------------------------------- Fig. 3b
def test_descending_theta0_falls_as_theta1_rises(arm):
    """Topology 1: motor counter-clockwise (theta1 up) lowers the arm (theta0 down)."""
    pose = _lifting_grid(arm, 5001)
    assert np.all(np.diff(pose.theta0) < 0.0)
    assert np.all(pose.theta4 == arm.geometry.theta4_left_stop)


def test_grasping_holds_theta0_and_theta4_falls_with_theta1(arm, pregrasp_theta0):
    """Topology 2: theta1 down moves the slider and closes the gripper (theta4 down)."""
    theta1 = _inner(arm.grasping_interval(pregrasp_theta0), 2001, 0.0)[::-1]
    pose = arm.solve_grasping(theta1, pregrasp_theta0)
    assert np.all(pose.theta0 == pregrasp_theta0)
    assert np.all(np.diff(pose.theta4) < 0.0)
    assert np.all(np.diff(arm.slider_travel(pose.theta4)) > 0.0)


def test_slider_travel_is_monotonic_in_theta4_between_the_stops(arm, params):
    theta4 = np.linspace(params.arm.theta4_right_stop, params.arm.theta4_left_stop, 2001)
    travel = arm.slider_travel(theta4)
    assert np.all(np.diff(travel) < 0.0)
    assert travel[-1] == pytest.approx(0.0, abs=1e-15)
    assert travel[0] == pytest.approx(arm.slider_stroke)


def test_lifting_after_the_lock_raises_the_arm(arm, params, pregrasp_theta0):
    """After the slider locks, theta1 falling lifts the arm (theta0 rising), Fig. 3b v."""
    lock = arm.grasping_interval(pregrasp_theta0)[0]
    theta1 = np.linspace(lock, lock - 0.5, 200)
    pose = arm.solve_lifting(theta1, params.arm.theta4_right_stop)
    assert pose.theta0[0] == pytest.approx(pregrasp_theta0, abs=1e-9)
    assert np.all(np.diff(pose.theta0) > 0.0)


def test_topologies_join_continuously(arm, params, pregrasp_theta0):
    """The pre-grasp pose is the same configuration in both topologies."""
    theta1 = math.radians(153.8)
    lifting = arm.solve_lifting(theta1)
    grasping = arm.solve_grasping(theta1, pregrasp_theta0)
    assert float(grasping.theta4) == pytest.approx(params.arm.theta4_left_stop, abs=1e-9)
    assert float(grasping.theta2) == pytest.approx(float(lifting.theta2), abs=1e-9)
    low, high = arm.grasping_interval(pregrasp_theta0)
    assert high == pytest.approx(theta1, abs=1e-9)  # theta4 = left stop at the upper end


# --------------------------------------------------------------------------- the whole descent
@pytest.fixture(scope="module")
def descent(arm):
    """Pre-grasp theta1 over the whole descent (a dense grid, its ends, and both sides of the
    ends of the part that can grasp), each with its theta0 and its lock found by continuation."""
    low, high = arm.lifting_interval()
    edges = [arm.pregrasp_theta1(t) for t in arm.grasping_theta0_interval()]
    near_edges = [edge + offset for edge in edges for offset in (-1e-6, 1e-6)]
    pregrasp = np.unique(np.concatenate([np.linspace(low, high, 2001), near_edges]))
    theta0 = arm.solve_lifting(pregrasp).theta0
    grasps = np.array([arm.grasp_reach(float(t)).grasps for t in theta0])
    return pregrasp, theta0, grasps, _grasp_by_continuation(arm, pregrasp)


def test_pregrasp_theta1_inverts_the_descent(arm, descent):
    pregrasp, theta0, _, _ = descent
    back = np.array([arm.pregrasp_theta1(float(t)) for t in theta0])
    np.testing.assert_allclose(back, pregrasp, atol=1e-9)


@pytest.mark.parametrize("theta0_deg", [30.0, 37.9, 86.0])
def test_pregrasp_theta1_refuses_a_theta0_the_descent_does_not_reach(arm, theta0_deg):
    with pytest.raises(
        OutOfReachError, match=r"\[37\.946, 85\.926\] deg\) of the descent .* no pre-grasp pose"
    ):
        arm.pregrasp_theta1(math.radians(theta0_deg))
    with pytest.raises(OutOfReachError, match="no pre-grasp pose"):
        arm.grasping_interval(math.radians(theta0_deg))


def test_a_grasp_exists_exactly_where_continuation_reaches_the_right_stop(arm, descent):
    pregrasp, theta0, grasps, lock = descent
    np.testing.assert_array_equal(grasps, np.isfinite(lock))
    assert 1500 < np.count_nonzero(grasps) < pregrasp.size  # most of the descent, not all
    ends = np.array([arm.grasping_interval(float(t)) for t in theta0[grasps]])
    np.testing.assert_allclose(ends[:, 0], lock[grasps], atol=1e-6)
    np.testing.assert_allclose(ends[:, 1], pregrasp[grasps], atol=1e-12)


def test_topology_2_starts_from_the_descent_pose_over_the_whole_descent(arm, params, descent):
    """At the pre-grasp theta1 both topologies give the same configuration (same C)."""
    pregrasp, theta0, grasps, _ = descent
    lifted = arm.solve_lifting(pregrasp[grasps])
    grasped = [
        arm.solve_grasping(t1, float(t0))
        for t1, t0 in zip(pregrasp[grasps], theta0[grasps], strict=True)
    ]
    theta4 = np.array([float(pose.theta4) for pose in grasped])
    theta2 = np.array([float(pose.theta2) for pose in grasped])
    c_grasped = np.array([arm.points(pose)["C"] for pose in grasped])
    np.testing.assert_allclose(theta4, params.arm.theta4_left_stop, atol=1e-9)
    np.testing.assert_allclose(theta2, lifted.theta2, atol=1e-9)
    assert np.max(np.linalg.norm(c_grasped - arm.points(lifted)["C"], axis=-1)) <= 1e-9


def test_grasping_runs_from_stop_to_stop_over_the_whole_descent(arm, params, descent):
    """Every grasp interval: loop closed, theta4 falls with theta1 from stop to stop."""
    pregrasp, theta0, grasps, _ = descent
    stops = (params.arm.theta4_right_stop, params.arm.theta4_left_stop)
    for t0 in theta0[grasps][::5]:
        low, high = arm.grasping_interval(float(t0))
        pose = arm.solve_grasping(np.linspace(low, high, 200), float(t0))
        assert np.max(np.abs(arm.loop_residual(pose))) <= 1e-9
        np.testing.assert_allclose(pose.theta4[[0, -1]], stops, atol=1e-9)
        assert np.all(np.diff(pose.theta4) > 0.0), math.degrees(t0)
        assert np.all(pose.theta0 == t0)


def test_no_grasp_beyond_the_grasping_theta0_interval_and_the_error_names_it(arm, descent):
    pregrasp, theta0, grasps, _ = descent
    assert not grasps[0] and not grasps[-1]  # both ends of the descent
    theta0_interval = arm.grasping_theta0_interval()
    for t1, t0 in zip(pregrasp[~grasps], theta0[~grasps], strict=True):
        with pytest.raises(
            OutOfReachError,
            match=r"theta0 = .* outside the reachable interval .* \(\[41\.636, 81\.668\] deg\) "
            r"in which topology 2 takes the slider from its left to its right stop",
        ) as raised:
            arm.grasping_interval(float(t0))
        assert raised.value.name == "theta0"
        assert raised.value.interval == theta0_interval
        with pytest.raises(OutOfReachError, match="in which topology 2"):
            arm.solve_grasping(t1, float(t0))


def test_grasping_theta0_interval_ends_where_the_grasp_degenerates(arm, params):
    """Bottom: the pre-grasp pose is topology 2's dead point (B, C, P aligned). Top: crank and
    coupler align (theta2 = pi) just as the slider reaches its right stop."""
    low, high = arm.grasping_theta0_interval()
    assert math.degrees(low) == pytest.approx(41.636, abs=5e-4)
    assert math.degrees(high) == pytest.approx(81.668, abs=5e-4)
    points = arm.points(arm.solve_lifting(arm.pregrasp_theta1(low)))
    coupler, rocker = points["C"] - points["B"], points["C"] - points["P"]
    assert abs(float(cross(coupler, rocker))) / params.arm.l3 / params.arm.l7 < 1e-6
    lock = arm.solve_grasping(arm.grasping_interval(high)[0], high)
    assert float(lock.theta2) == pytest.approx(math.pi, abs=1e-5)
    assert float(lock.theta4) == pytest.approx(params.arm.theta4_right_stop, abs=1e-9)


def test_near_the_bottom_of_the_descent_the_arm_is_on_the_other_assembly(arm, params):
    """Where a fixed branch -1 gave another assembly (theta4 27.0-35.0 deg, not the stop),
    the branch through the pre-grasp pose is +1; there theta4 falls only while theta1 rises,
    and not to the right stop."""
    left, right = params.arm.theta4_left_stop, params.arm.theta4_right_stop
    for pregrasp in np.radians(np.linspace(268.15, 274.04, 60)):
        descent = arm.solve_lifting(pregrasp)
        theta0 = float(descent.theta0)
        assert arm.grasping_branch(theta0) == 1
        own, _ = arm._grasping_raw(np.array(pregrasp), theta0, 1)
        other, _ = arm._grasping_raw(np.array(pregrasp), theta0, -1)
        assert float(own.theta4) == pytest.approx(left, abs=1e-9)
        c_own, c_descent = arm.points(own)["C"], arm.points(descent)["C"]
        assert float(np.linalg.norm(c_own - c_descent)) <= 1e-9
        assert right <= float(other.theta4) < left - 1e-6  # what the fixed branch returned
        reach = arm.grasp_reach(theta0)
        assert not reach.theta1_falls and reach.theta1_end > pregrasp
        assert reach.theta4_end > right + math.radians(1.0)
        assert reach.end in (GraspEnd.DEAD_POINT, GraspEnd.ALIGNMENT)
    for pregrasp in np.radians(np.linspace(60.0, 268.14, 60)):
        assert arm.grasping_branch(float(arm.solve_lifting(pregrasp).theta0)) == -1


# (theta1 deg, expected theta0 deg) from ../shared/notes/paper-errata.md (l7 = l8 = 200 mm).
@pytest.mark.parametrize(("theta1", "theta0"), [(56.0, 85.9), (153.8, 56.3), (251.5, 43.6)])
def test_errata_geometry_numbers_are_reproduced(arm, theta1, theta0):
    pose = arm.solve_lifting(math.radians(theta1))
    assert math.degrees(float(pose.theta0)) == pytest.approx(theta0, abs=0.06)


def test_slider_numbers_match_the_errata(arm):
    assert math.degrees(arm.slider_toggle_theta4) == pytest.approx(9.27, abs=0.005)
    assert float(arm.slider_position(arm.slider_toggle_theta4)) == pytest.approx(0.3553, abs=5e-5)
    stroke = arm.slider_travel(math.radians(12.3))
    assert float(stroke) == pytest.approx(0.0412, abs=5e-5)


def test_lifting_interval_ends_at_the_rocker_extreme_and_the_dead_point(arm):
    low, high = arm.lifting_interval()
    assert math.degrees(low) == pytest.approx(55.908, abs=1e-3)
    assert math.degrees(high) == pytest.approx(276.686, abs=1e-3)
    ends = arm.solve_lifting(np.array([low, high]))
    # Low end: crank and coupler aligned (theta2 = pi), theta0 at its maximum.
    assert float(ends.theta2[0]) == pytest.approx(math.pi, abs=1e-6)
    # High end: coupler and rocker aligned (B, C, G collinear), the crank's dead point.
    points = arm.points(ends)
    coupler = points["C"][1] - points["B"][1]
    rocker = points["C"][1] - points["G"][1]
    sine = cross(coupler, rocker) / np.linalg.norm(coupler) / np.linalg.norm(rocker)
    assert abs(float(sine)) < 1e-4


# --------------------------------------------------------------------------- servo range
def _lever(arm, theta1, theta4):
    """|d theta0 / d theta1| of topology 1 from Eq. 3, independent of servo_range's code."""
    pose = arm.solve_lifting(theta1, theta4)
    return np.abs(arm.velocities(pose, 1.0, Topology.LIFTING).omega0)


def _stops(params):
    return (params.arm.theta4_left_stop, params.arm.theta4_right_stop)


def test_servo_range_lies_inside_both_lifting_intervals_by_the_margin(arm, params):
    low, high = arm.servo_range()
    for theta4 in _stops(params):
        interval_low, interval_high = arm.lifting_interval(theta4)
        assert low - interval_low >= SERVO_END_MARGIN - 1e-12
        assert interval_high - high >= SERVO_END_MARGIN - 1e-12
        # Every commandable theta1 solves at both stops: nothing the servo accepts raises.
        pose = arm.solve_lifting(np.linspace(low, high, 2001), theta4)
        assert np.all(np.isfinite(pose.theta0))


def test_servo_range_ends_at_the_lever_cap_before_the_dead_point(arm, params):
    """docs/model.md: the high end is where |d theta0/d theta1| rises to 0.5 (1.608 deg short
    of the dead point); the low end is the rocker extreme plus 1 deg."""
    low, high = arm.servo_range()
    left = params.arm.theta4_left_stop
    interval_low, dead_point = arm.lifting_interval(left)
    assert float(_lever(arm, high, left)) == pytest.approx(SERVO_MAX_LEVER, abs=1e-9)
    # Between the end and the dead point the motor's lever is worse than the cap: the range
    # is as long as the criterion allows.
    assert np.all(_lever(arm, np.linspace(high, dead_point, 1001)[1:-1], left) > SERVO_MAX_LEVER)
    assert low == pytest.approx(interval_low + SERVO_END_MARGIN, abs=1e-12)
    assert float(_lever(arm, low, left)) < 0.02  # rocker extreme: torque to spare
    assert math.degrees(low) == pytest.approx(56.908, abs=5e-4)
    assert math.degrees(high) == pytest.approx(275.079, abs=5e-4)
    assert math.degrees(dead_point - high) == pytest.approx(1.608, abs=5e-4)
    ends = arm.solve_lifting(np.array([low, high]), left)
    assert np.degrees(ends.theta0) == pytest.approx([85.920, 39.820], abs=5e-4)
    points = arm.points(ends)
    coupler, rocker = points["B"][1] - points["C"][1], points["G"][1] - points["C"][1]
    transmission = math.acos(float(np.dot(coupler, rocker))
                             / float(np.linalg.norm(coupler) * np.linalg.norm(rocker)))
    assert math.degrees(transmission) == pytest.approx(173.0, abs=0.05)


def test_no_commandable_pose_needs_more_than_the_lever_cap(arm, params):
    """The lift's own hump (0.429 at 109.5 deg) stays under the cap: it cuts only at the end."""
    low, high = arm.servo_range()
    theta1 = np.linspace(low, high, 20001)
    for theta4 in _stops(params):
        assert np.max(_lever(arm, theta1, theta4)) <= SERVO_MAX_LEVER + 1e-9
    hump = _lever(arm, theta1[theta1 < 3.0], params.arm.theta4_left_stop)
    assert float(np.max(hump)) == pytest.approx(0.429, abs=5e-4)
    assert math.degrees(float(theta1[np.argmax(hump)])) == pytest.approx(109.5, abs=0.05)


@pytest.mark.parametrize("theta1_deg", [60.0, 65.0, 96.0, 110.0, 153.8])
def test_servo_range_holds_the_loading_cycle_poses(arm, theta1_deg):
    """Home, the lift targets and the grasp poses (sphere 153.8 deg, cylinder 110 deg)."""
    low, high = arm.servo_range()
    assert low < math.radians(theta1_deg) < high


@settings(deadline=None)
@given(l7=st.floats(0.17, 0.26), l8=st.floats(0.15, 0.25))
def test_property_servo_range_criteria_hold_for_other_geometries(params, l7, l8):
    try:
        arm = ArmKinematics(replace(params.arm, l7=l7, l8=l8))
        low, high = arm.servo_range()
    except KinematicsError:
        return  # refused with a message, as it should be
    assert low < high
    for theta4 in _stops(params):
        interval_low, interval_high = arm.lifting_interval(theta4)
        assert low - interval_low >= SERVO_END_MARGIN - 1e-12
        assert interval_high - high >= SERVO_END_MARGIN - 1e-12
        assert np.all(_lever(arm, np.array([low, high]), theta4) <= SERVO_MAX_LEVER + 1e-9)


# --------------------------------------------------------------------------- errors
def test_theta1_outside_the_lifting_interval_raises_with_the_interval(arm):
    with pytest.raises(
        OutOfReachError, match=r"theta1 = 5\.5 rad .* outside the reachable interval \[0\.9757"
    ) as raised:
        arm.solve_lifting(np.array([2.0, 5.5, 2.1]))
    assert raised.value.interval == pytest.approx(arm.lifting_interval())
    assert "deg" in str(raised.value)


def test_theta1_outside_the_grasping_interval_names_the_slider_stops(arm, pregrasp_theta0):
    with pytest.raises(OutOfReachError, match=r"topology 2 at theta0 = 56\.3"):
        arm.solve_grasping(math.radians(100.0), pregrasp_theta0)


def test_nan_theta1_raises_instead_of_returning_nan(arm):
    with pytest.raises(OutOfReachError, match="theta1 = nan"):
        arm.solve_lifting(float("nan"))


def test_theta4_beyond_the_toggle_raises(arm):
    with pytest.raises(OutOfReachError, match=r"theta4 = .* slider crank"):
        arm.slider_position(math.radians(5.0))


def test_right_stop_past_the_toggle_is_refused(params):
    geometry = replace(params.arm, theta4_right_stop=math.radians(8.0))
    with pytest.raises(KinematicsError, match=r"arm\.theta4_right_stop = 8\.000 deg"):
        ArmKinematics(geometry)


def test_unassemblable_arm_is_refused(params):
    geometry = replace(params.arm, l0=1.9)  # G beyond the reach of crank and coupler
    with pytest.raises(KinematicsError, match="cannot be assembled"):
        ArmKinematics(geometry)


@pytest.mark.parametrize(("l7", "l8"), [(0.2, 0.2), (0.17, 0.15), (0.26, 0.25), (0.22, 0.18)])
def test_interval_ends_solve_to_finite_values(params, l7, l8):
    """The ends are dead points (touching circles): rounding must not turn them into NaN."""
    arm = ArmKinematics(replace(params.arm, l7=l7, l8=l8))
    ends = np.array(arm.lifting_interval())
    pose = arm.solve_lifting(ends)
    assert np.all(np.isfinite(pose.theta0)) and np.all(np.isfinite(pose.theta2))
    theta0_low, theta0_high = arm.grasping_theta0_interval()
    for theta0 in np.linspace(theta0_low, theta0_high, 25):
        grasp_ends = np.array(arm.grasping_interval(float(theta0)))
        grasp = arm.solve_grasping(grasp_ends, float(theta0))
        assert np.all(np.isfinite(grasp.theta4)), math.degrees(theta0)
        assert np.max(np.abs(arm.loop_residual(grasp))) <= 1e-9


# --------------------------------------------------------------------------- properties
@settings(deadline=None)
@given(fraction=st.floats(0.001, 0.999), omega1=st.floats(-3.0, 3.0))
def test_property_lifting_closure_and_velocity(arm, fraction, omega1):
    low, high = arm.lifting_interval()
    theta1 = low + fraction * (high - low)
    pose = arm.solve_lifting(theta1)
    assert np.max(np.abs(arm.loop_residual(pose))) <= 1e-9
    rates = arm.velocities(pose, omega1, Topology.LIFTING)
    fd0, _ = _fd_lifting(arm, theta1)
    assert float(rates.omega0) == pytest.approx(omega1 * float(fd0), rel=1e-5, abs=1e-8)


def _grasping_interval_where_it_exists(arm, pregrasp_theta1):
    """The grasping interval from the descent pose at pregrasp_theta1, or assume(False).

    Near the ends of the descent topology 2 cannot take the slider to its right stop: there
    grasping_interval must refuse with the interval of theta0 that can, and following the
    loop by continuation must agree that no grasp exists.
    """
    theta0 = float(arm.solve_lifting(pregrasp_theta1).theta0)
    try:
        return arm.grasping_interval(theta0)
    except KinematicsError as error:
        assert "topology 2" in str(error)
        assert np.isnan(_grasp_by_continuation(arm, pregrasp_theta1, 201)[0]), (
            "grasping_interval refused a theta0 at which the slider can travel"
        )
        assume(False)


@settings(deadline=None)
@given(pose_fraction=st.floats(0.01, 0.99), fraction=st.floats(0.001, 0.999))
def test_property_grasping_closure_and_velocity(arm, pose_fraction, fraction):
    low, high = arm.lifting_interval()
    pregrasp = low + pose_fraction * (high - low)
    theta0 = float(arm.solve_lifting(pregrasp).theta0)
    g_low, g_high = _grasping_interval_where_it_exists(arm, pregrasp)
    assert g_high == pytest.approx(pregrasp, abs=1e-9)
    if g_high - g_low < 10 * STEP:
        return  # the rocker is at an extreme: no grasp motion to differentiate
    theta1 = g_low + fraction * (g_high - g_low)
    pose = arm.solve_grasping(theta1, theta0)
    assert np.max(np.abs(arm.loop_residual(pose))) <= 1e-9
    rates = arm.velocities(pose, 1.0, Topology.GRASPING)
    plus = arm.solve_grasping(min(theta1 + STEP, g_high), theta0)
    minus = arm.solve_grasping(max(theta1 - STEP, g_low), theta0)
    span = min(theta1 + STEP, g_high) - max(theta1 - STEP, g_low)
    assert float(rates.omega4) == pytest.approx(
        float(plus.theta4 - minus.theta4) / span, rel=1e-4, abs=1e-7
    )


@settings(deadline=None)
@given(l7=st.floats(0.17, 0.26), l8=st.floats(0.15, 0.25), fraction=st.floats(0.01, 0.99))
def test_property_closure_holds_for_other_valid_geometries(params, l7, l8, fraction):
    """Wherever the geometry assembles, the closed-form solution closes the loop."""
    try:
        arm = ArmKinematics(replace(params.arm, l7=l7, l8=l8))
    except KinematicsError:
        return  # not assemblable at this geometry: refused with a message, as it should be
    low, high = arm.lifting_interval()
    pose = arm.solve_lifting(np.linspace(low, high, 200)[1:-1])
    assert np.max(np.abs(arm.loop_residual(pose))) <= 1e-9
    assert np.all(np.diff(pose.theta0) <= 0.0)
    pregrasp = low + fraction * (high - low)
    theta0 = float(arm.solve_lifting(pregrasp).theta0)
    g_low, g_high = _grasping_interval_where_it_exists(arm, pregrasp)
    grasp = arm.solve_grasping(np.linspace(g_low, g_high, 50), theta0)
    assert np.max(np.abs(arm.loop_residual(grasp))) <= 1e-9
    stops = (arm.geometry.theta4_right_stop, arm.geometry.theta4_left_stop)
    np.testing.assert_allclose(grasp.theta4[[0, -1]], stops, atol=1e-9)
