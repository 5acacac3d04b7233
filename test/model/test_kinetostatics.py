"""Finger kinetostatics (Sec. 4): virtual work, energy, closed forms, limits, Figs. 11-12."""

import itertools
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from umlm_ros.model import FingerKinematics, ModelError
from umlm_ros.model.estimator import MIN_CONTACT_DISTANCE
from umlm_ros.model.gripper import link_direction, link_direction_derivative
from umlm_ros.model.kinetostatics import (
    contact_forces,
    contact_jacobian,
    corrected_closed_form,
    finger_input_torque,
    partial_contact_forces,
    slider_start_torque,
    spring_energy,
    spring_torques,
)
from umlm_ros.model.paper_printed import contact_forces_as_printed

TAU1 = 1.0  # N m, the paper's 1000 N mm


@pytest.fixture(scope="module")
def finger(params):
    """Finger kinematics of group B."""
    return FingerKinematics(params.finger, params.group)


def _state(finger, params, alpha2, alpha3, fractions=(0.5, 0.5, 0.5)):
    """Jacobian, transmission, torques and contact distances of one pose (group B)."""
    f, g = params.finger, params.group
    d = np.array(fractions) * np.array([f.l18, f.l19, f.l20])
    linkage = finger.solve(alpha2, alpha3)
    jacobian = contact_jacobian(alpha2, alpha3, d, f.l18, f.l19)
    transmission = finger.transmission_matrix(linkage)
    tau2, tau3 = spring_torques(alpha2, alpha3, g.k1, g.k2, g.tau_s1, g.tau_s2)
    return jacobian, transmission, np.array([TAU1, tau2, tau3]), d


def _contact_points(finger, alpha, d):
    """Contact points P1..3 (finger frame) and their normals for alpha = (a1, a2, a3)."""
    a1, a2, a3 = alpha
    joints = finger.phalanx_points(a1, a2, a3)
    angles = (a1, a1 + a2, a1 + a2 + a3)
    bases = (joints["mcp"], joints["pip"], joints["dip"])
    points = [base + di * link_direction(angle) for base, di, angle in zip(bases, d, angles,
                                                                               strict=True)]
    normals = [link_direction_derivative(angle) for angle in angles]
    return np.array(points), np.array(normals)


@given(
    alpha1=st.floats(0.5, 2.0), alpha2=st.floats(0.05, 1.0), alpha3=st.floats(0.05, 1.0),
    fractions=st.tuples(*[st.floats(0.1, 0.9)] * 3),
    direction=st.tuples(*[st.floats(-1.0, 1.0)] * 3).filter(lambda v: np.linalg.norm(v) > 0.1),
)
def test_virtual_work_balances_for_displacements_of_the_real_linkage(
    finger, params, alpha1, alpha2, alpha3, fractions, direction
):
    """f . dr = tau1 dtheta9 + tau2 da2 + tau3 da3, both sides by finite differences of the
    contact points and of the loop solution (not of J or T)."""
    jacobian, transmission, torques, d = _state(finger, params, alpha2, alpha3, fractions)
    forces = contact_forces(jacobian, transmission, torques)
    alpha = np.array([alpha1, alpha2, alpha3])
    delta = np.asarray(direction) * 1e-4
    _, normals = _contact_points(finger, alpha, d)
    plus, _ = _contact_points(finger, alpha + delta, d)
    minus, _ = _contact_points(finger, alpha - delta, d)
    normal_motion = np.sum((plus - minus) * normals, axis=-1) / 2
    d_theta9 = (finger.input_angle(*(alpha + delta)) - finger.input_angle(*(alpha - delta))) / 2
    drive_motion = np.array([d_theta9, delta[1], delta[2]])
    work_on_object = float(forces @ normal_motion)
    work_of_drive = float(torques @ drive_motion)
    # Terms of either sign cancel: compare at the scale of the largest term.
    scale = max(np.max(np.abs(forces * normal_motion)), np.max(np.abs(torques * drive_motion)))
    assert abs(work_on_object - work_of_drive) <= 1e-6 * scale


def test_forces_follow_from_the_potential_energy(finger, params):
    """J^T f = -grad V with V = U_springs - tau1 theta9(alpha), gradient by finite differences."""
    g = params.group
    alpha = np.radians([70.0, 40.0, 35.0])
    jacobian, transmission, torques, _ = _state(finger, params, alpha[1], alpha[2])
    forces = contact_forces(jacobian, transmission, torques)

    def potential(a):
        energy = spring_energy(a[1], a[2], g.k1, g.k2, g.tau_s1, g.tau_s2)
        return float(energy - TAU1 * finger.input_angle(*a))

    step = 1e-6
    gradient = np.array([
        (potential(alpha + step * e) - potential(alpha - step * e)) / (2 * step)
        for e in np.eye(3)
    ])
    np.testing.assert_allclose(jacobian.T @ forces, -gradient, rtol=1e-6)


def test_spring_torques_are_minus_the_energy_gradient(params):
    g = params.group
    alpha2, alpha3, step = 0.6, 0.4, 1e-6
    tau2, tau3 = spring_torques(alpha2, alpha3, g.k1, g.k2, g.tau_s1, g.tau_s2)

    def energy(a2, a3):
        return spring_energy(a2, a3, g.k1, g.k2, g.tau_s1, g.tau_s2)

    assert tau2 == pytest.approx(-(energy(alpha2 + step, alpha3) - energy(alpha2 - step, alpha3))
                                 / (2 * step), rel=1e-8)
    assert tau3 == pytest.approx(-(energy(alpha2, alpha3 + step) - energy(alpha2, alpha3 - step))
                                 / (2 * step), rel=1e-8)


def test_corrected_closed_form_is_the_general_model_with_identity_transmission(params):
    rng = np.random.default_rng(3)
    alpha2, alpha3 = rng.uniform(0.1, 1.0, 50), rng.uniform(0.1, 1.0, 50)
    d = rng.uniform(0.005, 0.03, (50, 3))
    torques = rng.uniform(-1.0, 1.0, (50, 3))
    f = params.finger
    general = contact_forces(contact_jacobian(alpha2, alpha3, d, f.l18, f.l19),
                             np.broadcast_to(np.eye(3), (50, 3, 3)), torques)
    closed = corrected_closed_form(*torques.T, alpha2, alpha3, d, f.l18, f.l19)
    np.testing.assert_allclose(closed, general, rtol=1e-12, atol=1e-12)


def test_printed_f1_differs_by_exactly_the_documented_term(params):
    """Printed (paper sign): f2, f3 are the corrected ones negated; f1 has
    -tau3 l19 cos(a3)/d3 - tau3 where the derivation gives -tau2."""
    f = params.finger
    rng = np.random.default_rng(4)
    tau1, tau2, tau3 = rng.uniform(-1, 1, (3, 20))
    alpha2, alpha3 = rng.uniform(0.1, 1.0, (2, 20))
    d = rng.uniform(0.005, 0.03, (20, 3))
    printed = contact_forces_as_printed(tau1, tau2, tau3, alpha2, alpha3, d, f.l18, f.l19)
    corrected = corrected_closed_form(tau1, tau2, tau3, alpha2, alpha3, d, f.l18, f.l19)
    np.testing.assert_allclose(printed[:, 1:], -corrected[:, 1:], rtol=1e-12)
    term = (tau2 - tau3 * f.l19 * np.cos(alpha3) / d[:, 2] - tau3) / d[:, 0]
    np.testing.assert_allclose(-printed[:, 0] - corrected[:, 0], term, rtol=1e-10, atol=1e-12)
    assert np.max(np.abs(term)) > 1.0  # the error is not negligible


def test_proximal_contact_alone_carries_the_input_by_the_lever_law(finger, params):
    """f1 = tau1 / d1 whatever the springs; the straight posture holds only while the
    preloads resist what the loops pass on to the PIP and DIP joints."""
    jacobian, transmission, torques, d = _state(finger, params, 0.0, 0.0)
    gentle = torques * np.array([0.1, 1.0, 1.0])  # tau1 = 0.1 N m
    statics = partial_contact_forces(jacobian, transmission, gentle, contacts=[0], stops=[1, 2])
    assert statics.forces[0] == pytest.approx(0.1 / d[0])
    assert statics.forces[1] == statics.forces[2] == 0.0
    assert statics.feasible  # the stops hold the preloaded joints open
    # At the paper's tau1 = 1 N m the input beats group B's preloads: the middle phalanx
    # starts to close once the proximal one touches (the sequential closure of Sec. 2.1).
    pushed = partial_contact_forces(jacobian, transmission, torques, contacts=[0], stops=[1, 2])
    assert pushed.forces[0] == pytest.approx(TAU1 / d[0])
    assert pushed.stop_torques[1] < 0.0 and not pushed.feasible


def test_distal_contact_of_a_straight_finger_on_its_stops(finger, params):
    """f3 = tau1 / (l18 + l19 + d3); feasible only while springs hold the joints on the stops."""
    jacobian, transmission, torques, d = _state(finger, params, 0.0, 0.0)
    f = params.finger
    stiff = torques.copy()
    stiff[1:] = -10.0  # strong preloads: the finger stays straight
    statics = partial_contact_forces(jacobian, transmission, stiff, contacts=[2], stops=[1, 2])
    assert statics.forces[2] == pytest.approx(TAU1 / (f.l18 + f.l19 + d[2]))
    assert statics.feasible
    weak = torques.copy()
    weak[1:] = 0.0  # no springs: the input curls the finger, the straight posture cannot hold
    assert not partial_contact_forces(jacobian, transmission, weak, contacts=[2],
                                      stops=[1, 2]).feasible


def test_no_drive_and_no_springs_give_no_force(finger, params):
    jacobian, transmission, _, _ = _state(finger, params, 0.7, 0.7)
    np.testing.assert_allclose(contact_forces(jacobian, transmission, np.zeros(3)), 0.0)


def test_partial_contact_refuses_an_ill_posed_set(finger, params):
    jacobian, transmission, torques, _ = _state(finger, params, 0.5, 0.5)
    with pytest.raises(ModelError, match="must name 3 distinct unknowns"):
        partial_contact_forces(jacobian, transmission, torques, contacts=[0, 1], stops=[1, 2])


def _force_grid(params, forces_of):
    f = params.finger
    d2 = np.linspace(0.2, 0.8, 7) * f.l19
    d3 = np.linspace(0.2, 0.8, 7) * f.l20
    grid2, grid3 = np.meshgrid(d2, d3, indexing="ij")
    d = np.stack([np.full_like(grid2, 0.5 * f.l18), grid2, grid3], axis=-1)
    forces = forces_of(d)
    return forces[..., 0], forces[..., 1]


def test_fig_11_12_trends_of_our_model(finger, params):
    """The paper: f1 rises with d2 and falls with d3 (Fig. 11); f2 rises with d2 and d3
    (Fig. 12). Our model (group B, pose 45/45 deg, tau1 = 1 N m, d1 at mid-phalanx)
    agrees only on f1 rising with d2: f1 rises with d3, and f2 falls with both d2 and d3.
    (Group B's springs beat the input there: f1 and f3 are negative, see
    docs/gripper_design.md.)"""
    f = params.finger
    alpha = math.radians(45)
    _, transmission, torques, _ = _state(finger, params, alpha, alpha)

    def ours(d):
        jac = contact_jacobian(alpha, alpha, d, f.l18, f.l19)
        return contact_forces(jac, np.broadcast_to(transmission, jac.shape), torques)

    f1, f2 = _force_grid(params, ours)
    assert np.all(np.diff(f1, axis=0) > 0)  # f1 rises with d2: as the paper
    assert np.all(np.diff(f1, axis=1) > 0)  # f1 rises with d3: the paper says it falls
    assert np.all(np.diff(f2, axis=0) < 0)  # f2 falls with d2: the paper says it rises
    assert np.all(np.diff(f2, axis=1) < 0)  # f2 falls with d3: the paper says it rises


def test_fig_11_12_trends_of_the_printed_formulas(params):
    """The paper's own printed closed form (its sign convention, same inputs) shows f2 rising
    with d2 and d3 as Fig. 12 says, but f1 FALLING with d2, against Fig. 11."""
    f, g = params.finger, params.group
    alpha = math.radians(45)
    tau2, tau3 = spring_torques(alpha, alpha, g.k1, g.k2, g.tau_s1, g.tau_s2)

    def printed(d):
        return contact_forces_as_printed(TAU1, tau2, tau3, alpha, alpha, d, f.l18, f.l19)

    f1, f2 = _force_grid(params, printed)
    assert np.all(np.diff(f2, axis=0) > 0) and np.all(np.diff(f2, axis=1) > 0)
    assert np.all(np.diff(f1, axis=0) < 0)


# --------------------------------------------------------------------------- input torque
def test_input_torque_balances_motor_power(kin, pregrasp_theta0):
    """tau_m dtheta1 = F_s ds + 2 tau1 dtheta9 along the grasp, by finite differences."""
    low, high = kin.arm.grasping_interval(pregrasp_theta0)
    theta1 = np.linspace(low + 0.01, high - 0.01, 20)
    state = kin.grasp(theta1, pregrasp_theta0)
    motor_torque, slider_force = -20.0, 180.0
    tau1 = finger_input_torque(kin, state, motor_torque, slider_force)
    step = 1e-6
    plus = kin.grasp(theta1 + step, pregrasp_theta0)
    minus = kin.grasp(theta1 - step, pregrasp_theta0)
    ds = (plus.slider_travel - minus.slider_travel) / 2
    d_theta9 = (plus.gripper.theta9 - minus.gripper.theta9) / 2
    np.testing.assert_allclose(motor_torque * step, slider_force * ds + 2 * tau1 * d_theta9,
                               rtol=1e-6)


def test_slider_starts_where_the_fingers_receive_no_torque(kin, pregrasp_theta0):
    state = kin.grasp(np.array([kin.arm.grasping_interval(pregrasp_theta0)[1]]), pregrasp_theta0)
    threshold = slider_start_torque(kin, state, 150.0)
    assert threshold.item() < 0.0  # clockwise
    assert finger_input_torque(kin, state, threshold, 150.0).item() == pytest.approx(0.0,
                                                                                     abs=1e-12)
    assert finger_input_torque(kin, state, 1.5 * threshold, 150.0).item() > 0.0


# ---------------------------------------------------------------------- properties
def _structurally_regular(contacts, stops):
    """Whether J^T f = q + S lambda can be solved for these unknowns at all: J is lower
    triangular (a contact moves only with the joints proximal to it), so a stop must stand in
    for every joint that no contact distal of it loads."""
    pattern = np.tril(np.arange(1.0, 10.0).reshape(3, 3) ** 0.5)  # a generic lower triangle
    system = np.zeros((3, 3))
    system[:, :len(contacts)] = pattern.T[:, contacts]
    for column, joint in enumerate(stops, start=len(contacts)):
        system[joint, column] = -1.0
    return np.linalg.matrix_rank(system) == 3


# Every set of 3 unknowns the signature admits: distinct contacts, stops on joints 1 and 2
# (a repeated stop included: it names no new unknown).
CONTACT_SETS = [(list(contacts), list(stops)) for n in (1, 2, 3)
                for contacts in itertools.combinations((0, 1, 2), n)
                for stops in itertools.product((1, 2), repeat=3 - n)]


@given(alpha2=st.floats(-0.2, 1.2), alpha3=st.floats(-0.2, 1.2),
       fractions=st.tuples(*[st.floats(0.0, 1.0)] * 3), tau1=st.floats(-2.0, 6.0))
def test_property_forces_are_finite_wherever_the_finger_assembles(
        finger, params, alpha2, alpha3, fractions, tau1):
    """Finger angles in and beyond their range, contacts anywhere on the phalanges from the
    estimator's least distance (MIN_CONTACT_DISTANCE: J is singular at d_i = 0) to the tip:
    the loops refuse with a ModelError where the finger cannot be assembled, and everywhere
    else the forces of every contact set that has a unique balance are finite; a set without
    one is refused with a ModelError."""
    f = params.finger
    lengths = np.array([f.l18, f.l19, f.l20])
    try:
        jacobian, transmission, torques, _ = _state(finger, params, alpha2, alpha3)
    except ModelError:
        return
    d = np.maximum(np.array(fractions) * lengths, MIN_CONTACT_DISTANCE)
    jacobian = contact_jacobian(alpha2, alpha3, d, f.l18, f.l19)
    torques = np.array([tau1, torques[1], torques[2]])
    assert np.all(np.isfinite(contact_forces(jacobian, transmission, torques)))
    for contacts, stops in CONTACT_SETS:
        try:
            statics = partial_contact_forces(jacobian, transmission, torques, contacts, stops)
        except ModelError:
            assert not _structurally_regular(contacts, stops), (contacts, stops)
            continue
        assert _structurally_regular(contacts, stops), (contacts, stops)
        assert np.all(np.isfinite(statics.forces)), (contacts, stops)
        assert np.all(np.isfinite(statics.stop_torques)), (contacts, stops)


@pytest.mark.parametrize(("contacts", "stops"), [([0, 1], [1]), ([0], [1, 1]), ([1], [1, 1])])
def test_a_contact_set_without_a_unique_balance_is_refused_as_a_model_error(
        finger, params, contacts, stops):
    """Regression (found by the property above over every set of 3 unknowns): these sets
    passed the check and then raised numpy's LinAlgError (a repeated stop was not refused;
    contacts (0, 1) with the stop at 1 leave the DIP joint unloaded)."""
    jacobian, transmission, torques, _ = _state(finger, params, 0.3, 0.3)
    with pytest.raises(ModelError, match=r"contacts \[.*stops"):
        partial_contact_forces(jacobian, transmission, torques, contacts, stops)
