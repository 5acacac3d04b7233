"""Contact forces of the underactuated finger (paper Sec. 4) and the input torque it receives.

Model (Birglen, Laliberte, Gosselin, *Underactuated Robotic Hands*, 2008, ch. 2), in this
package's conventions (docs/model.md, "Kinetostatics"):

* Phalanx i touches the object at distance d_i from its proximal joint. f_i is the normal
  force the phalanx applies to the object, positive when it pushes (the paper's
  ``f_i (sin phi_i, -cos phi_i)`` direction, with the paper's sign flipped so that closing
  torques give positive forces). Friction is neglected, as in the paper.
* Relative phalanx rates alpha_dot = (alpha1_dot, alpha2_dot, alpha3_dot) give the contact
  points' normal velocities ``v = J alpha_dot`` with
  ``J = [[d1, 0, 0], [d2 + l18 c2, d2, 0], [d3 + l19 c3 + l18 c23, d3 + l19 c3, d3]]``
  (c2 = cos alpha2, c3 = cos alpha3, c23 = cos(alpha2 + alpha3)).
* The actuated and spring coordinates are ``(theta9, alpha2, alpha3) = T alpha`` (rates), T from
  the finger loops (:meth:`FingerKinematics.transmission_matrix`), and
  ``t = (tau1, tau2, tau3)`` are the input-link torque and the spring torques
  ``tau_j = -(k_j delta_alpha_j + tau_s_j)`` (delta_alpha in rad from the rest pose 0).
* Virtual power, ``t . (T alpha_dot) = f . (J alpha_dot)`` for every alpha_dot, gives
  ``J^T f = T^T t``, i.e. ``f = J^-T T^T t``. (Birglen writes f = J^-T T^-T t with T defined
  the other way round, from the actuated rates to the phalanx rates.)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from umlm_ros.model.arm import Topology
from umlm_ros.model.errors import ModelError
from umlm_ros.model.kinematics import GraspState, UMLMKinematics
from umlm_ros.model.planar import FloatArray


def contact_jacobian(
    alpha2: ArrayLike, alpha3: ArrayLike, d: ArrayLike, l18: float, l19: float
) -> FloatArray:
    """Return J (..., 3, 3): normal contact velocities from relative phalanx rates (m/rad).

    From the paper's contact points and virtual displacements (Eqs. 30-31).

    Parameters
    ----------
    alpha2, alpha3 : float or array, rad
        Relative angles of the middle and distal phalanges.
    d : array (..., 3), m
        Contact distances d1, d2, d3 from each phalanx's proximal joint.
    l18, l19 : float, m
        Proximal and middle phalanx lengths.
    """
    d = np.asarray(d, dtype=float)
    alpha2 = np.asarray(alpha2, dtype=float)
    alpha3 = np.asarray(alpha3, dtype=float)
    shape = np.broadcast_shapes(alpha2.shape, alpha3.shape, d.shape[:-1])
    d1, d2, d3 = (np.broadcast_to(d[..., i], shape) for i in range(3))
    c2, c3, c23 = np.cos(alpha2), np.cos(alpha3), np.cos(alpha2 + alpha3)
    jacobian = np.zeros(shape + (3, 3))
    jacobian[..., 0, 0] = d1
    jacobian[..., 1, 0] = d2 + l18 * c2
    jacobian[..., 1, 1] = d2
    jacobian[..., 2, 0] = d3 + l19 * c3 + l18 * c23
    jacobian[..., 2, 1] = d3 + l19 * c3
    jacobian[..., 2, 2] = d3
    return jacobian


def spring_torques(
    alpha2: ArrayLike, alpha3: ArrayLike, k1: ArrayLike, k2: ArrayLike,
    tau_s1: ArrayLike, tau_s2: ArrayLike,
) -> tuple[FloatArray, FloatArray]:
    """Return the spring torques (tau2, tau3) = -(k delta_alpha + tau_s), N*m.

    The paper's spring law (Eq. 37) with the deflection in radians from the rest pose
    alpha = 0, where the preload tau_s holds each joint against its stop. Positive torques
    close the joint, so a resisting spring gives negative values.
    """
    alpha2 = np.asarray(alpha2, dtype=float)
    alpha3 = np.asarray(alpha3, dtype=float)
    return -(np.asarray(k1) * alpha2 + tau_s1), -(np.asarray(k2) * alpha3 + tau_s2)


def spring_energy(
    alpha2: ArrayLike, alpha3: ArrayLike, k1: ArrayLike, k2: ArrayLike,
    tau_s1: ArrayLike, tau_s2: ArrayLike,
) -> FloatArray:
    """Return the potential energy of the preloaded springs s1, s2, J (zero at the rest pose)."""
    alpha2 = np.asarray(alpha2, dtype=float)
    alpha3 = np.asarray(alpha3, dtype=float)
    return (
        0.5 * np.asarray(k1) * alpha2**2 + np.asarray(tau_s1) * alpha2
        + 0.5 * np.asarray(k2) * alpha3**2 + np.asarray(tau_s2) * alpha3
    )


def generalized_torques(transmission: FloatArray, torques: FloatArray) -> FloatArray:
    """Return T^T t (..., 3): the torques the input and springs exert on alpha1..3, N*m."""
    return np.einsum("...ji,...j->...i", transmission, torques)


def contact_forces(
    jacobian: FloatArray, transmission: FloatArray, torques: ArrayLike
) -> FloatArray:
    """Return the normal contact forces f = J^-T T^T t (..., 3), N, all three phalanges touching.

    Parameters
    ----------
    jacobian : array (..., 3, 3)
        :func:`contact_jacobian`.
    transmission : array (..., 3, 3)
        :meth:`FingerKinematics.transmission_matrix` (the identity applies the torques
        directly at the joints, as the paper's Sec. 4 does).
    torques : array (..., 3), N*m
        (tau1 at the input link, tau2, tau3 of the springs).
    """
    torques = np.asarray(torques, dtype=float)
    q = generalized_torques(transmission, torques)
    # J is lower triangular (a contact moves only with the joints proximal to it), so
    # J^T f = q is solved by back substitution, distal phalanx first.
    j = jacobian
    f3 = q[..., 2] / j[..., 2, 2]
    f2 = (q[..., 1] - j[..., 2, 1] * f3) / j[..., 1, 1]
    f1 = (q[..., 0] - j[..., 1, 0] * f2 - j[..., 2, 0] * f3) / j[..., 0, 0]
    return np.stack([f1, f2, f3], axis=-1)


@dataclass(frozen=True)
class PartialContactStatics:
    """Forces for a contact set with the other joints resting on their stops.

    ``forces`` (..., 3) N has zeros for phalanges out of contact; ``stop_torques`` (..., 3)
    N*m are the reactions of the joint stops (index 0 unused), positive when the stop pushes
    the joint closed, i.e. holds it open against the load. The configuration is statically
    possible only where every contact force and every stop torque is >= 0.
    """

    forces: FloatArray
    stop_torques: FloatArray

    @property
    def feasible(self) -> np.ndarray:
        """Where no contact pulls and no stop is asked to hold a joint closed."""
        return np.all(self.forces >= -1e-12, axis=-1) & np.all(
            self.stop_torques >= -1e-12, axis=-1
        )


def partial_contact_forces(
    jacobian: FloatArray,
    transmission: FloatArray,
    torques: ArrayLike,
    contacts: Sequence[int],
    stops: Sequence[int],
) -> PartialContactStatics:
    """Solve J^T f = T^T t + S lambda for the phalanges in ``contacts`` and joints on ``stops``.

    Parameters
    ----------
    contacts : sequence of {0, 1, 2}
        Phalanges touching the object (0 proximal, 1 middle, 2 distal).
    stops : sequence of {1, 2}
        Joints (1: PIP alpha2, 2: DIP alpha3) resting on their stop at alpha = 0. A stop can
        only push its joint towards closing (lambda >= 0). ``len(contacts) + len(stops)`` must
        be 3.

    Raises
    ------
    ModelError
        For a set that does not name 3 distinct unknowns, or whose balance has no unique
        solution (a joint that neither a contact distal of it nor a stop loads, such as
        contacts (0, 1) with the stop at 1: J is lower triangular).
    """
    contacts, stops = list(contacts), list(stops)
    if (len(contacts) + len(stops) != 3 or len(set(contacts)) != len(contacts)
            or len(set(stops)) != len(stops)):
        raise ModelError(
            f"contacts {contacts} and stops {stops} must name 3 distinct unknowns together"
        )
    if not set(contacts) <= {0, 1, 2} or not set(stops) <= {1, 2}:
        raise ModelError(f"contacts must be in {{0, 1, 2}} and stops in {{1, 2}}, got "
                         f"{contacts} and {stops}")
    torques = np.asarray(torques, dtype=float)
    q = generalized_torques(transmission, torques)
    jacobian_t = np.swapaxes(jacobian, -1, -2)
    system = np.zeros(np.broadcast_shapes(jacobian_t.shape, q.shape[:-1] + (3, 3)))
    system[..., :, : len(contacts)] = jacobian_t[..., :, contacts]
    for column, joint in enumerate(stops, start=len(contacts)):
        system[..., joint, column] = -1.0
    try:
        unknowns = np.linalg.solve(system, np.broadcast_to(q, system.shape[:-1])[..., None])[
            ..., 0]
    except np.linalg.LinAlgError as error:
        message = (f"contacts {contacts} with stops {stops}: the balance J^T f = T^T t + "
                   "S lambda has no unique solution (a joint that no contact distal of it "
                   "and no stop loads)")
        raise ModelError(message) from error
    forces = np.zeros(unknowns.shape)
    stop_torques = np.zeros(unknowns.shape)
    forces[..., contacts] = unknowns[..., : len(contacts)]
    stop_torques[..., stops] = unknowns[..., len(contacts):]
    return PartialContactStatics(forces, stop_torques)


def corrected_closed_form(
    tau1: ArrayLike, tau2: ArrayLike, tau3: ArrayLike, alpha2: ArrayLike, alpha3: ArrayLike,
    d: ArrayLike, l18: float, l19: float,
) -> FloatArray:
    """Return the closed form of Eq. 36, corrected, for torques applied directly at the joints, N.

    ``f3 = tau3 / d3``, ``f2 = [tau2 - tau3 (1 + l19 c3 / d3)] / d2``,
    ``f1 = [tau1 - tau2 - l18 c2 f2 - tau3 l18 c23 / d3] / d1``: the solution of
    ``J^T f = t`` (T = I) with closing torques and pushing forces positive.
    """
    d = np.asarray(d, dtype=float)
    d1, d2, d3 = d[..., 0], d[..., 1], d[..., 2]
    tau1, tau2, tau3 = (np.asarray(value, dtype=float) for value in (tau1, tau2, tau3))
    c2, c3 = np.cos(alpha2), np.cos(alpha3)
    c23 = np.cos(np.asarray(alpha2) + np.asarray(alpha3))
    f3 = tau3 / d3
    f2 = (tau2 - tau3 * (1.0 + l19 * c3 / d3)) / d2
    f1 = (tau1 - tau2 - l18 * c2 * f2 - tau3 * l18 * c23 / d3) / d1
    return np.stack(np.broadcast_arrays(f1, f2, f3), axis=-1)


def finger_input_torque(
    kinematics: UMLMKinematics,
    state: GraspState,
    motor_torque: ArrayLike,
    slider_force: ArrayLike,
    fingers: int = 2,
) -> FloatArray:
    """Return the torque on each finger's input link from the motor torque, N*m (virtual power).

    In topology 2 (theta0 held) the motor's power splits into the slider spring and the
    fingers' input links: ``tau_m w1 = F_s ds/dt + fingers * tau1 w9``, so
    ``tau1 = (tau_m - F_s ds/dtheta1) / (fingers * dtheta9/dtheta1)``. Gravity, inertia and
    friction are neglected; the ratios come from Eq. 4, Eq. 7 and the gripper input.

    Parameters
    ----------
    kinematics : UMLMKinematics
        The chain.
    state : GraspState
        :meth:`UMLMKinematics.grasp` at the measured theta1 and the held theta0.
    motor_torque : float or array, N*m
        Motor torque about theta1 (counter-clockwise positive; closing needs it negative).
    slider_force : float or array, N
        Force of the slider spring on the slider, pushing it towards the left stop (>= 0).
    fingers : int
        Fingers driven by the pusher.
    """
    arm = kinematics.arm
    rates = arm.velocities(state.arm, 1.0, Topology.GRASPING)
    ds_dtheta1 = arm.slider_velocity(state.arm.theta4, rates.omega4)
    dtheta9_dtheta1 = kinematics.gripper_input.rates(state.gripper, ds_dtheta1).omega9
    motor_torque = np.asarray(motor_torque, dtype=float)
    slider_force = np.asarray(slider_force, dtype=float)
    return (motor_torque - slider_force * ds_dtheta1) / (fingers * dtheta9_dtheta1)


def slider_start_torque(
    kinematics: UMLMKinematics, state: GraspState, slider_force: ArrayLike
) -> FloatArray:
    """Return the motor torque (N*m, negative: clockwise) at which the slider starts to move.

    The fingers are free (no contact: their input links carry no torque), so the motor only
    has to overcome the slider spring: ``tau_m = F_s ds/dtheta1``.
    """
    arm = kinematics.arm
    rates = arm.velocities(state.arm, 1.0, Topology.GRASPING)
    return np.asarray(slider_force, dtype=float) * arm.slider_velocity(
        state.arm.theta4, rates.omega4
    )
