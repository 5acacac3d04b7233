"""PSO objectives of the gripper design (Sec. 5): the paper's, the printed, and ours."""

import numpy as np
import pytest

from umlm_ros.model import FingerKinematics
from umlm_ros.model.gripper_design import (
    BOUNDS,
    INFEASIBLE,
    PAPER_LOWER,
    PAPER_POSE,
    PAPER_UNIT_FACTOR,
    PAPER_UPPER,
    DesignProblem,
    RobustGrid,
    design_vector,
    finger_forces,
    group_from_vector,
    paper_objective,
    printed_objective,
    robust_objective,
    robust_score,
)
from umlm_ros.model.kinetostatics import contact_forces, contact_jacobian, spring_torques


@pytest.fixture(scope="module")
def problem(params):
    """The design problem of the packaged parameters."""
    return DesignProblem.from_parameters(params)


@pytest.fixture(scope="module")
def groups(params):
    """Design vectors of the paper's groups A and B, shape (2, 7)."""
    return np.stack([design_vector(params.gripper_groups[name]) for name in ("A", "B")])


def test_bounds_are_the_papers_in_si():
    np.testing.assert_allclose(BOUNDS[0] / PAPER_UNIT_FACTOR, [20, 10, 10, 10, 10, 0, 0])
    np.testing.assert_allclose(BOUNDS[1] / PAPER_UNIT_FACTOR, [30, 15, 15, 1000, 1000, 200, 200])
    assert np.all(PAPER_LOWER < PAPER_UPPER)


def test_design_vector_round_trips(params):
    group = params.gripper_groups["A"]
    assert group_from_vector(design_vector(group)) == group
    with pytest.raises(ValueError, match="7 entries"):
        group_from_vector(np.zeros(6))


def test_printed_formulas_give_the_errata_values_for_groups_a_and_b(params, groups, problem):
    """docs/gripper_design.md: 138.5 N (A) and 170.0 N (B), not the paper's 0.0247 and 3.9e-11."""
    np.testing.assert_allclose(printed_objective(groups, problem), [138.46, 170.00],
                               atol=0.01)


def test_paper_objective_with_our_force_model(params, groups, problem):
    np.testing.assert_allclose(paper_objective(groups, problem), [112.24, 135.59],
                               atol=0.01)


def test_robust_score_of_groups_a_and_b(params, groups, problem):
    score = robust_score(groups, problem)
    assert np.all(score.feasible)
    np.testing.assert_allclose(score.ejecting_fraction, [0.815, 1.0], atol=1e-3)
    assert np.all(score.value > 1000.0)  # both groups leave phalanges pulling
    np.testing.assert_allclose(score.value, robust_objective(groups, problem))


def test_batched_forces_equal_the_single_group_model(params, groups):
    """finger_forces (all particles at once) against FingerKinematics + contact_forces."""
    f = params.finger
    alpha2 = np.radians([30.0, 45.0, 60.0])
    alpha3 = np.radians([60.0, 45.0, 30.0])
    d = np.array([[0.01, 0.012, 0.008], [0.02, 0.015, 0.0125], [0.03, 0.02, 0.02]])
    forces, valid = finger_forces(f, groups, alpha2, alpha3, d)
    assert forces.shape == (2, 3, 3) and np.all(valid)
    for row, name in enumerate(("A", "B")):
        group = params.gripper_groups[name]
        finger = FingerKinematics(f, group)
        transmission = finger.transmission_matrix(finger.solve(alpha2, alpha3))
        tau2, tau3 = spring_torques(alpha2, alpha3, group.k1, group.k2, group.tau_s1,
                                    group.tau_s2)
        torques = np.stack([np.ones(3), tau2, tau3], axis=-1)
        expected = contact_forces(contact_jacobian(alpha2, alpha3, d, f.l18, f.l19),
                                  transmission, torques)
        np.testing.assert_allclose(forces[row], expected, rtol=1e-12)


def test_a_design_whose_loops_do_not_close_is_infeasible(params, groups, problem):
    broken = groups[1].copy()
    broken[0] = 0.002  # an input link far too short to reach the coupler
    assert robust_objective(broken[None], problem)[0] == INFEASIBLE
    assert paper_objective(broken[None], problem)[0] == INFEASIBLE


def test_paper_objective_reaches_zero_inside_the_bounds(params, problem):
    """With our model, even forces at the paper's pose exist inside the bounds: this design
    (found by scipy's differential evolution) has Phi < 1e-3 N with all forces near 9.9 N."""
    x = np.array([26.348193, 14.553514, 11.658943, 70.859039, 160.339691, 145.050516,
                  118.056917]) * 1e-3
    assert paper_objective(x[None], problem)[0] < 1e-3
    forces, _ = finger_forces(params.finger, x[None], np.array([PAPER_POSE]),
                              np.array([PAPER_POSE]), x[None, None, :3])
    np.testing.assert_allclose(forces, 9.915, atol=0.01)


def test_robust_grid_is_the_documented_one(params):
    grid = RobustGrid()
    alpha2, alpha3, d = grid.arrays(params.finger)
    assert alpha2.shape == (243,) and d.shape == (243, 3)
    assert sorted(set(np.round(np.degrees(alpha2), 6))) == [30.0, 45.0, 60.0]
    assert grid.reference_force(params.finger) == pytest.approx(1.0 / 0.0933)
    assert grid.floor_fraction * grid.reference_force(params.finger) == pytest.approx(1.0718,
                                                                                      abs=1e-4)
    lengths = np.array([params.finger.l18, params.finger.l19, params.finger.l20])
    np.testing.assert_allclose(np.unique(np.round(d / lengths, 9)), [0.25, 0.5, 0.75])


def test_robust_spread_of_a_pressing_design_is_below_its_bound(params, problem):
    """Where every force is above the floor the spread is below 3 and nothing is penalised."""
    grid = RobustGrid(angles_deg=(45.0,), contact_fractions=(0.5,))
    x = np.array([26.348193, 14.553514, 11.658943, 70.859039, 160.339691, 145.050516,
                  118.056917]) * 1e-3
    score = robust_score(x[None], problem, grid)
    assert score.feasible[0] and score.ejecting_fraction[0] == 0.0
    assert 0.0 <= score.worst_spread[0] < 3.0
    assert score.mean_shortfall[0] == 0.0
    assert score.value[0] == pytest.approx(score.worst_spread[0])


def test_designs_that_do_not_fit_the_mechanism_are_infeasible(problem, groups):
    """l16 = 21 mm with group B's l21, l22: the finger loops do not close (they need 23 mm)."""
    short = groups[1].copy()
    short[0] = 0.021
    assert not problem.assembles(short[None])[0]
    assert robust_objective(short[None], problem)[0] == INFEASIBLE
    assert np.all(problem.assembles(groups))
