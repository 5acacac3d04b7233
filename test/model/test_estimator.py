"""Gripper force estimator: its kinetostatics, observability, held values and contacts."""

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from umlm_ros.model.errors import MeasurementError
from umlm_ros.model.estimator import (
    FROM_MOTOR,
    FROM_SPRINGS,
    HELD,
    LEFT_STOP,
    OPEN,
    PHALANX_FRAMES,
    RIGHT_STOP,
    TRAVELLING,
    UNKNOWN,
    EstimatorOptions,
    GripperForceEstimator,
    JointSample,
    ObjectGeometry,
    finger_balance,
    grasp_uniformity,
)
from umlm_ros.model.gripper import link_direction, link_direction_derivative
from umlm_ros.model.kinetostatics import (
    contact_forces,
    contact_jacobian,
    finger_input_torque,
    partial_contact_forces,
    slider_start_torque,
    spring_torques,
)

SLIDER_FORCE = 190.0  # N, a plausible spring force in the middle of the stroke
MIDPOINT = EstimatorOptions(contact_model="midpoint")


@pytest.fixture(scope="module")
def estimator(params):
    return GripperForceEstimator(params, MIDPOINT)


def grasp_sample(kin, theta0, travel_fraction, left, right=None, tau1=0.0,
                 free_closing_torque=MIDPOINT.free_closing_torque, slider_force=SLIDER_FORCE):
    """A consistent topology-2 sample: theta1 where the slider has travelled the fraction
    of its stroke, the finger angles given, and the motor torque that puts tau1 on each
    finger's input (the inverse of finger_input_torque)."""
    low, high = kin.arm.grasping_interval(theta0)
    theta1 = high + travel_fraction * (low - high)  # theta1 falls as the gripper closes
    state = kin.grasp(np.array([theta1]), theta0)
    motor = (free_closing_torque + slider_start_torque(kin, state, slider_force).item()
             + 2.0 * tau1 * kin.grasp_input_ratio(state).item())
    return JointSample(
        theta1=theta1, theta0=theta0, theta2=state.arm.theta2.item(),
        theta4=state.arm.theta4.item(), slider_travel=state.slider_travel.item(),
        vehicle_x=0.0, motor_torque=motor, slider_force=slider_force,
        left_alpha=tuple(left), right_alpha=tuple(left if right is None else right),
    ), state


def finger_model(params, finger, alpha, distances):
    """J, T and t's springs from the model functions (test_kinetostatics' way)."""
    f, g = params.finger, params.group
    linkage = finger.solve(alpha[1], alpha[2])
    jacobian = contact_jacobian(alpha[1], alpha[2], distances, f.l18, f.l19)
    transmission = finger.transmission_matrix(linkage)
    tau2, tau3 = spring_torques(alpha[1], alpha[2], g.k1, g.k2, g.tau_s1, g.tau_s2)
    return jacobian, transmission, float(tau2), float(tau3)


def midpoints(params):
    f = params.finger
    return 0.5 * np.array([f.l18, f.l19, f.l20])


# ---------------------------------------------------------------------- the kinetostatics
def test_three_contacts_give_the_forces_of_contact_forces(kin, params, estimator,
                                                         pregrasp_theta0):
    """A known pose, every phalanx touching: f = J^-T T^T t with tau1 from the motor."""
    alpha = (1.2, math.radians(35.0), math.radians(35.0))
    tau1 = 1.6
    sample, state = grasp_sample(kin, pregrasp_theta0, 0.6, alpha, tau1=tau1)
    estimate = estimator.estimate(sample)
    # The motor's tau1 is finger_input_torque's.
    expected_tau1 = finger_input_torque(
        kin, state, sample.motor_torque - MIDPOINT.free_closing_torque, SLIDER_FORCE).item()
    assert estimate.motor_input_torque == pytest.approx(expected_tau1, rel=1e-9)
    assert expected_tau1 == pytest.approx(tau1, rel=1e-9)
    jacobian, transmission, tau2, tau3 = finger_model(params, kin.finger, alpha,
                                                      midpoints(params))
    expected = contact_forces(jacobian, transmission, [tau1, tau2, tau3])
    assert np.all(expected > 0.0)  # a pose where every phalanx presses
    for finger in estimate.fingers:
        np.testing.assert_allclose(finger.forces, expected, rtol=1e-9)
        assert finger.touching.all()
        assert finger.input_torque_source == FROM_MOTOR  # three contacts: springs cannot tell
        assert finger.input_torque == pytest.approx(tau1, rel=1e-9)
        assert finger.balanced
    assert estimate.slider_state == TRAVELLING


def test_two_contacts_the_springs_decide_whatever_the_motor_says(kin, params):
    """Proximal and middle touching, the DIP deflected: the distal spring fixes tau1
    (-tau3 / r3) and the forces are partial_contact_forces' for that tau1."""
    alpha = (1.2, math.radians(25.0), math.radians(20.0))
    jacobian, transmission, tau2, tau3 = finger_model(params, kin.finger, alpha,
                                                      midpoints(params))
    r = transmission[0]
    tau1 = -tau3 / r[2]
    expected = partial_contact_forces(jacobian, transmission, [tau1, tau2, tau3],
                                      contacts=[0, 1], stops=[2])
    assert expected.stop_torques[2] == pytest.approx(0.0, abs=1e-12)
    assert np.all(expected.forces[:2] > 0.0)
    for prior in (0.0, tau1, 5.0):  # a motor far off does not move the answer
        balance = finger_balance(jacobian.T, r, [0.0, tau2, tau3], [0, 1], [], prior)
        assert balance.springs_determine
        assert balance.input_torque == pytest.approx(tau1, rel=1e-3)
        np.testing.assert_allclose(balance.forces, expected.forces, rtol=1e-3, atol=1e-9)
        assert balance.residual < 1e-3


def test_a_phalanx_the_balance_cannot_keep_in_contact_is_dropped(kin, params, estimator,
                                                               pregrasp_theta0):
    """tau1 too small to press the distal phalanx: contact_forces says f3 < 0; the estimate
    has f3 = 0, the distal phalanx not touching, and the others re-solved without it."""
    alpha = (1.2, math.radians(30.0), math.radians(30.0))
    sample, _ = grasp_sample(kin, pregrasp_theta0, 0.5, alpha, tau1=0.6)
    jacobian, transmission, tau2, tau3 = finger_model(params, kin.finger, alpha,
                                                      midpoints(params))
    assert contact_forces(jacobian, transmission, [0.6, tau2, tau3])[2] < 0.0
    finger = estimator.estimate(sample).left
    assert finger.forces[2] == 0.0 and not finger.touching[2]
    # Without the distal contact the distal spring fixes tau1, as two contacts do.
    tau1 = -tau3 / transmission[0, 2]
    resolved = partial_contact_forces(jacobian, transmission, [tau1, tau2, tau3],
                                      contacts=[0, 1], stops=[2])
    np.testing.assert_allclose(finger.forces, np.maximum(resolved.forces, 0.0), rtol=1e-3,
                               atol=1e-6)
    assert finger.input_torque_source == FROM_SPRINGS


def test_forces_are_never_negative(kin, estimator, pregrasp_theta0):
    rng = np.random.default_rng(11)
    for _ in range(60):
        left = (rng.uniform(0.9, 1.5), *rng.uniform(0.0, math.radians(55.0), 2))
        right = (rng.uniform(0.9, 1.5), *rng.uniform(0.0, math.radians(55.0), 2))
        sample, _ = grasp_sample(kin, pregrasp_theta0, rng.uniform(0.05, 0.95), left, right,
                                 tau1=rng.uniform(-1.0, 3.0))
        estimate = estimator.estimate(sample)
        assert np.all(estimate.forces >= 0.0)
        assert np.array_equal(estimate.touching, estimate.forces > 0.0)
        for finger in estimate.fingers:
            assert np.all(finger.stop_torques >= 0.0)


def test_one_proximal_contact_on_straight_joints_is_the_lever_law(kin, params, estimator,
                                                                 pregrasp_theta0):
    """Both joints on their stops: f1 = tau1 / d1 (the motor's tau1), the stops hold the rest."""
    sample, _ = grasp_sample(kin, pregrasp_theta0, 0.1, (1.0, 0.0, 0.0), tau1=0.1)
    finger = estimator.estimate(sample).left
    assert finger.forces[0] == pytest.approx(0.1 / (0.5 * params.finger.l18), rel=1e-6)
    assert finger.forces[1] == finger.forces[2] == 0.0
    assert finger.input_torque_source == FROM_MOTOR


# ---------------------------------------------------------------------- the fast route
def test_the_springs_bound_what_a_straight_finger_can_take(kin, params, estimator,
                                                         pregrasp_theta0):
    """Both joints on their stops with an input beyond the DIP preload (r3 tau1 > tau_s2):
    the straight posture could not hold, so the balance caps tau1 at -tau3 / r3."""
    sample, _ = grasp_sample(kin, pregrasp_theta0, 0.15, (1.05, 0.0, 0.0), tau1=0.5)
    finger = estimator.estimate(sample).left
    _, transmission, _, tau3 = finger_model(params, kin.finger, (1.05, 0.0, 0.0),
                                            midpoints(params))
    assert finger.input_torque == pytest.approx(-tau3 / transmission[0, 2], rel=1e-6)
    assert finger.input_torque_source == FROM_SPRINGS
    assert finger.stop_torques[2] == 0.0 and finger.stop_torques[1] > 0.0


def test_the_fast_route_equals_the_model_functions(kin, params, pregrasp_theta0):
    """Scalar closed form and the vectorised model functions give the same estimate."""
    rng = np.random.default_rng(5)
    for contact_model in ("midpoint", "object"):
        options = EstimatorOptions(contact_model=contact_model)
        fast = GripperForceEstimator(params, options)
        reference = GripperForceEstimator(params, options, fast=False)
        for _ in range(25):
            left = (rng.uniform(0.9, 1.4), *rng.uniform(0.0, math.radians(55.0), 2))
            right = (rng.uniform(0.9, 1.4), *rng.uniform(0.0, math.radians(55.0), 2))
            sample, _ = grasp_sample(kin, pregrasp_theta0, rng.uniform(0.0, 1.0), left, right,
                                     tau1=rng.uniform(0.0, 2.5))
            frame = fast.finger_frames(sample.theta0, 0.0)[0]
            centre = frame[0] + 0.06 * frame[1] - 0.04 * frame[2]  # near the left fingers
            target = ObjectGeometry.from_pose("sphere", params.objects, centre, [1, 0, 0, 0])
            one, two = fast.estimate(sample, target), reference.estimate(sample, target)
            assert one.slider_state == two.slider_state
            if one.motor_input_torque is not None:
                assert one.motor_input_torque == pytest.approx(two.motor_input_torque,
                                                               rel=1e-9, abs=1e-12)
            for a, b in zip(one.fingers, two.fingers, strict=True):
                np.testing.assert_allclose(a.forces, b.forces, rtol=1e-9, atol=1e-9)
                np.testing.assert_allclose(a.contact_distances, b.contact_distances,
                                           rtol=1e-12)
                assert a.input_torque == pytest.approx(b.input_torque, rel=1e-9, abs=1e-12)
                assert a.input_torque_source == b.input_torque_source


# ---------------------------------------------------------------------- observability
def test_the_slider_state_decides_what_the_motor_observes(kin, estimator, pregrasp_theta0):
    margin = MIDPOINT.slider_stop_margin
    stroke = estimator.slider_stroke
    assert estimator.slider_state(0.0) == LEFT_STOP
    assert estimator.slider_state(margin) == LEFT_STOP
    assert estimator.slider_state(2 * margin) == TRAVELLING
    assert estimator.slider_state(stroke - 2 * margin) == TRAVELLING
    assert estimator.slider_state(stroke) == RIGHT_STOP
    sample, _ = grasp_sample(kin, pregrasp_theta0, 1.0, (1.9, 0.0, 0.0), tau1=3.0)
    estimator.reset()
    estimate = estimator.estimate(sample)
    assert estimate.slider_state == RIGHT_STOP and estimate.motor_input_torque is None


def test_after_the_lock_the_input_torque_is_held_and_the_springs_still_count(
        kin, params, pregrasp_theta0):
    """Travelling into the stop (0.4 mm short of it): tau1 from the motor. On the right stop
    the motor torque says nothing (here a wild value): tau1 stays at the value observed at the
    lock, the forces follow the springs."""
    estimator = GripperForceEstimator(params, MIDPOINT)
    alpha = (1.3, math.radians(35.0), math.radians(35.0))
    travelling, _ = grasp_sample(kin, pregrasp_theta0, 0.98, alpha, tau1=1.6)
    first = estimator.estimate(travelling).left
    assert first.input_torque_source == FROM_MOTOR and first.input_torque == pytest.approx(1.6)
    assert first.touching.all()
    locked, _ = grasp_sample(kin, pregrasp_theta0, 1.0, alpha, tau1=1.6)
    locked = replace(locked, motor_torque=-35.0)
    assert estimator.slider_state(locked.slider_travel) == RIGHT_STOP
    held = estimator.estimate(locked).left
    assert held.input_torque_source == HELD
    assert held.input_torque == pytest.approx(1.6)
    np.testing.assert_allclose(held.forces, first.forces, rtol=1e-9)
    # The object's weight deflects the springs a little more: the forces follow, tau1 held.
    moved = replace(locked, left_alpha=(1.3, math.radians(36.0), math.radians(35.5)))
    after = estimator.estimate(moved).left
    jacobian, transmission, tau2, tau3 = finger_model(params, kin.finger, moved.left_alpha,
                                                      midpoints(params))
    expected = contact_forces(jacobian, transmission, [1.6, tau2, tau3])
    assert np.all(expected > 0.0)
    np.testing.assert_allclose(after.forces, expected, rtol=1e-9)
    assert not np.allclose(after.forces, held.forces, rtol=1e-3)
    assert after.input_torque_source == HELD
    # Back to travelling: the motor is heard again.
    again, _ = grasp_sample(kin, pregrasp_theta0, 0.9, alpha, tau1=1.7)
    heard = estimator.estimate(again).left
    assert heard.input_torque_source == FROM_MOTOR
    assert heard.input_torque == pytest.approx(1.7)


def test_reset_forgets_the_held_input_torque(kin, params, pregrasp_theta0):
    """A proximal contact on straight joints depends on tau1 alone: held on the stop; after a
    reset the lock has not been observed, so the finger has no estimate (before: tau1 = 0 and
    no force, a silently wrong number)."""
    estimator = GripperForceEstimator(params, MIDPOINT)
    straight = (1.9, 0.0, 0.0)
    travelling, _ = grasp_sample(kin, pregrasp_theta0, 0.97, straight, tau1=0.1)
    pressed = estimator.estimate(travelling).left.forces[0]
    assert pressed > 0.0
    locked, _ = grasp_sample(kin, pregrasp_theta0, 1.0, straight)
    held = estimator.estimate(locked).left
    assert held.input_torque_source == HELD and held.forces[0] == pytest.approx(pressed)
    estimator.reset()
    after = estimator.estimate(locked)
    assert not after.known and after.left.input_torque_source == UNKNOWN
    assert np.isnan(after.left.forces).all() and not after.left.touching.any()


def test_on_the_stop_a_lock_not_observed_leaves_the_input_unknown(kin, params,
                                                                  pregrasp_theta0):
    """Started on the stop, or the samples into it lost (the last one 2 mm short of it): three
    contacts do not determine tau1, so instead of holding a stale value the finger is unknown,
    with the interval of tau1 the springs allow. A lock seen 0.4 mm short of the stop is
    held."""
    alpha = (1.3, math.radians(35.0), math.radians(35.0))
    locked, _ = grasp_sample(kin, pregrasp_theta0, 1.0, alpha)
    locked = replace(locked, motor_torque=-35.0)
    started_late = GripperForceEstimator(params, MIDPOINT)
    finger = started_late.estimate(locked).left
    assert finger.input_torque_source == UNKNOWN and not finger.known
    assert math.isnan(finger.input_torque) and math.isnan(finger.residual)
    low, high = finger.input_torque_bounds
    # At either end of the interval a force (or a stop reaction) reaches 0.
    jacobian, transmission, tau2, tau3 = finger_model(params, kin.finger, alpha,
                                                      midpoints(params))
    for end in (low, high):
        forces = contact_forces(jacobian, transmission, [end, tau2, tau3])
        assert forces.min() == pytest.approx(0.0, abs=1e-6) and np.all(forces > -1e-6)
    assert low < 1.6 < high
    for fraction, source in ((0.9, UNKNOWN), (0.98, HELD)):
        estimator = GripperForceEstimator(params, MIDPOINT)
        last, _ = grasp_sample(kin, pregrasp_theta0, fraction, alpha, tau1=1.6)
        estimator.estimate(last)
        assert estimator.estimate(locked).left.input_torque_source == source, fraction
    # lock_travel_tolerance = inf holds whatever was observed last (the estimator before).
    stale = GripperForceEstimator(params, replace(MIDPOINT, lock_travel_tolerance=math.inf))
    stale.estimate(grasp_sample(kin, pregrasp_theta0, 0.9, alpha, tau1=1.6)[0])
    assert stale.estimate(locked).left.input_torque_source == HELD


def test_a_free_finger_on_the_stop_needs_no_lock(kin, params, pregrasp_theta0):
    """No contact can happen (the object far away) and both joints rest on their stops: the
    springs and stops determine tau1 = 0 without a lock observed, and nothing presses."""
    estimator = GripperForceEstimator(params)
    locked, _ = grasp_sample(kin, pregrasp_theta0, 1.0, (1.9, 0.0, 0.0))
    far = ObjectGeometry.from_pose("sphere", params.objects, [5.0, 5.0, 5.0], [1, 0, 0, 0])
    estimate = estimator.estimate(locked, far)
    assert estimate.known and estimate.contact_model == "object"
    for finger in estimate.fingers:
        assert finger.input_torque_source == FROM_SPRINGS
        assert finger.input_torque == pytest.approx(0.0, abs=1e-9)
        assert np.all(finger.forces == 0.0)


def test_on_the_left_stop_the_gripper_is_open(kin, estimator, pregrasp_theta0):
    """The slider on its left stop: tau1 is taken as 0 whatever the motor, so without spring
    deflection nothing presses."""
    sample, _ = grasp_sample(kin, pregrasp_theta0, 0.0, (0.96, 0.0, 0.0))
    sample = replace(sample, motor_torque=-12.0)
    estimate = estimator.estimate(sample)
    assert estimate.slider_state == LEFT_STOP
    assert not estimate.forces.any()
    assert estimate.left.input_torque_source == OPEN
    assert math.isnan(estimate.uniformity)


# ---------------------------------------------------------------------- object contacts
def touching_sphere(estimator, params, sample, phalanx, fraction, gap=0.0):
    """A sphere whose surface is ``gap`` from the left finger's ``phalanx`` face at the
    fraction of its length."""
    origin, x_axis, y_axis, _ = estimator.finger_frames(sample.theta0, sample.vehicle_x)[0]
    a1, a2, a3 = sample.left_alpha
    points = estimator.kinematics.finger.phalanx_points(a1, a2, a3)
    base = points[("mcp", "pip", "dip")[phalanx]]
    angle = (a1, a1 + a2, a1 + a2 + a3)[phalanx]
    length = estimator.lengths[phalanx]
    radius = 0.5 * params.objects.sphere_diameter
    offset = estimator.options.phalanx_thickness / 2 + radius + gap
    point = (base + fraction * length * link_direction(angle)
             + offset * link_direction_derivative(angle))
    centre = origin + point[0] * x_axis + point[1] * y_axis
    return ObjectGeometry.from_pose("sphere", params.objects, centre, [1.0, 0.0, 0.0, 0.0])


def test_a_sphere_on_the_proximal_face_is_a_proximal_contact_at_its_distance(
        kin, params, pregrasp_theta0):
    estimator = GripperForceEstimator(params)
    sample, _ = grasp_sample(kin, pregrasp_theta0, 0.15, (1.05, 0.0, 0.0), tau1=0.1)
    target = touching_sphere(estimator, params, sample, 0, 0.6)
    estimate = estimator.estimate(sample, target)
    assert estimate.contact_model == "object"
    finger = estimate.left
    assert finger.touching.tolist() == [True, False, False]
    assert finger.contact_distances[0] == pytest.approx(0.6 * params.finger.l18, rel=1e-9)
    assert finger.forces[0] == pytest.approx(0.1 / (0.6 * params.finger.l18), rel=1e-6)
    assert finger.input_torque_source == FROM_MOTOR
    # The right finger, far from the sphere, touches nothing.
    assert not estimate.right.touching.any()
    # A gap beyond the tolerance: no contact, whatever the motor says.
    away = touching_sphere(estimator, params, sample, 0, 0.6,
                           gap=2 * estimator.options.contact_tolerance)
    assert not estimator.estimate(sample, away).left.touching.any()


def test_a_sphere_behind_a_phalanx_is_no_contact(kin, params, pregrasp_theta0):
    estimator = GripperForceEstimator(params)
    sample, _ = grasp_sample(kin, pregrasp_theta0, 0.15, (1.05, 0.0, 0.0), tau1=0.2)
    front = touching_sphere(estimator, params, sample, 0, 0.5)
    origin = estimator.finger_frames(sample.theta0, 0.0)[0][0]
    a1 = sample.left_alpha[0]
    mid = 0.5 * params.finger.l18 * link_direction(a1)
    frame = estimator.finger_frames(sample.theta0, 0.0)[0]
    mid_world = origin + mid[0] * frame[1] + mid[1] * frame[2]
    behind = ObjectGeometry(front.shape, front.radius, 2 * mid_world - front.centre)
    assert not estimator.estimate(sample, behind).left.touching.any()


def test_a_cylinder_across_the_finger_plane_acts_as_its_circle(kin, params, pregrasp_theta0):
    """A cylinder with its axis along the finger frame's z: the same contacts as a sphere of
    its radius at its centre."""
    estimator = GripperForceEstimator(params)
    sample, _ = grasp_sample(kin, pregrasp_theta0, 0.4,
                             (1.1, math.radians(20.0), math.radians(10.0)), tau1=0.5)
    sphere = touching_sphere(estimator, params, sample, 1, 0.4)
    axis = estimator.finger_frames(sample.theta0, 0.0)[0][3]
    cylinder = ObjectGeometry("cylinder", sphere.radius, sphere.centre + 0.2 * axis, axis)
    one, two = estimator.estimate(sample, sphere).left, estimator.estimate(sample, cylinder).left
    assert one.touching.tolist() == two.touching.tolist()
    np.testing.assert_allclose(one.contact_distances, two.contact_distances, atol=1e-12)


def test_an_oblique_cylinder_touches_a_face_at_its_edge(kin, params, pregrasp_theta0):
    """A cylinder whose axis leans 20 deg out of the face towards the finger: it touches the
    proximal face along the face's edge (10 mm off the finger plane), 3.4 mm clear of the
    face's middle line; the contact is found at that edge."""
    estimator = GripperForceEstimator(params)
    sample, _ = grasp_sample(kin, pregrasp_theta0, 0.15, (1.05, 0.0, 0.0), tau1=0.1)
    origin, x_axis, y_axis, z_axis = estimator.finger_frames(sample.theta0, 0.0)[0]
    a1 = sample.left_alpha[0]
    normal = link_direction_derivative(a1)
    normal = normal[0] * x_axis + normal[1] * y_axis
    along = link_direction(a1)
    along = along[0] * x_axis + along[1] * y_axis
    lean = math.radians(20.0)
    axis = math.cos(lean) * z_axis + math.sin(lean) * normal
    across = math.cos(lean) * normal - math.sin(lean) * z_axis  # normal to the axis
    half_width = 0.5 * estimator.options.phalanx_width
    edge = (origin + 0.5 * params.finger.l18 * along
            + 0.5 * estimator.options.phalanx_thickness * normal - half_width * z_axis)
    radius = 0.5 * params.objects.cylinder_diameter
    cylinder = ObjectGeometry("cylinder", radius, edge + radius * across, axis)
    finger = estimator.estimate(sample, cylinder).left
    assert finger.touching.tolist() == [True, False, False]
    assert finger.contact_distances[0] == pytest.approx(0.5 * params.finger.l18, rel=1e-6)
    assert half_width * math.sin(lean) > 10 * estimator.options.contact_tolerance


def test_an_object_without_a_shape_or_no_target_falls_back_to_midpoints(kin, params,
                                                                       pregrasp_theta0):
    sample, _ = grasp_sample(kin, pregrasp_theta0, 0.5, (1.2, 0.3, 0.3), tau1=1.0)
    assert GripperForceEstimator(params).estimate(sample).contact_model == "midpoint"
    prism = GripperForceEstimator(params, EstimatorOptions(object_name="prism"))
    sphere = ObjectGeometry.from_pose("sphere", params.objects, [0, 0, 0], [1, 0, 0, 0])
    assert prism.estimate(sample, sphere).contact_model == "midpoint"
    with pytest.raises(ValueError, match="no contact shape"):
        ObjectGeometry.from_pose("prism", params.objects, [0, 0, 0], [1, 0, 0, 0])


def test_the_cylinder_axis_is_the_target_frame_x_axis(params):
    c = s = math.sqrt(0.5)  # a quarter turn about z: x -> y
    cylinder = ObjectGeometry.from_pose("cylinder", params.objects, [0, 0, 0], [c, 0, 0, s])
    np.testing.assert_allclose(cylinder.axis, [0.0, 1.0, 0.0], atol=1e-12)
    assert cylinder.radius == pytest.approx(0.5 * params.objects.cylinder_diameter)


# ---------------------------------------------------------------------- frames and output
def test_phalanx_frames_are_orthonormal_and_mirrored(estimator):
    normals, directions, axes = estimator.normals, estimator.directions, estimator.hinge_axes
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0)
    np.testing.assert_allclose(np.einsum("ij,ij->i", normals, directions), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.cross(directions, normals), axes, atol=1e-12)
    mirror = np.array([1.0, -1.0, 1.0])  # the right finger mirrors the left in world y
    np.testing.assert_allclose(normals[3:], normals[:3] * mirror, atol=1e-12)
    assert len(PHALANX_FRAMES) == 6 and PHALANX_FRAMES[0] == "left_proximal"


def test_wrenches_push_back_along_the_outward_normal(kin, estimator, pregrasp_theta0):
    sample, _ = grasp_sample(kin, pregrasp_theta0, 0.6, (1.2, 0.6, 0.5), tau1=1.6)
    estimate = estimator.estimate(sample)
    force, torque = estimator.wrenches(estimate)
    np.testing.assert_allclose(-np.einsum("ij,ij->i", force, estimator.normals),
                               estimate.forces, atol=1e-12)
    distances = np.concatenate([f.contact_distances for f in estimate.fingers])
    lever = distances[:, None] * estimator.directions
    np.testing.assert_allclose(torque, np.cross(lever, force), atol=1e-12)


@pytest.mark.parametrize(("forces", "expected"), [
    ([10.0, 10.0, 10.0], 1.0),
    ([10.0, 20.0], 1.0 - 10.0 / 15.0),
    ([5.0], 1.0),
    ([1.0, 9.0], 1.0 - 8.0 / 5.0),
])
def test_grasp_uniformity(forces, expected):
    assert grasp_uniformity(forces) == pytest.approx(expected)


def test_grasp_uniformity_without_contact_is_undefined():
    assert math.isnan(grasp_uniformity([]))


# ---------------------------------------------------------------------- bad input
def test_a_joint_state_with_a_nan_or_a_missing_joint_is_refused_by_name():
    position = dict.fromkeys(("theta1", "theta0", "theta2", "theta4", "slider", "vehicle_x",
                              "left_alpha1", "left_alpha2", "left_alpha3", "right_alpha1",
                              "right_alpha2", "right_alpha3"), 0.1)
    effort = {"theta1": -10.0, "slider": -170.0}
    assert JointSample.from_joints(position, effort).slider_force == 170.0
    with pytest.raises(MeasurementError, match="position of left_alpha2 = nan"):
        JointSample.from_joints({**position, "left_alpha2": math.nan}, effort)
    with pytest.raises(MeasurementError, match="effort of theta1 = inf"):
        JointSample.from_joints(position, {**effort, "theta1": math.inf})
    del position["theta4"]
    with pytest.raises(MeasurementError, match="position lacks theta4"):
        JointSample.from_joints(position, effort)


def test_values_beyond_the_mechanism_are_refused(kin, estimator, pregrasp_theta0):
    sample, _ = grasp_sample(kin, pregrasp_theta0, 0.5, (1.2, 0.3, 0.3))
    for bad, match in (
        (replace(sample, left_alpha=(1.2, -0.2, 0.3)), "left_alpha2 = -0.2"),
        (replace(sample, right_alpha=(1.2, 0.3, 1.5)), "right_alpha3 = 1.5"),
        (replace(sample, slider_travel=0.05), "slider = 0.05"),
        (replace(sample, slider_force=-5.0), "effort of slider = 5.0"),
    ):
        with pytest.raises(MeasurementError, match=match):
            estimator.estimate(bad)
    # Rounding below a stop is clipped, not refused.
    assert estimator.estimate(replace(sample, left_alpha=(1.2, -1e-4, 0.3))).left.forces.size


def test_a_bad_target_pose_is_refused(params):
    with pytest.raises(MeasurementError, match="not 3 finite"):
        ObjectGeometry.from_pose("sphere", params.objects, [0.0, math.nan, 0.0], [1, 0, 0, 0])
    with pytest.raises(MeasurementError, match="non-zero quaternion"):
        ObjectGeometry.from_pose("sphere", params.objects, [0.0, 0.0, 0.0], [0, 0, 0, 0])


@pytest.mark.parametrize(("field", "value", "match"), [
    ("contact_model", "fingertip", "contact_model"),
    ("object_name", "cube", "object_name"),
    ("contact_tolerance", -1.0, "contact_tolerance"),
    ("free_closing_torque", math.nan, "free_closing_torque"),
])
def test_bad_options_are_refused_by_name(field, value, match):
    with pytest.raises(ValueError, match=match):
        EstimatorOptions(**{field: value})


# ---------------------------------------------------------------------- properties
def _finite_estimate(estimate):
    """Every number of an estimate is finite (the uniformity is NaN, by definition, only when
    no phalanx touches), forces and stop reactions >= 0; a finger whose input torque is
    ``unknown`` (on the stop without an observed lock) says so: NaN forces, nothing touching,
    and the interval of the torque where the balance gives one."""
    for finger in estimate.fingers:
        if not finger.known:
            assert np.all(np.isnan(finger.forces)) and not finger.touching.any(), finger
            assert math.isnan(finger.input_torque), finger
            if finger.input_torque_bounds is not None:
                low, high = finger.input_torque_bounds
                assert math.isfinite(low) and math.isfinite(high) and low <= high, finger
            continue
        for values in (finger.forces, finger.contact_distances, finger.stop_torques):
            assert np.all(np.isfinite(values)), finger
        assert np.all(finger.forces >= 0.0) and np.all(finger.stop_torques >= 0.0), finger
        assert math.isfinite(finger.input_torque) and math.isfinite(finger.residual), finger
    if estimate.motor_input_torque is not None:
        assert math.isfinite(estimate.motor_input_torque)
    assert math.isnan(estimate.uniformity) == (not estimate.touching.any())


ALPHAS = st.tuples(st.floats(0.0, 2.0), st.floats(-0.3, 1.6), st.floats(-0.3, 1.6))


@given(theta0_fraction=st.floats(0.0, 1.0), travel_fraction=st.floats(0.0, 1.0),
       left=ALPHAS, right=ALPHAS, tau1=st.floats(-1.0, 5.0),
       slider_force=st.floats(0.0, 400.0), contact=st.sampled_from(["midpoint", "object"]),
       offset=st.tuples(*[st.floats(-0.1, 0.1)] * 3))
def test_property_estimate_raises_only_measurement_errors_and_gives_no_nan(
        kin, params, theta0_fraction, travel_fraction, left, right, tau1, slider_force,
        contact, offset):
    """Over the mechanism's topology-2 poses and finger angles in and beyond their stops,
    the only refusal is a MeasurementError; an estimate that succeeds has no NaN."""
    low, high = kin.arm.grasping_theta0_interval()
    theta0 = low + theta0_fraction * (high - low)
    sample, _ = grasp_sample(kin, theta0, travel_fraction, left, right, tau1=tau1,
                             slider_force=slider_force)
    estimator = GripperForceEstimator(params, EstimatorOptions(contact_model=contact))
    target = None
    if contact == "object":
        frames = estimator.finger_frames(theta0, 0.0)
        centre = 0.5 * (frames[0][0] + frames[1][0]) + np.asarray(offset)
        target = ObjectGeometry.from_pose("sphere", params.objects, centre, [1, 0, 0, 0])
    for _ in range(2):  # the second sample starts from the held state the first one left
        try:
            estimate = estimator.estimate(sample, target)
        except MeasurementError:
            continue
        _finite_estimate(estimate)
