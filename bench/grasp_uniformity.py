"""Benchmark: how evenly gripper groups A, B and our PSO group grasp, in MuJoCo (paper Sec. 6).

The paper's Sec. 6 says the gripper with group B grasps more uniformly than group A and holds
the object with a smaller force. This runs the loading cycle in the simulator, without ROS, for
each object (sphere, cylinder) and gripper group (A, B, and ``pso_robust``, the robust optimum
of ``optimize_gripper`` committed as ``config/pso_robust.yaml``):

* the object's centre and orientation in the scene give the plan, exactly as the
  ``vehicle_arm_planner`` node makes it (:class:`~umlm_ros.model.planner.VehicleArmPlanner`,
  mechanism mode, the object's convex form);
* the phase machine (:class:`~umlm_ros.model.phases.PhaseMachine`, default settings) runs the
  cycle by :func:`~umlm_ros.sim.cycle.run_phase_cycle` up to the end of HOLD (no release); the
  force estimator (:class:`~umlm_ros.model.estimator.GripperForceEstimator`, object contacts)
  reads every 10 ms sample and its total force feeds the machine's lock guard, as in the node
  suite;
* the reference forces are MuJoCo's contact forces on each phalanx
  (:meth:`~umlm_ros.sim.readout.SceneReadout.phalanx_wrenches`) along the phalanx's inward
  normal, as test/sim/test_estimator_ground_truth.py compares them.

Printed per object and group: the spread (max - min)/mean of the simulated forces of the
phalanges that press by more than 1 N, at the end of GRASP and (median) over HOLD; the largest
and the total simulated force in HOLD (medians over the hold, N); the estimator's median
relative error per phalanx (proximal / middle / distal, both fingers pooled, where the
simulated phalanx presses by more than 1 N) in GRASP while the slider travels (the motor
observes the input torque) and in HOLD (with the input torque's source there); the slider's
travel at the lock and its lowest value after it; the object's rise and the motion of its
centre in the palm from the lock to the end of the hold; and whether the object was held:
lifted by at least 50 mm at the end of the hold, held for the hold time, slipping less than
1 mm in the palm over it (``CycleRecord.slip``). Run: ``python bench/grasp_uniformity.py``
(the full table; ``--markdown`` for docs/gripper_design.md) or ``make bench``; figures and
their reading are in docs/gripper_design.md, "Uniformity in the simulator".
"""

from __future__ import annotations

import argparse
import math
import sys
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from umlm_ros.model import ModelError, UMLMKinematics, UMLMParameters, load_parameters
from umlm_ros.model.estimator import (
    TRAVELLING,
    EstimatorOptions,
    ForceEstimate,
    GripperForceEstimator,
    JointSample,
    ObjectGeometry,
)
from umlm_ros.model.parameters import default_config_path
from umlm_ros.model.phases import Phase, PhaseMachine, PhaseSettings
from umlm_ros.model.planner import VehicleArmPlanner
from umlm_ros.sim.cycle import PhaseCycle, run_phase_cycle
from umlm_ros.sim.objects import convex_form, object_shape
from umlm_ros.sim.readout import SceneReadout
from umlm_ros.sim.scene import UMLMScene

ROOT = Path(__file__).resolve().parents[1]
PSO_PARAMS_FILE = ROOT / "config" / "pso_robust.yaml"
OBJECTS = ("sphere", "cylinder")
GROUPS = ("A", "B", "pso_robust")
TOUCHING = 1.0  # N: a simulated phalanx force above this counts as a contact
LIFT_MIN = 0.05  # m: the object must rise by this from its rest position
SLIP_MAX = 1e-3  # m: largest motion of any point of the object in the palm over HOLD
FREE_CLOSING_TORQUE = {"sphere": -0.30, "cylinder": -0.47}
"""The estimator's free-closing torque at each object's grasp pose, N*m (EstimatorOptions;
docs/model.md, "Force estimator"): measured with group B; with groups A and pso_robust the
same no-object closing gives values within 0.02 N*m of these."""


@dataclass(frozen=True)
class GraspResult:
    """One object grasped by one gripper group; SI units (N, m, s), errors as fractions.

    ``spread_*`` are NaN where no phalanx presses; ``errors_*`` hold (median, samples) per
    phalanx, the median NaN without samples; ``hold_source`` names the estimator's input
    torque sources over HOLD, most frequent first (``held/springs``). ``slider_*`` are
    travels (m) at the lock and lowest after it; ``lift`` the object's rise at the end of HOLD
    and ``shift_in_palm`` its centre's motion in the palm from the lock to then (m).
    ``final_phase`` and ``reason`` are the machine's last phase and why it was entered (a
    FAULT's reason says what went wrong).
    """

    object_name: str
    group: str
    spread_grasp: float
    spread_hold: float
    touching_grasp: int
    touching_hold: int
    largest_hold: float
    total_hold: float
    errors_grasp: tuple[tuple[float, int], ...]
    errors_hold: tuple[tuple[float, int], ...]
    hold_source: str
    slider_at_lock: float
    slider_lowest_after_lock: float
    lift: float
    shift_in_palm: float
    hold_time: float
    slip: float
    final_phase: Phase
    reason: str

    def held(self, hold_time: float, period: float) -> bool:
        """Return whether the object was held.

        Lifted by at least LIFT_MIN, in HOLD for ``hold_time`` (s, within one sample
        ``period``) and slipping less than SLIP_MAX in the palm.
        """
        return (self.final_phase is Phase.HOLD and self.lift >= LIFT_MIN
                and self.hold_time >= hold_time - period - 1e-9 and self.slip < SLIP_MAX)


def spread(forces: np.ndarray) -> float:
    """(max - min) / mean of the forces above TOUCHING (N); NaN if none presses."""
    pressing = forces[forces > TOUCHING]
    if pressing.size == 0:
        return math.nan
    return float((pressing.max() - pressing.min()) / pressing.mean())


def median_errors(estimates: np.ndarray, simulated: np.ndarray,
                  rows: Sequence[int]) -> tuple[tuple[float, int], ...]:
    """Return the median relative error per phalanx, with its sample count.

    |estimate - simulated| / simulated of the proximal, middle and distal phalanx (both
    fingers pooled) over the samples ``rows`` where the simulated phalanx presses by more
    than TOUCHING.
    """
    rows = np.asarray(rows, dtype=int)
    out = []
    for part in range(3):
        relative = []
        for column in (part, part + 3):
            if rows.size == 0:
                continue
            pressed = rows[simulated[rows, column] > TOUCHING]
            relative.extend(np.abs(estimates[pressed, column] - simulated[pressed, column])
                            / simulated[pressed, column])
        out.append((float(np.median(relative)) if relative else math.nan, len(relative)))
    return tuple(out)


def group_parameters(params_files: Sequence[Path], group: str) -> UMLMParameters:
    """Return the UMLM parameters of ``params_files`` with gripper group ``group``."""
    return load_parameters(list(params_files), gripper_group=group)


def grasp(params: UMLMParameters, object_name: str, *, hold_time: float = 2.0,
          period: float = 0.01, lock_margin: float = 0.0) -> GraspResult:
    """Run one loading cycle of ``object_name`` with ``params``' gripper group; measure it.

    ``lock_margin`` (rad, >= 0) moves the plan's ``theta1_lock`` that much further along the
    grasp (0: the plan as the planner makes it).
    """
    scene = UMLMScene.from_parameters(params, object_name=object_name)
    readout = SceneReadout(scene)
    centre, quat_wxyz = readout.body_pose(readout.object_body)
    kinematics = UMLMKinematics(params)
    shape = object_shape(object_name, params.objects)
    plan = VehicleArmPlanner(params, kinematics=kinematics).plan(
        centre, convex_form(shape, quat_wxyz))
    plan = replace(plan, theta1_lock=plan.theta1_lock - lock_margin)
    arm = kinematics.arm
    stroke = float(arm.slider_travel(arm.geometry.theta4_right_stop))
    machine = PhaseMachine(PhaseSettings(), stroke,
                           lambda theta0: arm.grasping_interval(theta0)[1])
    estimator = GripperForceEstimator(params, EstimatorOptions(
        object_name=object_name, free_closing_torque=FREE_CLOSING_TORQUE[object_name]))
    simulated: list[np.ndarray] = []
    estimates: list[ForceEstimate] = []

    def estimated_grasp_force(scene: UMLMScene) -> float:
        # Called once per sample, before the machine's update: the same samples as the record.
        joints = readout.joints()
        sample = JointSample.from_joints(dict(zip(readout.names, joints.position, strict=True)),
                                         dict(zip(readout.names, joints.effort, strict=True)))
        position, quat = readout.body_pose(readout.object_body)
        estimate = estimator.estimate(
            sample, ObjectGeometry.from_pose(object_name, params.objects, position, quat))
        wrenches = readout.phalanx_wrenches()
        simulated.append(-np.einsum("ij,ij->i", wrenches.force, estimator.normals))
        estimates.append(estimate)
        return float(estimate.forces.sum())

    cycle = run_phase_cycle(scene, machine, plan, hold_time=hold_time, release=False,
                            period=period, grasp_force=estimated_grasp_force)
    return _measure(cycle, np.array(simulated), estimates, object_name,
                    params.gripper_group)


def _measure(cycle: PhaseCycle, simulated: np.ndarray, estimates: list[ForceEstimate],
             object_name: str, group: str) -> GraspResult:
    record = cycle.record
    forces = np.array([estimate.forces for estimate in estimates])
    grasping = record.of(Phase.GRASP)
    hold = record.of(Phase.HOLD)
    travelling = [k for k in grasping if estimates[k].slider_state == TRAVELLING]
    end_of_grasp = simulated[grasping[-1]] if grasping else np.zeros(6)
    hold_forces = simulated[hold] if hold else np.zeros((0, 6))
    hold_spreads = [spread(row) for row in hold_forces]
    locked = record.of(Phase.LOCKED) or hold
    after_lock = range(locked[0], len(record.time)) if locked else range(0)
    slider = [record.joints[k]["slider"] for k in after_lock]
    z = [float(position[2]) for position in record.object_position]
    sources = Counter(estimates[k].left.input_torque_source for k in hold)
    sources.update(estimates[k].right.input_torque_source for k in hold)
    _, last_phase, reason = cycle.transitions[-1]
    return GraspResult(
        object_name=object_name,
        group=group,
        spread_grasp=spread(end_of_grasp),
        spread_hold=(float(np.nanmedian(hold_spreads))
                     if hold and not np.all(np.isnan(hold_spreads)) else math.nan),
        touching_grasp=int(np.sum(end_of_grasp > TOUCHING)),
        touching_hold=(int(np.median(np.sum(hold_forces > TOUCHING, axis=1))) if hold else 0),
        largest_hold=(float(np.median(np.max(np.maximum(hold_forces, 0.0), axis=1)))
                      if hold else math.nan),
        total_hold=(float(np.median(np.sum(np.maximum(hold_forces, 0.0), axis=1)))
                    if hold else math.nan),
        errors_grasp=median_errors(forces, simulated, travelling),
        errors_hold=median_errors(forces, simulated, hold),
        hold_source="/".join(name for name, _ in sources.most_common()) or "-",
        slider_at_lock=slider[0] if slider else math.nan,
        slider_lowest_after_lock=min(slider) if slider else math.nan,
        lift=z[hold[-1]] - z[0] if hold else math.nan,
        shift_in_palm=(float(np.linalg.norm(record.object_in_palm[-1]
                                            - record.object_in_palm[locked[0]]))
                       if locked else math.nan),
        hold_time=record.time[hold[-1]] - record.time[hold[0]] if hold else 0.0,
        slip=record.slip(Phase.HOLD) if hold else math.nan,
        final_phase=last_phase,
        reason=reason,
    )


COLUMNS = (
    ("object", "", 8), ("group", "", 10),
    ("spread", "GRASP end", 9), ("spread", "HOLD", 6), ("touching", "GRASP/HOLD", 10),
    ("largest", "HOLD N", 7), ("total", "HOLD N", 7),
    ("est. error GRASP", "p / m / d %", 16), ("est. error HOLD", "p / m / d %", 16),
    ("tau1 in", "HOLD", 11), ("slider mm", "lock/lowest", 11),
    ("lift", "mm", 5), ("shift", "mm", 5), ("slip", "mm", 5), ("held", "", 4),
)


def _percent(errors: tuple[tuple[float, int], ...]) -> str:
    return " / ".join("-" if math.isnan(median) else f"{100 * median:.1f}"
                      for median, _ in errors)


def _number(value: float, digits: int) -> str:
    if math.isnan(value):
        return "-"
    return f"{round(value, digits) + 0.0:.{digits}f}"  # + 0.0: no "-0"


def row_cells(result: GraspResult, hold_time: float, period: float) -> list[str]:
    """Return the table cells of one result (the columns of :data:`COLUMNS`)."""
    return [
        result.object_name, result.group,
        _number(result.spread_grasp, 2), _number(result.spread_hold, 2),
        f"{result.touching_grasp}/{result.touching_hold}",
        _number(result.largest_hold, 1), _number(result.total_hold, 1),
        _percent(result.errors_grasp), _percent(result.errors_hold), result.hold_source,
        f"{_number(1e3 * result.slider_at_lock, 1)}/"
        f"{_number(1e3 * result.slider_lowest_after_lock, 1)}",
        _number(1e3 * result.lift, 0), _number(1e3 * result.shift_in_palm, 0),
        _number(1e3 * result.slip, 2),
        "yes" if result.held(hold_time, period) else "NO",
    ]


def format_table(rows: list[list[str]], markdown: bool) -> str:
    """Return the table as aligned text, or as a Markdown table (``markdown``)."""
    if markdown:
        header = [f"{top} {bottom}".strip() for top, bottom, _ in COLUMNS]
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        lines += ["| " + " | ".join(row) + " |" for row in rows]
        return "\n".join(lines)
    widths = [max(width, len(top), len(bottom), *(len(row[i]) for row in rows))
              for i, (top, bottom, width) in enumerate(COLUMNS)]

    def line(cells: Sequence[str]) -> str:
        return "  ".join(cell.ljust(w) if i < 2 else cell.rjust(w)
                         for i, (cell, w) in enumerate(zip(cells, widths, strict=True))).rstrip()

    return "\n".join([line([top for top, _, _ in COLUMNS]),
                      line([bottom for _, bottom, _ in COLUMNS]),
                      *(line(row) for row in rows)])


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", nargs="+", choices=OBJECTS, default=list(OBJECTS),
                        help="objects to grasp (default: both)")
    parser.add_argument("--groups", nargs="+", default=list(GROUPS),
                        help="gripper groups (default: A B pso_robust)")
    parser.add_argument("--hold-time", type=float, default=2.0, help="time in HOLD, s")
    parser.add_argument("--params-file", type=Path, action="append", default=None,
                        help="params file(s) (default: config/umlm.yaml and "
                             "config/pso_robust.yaml)")
    parser.add_argument("--lock-margin", type=float, default=0.0,
                        help="move the plan's theta1_lock this far on along the grasp, deg "
                             "(default 0: the planner's plan)")
    parser.add_argument("--markdown", action="store_true", help="print a Markdown table")
    return parser


def main(args: Sequence[str] | None = None) -> int:
    """Run every object with every group and print the table."""
    options = _parser().parse_args(args)
    period = 0.01
    if not (math.isfinite(options.hold_time) and options.hold_time > 0.0):
        print(f"--hold-time = {options.hold_time} must be > 0", file=sys.stderr)
        return 2
    files = options.params_file or [default_config_path(), PSO_PARAMS_FILE]
    print("Grasp uniformity in MuJoCo (paper Sec. 6): the phase machine's loading cycle, "
          "planned from the object's pose, up to the end of HOLD")
    print(f"  spread = (max - min)/mean of the simulated phalanx forces above {TOUCHING:g} N "
          "(MuJoCo contact forces along each phalanx's inward normal), at the last GRASP "
          "sample and the median over HOLD; largest and total force: medians over HOLD")
    print("  est. error: the force estimator's median |estimate - simulated|/simulated per "
          "phalanx (proximal / middle / distal, both fingers), in GRASP while the slider "
          "travels (tau1 observed by the motor) and over HOLD (tau1 from the source shown)")
    print("  slider: its travel at the lock (entering LOCKED) and its lowest after; lift: the "
          "object's rise at the end of HOLD; shift: its centre's motion in the palm from the "
          "lock to the end of HOLD")
    print(f"  held: lifted >= {LIFT_MIN * 1e3:g} mm, held {options.hold_time:g} s, slip < "
          f"{SLIP_MAX * 1e3:g} mm; sampled every {period * 1e3:g} ms; lock margin "
          f"{options.lock_margin:g} deg; params {', '.join(Path(f).name for f in files)}")
    rows, notes = [], []
    for object_name in options.objects:
        for group in options.groups:
            try:
                params = group_parameters(files, group)
            except ModelError as error:
                print(f"grasp_uniformity: {error}", file=sys.stderr)
                return 2
            result = grasp(params, object_name, hold_time=options.hold_time, period=period,
                           lock_margin=math.radians(options.lock_margin))
            rows.append(row_cells(result, options.hold_time, period))
            if result.final_phase is not Phase.HOLD:
                notes.append(f"{object_name}, group {group}: ended in "
                             f"{result.final_phase.value}: {result.reason}")
    print(format_table(rows, options.markdown))
    for note in notes:
        print(note)
    return 0


if __name__ == "__main__":
    # Exit only on an error: ``python -m bench`` runs the scripts in one process, in turn.
    if (status := main()) != 0:
        sys.exit(status)
