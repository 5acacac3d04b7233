"""Objectives for the gripper's PSO design (paper Sec. 5), vectorised over particles.

The design vector is the paper's x = (l16, l21, l22, k1, k2, tau_s1, tau_s2), here in SI
(m, m, m, N*m/rad, N*m/rad, N*m, N*m); :data:`PAPER_UNITS` converts to the paper's mm, N mm/rad
and N mm. Every objective takes an array of shape (n, 7) and returns shape (n,).

* :func:`paper_objective` - the paper's Phi = |f_max - f_min| at its single pose
  (alpha2 = alpha3 = 45 deg, tau1 = 1000 N mm) computed with our force model
  (:mod:`umlm_ros.model.kinetostatics`, transmission through the finger loops).
* :func:`printed_objective` - the same Phi from the paper's printed closed form, for comparison.
* :func:`robust_objective` - ours, the default: the worst case over a grid of poses and contact
  locations of the normalised spread (f_max - f_min) / mean(f), plus a penalty wherever a
  force falls below a positive floor (a phalanx about to lose contact).

The paper does not say where the contacts are for Phi. Its printed numbers are only consistent
with contact distances (d1, d2, d3) = (l16, l21, l22): with that reading the printed formulas
give Phi = 138.5 N for group A and 170.0 N for group B, the values every other reading misses
(docs/gripper_design.md). The paper-faithful objectives use that reading; the robust one
places the contacts on the phalanges instead.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from umlm_ros.model.arm import ArmKinematics
from umlm_ros.model.gripper import (
    finger_transmission_ratios,
    solve_finger_loops,
    solve_gripper_input,
)
from umlm_ros.model.kinetostatics import contact_forces, contact_jacobian, spring_torques
from umlm_ros.model.paper_printed import contact_forces_as_printed
from umlm_ros.model.parameters import FingerGeometry, GripperGroup, GripperInput, UMLMParameters
from umlm_ros.model.planar import FloatArray

DESIGN_NAMES = ("l16", "l21", "l22", "k1", "k2", "tau_s1", "tau_s2")
PAPER_UNITS = ("mm", "mm", "mm", "N mm/rad", "N mm/rad", "N mm", "N mm")
PAPER_UNIT_FACTOR = np.full(7, 1e-3)
"""Multiply a design vector in the paper's units by this to get SI (every entry is milli)."""

PAPER_LOWER = np.array([20.0, 10.0, 10.0, 10.0, 10.0, 0.0, 0.0])
PAPER_UPPER = np.array([30.0, 15.0, 15.0, 1000.0, 1000.0, 200.0, 200.0])
BOUNDS = (PAPER_LOWER * PAPER_UNIT_FACTOR, PAPER_UPPER * PAPER_UNIT_FACTOR)
"""The paper's search bounds lb, ub (Sec. 5) in SI."""

PAPER_TAU1 = 1.0
"""The paper's drive torque tau1 = 1000 N mm, in N*m."""
PAPER_POSE = math.radians(45.0)
"""The paper's relative angles between phalanges, 45 deg, in rad."""

INFEASIBLE = 1.0e6
"""Objective value of a design whose finger loops do not close (or do not drive) on the grid."""
MAX_SPREAD = 3.0
"""Upper bound of (f_max - f_min) / mean(f) over three positive forces."""


@dataclass(frozen=True)
class DesignProblem:
    """What a design must fit: the fixed finger geometry and the gripper input driving it.

    Build it with :meth:`from_parameters`. ``assembles`` checks the design against the whole
    mechanism, not just the objective's poses: both finger loops close and the input closes
    both joints on a 7 x 7 grid over [0, alpha_max]^2, and the drive coupler l15 reaches the
    input link (l16 / 2) with theta9 rising over the whole slider stroke.
    """

    finger: FingerGeometry
    gripper_input: GripperInput
    slider_stroke: float

    @classmethod
    def from_parameters(cls, params: UMLMParameters) -> DesignProblem:
        """Return the problem of a parameter set (its arm gives the slider stroke)."""
        stroke = ArmKinematics(params.arm).slider_stroke
        return cls(params.finger, params.gripper_input, stroke)

    def assembles(self, x: ArrayLike) -> np.ndarray:
        """Return where designs x (n, 7) fit the mechanism, shape (n,)."""
        l16, l21, l22 = (value[:, None] for value in _split(x)[:3])
        grid = np.linspace(0.0, self.finger.alpha_max, 7)
        alpha2, alpha3 = (a.reshape(-1) for a in np.meshgrid(grid, grid, indexing="ij"))
        linkage, closes = solve_finger_loops(self.finger, l16, l21, l22, alpha2, alpha3)
        ratio2, ratio3 = finger_transmission_ratios(self.finger, l16, l21, l22, linkage)
        fingers_ok = np.all(closes & (ratio2 > 0.0) & (ratio3 > 0.0), axis=-1)
        travel = np.linspace(0.0, self.slider_stroke, 51)
        state, drive_closes = solve_gripper_input(self.gripper_input, l16, travel)
        drive_ok = np.all(drive_closes, axis=-1) & np.all(np.diff(state.theta9, axis=-1) > 0.0,
                                                          axis=-1)
        return fingers_ok & drive_ok


def design_vector(group: GripperGroup) -> FloatArray:
    """Return the design vector x (SI) of a gripper group."""
    return np.array([getattr(group, name) for name in DESIGN_NAMES], dtype=float)


def group_from_vector(x: ArrayLike) -> GripperGroup:
    """Return the :class:`GripperGroup` of a design vector x (SI)."""
    values = np.asarray(x, dtype=float)
    if values.shape != (7,):
        raise ValueError(f"a design vector has 7 entries {DESIGN_NAMES}, got shape {values.shape}")
    return GripperGroup(**{name: float(value) for name, value in zip(DESIGN_NAMES, values,
                                                                          strict=True)})


def _split(x: ArrayLike) -> tuple[FloatArray, ...]:
    x = np.atleast_2d(np.asarray(x, dtype=float))
    if x.shape[-1] != 7:
        raise ValueError(f"design vectors must have 7 entries, got shape {x.shape}")
    return tuple(x[:, i] for i in range(7))


def finger_forces(
    finger: FingerGeometry,
    x: ArrayLike,
    alpha2: ArrayLike,
    alpha3: ArrayLike,
    d: ArrayLike,
    tau1: float = PAPER_TAU1,
) -> tuple[FloatArray, np.ndarray]:
    """Return contact forces (n, m, 3) N of n designs in m scenarios, and where they are valid.

    Parameters
    ----------
    finger : FingerGeometry
        Fixed finger lengths.
    x : array (n, 7)
        Design vectors (SI).
    alpha2, alpha3 : array (m,) or broadcastable to (n, m), rad
        Poses.
    d : array (m, 3) or (n, m, 3), m
        Contact distances.
    tau1 : float, N*m
        Input-link torque.
    """
    l16, l21, l22, k1, k2, tau_s1, tau_s2 = (value[:, None] for value in _split(x))
    # The loops depend on the pose only: solve each distinct pose once, then index.
    poses, index = np.unique(
        np.stack(np.broadcast_arrays(np.asarray(alpha2, float), np.asarray(alpha3, float)),
                 axis=-1).reshape(-1, 2), axis=0, return_inverse=True)
    linkage, closes = solve_finger_loops(finger, l16, l21, l22, poses[:, 0], poses[:, 1])
    ratio2, ratio3 = finger_transmission_ratios(finger, l16, l21, l22, linkage)
    index = index.reshape(-1)
    ratio2, ratio3, closes = ratio2[:, index], ratio3[:, index], closes[:, index]
    alpha2, alpha3 = poses[index, 0], poses[index, 1]
    tau2, tau3 = spring_torques(alpha2, alpha3, k1, k2, tau_s1, tau_s2)
    shape = ratio2.shape
    transmission = np.zeros(shape + (3, 3))
    transmission[..., 0, 0] = 1.0
    transmission[..., 0, 1] = ratio2
    transmission[..., 0, 2] = ratio3
    transmission[..., 1, 1] = 1.0
    transmission[..., 2, 2] = 1.0
    torques = np.stack(np.broadcast_arrays(np.full(shape, tau1), tau2, tau3), axis=-1)
    jacobian = contact_jacobian(alpha2, alpha3, d, finger.l18, finger.l19)
    valid = closes & (ratio2 > 0.0) & (ratio3 > 0.0)
    # Solve on a harmless stand-in where the loops do not close, then mask.
    transmission = np.where(valid[..., None, None], transmission, np.eye(3))
    forces = contact_forces(jacobian, transmission, torques)
    return forces, valid


def _paper_contacts(x: ArrayLike) -> FloatArray:
    l16, l21, l22 = _split(x)[:3]
    return np.stack([l16, l21, l22], axis=-1)[:, None, :]


def paper_objective(x: ArrayLike, problem: DesignProblem) -> FloatArray:
    """Return the paper's Phi = |f_max - f_min| (Eqs. 38-39, N) at its pose, with our force model.

    Designs that do not fit the mechanism (:meth:`DesignProblem.assembles`) get
    :data:`INFEASIBLE`.
    """
    forces, valid = finger_forces(
        problem.finger, x, np.array([PAPER_POSE]), np.array([PAPER_POSE]), _paper_contacts(x)
    )
    spread = np.ptp(forces, axis=-1)[:, 0]
    return np.where(valid[:, 0] & problem.assembles(x), spread, INFEASIBLE)


def printed_objective(x: ArrayLike, problem: DesignProblem) -> FloatArray:
    """Return Phi (N) from the paper's printed closed form (Sec. 4), torques at the joints.

    No feasibility check: the printed model has no linkage.
    """
    finger = problem.finger
    l16, l21, l22, k1, k2, tau_s1, tau_s2 = _split(x)
    tau2, tau3 = spring_torques(PAPER_POSE, PAPER_POSE, k1, k2, tau_s1, tau_s2)
    forces = contact_forces_as_printed(
        PAPER_TAU1, tau2, tau3, PAPER_POSE, PAPER_POSE, _paper_contacts(x)[:, 0, :],
        finger.l18, finger.l19,
    )
    return np.ptp(forces, axis=-1)


@dataclass(frozen=True)
class RobustGrid:
    """Poses and contact locations of the robust objective, its force floor and penalty.

    Defaults: alpha2, alpha3 in {30, 45, 60} deg (9 poses); each contact at 25, 50 or 75 %
    of its phalanx (l18, l19, l20): 27 combinations, 243 scenarios in all. Forces are measured
    against ``F_ref = tau1 / (l18 + l19 + l20)``, the tip force of a straight rigid finger
    (10.7 N for tau1 = 1 N*m); the floor is ``floor_fraction * F_ref`` (1.07 N by default).
    A mean shortfall of 1 % of F_ref costs as much (penalty_weight = 100) as a worst spread of 1.
    """

    angles_deg: tuple[float, ...] = (30.0, 45.0, 60.0)
    contact_fractions: tuple[float, ...] = (0.25, 0.5, 0.75)
    floor_fraction: float = 0.1
    penalty_weight: float = 100.0
    tau1: float = PAPER_TAU1

    def arrays(self, finger: FingerGeometry) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Return (alpha2, alpha3, d) of every scenario, shapes (m,), (m,), (m, 3)."""
        angles = np.radians(self.angles_deg)
        fractions = np.asarray(self.contact_fractions)
        lengths = np.array([finger.l18, finger.l19, finger.l20])
        a2, a3, f1, f2, f3 = np.meshgrid(angles, angles, fractions, fractions, fractions,
                                         indexing="ij")
        d = np.stack([f1, f2, f3], axis=-1).reshape(-1, 3) * lengths
        return a2.reshape(-1), a3.reshape(-1), d

    def reference_force(self, finger: FingerGeometry) -> float:
        """Return F_ref = tau1 / (l18 + l19 + l20), N."""
        return self.tau1 / (finger.l18 + finger.l19 + finger.l20)


@dataclass(frozen=True)
class RobustScore:
    """Parts of the robust objective for each design (arrays of shape (n,))."""

    value: FloatArray
    worst_spread: FloatArray
    mean_shortfall: FloatArray
    ejecting_fraction: FloatArray
    min_force: FloatArray
    feasible: np.ndarray


def robust_score(
    x: ArrayLike, problem: DesignProblem, grid: RobustGrid | None = None
) -> RobustScore:
    """Evaluate the robust objective and its parts (see :func:`robust_objective`)."""
    grid = grid or RobustGrid()
    finger = problem.finger
    alpha2, alpha3, d = grid.arrays(finger)
    forces, valid = finger_forces(finger, x, alpha2, alpha3, d, grid.tau1)
    reference = grid.reference_force(finger)
    floor = grid.floor_fraction * reference
    minimum = np.min(forces, axis=-1)
    pressing = minimum >= floor
    spread = np.ptp(forces, axis=-1) / np.maximum(np.mean(forces, axis=-1), floor)
    # With every force >= floor > 0 the spread is below 3; a design with no pressing
    # scenario at all gets that bound, so that total ejection is never rewarded.
    worst = np.max(np.where(pressing, spread, 0.0), axis=-1, initial=0.0)
    worst = np.where(np.any(pressing, axis=-1), worst, MAX_SPREAD)
    shortfall = np.maximum(0.0, floor - minimum) / reference
    mean_shortfall = np.mean(shortfall, axis=-1)
    feasible = np.all(valid, axis=-1) & problem.assembles(x)
    value = np.where(feasible, worst + grid.penalty_weight * mean_shortfall, INFEASIBLE)
    return RobustScore(value, worst, mean_shortfall, np.mean(minimum < floor, axis=-1),
                       np.min(minimum, axis=-1), feasible)


def robust_objective(
    x: ArrayLike, problem: DesignProblem, grid: RobustGrid | None = None
) -> FloatArray:
    """Return the worst normalised force spread over the grid plus the ejection penalty.

    For scenario i, spread_i = (f_max - f_min) / mean(f) and
    shortfall_i = max(0, floor - f_min) / F_ref. The objective is
    ``max spread_i over the scenarios where every force >= floor + penalty_weight *
    mean_i shortfall_i`` (the first term is :data:`MAX_SPREAD` if no scenario qualifies). It is
    dimensionless and equals the worst spread for a design that keeps every phalanx pressing in
    every scenario. Designs that do not fit the mechanism (:meth:`DesignProblem.assembles`)
    get :data:`INFEASIBLE`.
    """
    return robust_score(x, problem, grid).value


OBJECTIVES: dict[str, Callable[..., FloatArray]] = {
    "robust": robust_objective,
    "paper": paper_objective,
}
