"""The whole UMLM chain: motor angle theta1 -> arm -> slider -> gripper input -> fingers.

:class:`UMLMKinematics` builds the three solvers from one :class:`UMLMParameters` and
composes them; :func:`loading_cycle_sweep` gives the angle curves of the paper's Fig. 3b
(descend in topology 1, grasp in topology 2, lift in topology 1 after the slider locks).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from umlm_ros.model.arm import ArmKinematics, ArmPose, Topology
from umlm_ros.model.errors import KinematicsError
from umlm_ros.model.gripper import FingerKinematics, GripperInputKinematics, GripperInputState
from umlm_ros.model.parameters import UMLMParameters
from umlm_ros.model.phases import Phase
from umlm_ros.model.planar import FloatArray


@dataclass(frozen=True)
class GraspState:
    """State of the whole chain in topology 2 (no finger contact), SI units.

    ``alpha1_free`` is the proximal angle of both fingers while no phalanx touches anything
    (the springs hold alpha2 = alpha3 = 0); ``theta9`` the input link angle (left finger).
    """

    arm: ArmPose
    slider_travel: FloatArray
    gripper: GripperInputState
    alpha1_free: FloatArray


class UMLMKinematics:
    """Arm, gripper input and finger kinematics built from one parameter set.

    Parameters
    ----------
    params : UMLMParameters
        Loaded with :func:`umlm_ros.model.parameters.load_parameters`.
    """

    def __init__(self, params: UMLMParameters) -> None:
        self.params = params
        self.arm = ArmKinematics(params.arm)
        self.gripper_input = GripperInputKinematics(
            params.gripper_input, params.group, self.arm.slider_stroke
        )
        self.finger = FingerKinematics(params.finger, params.group)

    def grasp(self, theta1: ArrayLike, theta0: float) -> GraspState:
        """Topology 2 at held theta0 (rad): the chain from motor angle(s) theta1 (rad)."""
        pose = self.arm.solve_grasping(theta1, theta0)
        travel = np.clip(self.arm.slider_travel(pose.theta4), 0.0, self.arm.slider_stroke)
        gripper = self.gripper_input.solve(travel)
        return GraspState(pose, travel, gripper, self.finger.free_alpha1(gripper.theta9))

    def grasp_input_ratio(self, state: GraspState) -> FloatArray:
        """Return d theta9 / d theta1 in topology 2 (dimensionless), by the chain rule.

        Eq. 4 gives omega4 per omega1, Eq. 7 the slider velocity per omega4, and the gripper
        input's rates (Eqs. 11, 14 and the cross-section) omega9 per slider velocity.
        """
        rates = self.arm.velocities(state.arm, 1.0, Topology.GRASPING)
        slider_velocity = self.arm.slider_velocity(state.arm.theta4, rates.omega4)
        return self.gripper_input.rates(state.gripper, slider_velocity).omega9


@dataclass(frozen=True)
class CycleSweep:
    """Angle curves of one loading cycle at constant motor speed (Fig. 3b), SI units.

    ``phase`` holds, for every sample, the index into :attr:`PHASE_NAMES` of its phase: 0
    (DESCEND, topology 1), 1 (GRASP, topology 2), 2 (LIFT, topology 1 with the slider locked at
    its right stop).
    """

    time: FloatArray
    phase: np.ndarray
    theta1: FloatArray
    theta0: FloatArray
    theta4: FloatArray
    slider_travel: FloatArray
    alpha1_free: FloatArray

    PHASE_NAMES = (Phase.DESCEND, Phase.GRASP, Phase.LIFT)


def loading_cycle_sweep(
    kinematics: UMLMKinematics,
    theta1_home: float,
    theta1_pregrasp: float,
    lift_theta1: float,
    motor_speed: float = 0.5,
    samples_per_phase: int = 200,
) -> CycleSweep:
    """Descend from home to the pre-grasp pose, close the gripper, lift (Fig. 3b).

    Parameters
    ----------
    kinematics : UMLMKinematics
        The chain to sweep.
    theta1_home, theta1_pregrasp : float, rad
        Motor angles of the start pose and the pre-grasp pose (topology 1, slider at left).
    lift_theta1 : float, rad
        Motor angle at the end of the lift (topology 1 with the slider at its right stop);
        must be below the angle at which the slider locks.
    motor_speed : float, rad/s
        Constant |omega1| (the paper assumes constant speed).
    samples_per_phase : int
        Samples in each of the three phases.

    Raises
    ------
    KinematicsError
        If the angles do not describe descend (theta1 rising), grasp and lift (falling).
    """
    if not motor_speed > 0.0:
        raise ValueError(f"motor_speed = {motor_speed!r} rad/s must be positive")
    if not theta1_pregrasp > theta1_home:
        raise KinematicsError(
            "descending needs theta1 to rise: theta1_pregrasp = "
            f"{math.degrees(theta1_pregrasp):.3f} deg must exceed theta1_home = "
            f"{math.degrees(theta1_home):.3f} deg"
        )
    arm = kinematics.arm
    geometry = kinematics.params.arm
    descend = np.linspace(theta1_home, theta1_pregrasp, samples_per_phase)
    down = arm.solve_lifting(descend)
    theta0_grasp = float(down.theta0[-1])
    lock_theta1 = arm.grasping_interval(theta0_grasp)[0]
    grasp_theta1 = np.linspace(theta1_pregrasp, lock_theta1, samples_per_phase)
    grasp = kinematics.grasp(grasp_theta1, theta0_grasp)
    if not lift_theta1 < lock_theta1:
        raise KinematicsError(
            f"lift_theta1 = {math.degrees(lift_theta1):.3f} deg must be below the slider-lock "
            f"angle {math.degrees(lock_theta1):.3f} deg (lifting turns the motor on clockwise)"
        )
    lift_theta1s = np.linspace(lock_theta1, lift_theta1, samples_per_phase)
    up = arm.solve_lifting(lift_theta1s, geometry.theta4_right_stop)
    stroke = arm.slider_stroke
    closed_alpha1 = float(grasp.alpha1_free[-1])
    theta1 = np.concatenate([descend, grasp_theta1, lift_theta1s])
    time = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(theta1)))]) / motor_speed
    n = samples_per_phase
    open_alpha1 = float(kinematics.finger.free_alpha1(kinematics.gripper_input.solve(0.0).theta9))
    return CycleSweep(
        time=time,
        phase=np.repeat(np.arange(3), n),
        theta1=theta1,
        theta0=np.concatenate([down.theta0, grasp.arm.theta0, up.theta0]),
        theta4=np.concatenate([down.theta4, grasp.arm.theta4, up.theta4]),
        slider_travel=np.concatenate([np.zeros(n), grasp.slider_travel, np.full(n, stroke)]),
        alpha1_free=np.concatenate(
            [np.full(n, open_alpha1), grasp.alpha1_free, np.full(n, closed_alpha1)]
        ),
    )
