"""The grasp envelope: which objects the simulated UMLM grasps, lifts and holds, and why not.

One case is one object (shape, size, mass; for the irregular object its seed) placed where the
scene puts it (:mod:`umlm_ros.sim.placement`: the open fingers clear it by
``finger_clearance`` at its grasp pose, on a pedestal) and one loading cycle commanded by motor
positions only (:func:`umlm_ros.sim.cycle.run_loading_cycle`: descend, one close-and-lift
command, hold). The outcome is *held* when, at the end of the hold, the object's centre is at
least :data:`LIFT_MIN` above where it rested and no point of it moved more than
:data:`SLIP_MAX` in the palm over the hold (``CycleRecord.slip``, which counts a turn at the
object's farthest point); otherwise the first of these that applies names the failure:

``not placed``
    The scene cannot put the object at the grasp pose (no depth clears it, or its pedestal
    would lie below the ground): the open hand is too small for it.
``missed``
    No phalanx touched the object before the arm lifted (and it was not caught on the way up:
    an object the phalanges catch as the arm lifts and that is held counts as held).
``overload``
    The motor reached its torque limit and the object stayed in the hand but was not lifted
    :data:`LIFT_MIN` (the arm stalls), or the arm never lifted at all.
``ejected``
    The closing fingers pushed the object out before the arm lifted: at the last sample
    before the lift it was more than :data:`EJECTED_MOTION` from where it rested.
``slid out``
    It came up with the hand and left it (it ended below :data:`LIFT_MIN`).
``slipping``
    Lifted, but it moved more than :data:`SLIP_MAX` in the palm over the hold.

SI units throughout (m, kg, N*m, s).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from umlm_ros.model import UMLMParameters
from umlm_ros.model.phases import Phase
from umlm_ros.sim.cycle import CycleCommands, CycleRecord, run_loading_cycle
from umlm_ros.sim.readout import OBJECT_BODY, PHALANX_BODIES
from umlm_ros.sim.scene import UMLMScene

LIFT_MIN = 0.050
"""m: the object's centre must end the hold this far above its rest (issue 11: lifted 50 mm)."""
SLIP_MAX = 3e-3
"""m: the largest motion of any point of the object in the palm over the hold
(test/sim/test_cycle.py's bound)."""
EJECTED_MOTION = 0.020
"""m: an object that moved this far from its rest before the arm lifted was pushed away."""
SATURATED = 0.98
"""Fraction of the motor's torque limit that counts as reaching it."""
ALONG_THE_ARM = math.cos(math.radians(45.0))
"""An object that leaves the hand within 45 deg of the fingers' joint axis left along the arm."""
FINGER_AXIS_JOINT = "left_theta9_joint"
"""A joint on the fingers' joint axis (along the arm; every finger joint is parallel to it)."""
OUTCOMES = ("held", "slipping", "slid out", "ejected", "overload", "missed", "not placed")


@dataclass(frozen=True)
class EnvelopeCase:
    """One object of the envelope.

    ``object_name``, ``mass`` (kg), ``diameter`` (m, sphere and cylinder; None keeps
    Table 1's) and ``seed`` (the irregular object's).
    """

    object_name: str
    mass: float
    diameter: float | None = None
    seed: int = 0

    @property
    def label(self) -> str:
        """A short name: ``sphere 100 mm 0.52 kg``, ``irregular seed 3 0.65 kg``."""
        if self.object_name == "irregular":
            return f"irregular seed {self.seed} {self.mass:g} kg"
        size = "" if self.diameter is None else f" {self.diameter * 1e3:.0f} mm"
        return f"{self.object_name}{size} {self.mass:g} kg"


@dataclass(frozen=True)
class GraspOutcome:
    """What one cycle did: ``outcome`` (one of :data:`OUTCOMES`) and why, in ``detail``.

    ``lift`` is the object's rise at the end of the hold (m), ``peak_lift`` its highest rise
    (m), ``slip`` its largest motion in the palm over the hold (m; NaN without a hold),
    ``peak_torque`` the largest motor torque (N*m) against ``torque_limit``;
    ``slider_at_lift`` the slider's travel when the arm lifted (m; NaN if it never did) against
    its ``stroke`` (m): short of it, the object stopped the fingers before their stop; ``touched``
    whether a phalanx touched the object before the arm lifted; ``sim_time`` the simulated
    time (s). All NaN where the object was not placed.
    """

    case: EnvelopeCase
    outcome: str
    detail: str
    lift: float = math.nan
    peak_lift: float = math.nan
    slip: float = math.nan
    peak_torque: float = math.nan
    torque_limit: float = math.nan
    slider_at_lift: float = math.nan
    stroke: float = math.nan
    touched: bool = False
    sim_time: float = math.nan

    @property
    def held(self) -> bool:
        """True when the object was lifted and held (:data:`LIFT_MIN`, :data:`SLIP_MAX`)."""
        return self.outcome == "held"


def case_parameters(params: UMLMParameters, case: EnvelopeCase) -> UMLMParameters:
    """Return ``params`` with the case's object size and mass (``params.objects``)."""
    objects = params.objects
    name = case.object_name
    if name == "sphere":
        objects = replace(objects, sphere_mass=case.mass, **(
            {} if case.diameter is None else {"sphere_diameter": case.diameter}))
    elif name == "cylinder":
        objects = replace(objects, cylinder_mass=case.mass, **(
            {} if case.diameter is None else {"cylinder_diameter": case.diameter}))
    elif name == "prism":
        objects = replace(objects, prism_mass=case.mass)
    elif name == "irregular":
        objects = replace(objects, irregular_mass=case.mass)
    else:
        raise ValueError(f"object_name = {name!r} is not sphere, cylinder, prism or irregular")
    if case.diameter is not None and name not in ("sphere", "cylinder"):
        raise ValueError(f"diameter applies to the sphere and the cylinder, not the {name}")
    return replace(params, objects=objects)


class _Watch:
    """Per sample of a cycle: the motor torque and whether a phalanx touches the object."""

    def __init__(self, scene: UMLMScene) -> None:
        model = scene.model
        self.object_body = model.body(OBJECT_BODY).id
        self.phalanx_bodies = {model.body(name).id for name in PHALANX_BODIES.values()}
        self.finger_joint = model.joint(FINGER_AXIS_JOINT).id
        self.palm = model.body("palm").id
        self.finger_axis_in_palm: np.ndarray | None = None
        self.torques: list[float] = []
        self.touching: list[bool] = []

    def __call__(self, scene: UMLMScene, _phase: Phase) -> None:
        data, model = scene.data, scene.model
        if self.finger_axis_in_palm is None:  # fixed in the palm: the fingers' joint axis
            rotation = data.xmat[self.palm].reshape(3, 3)
            self.finger_axis_in_palm = rotation.T @ data.xaxis[self.finger_joint]
        self.torques.append(scene.motor_torque())
        touching = False
        for contact in data.contact[: data.ncon]:
            bodies = {int(model.geom_bodyid[contact.geom1]), int(model.geom_bodyid[contact.geom2])}
            if self.object_body in bodies and bodies & self.phalanx_bodies:
                touching = True
                break
        self.touching.append(touching)


def classify(record: CycleRecord, torques: Sequence[float], touching: Sequence[bool],
             torque_limit: float, finger_axis_in_palm: Sequence[float] | None = None,
             ) -> tuple[str, str]:
    """Name the outcome of one recorded cycle and say why (see the module's docstring).

    ``torques`` (N*m) and ``touching`` are per sample of ``record``; ``finger_axis_in_palm``,
    the fingers' joint axis in the palm's frame (along the arm), lets a ``slid out`` say
    whether the object left along it (where only friction holds it) or across it.
    """
    positions = np.asarray(record.object_position)
    rest = positions[0]
    rise = positions[:, 2] - rest[2]
    lift_samples = record.of(Phase.LIFT)
    hold = record.of(Phase.HOLD)
    first_lift = lift_samples[0] if lift_samples else len(record.phase)
    peak = float(np.max(np.abs(torques))) if len(torques) else 0.0
    saturated = peak >= SATURATED * torque_limit
    touched = any(touching[:first_lift])
    if lift_samples and hold:
        lift, slip = float(rise[hold[-1]]), record.slip(Phase.HOLD)
        if lift >= LIFT_MIN and slip <= SLIP_MAX:
            return "held", (f"lifted {lift * 1e3:.0f} mm, {slip * 1e3:.2f} mm of slip in the hold"
                            + ("" if touched else "; caught as the arm lifted (no phalanx "
                               "touched it before)"))
    if not touched:
        return "missed", "no phalanx touched it before the arm lifted"
    if not lift_samples:
        return "overload", (f"the arm never lifted (motor peak {peak:.1f} of "
                            f"{torque_limit:.0f} N*m)")
    moved = float(np.linalg.norm(positions[first_lift - 1] - rest))  # the last before the lift
    if moved > EJECTED_MOTION:
        return "ejected", f"pushed {moved * 1e3:.0f} mm away before the arm lifted"
    lift = float(rise[hold[-1]])
    if lift < LIFT_MIN:
        in_palm = np.asarray(record.object_in_palm)
        left = float(np.linalg.norm(in_palm[hold[-1]] - in_palm[first_lift]))
        if saturated and left < EJECTED_MOTION:
            return "overload", (f"the motor at its {torque_limit:.0f} N*m limit, the object "
                                f"in the hand raised {lift * 1e3:.0f} mm only")
        return "slid out", (f"rose {float(rise.max()) * 1e3:.0f} mm with the hand and left it"
                            + _departure(in_palm[first_lift:], finger_axis_in_palm))
    return "slipping", f"{record.slip(Phase.HOLD) * 1e3:.1f} mm in the palm over the hold"


def _departure(in_palm: np.ndarray, finger_axis: Sequence[float] | None) -> str:
    """Where the object left the hand: along the fingers' joint axis or across it."""
    moved = in_palm - in_palm[0]
    away = np.flatnonzero(np.linalg.norm(moved, axis=1) > EJECTED_MOTION)
    if finger_axis is None or not len(away):
        return ""
    step = moved[away[0]]
    along = abs(float(np.dot(step, finger_axis))) / float(np.linalg.norm(step))
    if along > ALONG_THE_ARM:
        return " along the arm (the fingers' joint axis: only friction holds it there)"
    return " between the fingers (across their joint axis)"


def run_case(params: UMLMParameters, case: EnvelopeCase, *, hold_time: float = 2.0,
             commands: CycleCommands | None = None, **options: object) -> GraspOutcome:
    """Place the case's object, run one loading cycle and classify it.

    ``options`` are :class:`~umlm_ros.sim.scene_options.SceneOptions` overrides (the object's
    name and seed come from ``case``).
    """
    case_params = case_parameters(params, case)
    try:
        scene = UMLMScene.from_parameters(case_params, object_name=case.object_name,
                                          irregular_seed=case.seed, **options)
    except ValueError as error:
        return GraspOutcome(case, "not placed", str(error))
    watch = _Watch(scene)
    commands = replace(commands or CycleCommands(), hold_time=hold_time)
    record = run_loading_cycle(scene, commands, on_sample=watch)
    outcome, detail = classify(record, watch.torques, watch.touching, scene.peak_torque,
                               watch.finger_axis_in_palm)
    rise = np.asarray(record.object_position)[:, 2] - record.object_position[0][2]
    hold = record.of(Phase.HOLD)
    lift_samples = record.of(Phase.LIFT)
    return GraspOutcome(
        case, outcome, detail,
        lift=float(rise[hold[-1]]) if hold else math.nan,
        peak_lift=float(rise.max()),
        slip=record.slip(Phase.HOLD) if hold and lift_samples else math.nan,
        peak_torque=float(np.max(np.abs(watch.torques))),
        torque_limit=scene.peak_torque,
        slider_at_lift=record.joints[lift_samples[0]]["slider"] if lift_samples else math.nan,
        stroke=float(scene.model.jnt_range[scene.model.joint("slider_joint").id][1]),
        touched=any(watch.touching),
        sim_time=scene.time,
    )

