"""The calibration experiment (issue 4): a slow torque ramp at the pre-grasp pose.

:func:`run_torque_ramp` descends to the pre-grasp pose, then ramps the motor's clockwise torque
limit from zero at 1 N*m/s; :func:`ramp_thresholds` reads off when the slider starts, when it
locks and when the loaded arm lifts, and whether that happened in the paper's order (slider
first, the arm held until the lock). ``test/sim/test_calibration.py`` checks the thresholds
against Table 1 and ``design/metamorphosis_sensitivity.py`` repeats the ramp with the three
tuned constants varied (docs/simulation.md, "Calibration" and "The three tuned constants").
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from umlm_ros.model import UMLMParameters
from umlm_ros.model.grasp_poses import PAPER_PREGRASP
from umlm_ros.sim.scene import UMLMScene

RAMP_RATE = 1.0
"""Rate of the torque ramp, N*m/s: slow against the mechanism's dynamics (tens of ms)."""
RAMP_STEP = 0.01
"""Time between torque-limit updates and samples, s."""
PREGRASP_THETA1 = PAPER_PREGRASP.theta1_pregrasp
"""Motor angle of the pre-grasp pose of the sphere (Table 1), rad: the errata's pose."""
DESCENT_TIME = 5.0
"""Time the descent to the pre-grasp pose is given (at 0.5 rad/s), s."""
RAMP_TARGET_THETA1 = math.radians(60.0)
"""The servo's target during the ramp, rad: far clockwise, so that the servo saturates and
applies exactly the torque limit."""
LIFT_END = math.radians(5.0)
"""theta0 rise after which the ramp stops (the arm has lifted well clear), rad."""

SLIDER_MOVED = 0.5e-3
"""Slider travel that counts as moved, and distance short of the right stop that counts as
at the stop, m."""
LIFT_ANGLE = math.radians(1.0)
"""theta0 rise that counts as lifting, rad: the loading cycle's criterion
(``umlm_ros/sim/cycle.py``)."""
HOLD_TOLERANCE = math.radians(0.1)
"""How far theta0 may drift before the lock for the paper's order to hold, rad."""


@dataclass(frozen=True)
class TorqueRamp:
    """Samples of the torque-ramp experiment at the pre-grasp pose.

    ``torque`` is the ramped torque limit (N*m, clockwise); ``states`` the joint positions at
    each sample (rad or m, published names plus ``h``, ``left_theta9``, ``right_theta9``);
    ``descent_loop_error`` and ``loop_error`` the largest loop-closure error (m) during the
    descent and at each ramp sample; ``theta0_pregrasp`` theta0 at the end of the descent
    (rad); ``stroke`` the slider's travel from its left stop to its right stop (m).
    """

    torque: np.ndarray
    states: list[dict[str, float]]
    loop_error: np.ndarray
    descent_loop_error: float
    theta0_pregrasp: float
    stroke: float

    def series(self, name: str) -> np.ndarray:
        """One joint's samples over the ramp (rad or m)."""
        return np.array([q[name] for q in self.states])


def run_torque_ramp(
    max_torque: float = 40.0, object_name: str = "sphere",
    params: UMLMParameters | None = None,
    ramp_hook: Callable[[UMLMScene], None] | None = None, **options: object,
) -> TorqueRamp:
    """Descend to the pre-grasp pose, then ramp the clockwise torque limit from zero.

    The motor's position target is far clockwise (theta1 = 60 deg), so the servo saturates and
    applies exactly the torque limit: a torque ramp, as in the calibration of issue 4.

    Parameters
    ----------
    max_torque : float, N*m
        The ramp ends here, or once theta0 has risen by ``LIFT_END``.
    object_name : str
        The grasped object (Table 1).
    params : UMLMParameters, optional
        The mechanism's parameters (default: the packaged config/umlm.yaml, group B).
    ramp_hook : callable, optional
        Called with the scene once at the pre-grasp pose before the ramp and after every
        ramp step: a mechanism that is not in the MJCF can change the model there (e.g. a
        latch at G, ``design/metamorphosis_sensitivity.py``).
    **options
        :class:`~umlm_ros.sim.scene_options.SceneOptions` fields to override.
    """
    scene = UMLMScene.from_parameters(params, object_name=object_name, **options)
    scene.command_motor(position=PREGRASP_THETA1, velocity=0.5, effort=40.0)
    descent_error = 0.0
    while scene.time < DESCENT_TIME:
        scene.step_for(0.05)
        descent_error = max(descent_error, scene.loop_closure_errors().max)
    theta0 = scene.joint_positions()["theta0"]
    scene.command_motor(position=RAMP_TARGET_THETA1, velocity=scene.peak_speed, effort=0.0)
    torques, states, errors = [], [], []
    torque = 0.0
    if ramp_hook is not None:
        ramp_hook(scene)
    while torque < max_torque:
        torque += RAMP_RATE * RAMP_STEP
        scene.command_motor(effort=torque)
        scene.step_for(RAMP_STEP)
        if ramp_hook is not None:
            ramp_hook(scene)
        q = scene.joint_positions()
        q["h"] = scene.joint_position("pusher_joint")
        q["left_theta9"] = scene.joint_position("left_theta9_joint")
        q["right_theta9"] = scene.joint_position("right_theta9_joint")
        torques.append(torque)
        states.append(q)
        errors.append(scene.loop_closure_errors().max)
        if q["theta0"] - theta0 > LIFT_END:
            break  # lifted well clear: the experiment is over
    stroke = float(scene.model.jnt_range[scene.model.joint("slider_joint").id][1])
    return TorqueRamp(np.array(torques), states, np.array(errors), descent_error, theta0, stroke)


@dataclass(frozen=True)
class RampThresholds:
    """What a torque ramp shows: torques in N*m, angles in rad, indices into the samples.

    A torque or an index is None where the event did not happen before the ramp ended.
    ``lock_at_stop`` says whether the slider locked at its right stop (True) or stopped short
    of it (False: the object stopped the fingers); ``theta0_drift`` is the largest
    |theta0 - theta0 at the pre-grasp pose| before the lock (None if the slider never locked).
    """

    start_torque: float | None
    lock_torque: float | None
    lift_torque: float | None
    start_index: int | None
    lock_index: int | None
    lift_index: int | None
    lock_at_stop: bool | None
    theta0_drift: float | None

    @property
    def order_holds(self) -> bool:
        """Whether the ramp shows the paper's order.

        The slider starts, then locks, then the loaded arm lifts, with theta0 held within
        ``HOLD_TOLERANCE`` until the lock.
        """
        events = (self.start_index, self.lock_index, self.lift_index)
        if any(index is None for index in events) or self.theta0_drift is None:
            return False
        return (self.start_index < self.lock_index < self.lift_index
                and self.theta0_drift <= HOLD_TOLERANCE)


def _first(condition: np.ndarray, after: int = 0) -> int | None:
    indices = np.flatnonzero(condition[after:])
    return int(indices[0]) + after if indices.size else None


def _rest(slider: np.ndarray, start: int) -> int | None:
    """Return the first sample from ``start`` on where the slider has come to rest.

    From there to the end of the ramp it stays within ``SLIDER_MOVED`` (None if it still
    moved at the last sample).
    """
    reach = np.maximum.accumulate(slider[::-1])[::-1]  # the farthest travel from each sample on
    low = np.minimum.accumulate(slider[::-1])[::-1]
    still = (reach - slider < SLIDER_MOVED) & (slider - low < SLIDER_MOVED)
    return _first(still[:-1], start)


def ramp_thresholds(ramp: TorqueRamp) -> RampThresholds:
    """Read the slider's start and lock and the loaded arm's lift off a torque ramp.

    The slider starts at the first sample ``SLIDER_MOVED`` from its left stop. It locks at the
    first sample after that within ``SLIDER_MOVED`` of its right stop, or, if earlier, at the
    first sample from which it stays within ``SLIDER_MOVED`` to the end of the ramp (the
    object stopped the fingers short of the stop); a slider that comes to rest only after the
    arm lifted has not locked (the arm went first: ``lock_torque`` None). The arm lifts at
    the first sample with theta0 ``LIFT_ANGLE`` above the pre-grasp pose.
    """
    slider = ramp.series("slider")
    theta0 = ramp.series("theta0") - ramp.theta0_pregrasp
    torque = ramp.torque
    start = _first(slider > SLIDER_MOVED)
    lift = _first(theta0 > LIFT_ANGLE)
    lock, at_stop = None, None
    if start is not None:
        stop_index = _first(slider > ramp.stroke - SLIDER_MOVED, start)
        rest_index = _rest(slider, start)
        if rest_index is not None and lift is not None and rest_index >= lift:
            rest_index = None  # it came to rest during the lift: no lock
        candidates = [index for index in (stop_index, rest_index) if index is not None]
        if candidates:
            lock = min(candidates)
            at_stop = lock == stop_index
    drift = None if lock is None else float(np.max(np.abs(theta0[:lock]), initial=0.0))

    def at(index: int | None) -> float | None:
        return None if index is None else float(torque[index])

    return RampThresholds(at(start), at(lock), at(lift), start, lock, lift, at_stop, drift)
