"""Load, reset and step the UMLM scene; read joint states, the motor torque and loop errors.

A thin layer over ``mujoco.MjModel`` / ``mujoco.MjData`` that a ROS node (or a test) can drive
without knowing the MJCF::

    scene = UMLMScene.from_parameters(object_name="sphere")
    scene.command_motor(position=math.radians(150.0), velocity=0.5)
    scene.step_for(3.0)
    scene.joint_positions()["theta0"], scene.motor_torque(), scene.loop_closure_errors()

The motor is a position servo (MJCF actuator ``theta1_motor``) whose set-point moves towards
the commanded target at no more than the commanded speed, as a servo drive's profile generator
does. The set-point is the actuator's activation (an ``intvelocity`` actuator: ctrl is the
set-point's speed, ``actearly``), so MuJoCo ramps it and a block of steps is one ``mj_step``
call; this class sets the speed and lands the set-point on the target exactly. The torque
limit is the actuator's ``forcerange``, clamped to the motor's peak torque.

One call per block matters beside ROS: ``mj_step`` releases the GIL, and a thread that wants
it back waits for another busy thread's switch interval (5 ms), so a ramp stepped one 0.5 ms
step per call ran 2000 steps in 10.4 s of wall time beside one busy thread instead of 0.09 s
(``bench/gil_stepping.py``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import mujoco
import numpy as np

from umlm_ros.model import UMLMParameters
from umlm_ros.model.grasp_poses import PAPER_PREGRASP, GraspPose
from umlm_ros.sim.errors import SimulationDivergedError
from umlm_ros.sim.mjcf import build_model
from umlm_ros.sim.placement import grasp_pose
from umlm_ros.sim.scene_options import (
    HOME_KEYFRAME,
    MOTOR_ACTUATOR,
    MOTOR_TORQUE_SENSOR,
    VEHICLE_ACTUATOR,
    SceneOptions,
    scene_options,
)

# Published joint-state names (issue 4) -> MJCF joint names. Angles in rad, travels in m.
JOINT_STATE_NAMES: Mapping[str, str] = {
    "theta1": "theta1_joint",
    "theta0": "theta0_joint",
    "theta2": "theta2_joint",
    "theta4": "theta4_joint",
    "slider": "slider_joint",
    "vehicle_x": "vehicle_x_joint",
    **{
        f"{side}_alpha{index}": f"{side}_alpha{index}_joint"
        for side in ("left", "right")
        for index in (1, 2, 3)
    },
}

REMOVED_OBJECT_OFFSET = 1.0  # m along world y: where remove_object puts the object


@dataclass(frozen=True)
class LoopClosureError:
    """Distance between the two sites of each ``connect`` equality, m."""

    names: tuple[str, ...]
    distances: np.ndarray

    @property
    def max(self) -> float:
        """Largest distance over all loops, m."""
        return float(np.max(self.distances))


class UMLMScene:
    """A compiled UMLM scene with its data, a motor set-point generator and name lookups.

    Parameters
    ----------
    model : mujoco.MjModel
        Compiled by :func:`umlm_ros.sim.mjcf.build_model`.
    motor_torque_limit : float, N*m
        The motor's peak torque: commanded torque limits are clamped to it.
    motor_speed_limit : float, rad/s
        The motor's no-load speed: commanded speeds are clamped to it.
    grasp_pose : GraspPose, optional
        Motor angles of the object's loading cycle (default: the paper's pre-grasp pose);
        :func:`umlm_ros.sim.cycle.run_loading_cycle` uses them unless told otherwise.
    """

    def __init__(
        self, model: mujoco.MjModel, motor_torque_limit: float, motor_speed_limit: float,
        grasp_pose: GraspPose = PAPER_PREGRASP,
    ) -> None:
        self.model = model
        self.grasp_pose = grasp_pose
        self.data = mujoco.MjData(model)
        self.peak_torque = float(motor_torque_limit)
        self.peak_speed = float(motor_speed_limit)
        self._motor = model.actuator(MOTOR_ACTUATOR).id
        self._setpoint = int(model.actuator_actadr[self._motor])
        self._vehicle = model.actuator(VEHICLE_ACTUATOR).id
        self._home = model.key(HOME_KEYFRAME).id
        self._torque_sensor = model.sensor(MOTOR_TORQUE_SENSOR)
        self._qpos_adr = {
            name: int(model.joint(joint).qposadr[0]) for name, joint in JOINT_STATE_NAMES.items()
        }
        self._dof_adr = {
            name: int(model.joint(joint).dofadr[0]) for name, joint in JOINT_STATE_NAMES.items()
        }
        connect = mujoco.mjtEq.mjEQ_CONNECT
        site = mujoco.mjtObj.mjOBJ_SITE
        loops = [
            i for i in range(model.neq)
            if model.eq_type[i] == connect and model.eq_objtype[i] == site
        ]
        self._loop_names = tuple(model.equality(i).name for i in loops)
        self._loop_sites = (
            np.array([model.eq_obj1id[i] for i in loops], dtype=int),
            np.array([model.eq_obj2id[i] for i in loops], dtype=int),
        )
        self.reset()

    @classmethod
    def from_parameters(
        cls, params: UMLMParameters | None = None, options: SceneOptions | None = None,
        **overrides: object,
    ) -> UMLMScene:
        """Build the model (:func:`umlm_ros.sim.mjcf.build_model`, same arguments)."""
        options = scene_options(options, **overrides)
        model = build_model(params, options)
        return cls(model, options.motor_torque_limit, options.motor_speed_limit,
                   grasp_pose(options))

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Back to the initial configuration (keyframe ``home``), motor holding theta1."""
        mujoco.mj_resetDataKeyframe(self.model, self.data, self._home)
        self.model.actuator_forcerange[self._motor] = (-self.peak_torque, self.peak_torque)
        self._target = float(self.data.act[self._setpoint])
        self._speed = self.peak_speed
        mujoco.mj_forward(self.model, self.data)

    def remove_object(self, offset_y: float = REMOVED_OBJECT_OFFSET) -> np.ndarray:
        """Take the object out of the gripper, as if it had slipped out or been pulled away.

        The object's free joint is moved ``offset_y`` (m) along world y, clear of the gripper
        and the pedestal, at rest and with its orientation; it falls to the ground there. For
        testing what a lost object does to the phase machine (``sim/drop_object``).

        Returns
        -------
        numpy.ndarray, m
            The object's new position in the world frame (before it falls).
        """
        if not math.isfinite(offset_y):
            raise ValueError(f"offset_y = {offset_y!r} m is not finite")
        joint = self.model.body("object").jntadr[0]
        qpos = int(self.model.jnt_qposadr[joint])
        dof = int(self.model.jnt_dofadr[joint])
        self.data.qpos[qpos + 1] += offset_y
        self.data.qvel[dof:dof + 6] = 0.0
        mujoco.mj_forward(self.model, self.data)
        return self.data.qpos[qpos:qpos + 3].copy()

    @property
    def time(self) -> float:
        """Simulation time, s."""
        return float(self.data.time)

    @property
    def timestep(self) -> float:
        """Simulation time step, s."""
        return float(self.model.opt.timestep)

    def joint_positions(self) -> dict[str, float]:
        """Joint positions by published name (:data:`JOINT_STATE_NAMES`), rad or m."""
        qpos = self.data.qpos
        return {name: float(qpos[adr]) for name, adr in self._qpos_adr.items()}

    def joint_velocities(self) -> dict[str, float]:
        """Joint velocities by published name, rad/s or m/s."""
        qvel = self.data.qvel
        return {name: float(qvel[adr]) for name, adr in self._dof_adr.items()}

    def joint_position(self, name: str) -> float:
        """Position of one joint, by published name (``theta0``) or MJCF name."""
        joint = JOINT_STATE_NAMES.get(name, name)
        try:
            return float(self.data.joint(joint).qpos[0])
        except KeyError as error:
            raise ValueError(f"joint name = {name!r} is not a joint of the scene") from error

    def motor_torque(self) -> float:
        """Torque the motor applies at joint A, N*m (the actuator force after its limits)."""
        return float(self.data.sensordata[self._torque_sensor.adr[0]])

    def loop_closure_errors(self) -> LoopClosureError:
        """Distances between the two sites of every loop-closing connect, m (current qpos)."""
        mujoco.mj_kinematics(self.model, self.data)
        first, second = self._loop_sites
        gaps = self.data.site_xpos[first] - self.data.site_xpos[second]
        return LoopClosureError(self._loop_names, np.linalg.norm(gaps, axis=1))

    def warnings(self) -> dict[str, int]:
        """MuJoCo's warning counters by name (all zero in a healthy run)."""
        return {
            name: int(self.data.warning[int(value)].number)
            for name, value in mujoco.mjtWarning.__members__.items()
            if value != mujoco.mjtWarning.mjNWARNING
        }

    # ------------------------------------------------------------------ commands
    @property
    def motor_target(self) -> float:
        """The commanded theta1 (rad) the set-point moves towards."""
        return self._target

    def command_motor(
        self,
        position: float | None = None,
        velocity: float | None = None,
        effort: float | None = None,
    ) -> None:
        """Command the motor; a field left None keeps its last value.

        Parameters
        ----------
        position : float, rad, optional
            Target theta1, clipped to the actuator's actrange (the servo range,
            :meth:`umlm_ros.model.ArmKinematics.servo_range`).
        velocity : float, rad/s, optional
            Speed limit of the set-point, clipped to (0, peak speed].
        effort : float, N*m, optional
            Torque limit, clipped to [0, peak torque].

        Raises
        ------
        ValueError
            If a given value is not finite.
        """
        for name, value in (("position", position), ("velocity", velocity),
                            ("effort", effort)):
            if value is not None and not math.isfinite(value):
                raise ValueError(f"motor command {name} = {value!r} is not finite")
        if position is not None:
            low, high = self.model.actuator_actrange[self._motor]
            self._target = float(np.clip(position, low, high))
        if velocity is not None:
            self._speed = float(np.clip(abs(velocity), 0.0, self.peak_speed))
        if effort is not None:
            limit = float(np.clip(abs(effort), 0.0, self.peak_torque))
            self.model.actuator_forcerange[self._motor] = (-limit, limit)

    def command_vehicle(self, speed: float) -> None:
        """Command the vehicle's speed along world x, m/s (clipped to its ctrlrange)."""
        if not math.isfinite(speed):
            raise ValueError(f"vehicle speed = {speed!r} is not finite")
        low, high = self.model.actuator_ctrlrange[self._vehicle]
        self.data.ctrl[self._vehicle] = float(np.clip(speed, low, high))

    @property
    def motor_range(self) -> tuple[float, float]:
        """The servo's range of targets theta1 (the actuator's actrange), rad."""
        low, high = self.model.actuator_actrange[self._motor]
        return float(low), float(high)

    @property
    def motor_torque_limit(self) -> float:
        """The torque limit in force, N*m."""
        return float(self.model.actuator_forcerange[self._motor][1])

    @property
    def vehicle_speed_limit(self) -> float:
        """The largest vehicle speed a command may ask for (the drive's ctrlrange), m/s."""
        low, high = self.model.actuator_ctrlrange[self._vehicle]
        return float(min(abs(low), abs(high)))

    @property
    def vehicle_command(self) -> float:
        """The commanded vehicle speed, m/s."""
        return float(self.data.ctrl[self._vehicle])

    @property
    def motor_setpoint(self) -> float:
        """The servo's current set-point (rad): the target reached at the speed limit."""
        return float(self.data.act[self._setpoint])

    # ------------------------------------------------------------------ stepping
    def step(self, count: int = 1) -> None:
        """Advance ``count`` time steps, moving the servo set-point at the speed limit.

        Raises
        ------
        SimulationDivergedError
            If the state stops being finite.
        """
        data, model = self.data, self.model
        before = self._instability_count()
        ramp, lands = self._ramp_steps(count)
        # The set-point moves at the speed limit (act += ctrl * timestep each step, as MuJoCo
        # integrates it) ...
        data.ctrl[self._motor] = math.copysign(self._speed, self._target - self.motor_setpoint)
        if ramp:
            mujoco.mj_step(model, data, nstep=ramp)
        if lands:  # ... then lands on the target exactly and stays there
            data.act[self._setpoint] = self._target
            data.ctrl[self._motor] = 0.0
            mujoco.mj_step(model, data, nstep=count - ramp)
        # MuJoCo resets the state itself when qpos, qvel or qacc stop being finite (and
        # counts a warning), so a finite state after the step does not prove health.
        if self._instability_count() != before or not (
            np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
        ):
            raise SimulationDivergedError(
                f"the simulation diverged before t = {data.time:.4f} s and MuJoCo reset the "
                f"state (warnings: {self.warnings()})"
            )

    def _ramp_steps(self, count: int) -> tuple[int, bool]:
        """Return the whole speed-limit moves among the next ``count`` steps, and whether it lands.

        ``(ramp, lands)``: the first ``ramp`` steps move the set-point by the speed limit; if
        ``lands``, the next one lands it on the target and the rest stay there. A step lands
        when its move would reach or pass the target. The moves are added up as MuJoCo adds
        them, so the landing step is the one a step-by-step ramp would take.
        """
        max_move = self._speed * self.model.opt.timestep
        setpoint, target = self.motor_setpoint, self._target
        move = math.copysign(max_move, target - setpoint)
        ramp = 0
        while ramp < count and abs(target - setpoint) > max_move:
            setpoint += move
            ramp += 1
        return ramp, ramp < count and (max_move > 0.0 or setpoint == target)

    def _instability_count(self) -> int:
        warning = mujoco.mjtWarning
        return sum(
            int(self.data.warning[int(kind)].number)
            for kind in (warning.mjWARN_BADQPOS, warning.mjWARN_BADQVEL, warning.mjWARN_BADQACC)
        )

    def step_for(self, duration: float) -> None:
        """Advance by ``duration`` seconds (rounded to whole steps)."""
        self.step(max(0, round(duration / self.model.opt.timestep)))
