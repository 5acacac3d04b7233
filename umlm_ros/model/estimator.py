"""Gripper force estimator: each phalanx's contact force from one joint-state sample.

Pure numpy/scipy (no ROS): ``umlm_ros.nodes.force_estimator`` is its thin ROS adapter. The
physics is the finger kinetostatics of :mod:`umlm_ros.model.kinetostatics` (docs/model.md,
"Force estimator", and docs/gripper_design.md):

* **Balance of one finger.** With the contact forces f (N, positive pressing), the input-link
  torque tau1 and the spring torques tau2, tau3 (Eq. 37), virtual power gives
  ``J^T f - S lambda = T^T t = tau1 r + (0, tau2, tau3)`` with J the contact Jacobian of the
  contact points (Eqs. 30-31), ``r = (1, d psi1/d alpha2, d psi1/d alpha3)`` the first row of
  the finger loops' transmission T (Eqs. 22, 25) and lambda >= 0 the reactions of the joint
  stops of joints resting at alpha = 0. This is the force model behind Eqs. 32-36, corrected
  (docs/gripper_design.md, K1-K4).
* **What is measured.** The spring torques are known from the measured alpha2, alpha3 at every
  sample. The input torque tau1 is known from the motor only while the slider travels
  (topology 2, the slider off both stops): virtual power over the six-bar (Eq. 4, Eq. 7 and
  the gripper input's rates) gives ``tau_m - tau_free = F_s ds/dtheta1 + 2 tau1 dtheta9/dtheta1``
  (:func:`~umlm_ros.model.kinetostatics.finger_input_torque`), with ``tau_free`` the torque the
  six-bar needs with free fingers (gravity of its links, bearing losses;
  :attr:`EstimatorOptions.free_closing_torque`). On a slider stop the stop's reaction takes up
  the difference and the motor says nothing about tau1.
* **Solve.** Per finger, a non-negative least-squares problem over the pressing forces of the
  phalanges that may touch, the stop reactions and tau1 (free sign): the three balance rows
  exactly (they are the precise sensor: the springs), and tau1's prior -- the motor's value while
  the slider travels, the value observed at the lock on the right stop, 0 on the left stop (the
  gripper open) -- with the small weight :data:`PRIOR_WEIGHT`. Where the springs determine tau1
  (two touching phalanges, or one with a deflected joint beyond it) the prior does not change
  it; where they do not (three contacts, or both joints on their stops), tau1 is the prior. No
  force is ever negative: a phalanx the balance cannot keep in contact gets zero force, and the
  others are solved without it (the active set of :func:`scipy.optimize.nnls`).
* **A lock not observed.** On the right stop tau1 is held only if it was last observed with
  the slider within :attr:`EstimatorOptions.lock_travel_tolerance` of its stroke. If the
  estimator started on the stop, or the samples into it were lost, and the springs do not
  determine tau1 (:func:`input_torque_interval` gives an interval, not a value), the finger's
  input torque is ``unknown``: NaN forces, and the interval in
  :attr:`FingerEstimate.input_torque_bounds`. A held stale value was worse than none: with
  three contacts the forces swing from 0 to twice their value across that interval.
* **Contacts.** ``object``: the object (a sphere, or a cylinder along its frame's x axis, of
  the diameter in ``params.objects``) at the target pose; a phalanx may touch where the gap
  between its inner face and the object's surface is at most
  :attr:`EstimatorOptions.contact_tolerance`, at the face's closest point (Eqs. 30-31 with d_i
  from the geometry). ``midpoint``: each phalanx's middle; the proximal phalanx may always
  touch, the middle and distal ones only where the joint proximal to them has left its stop
  (an underactuated finger closes proximal phalanx first).

:class:`GripperForceEstimator` keeps the one piece of state, the last observable tau1 of each
finger and the slider travel it was observed at, so a replay of the same joint states and
targets gives the same estimates.
The single-sample path evaluates the chain in scalar closed form (:class:`_ScalarChain`); a whole
estimate then takes about a fifth of the time it takes with the vectorised model functions on
one sample (``bench/estimator.py``). ``fast=False`` evaluates the chain with the model functions
instead, and the tests hold both equal.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import linprog, nnls

from umlm_ros.model.arm import ArmPose, Topology
from umlm_ros.model.errors import MeasurementError
from umlm_ros.model.gripper import link_direction, link_direction_derivative
from umlm_ros.model.kinematics import UMLMKinematics
from umlm_ros.model.kinetostatics import contact_jacobian, spring_torques
from umlm_ros.model.parameters import TestObjects, UMLMParameters
from umlm_ros.model.world_geometry import (  # noqa: F401 - JOINT_NAMES is re-exported
    JOINT_NAMES,
    PHALANGES,
    PHALANX_FRAMES,
    SIDES,
    finger_frames,
)

CONTACT_MODELS = ("object", "midpoint")
KNOWN_OBJECTS = ("sphere", "cylinder", "prism", "irregular")
SHAPED_OBJECTS = ("sphere", "cylinder")
"""Objects the ``object`` contact model has a shape for; the others fall back to midpoint."""

PRIOR_WEIGHT = 1e-4
"""Weight of tau1's prior (N*m) against the balance rows (N*m): small, so that the springs
decide tau1 wherever they can (a prior 1 N*m off moves such a tau1 by about 3e-8 N*m)."""
MIN_CONTACT_DISTANCE = 1e-3  # m: d_i is kept above this so that J stays invertible
ANGLE_SLACK = math.radians(2.0)  # rad a measured alpha2, alpha3 may pass [0, alpha_max] by
TRAVEL_SLACK = 1e-3  # m the measured slider travel may pass its stroke by
BALANCE_RESIDUAL_LIMIT = 0.02  # N*m: above this the balance does not close (wrong contacts?)
FORCE_EPSILON = 1e-9  # N: a force above this is a touching phalanx
INTERVAL_TOLERANCE = 1e-6  # N*m: a tau1 interval narrower than this is a single value

# Slider states and the sources of a finger's input torque.
LEFT_STOP, TRAVELLING, RIGHT_STOP = "left_stop", "travelling", "right_stop"
FROM_SPRINGS, FROM_MOTOR, OPEN, HELD = "springs", "motor", "open", "held"
UNKNOWN = "unknown"
"""Source of a finger on the right stop whose lock was not observed: no estimate."""


@dataclass(frozen=True)
class EstimatorOptions:
    """The estimator's own settings (the node's parameters); SI units.

    Attributes
    ----------
    contact_model : str
        ``object`` (contact points from the object's shape at the target pose) or
        ``midpoint`` (each phalanx's middle).
    object_name : str
        The grasped object, as hardware_sim's ``object``; ``object`` contacts need a sphere or
        a cylinder (``prism`` and ``irregular`` fall back to midpoint contacts).
    phalanx_thickness : float, m, optional
        Thickness of a phalanx in the finger plane: its inner face lies half of it from the
        link line. None (the default): the UMLM parameter ``finger.phalanx_thickness``, which
        the simulator's phalanges have too (10 mm).
    phalanx_width : float, m, optional
        Width of a phalanx's face across the finger plane, centred on it: an oblique cylinder
        touches its edge. None (the default): ``finger.phalanx_width`` (20 mm).
    contact_tolerance : float, m
        Largest gap between a phalanx's face and the object at which the phalanx may touch.
    free_closing_torque : float, N*m
        Motor torque beyond the slider spring's that closes the free fingers (gravity of the
        six-bar's links and bearing losses), counter-clockwise positive like theta1's effort.
        -0.30 N*m is hardware_sim's at the paper's pre-grasp pose (theta1 = 153.8 deg), the
        median over a closing without an object (test/sim/test_estimator_ground_truth.py
        keeps it); it depends on the pose (-0.47 N*m at the cylinder's, theta1 = 110 deg).
    slider_stop_margin : float, m
        Slider travel within which the slider counts as on a stop.
    joint_stop_tolerance : float, rad
        alpha2 or alpha3 at or below this counts as resting on its stop.
    home_theta1 : float, rad
        Motor angle of the configuration at which every phalanx frame is parallel to the
        world (hardware_sim's initial configuration, ``SceneOptions.theta1_home``).
    lock_travel_tolerance : float, m
        On the right stop a finger's input torque is held only if it was last observed with
        the slider at most this far short of its stroke (the lock observed); otherwise it is
        unknown and the finger has no estimate. 1 mm: with three samples (0.9 mm) into the
        stop lost, the sphere's median errors through lift and hold were 6.1 / 12.6 / 3.3 %
        (12.9 / 5.7 / 2.7 % with none lost); held with four (1.1 mm) lost the middle
        phalanx's would have been 17.4 % (docs/model.md, "A missed lock"). hardware_sim's
        slider moves 0.2-0.3 mm per 10 ms
        sample into its stop, so a lock with one to three samples missed is still observed.
        ``inf`` holds whatever was observed last, wherever (the estimator before this option).
    """

    contact_model: str = "object"
    object_name: str = "sphere"
    phalanx_thickness: float | None = None
    phalanx_width: float | None = None
    contact_tolerance: float = 1e-4
    free_closing_torque: float = -0.30
    slider_stop_margin: float = 2e-4
    joint_stop_tolerance: float = math.radians(0.5)
    home_theta1: float = math.radians(60.0)
    lock_travel_tolerance: float = 1e-3

    def __post_init__(self) -> None:
        if self.contact_model not in CONTACT_MODELS:
            raise ValueError(f"contact_model = {self.contact_model!r} is not one of "
                             f"{', '.join(CONTACT_MODELS)}")
        if self.object_name not in KNOWN_OBJECTS:
            raise ValueError(f"object_name = {self.object_name!r} is not one of "
                             f"{', '.join(KNOWN_OBJECTS)}")
        for name in ("phalanx_thickness", "phalanx_width", "contact_tolerance",
                     "slider_stop_margin", "joint_stop_tolerance"):
            value = getattr(self, name)
            if value is None and name.startswith("phalanx_"):
                continue
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} = {value!r} must be a finite number >= 0")
        if not self.lock_travel_tolerance >= 0.0:  # inf allowed: hold any last observation
            raise ValueError(f"lock_travel_tolerance = {self.lock_travel_tolerance!r} must be "
                             "a number >= 0 (m; inf holds whatever was observed last)")
        for name in ("free_closing_torque", "home_theta1"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name} = {getattr(self, name)!r} must be finite")

    @property
    def shaped(self) -> bool:
        """Whether ``object`` contacts are possible (contact_model object, a shaped object)."""
        return self.contact_model == "object" and self.object_name in SHAPED_OBJECTS


@dataclass(frozen=True)
class JointSample:
    """What the estimator reads from one joint-state message; rad, m, N*m, N.

    ``slider_force`` is the slider spring's push towards the left stop (N, >= 0 in use): minus
    the effort hardware_sim publishes for ``slider``. ``left_alpha`` and ``right_alpha`` are
    (alpha1, alpha2, alpha3) of each finger.
    """

    theta1: float
    theta0: float
    theta2: float
    theta4: float
    slider_travel: float
    vehicle_x: float
    motor_torque: float
    slider_force: float
    left_alpha: tuple[float, float, float]
    right_alpha: tuple[float, float, float]

    @classmethod
    def from_joints(
        cls, position: Mapping[str, float], effort: Mapping[str, float]
    ) -> JointSample:
        """Build a sample from positions and efforts by joint name (:data:`JOINT_NAMES`).

        Raises
        ------
        MeasurementError
            If a name is missing, or a value that is used is NaN or infinite.
        """
        for kind, values, names in (("position", position, JOINT_NAMES),
                                    ("effort", effort, ("theta1", "slider"))):
            missing = [name for name in names if name not in values]
            if missing:
                raise MeasurementError(f"joint state {kind} lacks {', '.join(missing)}")
            for name in names:
                value = values[name]
                if not math.isfinite(value):
                    raise MeasurementError(f"joint state {kind} of {name} = {value!r} is not "
                                           "finite")
        return cls(
            theta1=float(position["theta1"]), theta0=float(position["theta0"]),
            theta2=float(position["theta2"]), theta4=float(position["theta4"]),
            slider_travel=float(position["slider"]), vehicle_x=float(position["vehicle_x"]),
            motor_torque=float(effort["theta1"]), slider_force=-float(effort["slider"]),
            left_alpha=tuple(float(position[f"left_alpha{i}"]) for i in (1, 2, 3)),
            right_alpha=tuple(float(position[f"right_alpha{i}"]) for i in (1, 2, 3)),
        )


@dataclass(frozen=True)
class ObjectGeometry:
    """The grasped object in the world: a sphere, or an (unbounded) cylinder; m.

    ``centre`` is the object frame's origin (its centre) and ``axis`` the cylinder's axis (the
    object frame's x axis, as hardware_sim lays the cylinder), both in the world.
    """

    shape: str
    radius: float
    centre: np.ndarray
    axis: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))

    @classmethod
    def from_pose(
        cls, object_name: str, objects: TestObjects, position: ArrayLike, quat_wxyz: ArrayLike
    ) -> ObjectGeometry:
        """Return the object ``object_name`` (sphere or cylinder) with its frame at a pose.

        Parameters
        ----------
        position : array (3,), m
            The object's centre in the world.
        quat_wxyz : array (4,)
            Its orientation, MuJoCo order (w, x, y, z); any non-zero norm.

        Raises
        ------
        MeasurementError
            For a non-finite position or quaternion, or a quaternion of zero length.
        ValueError
            If the object has no shape here (prism, irregular).
        """
        position = np.asarray(position, dtype=float)
        quat = np.asarray(quat_wxyz, dtype=float)
        if position.shape != (3,) or not np.all(np.isfinite(position)):
            raise MeasurementError(f"target position {position.tolist()} is not 3 finite values")
        norm = float(np.linalg.norm(quat)) if quat.shape == (4,) else 0.0
        if not (math.isfinite(norm) and norm > 1e-9):
            raise MeasurementError(f"target orientation {quat.tolist()} (w, x, y, z) is not a "
                                   "finite non-zero quaternion")
        w, x, y, z = quat / norm
        axis = np.array([1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + w * z),
                         2.0 * (x * z - w * y)])
        if object_name == "sphere":
            return cls("sphere", 0.5 * objects.sphere_diameter, position, axis)
        if object_name == "cylinder":
            return cls("cylinder", 0.5 * objects.cylinder_diameter, position, axis)
        raise ValueError(f"object_name = {object_name!r} has no contact shape: one of "
                         f"{', '.join(SHAPED_OBJECTS)}")


@dataclass(frozen=True)
class FingerEstimate:
    """One finger's estimate.

    Attributes
    ----------
    forces : array (3,), N
        Pressing force of the proximal, middle and distal phalanx (>= 0; 0 without contact).
    touching : array (3,) of bool
        Whether each phalanx touches (its force is positive).
    contact_distances : array (3,), m
        d_i, the contact point's distance from the phalanx's proximal joint.
    stop_torques : array (3,), N*m
        Reactions of the joint stops (index 0 unused), >= 0.
    input_torque : float, N*m
        tau1 on the finger's input link.
    input_torque_source : str
        ``springs`` (the balance of a touching finger determines it: its spring deflections
        and contacts), ``motor`` (the slider travels), ``open`` (slider on its left stop:
        taken as 0), ``held`` (on the right stop: the value observed at the lock) or
        ``unknown`` (on the right stop, the lock not observed: forces, stop torques, tau1
        and the residual are NaN, nothing touches).
    residual : float, N*m
        Norm of what the balance rows leave unbalanced.
    input_torque_bounds : tuple of float, N*m, optional
        For ``unknown``: the interval of tau1 in which the measured springs keep every
        force and stop reaction >= 0 (None where the balance closes for no tau1).
    """

    forces: np.ndarray
    touching: np.ndarray
    contact_distances: np.ndarray
    stop_torques: np.ndarray
    input_torque: float
    input_torque_source: str
    residual: float
    input_torque_bounds: tuple[float, float] | None = None

    @property
    def balanced(self) -> bool:
        """Whether the balance closes within :data:`BALANCE_RESIDUAL_LIMIT`."""
        return self.residual <= BALANCE_RESIDUAL_LIMIT

    @property
    def known(self) -> bool:
        """Whether the finger has an estimate (its input torque is not ``unknown``)."""
        return self.input_torque_source != UNKNOWN


@dataclass(frozen=True)
class ForceEstimate:
    """The estimate of one joint-state sample.

    ``motor_input_torque`` is tau1 per finger from the motor (N*m; None unless the slider
    travels); ``contact_model`` the one used for this sample (``midpoint`` where ``object``
    had no target or no shape).
    """

    left: FingerEstimate
    right: FingerEstimate
    slider_state: str
    motor_input_torque: float | None
    contact_model: str

    @property
    def fingers(self) -> tuple[FingerEstimate, FingerEstimate]:
        """(left, right)."""
        return self.left, self.right

    @property
    def forces(self) -> np.ndarray:
        """Pressing forces (6,), N, in :data:`PHALANX_FRAMES` order."""
        return np.concatenate([self.left.forces, self.right.forces])

    @property
    def touching(self) -> np.ndarray:
        """Which phalanges touch (6,), in :data:`PHALANX_FRAMES` order."""
        return np.concatenate([self.left.touching, self.right.touching])

    @property
    def known(self) -> bool:
        """Whether both fingers have an estimate (no input torque ``unknown``)."""
        return self.left.known and self.right.known

    @property
    def motor_observable(self) -> bool:
        """Whether the motor observed tau1 (the slider travels)."""
        return self.motor_input_torque is not None

    @property
    def uniformity(self) -> float:
        """:func:`grasp_uniformity` of the touching phalanges of both fingers."""
        return grasp_uniformity(self.forces[self.touching])


def grasp_uniformity(forces: ArrayLike) -> float:
    """Return 1 - (max - min) / mean of the pressing forces of the touching phalanges.

    1 for equal forces (also for a single touching phalanx), 0 when the spread equals the
    mean, negative beyond; NaN when no phalanx touches (undefined).
    """
    forces = np.asarray(forces, dtype=float).ravel()
    if forces.size == 0:
        return math.nan
    mean = float(np.mean(forces))
    return 1.0 - float(np.max(forces) - np.min(forces)) / mean


@dataclass(frozen=True)
class FingerBalance:
    """Result of :func:`finger_balance`.

    Forces (3,) N, stop torques (3,) N*m, tau1 N*m, the residual norm of the balance rows
    (N*m) and whether the rows alone determine tau1.
    """

    forces: np.ndarray
    stop_torques: np.ndarray
    input_torque: float
    residual: float
    springs_determine: bool


def finger_balance(
    jacobian_t: ArrayLike,
    input_row: ArrayLike,
    spring_row: ArrayLike,
    candidates: Sequence[int],
    stops: Sequence[int],
    torque_prior: float,
    weight: float = PRIOR_WEIGHT,
) -> FingerBalance:
    """Solve ``J^T f - S lambda - tau1 r = s`` with f, lambda >= 0 and tau1 near its prior.

    Non-negative least squares (:func:`scipy.optimize.nnls`) over the forces of the
    ``candidates``, the stop reactions of the ``stops`` and tau1 = tau+ - tau-, with the row
    ``weight (tau1 - torque_prior) = 0`` appended.

    Parameters
    ----------
    jacobian_t : array (3, 3), m
        J^T, the transposed contact Jacobian (:func:`~umlm_ros.model.kinetostatics.
        contact_jacobian`, Eqs. 30-31).
    input_row : array (3,)
        r = (1, d psi1/d alpha2, d psi1/d alpha3): T^T's column of tau1.
    spring_row : array (3,), N*m
        s = (0, tau2, tau3) (Eq. 37).
    candidates : sequence of {0, 1, 2}
        Phalanges that may touch.
    stops : sequence of {1, 2}
        Joints resting on their stop.
    torque_prior : float, N*m
        tau1's prior.
    weight : float
        Weight of the prior row.
    """
    rows = np.asarray(jacobian_t, dtype=float).tolist()
    r = [float(v) for v in input_row]
    s = [float(v) for v in spring_row]
    candidates, stops = list(candidates), list(stops)
    count = len(candidates) + len(stops)
    # Columns: the candidates' forces, the stops' reactions, tau+ and tau-.
    columns = [[rows[0][i], rows[1][i], rows[2][i]] for i in candidates]
    for joint in stops:
        columns.append([0.0, -1.0, 0.0] if joint == 1 else [0.0, 0.0, -1.0])
    system = [[column[row] for column in columns] + [-r[row], r[row]] for row in range(3)]
    system.append([0.0] * count + [weight, -weight])
    solution, _ = nnls(np.array(system), np.array([s[0], s[1], s[2], weight * torque_prior]))
    values = solution.tolist()
    forces = [0.0, 0.0, 0.0]
    stop_torques = [0.0, 0.0, 0.0]
    for column, index in enumerate(candidates):
        forces[index] = values[column]
    for column, joint in enumerate(stops, start=len(candidates)):
        stop_torques[joint] = values[column]
    tau1 = values[count] - values[count + 1]
    balance = [-tau1 * r[0] - s[0], -tau1 * r[1] - s[1], -tau1 * r[2] - s[2]]
    active = []
    for column, value in zip(columns, values, strict=False):
        if value > 0.0:
            active.append(column)
            for row in range(3):
                balance[row] += column[row] * value
    residual = math.sqrt(balance[0] ** 2 + balance[1] ** 2 + balance[2] ** 2)
    # The rows determine tau1 if the active columns and tau1's column are independent.
    determined = _independent(active + [r])
    return FingerBalance(np.array(forces), np.array(stop_torques), tau1, residual, determined)


def input_torque_interval(
    jacobian_t: ArrayLike,
    input_row: ArrayLike,
    spring_row: ArrayLike,
    candidates: Sequence[int],
    stops: Sequence[int],
) -> tuple[float, float] | None:
    """Return the tau1 for which ``J^T f - S lambda - tau1 r = s`` has f, lambda >= 0.

    The balance of :func:`finger_balance` without a prior, as two linear programmes
    (:func:`scipy.optimize.linprog`): the least and the largest tau1, N*m (either may be
    infinite). A single value where the springs determine tau1; an interval where they do not
    (three contacts, both joints on their stops). None if no tau1 closes the balance.
    """
    rows = np.asarray(jacobian_t, dtype=float)
    r = np.asarray(input_row, dtype=float)
    columns = [rows[:, i] for i in candidates]
    for joint in stops:
        columns.append(np.array([0.0, -1.0, 0.0] if joint == 1 else [0.0, 0.0, -1.0]))
    system = np.column_stack(columns + [-r])
    bounds = [(0.0, None)] * len(columns) + [(None, None)]
    cost = np.zeros(system.shape[1])
    ends = []
    for sign in (1.0, -1.0):
        cost[-1] = sign
        result = linprog(cost, A_eq=system, b_eq=np.asarray(spring_row, dtype=float),
                         bounds=bounds, method="highs")
        if result.status == 2:  # infeasible
            return None
        if result.status == 3:  # unbounded: tau1 may go to -inf (sign 1) or +inf (sign -1)
            ends.append(-sign * math.inf)
        else:
            ends.append(float(result.x[-1]))
    return ends[0], ends[1]


def _independent(vectors: list[list[float]]) -> bool:
    """Whether 1 to 3 vectors of length 3 are linearly independent (relative tolerance)."""
    scale = max(abs(value) for vector in vectors for value in vector)
    if len(vectors) == 1:
        return scale > 0.0
    if len(vectors) > 3:
        return False
    (a0, a1, a2), (b0, b1, b2) = vectors[0], vectors[1]
    cross = (a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0)
    if len(vectors) == 2:
        return math.sqrt(sum(v * v for v in cross)) > 1e-9 * scale**2
    c0, c1, c2 = vectors[2]
    return abs(cross[0] * c0 + cross[1] * c1 + cross[2] * c2) > 1e-9 * scale**3


def _unknown_finger(distances: Sequence[float],
                   bounds: tuple[float, float] | None) -> FingerEstimate:
    """Return the estimate of a finger whose input torque is unknown: NaN, none touching."""
    nan = np.full(3, math.nan)
    return FingerEstimate(
        forces=nan, touching=np.zeros(3, dtype=bool),
        contact_distances=np.asarray(distances, dtype=float), stop_torques=nan.copy(),
        input_torque=math.nan, input_torque_source=UNKNOWN, residual=math.nan,
        input_torque_bounds=bounds)


# ---------------------------------------------------------------------- the chain
@dataclass
class _FingerState:
    """One finger's kinematics at a sample (finger frame, left-finger convention)."""

    alpha: tuple[float, float, float]
    input_row: tuple[float, float, float]
    spring_row: tuple[float, float, float]
    bases: tuple[tuple[float, float], ...]  # MCP, PIP, DIP in the finger frame, m
    angles: tuple[float, float, float]  # absolute link angles of the three phalanges, rad


@dataclass
class _ChainState:
    """The chain at a sample: the motor's ratios and both fingers."""

    ds_dtheta1: float  # m/rad, Eqs. 4 and 7
    dtheta9_dtheta1: float  # rad/rad, with the gripper input's rates
    fingers: tuple[_FingerState, _FingerState]


def _circle_intersection(
    c1: tuple[float, float], r1: float, c2: tuple[float, float], r2: float, branch: int
) -> tuple[float, float]:
    """Scalar :func:`umlm_ros.model.planar.circle_intersection` (same branch convention)."""
    ox, oy = c2[0] - c1[0], c2[1] - c1[1]
    separation = math.hypot(ox, oy)
    along = (r1 * r1 - r2 * r2 + separation * separation) / (2.0 * separation)
    half_chord = math.sqrt(max(r1 * r1 - along * along, 0.0))
    ux, uy = ox / separation, oy / separation
    return (c1[0] + along * ux - branch * half_chord * uy,
            c1[1] + along * uy + branch * half_chord * ux)


def _closest_on_face(
    w: tuple[float, float, float], e: tuple[float, float, float],
    k: tuple[float, float, float], length: float, half_width: float,
) -> tuple[float, float]:
    """(s, z) in [0, length] x [-half_width, half_width] that minimise |w + s e + z k|.

    A box-constrained quadratic in two variables: the interior minimum if it lies in the box,
    else the best of the minima along the four edges.
    """
    ee = e[0] * e[0] + e[1] * e[1] + e[2] * e[2]
    kk = k[0] * k[0] + k[1] * k[1] + k[2] * k[2]
    ek = e[0] * k[0] + e[1] * k[1] + e[2] * k[2]
    we = w[0] * e[0] + w[1] * e[1] + w[2] * e[2]
    wk = w[0] * k[0] + w[1] * k[1] + w[2] * k[2]
    det = ee * kk - ek * ek
    if det > 1e-12 * max(ee * kk, 1e-30):
        s = (-we * kk + wk * ek) / det
        z = (-wk * ee + we * ek) / det
        if 0.0 <= s <= length and -half_width <= z <= half_width:
            return s, z
    best, best_value = (0.0, 0.0), math.inf
    for edge in range(4):
        if edge < 2:
            z = half_width if edge else -half_width
            s = -(we + z * ek) / ee if ee > 1e-12 else 0.5 * length
            s = min(max(s, 0.0), length)
        else:
            s = length if edge == 3 else 0.0
            z = -(wk + s * ek) / kk if kk > 1e-12 else 0.0
            z = min(max(z, -half_width), half_width)
        value = s * s * ee + z * z * kk + 2.0 * (s * z * ek + s * we + z * wk)
        if value < best_value:
            best, best_value = (s, z), value
    return best


class _ScalarChain:
    """The chain of one sample in scalar closed form (math, not numpy): the fast route.

    Exactly the equations of the model functions :class:`_ModelChain` calls: Eq. 4 and Eq. 7
    (:meth:`ArmKinematics.velocities`, :meth:`ArmKinematics.slider_velocity`), Eqs. 10-11, 13-14
    and the cross-section (:meth:`GripperInputKinematics.solve`, ``rates``), the finger loops
    and their ratios (:func:`solve_finger_loops`, :func:`finger_transmission_ratios`,
    Eqs. 20-25) and Eq. 37 (:func:`spring_torques`).
    """

    def __init__(self, kinematics: UMLMKinematics) -> None:
        from umlm_ros.model.gripper import (
            BELL_CRANK_BRANCH,
            DRIVE_BRANCH,
            LOOP1_BRANCH,
            LOOP2_BRANCH,
        )

        self.kinematics = kinematics
        params = kinematics.params
        self.arm = params.arm
        self.gi = params.gripper_input
        self.finger = params.finger
        self.group = params.group
        self.branches = (BELL_CRANK_BRANCH, DRIVE_BRANCH, LOOP2_BRANCH, LOOP1_BRANCH)
        self.mcp = (-self.gi.l17 * math.cos(self.gi.theta10),
                    -self.gi.l17 * math.sin(self.gi.theta10))

    def evaluate(self, sample: JointSample, travel: float,
                 alphas: tuple[tuple[float, ...], ...]) -> _ChainState:
        a, g = self.arm, self.gi
        t1, t0, t2, t4 = sample.theta1, sample.theta0, sample.theta2, sample.theta4
        # Eq. 4 with omega1 = 1 (Cramer's rule as in ArmKinematics.velocities), then Eq. 7.
        s12, c12 = math.sin(t1 + t2), math.cos(t1 + t2)
        s04, c04 = math.sin(t0 - t4), math.cos(t0 - t4)
        rhs0 = -a.l2 * math.sin(t1) + a.l3 * s12
        rhs1 = a.l2 * math.cos(t1) - a.l3 * c12
        m00, m01, m10, m11 = -a.l3 * s12, -a.l7 * c04, a.l3 * c12, -a.l7 * s04
        omega4 = (m00 * rhs1 - rhs0 * m10) / (m00 * m11 - m01 * m10)
        c = a.l5 - a.l7 * math.sin(t4)
        ds = omega4 * (-a.l7 * math.sin(t4) + c * a.l7 * math.cos(t4)
                       / math.sqrt(a.l4 * a.l4 - c * c))
        # Gripper input at the travel (Eqs. 10, 13 and the cross-section), then its rates.
        bell_branch, drive_branch, loop2_branch, loop1_branch = self.branches
        l9 = g.l9_open - travel
        jx, jy = _circle_intersection((0.0, g.l10), g.l11, (l9, 0.0), g.l12, bell_branch)
        theta5 = math.atan2(jx, -(jy - g.l10))
        theta6 = math.atan2(jy, -(jx - l9))
        h = g.l13 * math.sin(math.pi - theta6 - g.alpha)
        pin = (0.0, h - g.l14)
        half = 0.5 * self.group.l16
        mx, my = _circle_intersection(pin, g.l15, self.mcp, half, drive_branch)
        theta9 = math.atan2(-(my - self.mcp[1]), -(mx - self.mcp[0]))
        c5, s5 = math.cos(theta5), math.sin(theta5)
        c6, s6 = math.cos(theta6), math.sin(theta6)
        det = (g.l11 * c5) * (-g.l12 * c6) - (-g.l12 * s6) * (g.l11 * s5)
        omega6 = -(g.l11 * s5) * (-ds) / det
        h_dot = -g.l13 * omega6 * math.cos(math.pi - theta6 - g.alpha)
        drive_x, drive_y = mx - pin[0], my - pin[1]
        omega9 = drive_y * h_dot / (drive_x * half * math.sin(theta9)
                                    - drive_y * half * math.cos(theta9))
        fingers = tuple(self._finger(alpha, loop1_branch, loop2_branch) for alpha in alphas)
        return _ChainState(ds, omega9, fingers)

    def _finger(self, alpha: tuple[float, ...], loop1_branch: int,
                loop2_branch: int) -> _FingerState:
        f, g = self.finger, self.group
        a1, a2, a3 = alpha
        # Loops in the proximal phalanx's frame (solve_finger_loops).
        mx, my = -f.l18, 0.0
        rx, ry = mx - f.l19 * math.cos(a2), my - f.l19 * math.sin(a2)
        link = a2 + a3 + f.distal_link_angle
        sx, sy = rx - g.l22 * math.cos(link), ry - g.l22 * math.sin(link)
        nx, ny = _circle_intersection((mx, my), g.l21, (sx, sy), f.l24, loop2_branch)
        kx, ky = _circle_intersection((0.0, 0.0), g.l16, (nx, ny), f.l23, loop1_branch)
        psi1 = math.atan2(-ky, -kx)
        psi2 = math.atan2(-(ny - my), -(nx - mx))
        # Ratios (finger_transmission_ratios): e'(a) = (sin a, -cos a).
        nsx, nsy = nx - sx, ny - sy
        dnx, dny = g.l21 * math.sin(psi2), -g.l21 * math.cos(psi2)
        dsx, dsy = g.l22 * math.sin(link), -g.l22 * math.cos(link)
        drx, dry = f.l19 * math.sin(a2), -f.l19 * math.cos(a2)
        denominator = nsx * dnx + nsy * dny
        dpsi2_da3 = (nsx * dsx + nsy * dsy) / denominator
        dpsi2_da2 = (nsx * (dsx + drx) + nsy * (dsy + dry)) / denominator
        knx, kny = kx - nx, ky - ny
        dpsi1_dpsi2 = (knx * dnx + kny * dny) / (
            knx * g.l16 * math.sin(psi1) - kny * g.l16 * math.cos(psi1))
        tau2 = -(g.k1 * a2 + g.tau_s1)
        tau3 = -(g.k2 * a3 + g.tau_s2)
        angles = (a1, a1 + a2, a1 + a2 + a3)
        pip = (-f.l18 * math.cos(angles[0]), -f.l18 * math.sin(angles[0]))
        dip = (pip[0] - f.l19 * math.cos(angles[1]), pip[1] - f.l19 * math.sin(angles[1]))
        return _FingerState(
            alpha=(a1, a2, a3),
            input_row=(1.0, dpsi1_dpsi2 * dpsi2_da2, dpsi1_dpsi2 * dpsi2_da3),
            spring_row=(0.0, tau2, tau3),
            bases=((0.0, 0.0), pip, dip),
            angles=angles,
        )


class _ModelChain:
    """The same chain from the (vectorised) model functions.

    The reference the fast route is held to, and the "before" of ``bench/estimator.py``.
    """

    def __init__(self, kinematics: UMLMKinematics) -> None:
        self.kinematics = kinematics

    def evaluate(self, sample: JointSample, travel: float,
                 alphas: tuple[tuple[float, ...], ...]) -> _ChainState:
        kin = self.kinematics
        pose = ArmPose(*(np.asarray(v, dtype=float) for v in (
            sample.theta1, sample.theta0, sample.theta2, sample.theta4)))
        rates = kin.arm.velocities(pose, 1.0, Topology.GRASPING)
        ds = kin.arm.slider_velocity(pose.theta4, rates.omega4)
        gripper = kin.gripper_input.solve(travel)
        omega9 = kin.gripper_input.rates(gripper, ds).omega9
        group = kin.params.group
        fingers = []
        for a1, a2, a3 in alphas:
            linkage = kin.finger.solve(a2, a3)
            transmission = kin.finger.transmission_matrix(linkage)
            tau2, tau3 = spring_torques(a2, a3, group.k1, group.k2, group.tau_s1, group.tau_s2)
            points = kin.finger.phalanx_points(a1, a2, a3)
            fingers.append(_FingerState(
                alpha=(a1, a2, a3),
                input_row=tuple(float(v) for v in transmission[0]),
                spring_row=(0.0, float(tau2), float(tau3)),
                bases=tuple(tuple(float(v) for v in points[name])
                            for name in ("mcp", "pip", "dip")),
                angles=(a1, a1 + a2, a1 + a2 + a3),
            ))
        return _ChainState(float(ds), float(omega9), tuple(fingers))


# ---------------------------------------------------------------------- the estimator
class GripperForceEstimator:
    """Contact forces of both fingers from joint-state samples (see the module docstring).

    Parameters
    ----------
    params : UMLMParameters
        The UMLM (geometry, springs of the selected group, objects).
    options : EstimatorOptions, optional
        The estimator's settings.
    fast : bool
        Evaluate the chain in scalar closed form (True) or with the model functions.

    Attributes
    ----------
    normals : array (6, 3)
        Each phalanx's inward normal (towards the object) in its own frame.
    directions : array (6, 3)
        Each phalanx's direction (from its proximal joint to its distal end) in its frame.
    hinge_axes : array (6, 3)
        The axis about which each phalanx's alpha grows, in its frame.
    """

    def __init__(
        self, params: UMLMParameters, options: EstimatorOptions | None = None, fast: bool = True
    ) -> None:
        self.params = params
        options = options or EstimatorOptions()
        if options.phalanx_thickness is None or options.phalanx_width is None:
            options = replace(
                options,
                phalanx_thickness=(params.finger.phalanx_thickness
                                   if options.phalanx_thickness is None
                                   else options.phalanx_thickness),
                phalanx_width=(params.finger.phalanx_width if options.phalanx_width is None
                               else options.phalanx_width))
        self.options = options
        self.kinematics = UMLMKinematics(params)
        self._chain = _ScalarChain(self.kinematics) if fast else _ModelChain(self.kinematics)
        arm = self.kinematics.arm
        self.slider_stroke = arm.slider_stroke
        finger = params.finger
        self.lengths = (finger.l18, finger.l19, finger.l20)
        self.normals, self.directions, self.hinge_axes = self._phalanx_frames()
        # Per finger: (tau1 N*m, slider travel m) of its last observation, None before one.
        self._held: list[tuple[float, float] | None] = [None, None]

    def reset(self) -> None:
        """Forget the held input torques (as at start-up: none observed)."""
        self._held = [None, None]

    def lock_observed(self, side: int) -> bool:
        """Whether finger ``side`` (0 left, 1 right) has an input torque to hold on the stop.

        Its last observation (motor, open gripper or springs) was made with the slider at most
        :attr:`EstimatorOptions.lock_travel_tolerance` short of its stroke.
        """
        held = self._held[side]
        return held is not None and (
            held[1] >= self.slider_stroke - self.options.lock_travel_tolerance)

    # ------------------------------------------------------------------ frames
    def finger_frames(self, theta0: float, vehicle_x: float) -> list[tuple[np.ndarray, ...]]:
        """World origin (MCP joint) and axes (x, y, z) of the left and right finger frames, m.

        :func:`umlm_ros.model.world_geometry.finger_frames`: the frames of
        :mod:`umlm_ros.sim.assembly` at theta0 (rad) with the vehicle at vehicle_x (m).
        """
        return finger_frames(self.kinematics, theta0, vehicle_x)

    def _phalanx_frames(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the normals, directions and hinge axes of the phalanges in their frames.

        Every body frame of hardware_sim is parallel to the world at the initial configuration
        (``home_theta1``, topology 1, slider on its left stop, free fingers with alpha2 =
        alpha3 = 0), so a vector fixed in a phalanx has, in its frame, the world coordinates it
        has there.
        """
        kin = self.kinematics
        theta0 = float(kin.arm.solve_lifting(self.options.home_theta1).theta0)
        alpha1 = float(kin.finger.free_alpha1(kin.gripper_input.solve(0.0).theta9))
        normal_local = link_direction_derivative(alpha1)
        direction_local = link_direction(alpha1)
        normals, directions, axes = [], [], []
        for _, x_axis, y_axis, z_axis in self.finger_frames(theta0, 0.0):
            for _ in PHALANGES:
                normals.append(normal_local[0] * x_axis + normal_local[1] * y_axis)
                directions.append(direction_local[0] * x_axis + direction_local[1] * y_axis)
                axes.append(z_axis)
        return np.array(normals), np.array(directions), np.array(axes)

    # ------------------------------------------------------------------ one sample
    def _checked(self, sample: JointSample) -> tuple[float, tuple[tuple[float, ...], ...]]:
        """Clip the travel and alpha2, alpha3 to their ranges; refuse what lies beyond."""
        stroke = self.slider_stroke
        travel = sample.slider_travel
        if not -TRAVEL_SLACK <= travel <= stroke + TRAVEL_SLACK:
            raise MeasurementError(
                f"joint state position of slider = {travel!r} m is outside the slider's "
                f"stroke [0, {stroke:.6g}] m")
        if not sample.slider_force >= 0.0:
            raise MeasurementError(
                f"joint state effort of slider = {-sample.slider_force!r} N: the spring can "
                "only push the slider towards its left stop (effort <= 0)")
        limit = self.params.finger.alpha_max
        alphas = []
        for side, alpha in zip(SIDES, (sample.left_alpha, sample.right_alpha), strict=True):
            clipped = [alpha[0]]
            for index in (1, 2):
                value = alpha[index]
                if not -ANGLE_SLACK <= value <= limit + ANGLE_SLACK:
                    raise MeasurementError(
                        f"joint state position of {side}_alpha{index + 1} = {value!r} rad "
                        f"({math.degrees(value):.2f} deg) is outside the finger's range "
                        f"[0, {math.degrees(limit):.1f}] deg")
                clipped.append(min(max(value, 0.0), limit))
            alphas.append(tuple(clipped))
        return min(max(travel, 0.0), stroke), tuple(alphas)

    def slider_state(self, travel: float) -> str:
        """``left_stop``, ``travelling`` or ``right_stop`` for a slider travel (m)."""
        margin = self.options.slider_stop_margin
        if travel <= margin:
            return LEFT_STOP
        if travel >= self.slider_stroke - margin:
            return RIGHT_STOP
        return TRAVELLING

    def estimate(self, sample: JointSample, target: ObjectGeometry | None = None) -> ForceEstimate:
        """Estimate every phalanx's force at one sample; update the held input torques.

        Parameters
        ----------
        sample : JointSample
            The joint state.
        target : ObjectGeometry, optional
            The object, for ``object`` contacts; without it (or for an object without a
            shape) the contacts are the midpoints.

        Raises
        ------
        MeasurementError
            For a travel, spring force or alpha2, alpha3 outside what the mechanism can reach.
            The held state is left as it was.
        """
        travel, alphas = self._checked(sample)
        chain = self._chain.evaluate(sample, travel, alphas)
        state = self.slider_state(travel)
        motor_tau1 = None
        if state == TRAVELLING:
            motor_tau1 = (sample.motor_torque - self.options.free_closing_torque
                          - sample.slider_force * chain.ds_dtheta1) / (
                2.0 * chain.dtheta9_dtheta1)
        use_object = self.options.shaped and target is not None
        frames = self.finger_frames(sample.theta0, sample.vehicle_x) if use_object else None
        results = []
        for side, finger in enumerate(chain.fingers):
            if use_object:
                candidates, distances = self._object_contacts(finger, frames[side], target)
            else:
                candidates, distances = self._midpoint_contacts(finger)
            stops = [j for j in (1, 2) if finger.alpha[j] <= self.options.joint_stop_tolerance]
            jacobian_t = self._jacobian_t(finger, distances)
            if state == TRAVELLING:
                prior, source = motor_tau1, FROM_MOTOR
            elif state == LEFT_STOP:
                prior, source = 0.0, OPEN
            elif self.lock_observed(side):
                prior, source = self._held[side][0], HELD
            else:
                # The lock was not observed (started late, or the samples into the stop were
                # lost): the springs alone must determine tau1, else the finger is unknown.
                bounds = input_torque_interval(jacobian_t, finger.input_row,
                                               finger.spring_row, candidates, stops)
                if bounds is None or not bounds[1] - bounds[0] <= INTERVAL_TOLERANCE:
                    results.append(_unknown_finger(distances, bounds))
                    continue
                prior, source = 0.5 * (bounds[0] + bounds[1]), FROM_SPRINGS
            balance = finger_balance(jacobian_t, finger.input_row, finger.spring_row,
                                     candidates, stops, prior)
            forces = balance.forces
            touching = forces > FORCE_EPSILON
            if balance.springs_determine or source != HELD:
                # Observable: the new value to hold, and where it was observed.
                self._held[side] = (balance.input_torque, travel)
            if balance.springs_determine and touching.any():
                source = FROM_SPRINGS
            results.append(FingerEstimate(
                forces=forces, touching=touching,
                contact_distances=np.asarray(distances, dtype=float),
                stop_torques=balance.stop_torques, input_torque=balance.input_torque,
                input_torque_source=source, residual=balance.residual,
            ))
        return ForceEstimate(results[0], results[1], state, motor_tau1,
                             "object" if use_object else "midpoint")

    def _jacobian_t(self, finger: _FingerState, distances: Sequence[float]) -> np.ndarray:
        """J^T (Eqs. 30-31), as :func:`contact_jacobian` builds J."""
        if isinstance(self._chain, _ModelChain):
            f = self.params.finger
            return contact_jacobian(finger.alpha[1], finger.alpha[2], distances, f.l18,
                                    f.l19).T
        l18, l19 = self.lengths[0], self.lengths[1]
        _, a2, a3 = finger.alpha
        d1, d2, d3 = distances
        c2, c3, c23 = math.cos(a2), math.cos(a3), math.cos(a2 + a3)
        return np.array([
            [d1, d2 + l18 * c2, d3 + l19 * c3 + l18 * c23],
            [0.0, d2, d3 + l19 * c3],
            [0.0, 0.0, d3],
        ])

    def _midpoint_contacts(self, finger: _FingerState) -> tuple[list[int], list[float]]:
        tolerance = self.options.joint_stop_tolerance
        candidates = [0] + [j for j in (1, 2) if finger.alpha[j] > tolerance]
        return candidates, [0.5 * length for length in self.lengths]

    def _object_contacts(
        self, finger: _FingerState, frame: tuple[np.ndarray, ...], target: ObjectGeometry
    ) -> tuple[list[int], list[float]]:
        """Candidates and contact distances from the object's shape (module docstring)."""
        origin, x_axis, y_axis, z_axis = (vector.tolist() for vector in frame)
        ox, oy, oz = (c - o for c, o in zip(target.centre.tolist(), origin, strict=True))
        cx = ox * x_axis[0] + oy * x_axis[1] + oz * x_axis[2]
        cy = ox * y_axis[0] + oy * y_axis[1] + oz * y_axis[2]
        cz = ox * z_axis[0] + oy * z_axis[1] + oz * z_axis[2]
        cylinder = target.shape == "cylinder"
        if cylinder:
            tx, ty, tz = target.axis.tolist()
            ax = tx * x_axis[0] + ty * x_axis[1] + tz * x_axis[2]
            ay = tx * y_axis[0] + ty * y_axis[1] + tz * y_axis[2]
            az = tx * z_axis[0] + ty * z_axis[1] + tz * z_axis[2]
        half = 0.5 * self.options.phalanx_thickness
        half_width = 0.5 * self.options.phalanx_width
        tolerance = self.options.contact_tolerance
        candidates, distances = [], []
        for index, ((bx, by), angle, length) in enumerate(zip(
                finger.bases, finger.angles, self.lengths, strict=True)):
            ex, ey = -math.cos(angle), -math.sin(angle)
            nx, ny = -ey, ex  # e'(a) = (sin a, -cos a): the inward normal
            # The face: start point + s e + z k (s along the phalanx, z across the finger
            # plane), relative to the object's centre; for the cylinder without the
            # components along its axis.
            wx, wy, wz = bx + half * nx - cx, by + half * ny - cy, -cz
            if cylinder:
                along_w = wx * ax + wy * ay + wz * az
                along_e = ex * ax + ey * ay
                w = (wx - along_w * ax, wy - along_w * ay, wz - along_w * az)
                e = (ex - along_e * ax, ey - along_e * ay, -along_e * az)
                k = (-az * ax, -az * ay, 1.0 - az * az)
                s, z = _closest_on_face(w, e, k, length, half_width)
                vx, vy, vz = (w[0] + s * e[0] + z * k[0], w[1] + s * e[1] + z * k[1],
                              w[2] + s * e[2] + z * k[2])
            else:  # sphere: e and k are orthonormal, the two minimisations separate
                s = min(max(-(wx * ex + wy * ey), 0.0), length)
                z = min(max(-wz, -half_width), half_width)
                vx, vy, vz = wx + s * ex, wy + s * ey, wz + z
            gap = math.sqrt(vx * vx + vy * vy + vz * vz) - target.radius
            inward = vx * nx + vy * ny < 0.0  # the object lies on the face's inner side
            if inward and gap <= tolerance:
                candidates.append(index)
            distances.append(min(max(s, MIN_CONTACT_DISTANCE), length))
        return candidates, distances

    # ------------------------------------------------------------------ output
    def wrenches(self, estimate: ForceEstimate) -> tuple[np.ndarray, np.ndarray]:
        """Return the contact wrench on each phalanx in its own frame.

        Force (6, 3) N and torque (6, 3) N*m about its proximal joint: the same quantity as
        hardware_sim's ``sim/contact_wrench``. The object pushes a pressing phalanx back along
        its outward normal: force ``-f n``; its moment about the joint is
        ``d e x (-f n) = -f d z``.
        """
        forces = estimate.forces
        distances = np.concatenate([estimate.left.contact_distances,
                                    estimate.right.contact_distances])
        force = -forces[:, None] * self.normals
        torque = -(forces * distances)[:, None] * self.hinge_axes
        return force, torque
