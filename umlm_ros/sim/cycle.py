"""Loading cycles in the simulator without ROS.

- :func:`run_phase_cycle`: the whole cycle as the ``phase_manager`` node runs it, by the phase
  machine (:mod:`umlm_ros.model.phases`) on the scene's measurements.
- :func:`run_loading_cycle`: a cycle driven by motor position commands only: descend, close,
  lift, hold.

In both the motor is commanded exactly as a user would command it: a target angle, a speed and
a torque limit. Nothing here switches the topology; which part of the mechanism moves (the arm or
the slider) is decided by the physics of the scene, and the phase of each sample is read back
from what moved.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from umlm_ros.model.phases import FINGER_JOINTS, CyclePlan, Measurement, Phase, PhaseMachine, Step
from umlm_ros.sim.scene import UMLMScene

PHASES = (Phase.DESCEND, Phase.GRASP, Phase.LIFT, Phase.HOLD)


@dataclass(frozen=True)
class CycleCommands:
    """Motor commands of the cycle (angles in rad, speeds in rad/s, torque in N*m, time s).

    ``theta1_pregrasp`` and ``theta1_lift`` default (None) to the scene's grasp pose
    (``UMLMScene.grasp_pose``: the object's entry of
    ``umlm_ros.model.grasp_poses.GRASP_POSES``), and ``torque_limit`` to the motor's peak torque.
    """

    theta1_pregrasp: float | None = None
    theta1_lift: float | None = None
    descend_speed: float = 0.5
    close_speed: float = 0.3
    torque_limit: float | None = None
    settle_time: float = 0.5
    hold_time: float = 2.0
    sample_period: float = 0.02


@dataclass
class CycleRecord:
    """Samples of a cycle: time (s), commanded phase, joint positions, object and palm (m).

    ``object_in_palm`` and ``object_rotation_in_palm`` are the object frame's position (m) and
    orientation (3 x 3) in the palm's frame; ``object_radius`` is the largest distance of any
    point of the object from its frame's origin (m).
    """

    time: list[float] = field(default_factory=list)
    phase: list[Phase] = field(default_factory=list)
    joints: list[dict[str, float]] = field(default_factory=list)
    object_position: list[np.ndarray] = field(default_factory=list)
    object_in_palm: list[np.ndarray] = field(default_factory=list)
    object_rotation_in_palm: list[np.ndarray] = field(default_factory=list)
    loop_error: list[float] = field(default_factory=list)
    object_radius: float = 0.0

    def of(self, phase: Phase) -> list[int]:
        """Return the sample indices of one phase."""
        return [i for i, name in enumerate(self.phase) if name == phase]

    def slip(self, phase: Phase = Phase.HOLD) -> float:
        """Largest motion of any point of the object in the palm over ``phase``, m.

        Measured from the phase's first sample: the bound |delta centre| + 2 sin(angle / 2) *
        ``object_radius`` on every point of the rigid object, so a long object turning in the
        grasp counts as slipping at its ends.
        """
        indices = self.of(phase)
        if not indices:
            raise ValueError(f"the record has no {phase!r} samples")
        first = indices[0]
        worst = 0.0
        for i in indices[1:]:
            shift = float(np.linalg.norm(self.object_in_palm[i] - self.object_in_palm[first]))
            turn = self.object_rotation_in_palm[first].T @ self.object_rotation_in_palm[i]
            cosine = float(np.clip(0.5 * (np.trace(turn) - 1.0), -1.0, 1.0))
            chord = 2.0 * math.sin(0.5 * math.acos(cosine)) * self.object_radius
            worst = max(worst, shift + chord)
        return worst


def _sample(scene: UMLMScene, record: CycleRecord, phase: Phase) -> None:
    data = scene.data
    obj = data.body("object")
    palm = data.body("palm")
    record.time.append(scene.time)
    record.phase.append(phase)
    record.joints.append(scene.joint_positions())
    record.object_position.append(obj.xpos.copy())
    rotation = palm.xmat.reshape(3, 3)
    record.object_in_palm.append(rotation.T @ (obj.xpos - palm.xpos))
    record.object_rotation_in_palm.append(rotation.T @ obj.xmat.reshape(3, 3))
    record.loop_error.append(scene.loop_closure_errors().max)


def _object_radius(scene: UMLMScene) -> float:
    """Largest distance of the object's points from its body frame, m (MuJoCo's rbound)."""
    geom = scene.model.geom("object_geom")
    return float(np.linalg.norm(geom.pos) + geom.rbound[0])


def run_loading_cycle(
    scene: UMLMScene,
    commands: CycleCommands | None = None,
    on_sample: Callable[[UMLMScene, Phase], None] | None = None,
) -> CycleRecord:
    """Run descend -> close -> lift -> hold on ``scene`` and record it.

    Descend: theta1 to ``theta1_pregrasp``. Close and lift are ONE command, theta1 towards
    ``theta1_lift`` at ``close_speed``: the slider travels first and the arm lifts once it has
    locked, as the physics decides. The recorded phase of a sample of that command is GRASP
    until theta0 has risen by 1 deg, then LIFT. Hold: the same target for ``hold_time``.
    """
    commands = commands or CycleCommands()
    theta1_pregrasp = (scene.grasp_pose.theta1_pregrasp if commands.theta1_pregrasp is None
                       else commands.theta1_pregrasp)
    theta1_lift = (scene.grasp_pose.theta1_lift if commands.theta1_lift is None
                   else commands.theta1_lift)
    record = CycleRecord(object_radius=_object_radius(scene))
    steps = max(1, round(commands.sample_period / scene.timestep))

    def run(duration: float, phase_of: Callable[[], Phase]) -> None:
        end = scene.time + duration
        while scene.time < end - 1e-12:
            scene.step(steps)
            phase = phase_of()
            _sample(scene, record, phase)
            if on_sample is not None:
                on_sample(scene, phase)

    scene.command_motor(position=theta1_pregrasp, velocity=commands.descend_speed,
                        effort=(scene.peak_torque if commands.torque_limit is None
                                else commands.torque_limit))
    start = scene.joint_positions()["theta1"]
    run(abs(theta1_pregrasp - start) / commands.descend_speed + commands.settle_time,
        lambda: Phase.DESCEND)
    theta0_pregrasp = scene.joint_positions()["theta0"]
    scene.command_motor(position=theta1_lift, velocity=commands.close_speed)

    def grasp_or_lift() -> Phase:
        rise = scene.joint_positions()["theta0"] - theta0_pregrasp
        return Phase.LIFT if rise > math.radians(1.0) else Phase.GRASP

    run(abs(theta1_lift - theta1_pregrasp) / commands.close_speed
        + commands.settle_time, grasp_or_lift)
    run(commands.hold_time, lambda: Phase.HOLD)
    return record


def measure(scene: UMLMScene, grasp_force: float | None = None) -> Measurement:
    """Return the phase machine's :class:`~umlm_ros.model.phases.Measurement` of ``scene`` now."""
    q, v = scene.joint_positions(), scene.joint_velocities()
    return Measurement(
        time=scene.time, theta1=q["theta1"], theta0=q["theta0"], slider_travel=q["slider"],
        vehicle_x=q["vehicle_x"], theta1_velocity=v["theta1"], slider_velocity=v["slider"],
        vehicle_velocity=v["vehicle_x"], grasp_force=grasp_force,
        finger_angles=tuple(q[name] for name in FINGER_JOINTS),
    )


@dataclass
class PhaseCycle:
    """A loading cycle run by the phase machine: every transition and the samples (SI)."""

    transitions: list[tuple[float, Phase, str]] = field(default_factory=list)
    record: CycleRecord = field(default_factory=CycleRecord)

    @property
    def phases(self) -> list[Phase]:
        """The phases entered, in order."""
        return [phase for _, phase, _ in self.transitions]


def apply_step(scene: UMLMScene, step: Step) -> None:
    """Send a :class:`~umlm_ros.model.phases.Step`'s commands to the scene."""
    if step.motor is not None:
        scene.command_motor(position=step.motor.position, velocity=step.motor.velocity,
                            effort=step.motor.effort)
    if step.vehicle_speed is not None:
        scene.command_vehicle(step.vehicle_speed)


def run_phase_cycle(
    scene: UMLMScene,
    machine: PhaseMachine,
    plan: CyclePlan,
    *,
    hold_time: float = 2.0,
    release: bool = True,
    period: float = 0.01,
    max_time: float = 120.0,
    grasp_force: Callable[[UMLMScene], float | None] | None = None,
) -> PhaseCycle:
    """Run a whole cycle with ``machine`` on ``scene``, without ROS, sampling every ``period``.

    Start with ``plan``, go to HOLD, hold ``hold_time``, then (``release``) release and retract
    to IDLE. Stops early in FAULT, and after ``max_time`` s of simulation time.
    ``grasp_force(scene)`` stands for the force estimator (N, or None: no estimate).
    """
    cycle = PhaseCycle(record=CycleRecord(object_radius=_object_radius(scene)))
    steps = max(1, round(period / scene.timestep))

    def take(step: Step) -> None:
        for phase, reason in zip(step.entered, step.reasons, strict=True):
            cycle.transitions.append((scene.time, phase, reason))
        apply_step(scene, step)

    def run_until(done: Callable[[], bool]) -> None:
        while not done() and machine.phase is not Phase.FAULT and scene.time < max_time:
            scene.step(steps)
            force = None if grasp_force is None else grasp_force(scene)
            take(machine.update(measure(scene, force)))
            _sample(scene, cycle.record, machine.phase)

    take(machine.start(plan, measure(scene)))
    run_until(lambda: machine.phase is Phase.HOLD)
    if machine.phase is Phase.HOLD:
        held_from = scene.time
        run_until(lambda: scene.time >= held_from + hold_time - 1e-12)
        if release:
            take(machine.release(measure(scene)))
            run_until(lambda: machine.phase is Phase.IDLE)
    return cycle
