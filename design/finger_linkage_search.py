"""Search the finger linkage with the springs: no ejection, every transmission angle >= 30 deg.

Issue 11 ("Widen it"). With the configured finger linkage (l20 = 25, l23 = 49 mm, distal link
angle 80 deg) no PSO design keeps every phalanx pressing over the robust grid, and the linkage's
smallest transmission angle is 19 deg (docs/gripper_design.md). This search widens the design
vector of the paper's PSO, x = (l16, l21, l22, k1, k2, tau_s1, tau_s2) within the paper's bounds,
by the finger lengths the paper leaves open: the distal phalanx l20, the loop-1 coupler l23 and
the angle of the distal triangle (l20, l22, l25; l25 follows from Eq. 26). l18 = 38.3, l19 = 30
and l24 = 20.5 mm are given by Sec. 5 and stay; the assembly branches stay those of
:mod:`umlm_ros.model.gripper`.

Constraints, checked for every candidate:

* it fits the whole mechanism (:meth:`DesignProblem.assembles`, with the candidate's finger);
* the smallest transmission angle is at least ``--angle-floor`` (30 deg): every joint of both
  finger four-bars (K, N in loop 1, N, S in loop 2; ``FingerKinematics.transmission_angles``)
  on a 25 x 25 grid over alpha2, alpha3 in [0, alpha_max], and the drive coupler l15 on the
  input link l16 over the slider stroke (51 travels);
* no ejection: every phalanx force at or above the robust objective's floor in each of its 243
  scenarios (``RobustGrid``; the contacts sit at 25/50/75 % of the candidate's own phalanges).
  The floor stays 0.1 F_ref of the configured finger, F_ref = tau1 / (l18 + l19 + l20) =
  10.7 N, so 1.07 N: a longer l20 lowers its own F_ref and must not lower the bar with it.

What is minimised (the ejection constraint enters as the leading term, since it turned out that
it cannot be met; see docs/gripper_design.md, "Widening the search"):
``100 x (fraction of scenarios with a force below the floor) + mean shortfall / F_ref
+ 0.1 x worst spread``, the shortfall giving the swarm a slope between the fraction's steps.
A candidate below the angle floor scores ``PENALTY`` plus its deficit in degrees; one that
does not assemble scores ``INFEASIBLE``. The optimiser is our PSO
(:mod:`umlm_ros.model.pso`) with a fixed seed, so a run is reproducible.

Run ``python design/finger_linkage_search.py`` (defaults: seed 0, 300 particles, 150
generations, about 25 s on this 2-core machine). Inside the paper's bounds no candidate reaches
30 deg (``--largest-angle``, about 17 s: 28.23 deg at most), so with the default floor the
script says so and exits with status 1. The committed group is
``--angle-floor 28 --output config``: ``config/linkage_search.yaml``, group ``linkage28``
(``linkage<floor>``). That file overrides ``finger:`` too: the linkage is shared by all
groups, so it must be loaded after config/umlm.yaml and only with its own group (A and B do
not assemble on the new linkage).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import yaml
from numpy.typing import ArrayLike

from umlm_ros.model import load_parameters
from umlm_ros.model.gripper import (
    left_mcp_position,
    solve_finger_loops,
    solve_gripper_input,
    transmission_angle,
)
from umlm_ros.model.gripper_design import (
    BOUNDS,
    DESIGN_NAMES,
    INFEASIBLE,
    MAX_SPREAD,
    DesignProblem,
    RobustGrid,
    design_vector,
    finger_forces,
)
from umlm_ros.model.parameters import FingerGeometry, UMLMParameters
from umlm_ros.model.planar import FloatArray
from umlm_ros.model.pso import PSOResult, minimize

LINKAGE_NAMES = ("l20", "l23", "distal_link_angle")
NAMES = DESIGN_NAMES + LINKAGE_NAMES
LINKAGE_LOWER = np.array([0.015, 0.020, -math.pi])
LINKAGE_UPPER = np.array([0.0383, 0.080, math.pi])
SEARCH_BOUNDS = (np.concatenate([BOUNDS[0], LINKAGE_LOWER]),
                 np.concatenate([BOUNDS[1], LINKAGE_UPPER]))
"""Box of the 10-vector, SI: the paper's bounds, then l20 15-38.3 mm (no longer than the
proximal phalanx), l23 20-80 mm and the distal link angle over the whole circle."""

ANGLE_FLOOR = math.radians(30.0)
PENALTY = 1.0e3
"""Score offset of an assembling candidate below the angle floor (plus its deficit in deg)."""
ANGLE_GRID = 25  # poses per axis of the transmission-angle check (FingerKinematics' own grid)
STROKE_SAMPLES = 51  # slider travels of the drive-angle check (DesignProblem.assembles' own)
OUTPUT_NAME = "linkage_search.yaml"


def group_name(angle_floor: float) -> str:
    """Return the group name for an angle floor (rad): ``linkage28`` for 28 deg."""
    return f"linkage{math.degrees(angle_floor):g}"


@dataclass(frozen=True)
class Evaluation:
    """What the search knows of n candidates, arrays of shape (n,) (angles in rad, forces N)."""

    assembles: np.ndarray
    finger_angle: FloatArray
    drive_angle: FloatArray
    pressing_fraction: FloatArray
    mean_shortfall: FloatArray
    worst_spread: FloatArray
    min_force: FloatArray
    floor: FloatArray

    @property
    def min_angle(self) -> FloatArray:
        """Smallest transmission angle, finger loops and drive coupler, rad."""
        return np.minimum(self.finger_angle, self.drive_angle)

    def score(self, angle_floor: float = ANGLE_FLOOR) -> FloatArray:
        """Return the minimised value (module docstring)."""
        value = (100.0 * (1.0 - self.pressing_fraction) + self.mean_shortfall
                 + 0.1 * self.worst_spread)
        deficit = np.degrees(np.maximum(0.0, angle_floor - self.min_angle))
        value = np.where(deficit > 0.0, PENALTY + deficit, value)
        return np.where(self.assembles, value, INFEASIBLE)


def finger_of(base: FingerGeometry, x: ArrayLike) -> FingerGeometry:
    """Return ``base`` with the linkage of 10-vectors x (n, 10), one row per candidate.

    The fields hold arrays shaped to broadcast against the model's (n, poses) arrays: l23 and
    the distal link angle (n, 1), l20 (n, 1, 1), since it scales (n, poses, 2) vectors. The
    model's loop functions broadcast over every length, so one call evaluates all candidates.
    """
    x = np.atleast_2d(np.asarray(x, dtype=float))
    return replace(base, l20=x[:, 7, None, None], l23=x[:, 8, None],
                   distal_link_angle=x[:, 9, None])


def finger_transmission_angle(finger: FingerGeometry, x: FloatArray) -> FloatArray:
    """Smallest transmission angle of both finger loops over [0, alpha_max]^2, rad, shape (n,)."""
    grid = np.linspace(0.0, finger.alpha_max, ANGLE_GRID)
    alpha2, alpha3 = (a.reshape(-1) for a in np.meshgrid(grid, grid, indexing="ij"))
    linkage, _ = solve_finger_loops(finger, x[:, 0, None], x[:, 1, None], x[:, 2, None],
                                    alpha2, alpha3)
    p = linkage.points
    angles = np.stack([
        transmission_angle(p["K"] - p["O"], p["N"] - p["K"]),
        transmission_angle(p["N"] - p["K"], p["N"] - p["M"]),
        transmission_angle(p["N"] - p["M"], p["S"] - p["N"]),
        transmission_angle(p["S"] - p["N"], p["S"] - p["R"]),
    ])
    return np.min(np.nan_to_num(angles, nan=0.0), axis=(0, 2))


def drive_transmission_angle(problem: DesignProblem, l16: FloatArray) -> FloatArray:
    """Smallest angle of the drive coupler l15 on the input link over the stroke, rad, (n,)."""
    travel = np.linspace(0.0, problem.slider_stroke, STROKE_SAMPLES)
    state, _ = solve_gripper_input(problem.gripper_input, l16[:, None], travel)
    mcp = left_mcp_position(problem.gripper_input)
    angle = transmission_angle(state.input_link_middle - state.drive_pin,
                               state.input_link_middle - mcp)
    return np.min(np.nan_to_num(angle, nan=0.0), axis=-1)


def evaluate(x: ArrayLike, problem: DesignProblem, grid: RobustGrid | None = None) -> Evaluation:
    """Evaluate 10-vectors x (n, 10) against the mechanism, the angle floor and the robust grid."""
    grid = grid or RobustGrid()
    x = np.atleast_2d(np.asarray(x, dtype=float))
    if x.shape[-1] != len(NAMES):
        raise ValueError(f"x must have {len(NAMES)} entries {NAMES}, got shape {x.shape}")
    finger = finger_of(problem.finger, x)
    design = x[:, :7]
    fits = replace(problem, finger=finger).assembles(design)
    # The grid of RobustGrid.arrays, with the distal contacts on each candidate's own l20.
    alpha2, alpha3, d = grid.arrays(problem.finger)
    fractions = d[:, 2] / problem.finger.l20
    d = np.broadcast_to(d, (x.shape[0],) + d.shape).copy()
    d[..., 2] = fractions * x[:, 7, None]
    forces, valid = finger_forces(finger, design, alpha2, alpha3, d, grid.tau1)
    # The floor stays that of the configured finger (1.07 N): a longer distal phalanx lowers
    # its own F_ref = tau1 / (l18 + l19 + l20), and must not lower the bar with it.
    reference = np.full(x.shape[0], grid.reference_force(problem.finger))
    floor = grid.floor_fraction * reference
    minimum = np.min(forces, axis=-1)
    pressing = minimum >= floor[:, None]
    spread = np.ptp(forces, axis=-1) / np.maximum(np.mean(forces, axis=-1), floor[:, None])
    worst = np.max(np.where(pressing, spread, 0.0), axis=-1, initial=0.0)
    worst = np.where(np.any(pressing, axis=-1), worst, MAX_SPREAD)
    shortfall = np.mean(np.maximum(0.0, floor[:, None] - minimum), axis=-1) / reference
    return Evaluation(
        assembles=fits & np.all(valid, axis=-1),
        finger_angle=finger_transmission_angle(finger, x),
        drive_angle=drive_transmission_angle(problem, x[:, 0]),
        pressing_fraction=np.mean(pressing, axis=-1),
        mean_shortfall=shortfall,
        worst_spread=worst,
        min_force=np.min(minimum, axis=-1),
        floor=floor,
    )


def full_vector(params: UMLMParameters) -> FloatArray:
    """Return the 10-vector (SI) of a parameter set's group and finger."""
    f = params.finger
    return np.concatenate([design_vector(params.group), [f.l20, f.l23, f.distal_link_angle]])


def search(problem: DesignProblem, *, seed: int = 0, n_particles: int = 300,
           max_iter: int = 150, angle_floor: float = ANGLE_FLOOR) -> PSOResult:
    """Run the PSO on :meth:`Evaluation.score`; return its :class:`PSOResult`."""
    return minimize(lambda x: evaluate(x, problem).score(angle_floor), SEARCH_BOUNDS,
                    n_particles=n_particles, max_iter=max_iter, tol=0.0, rng=seed)


def largest_angle(problem: DesignProblem, *, seed: int = 0, n_particles: int = 300,
                  max_iter: int = 100) -> PSOResult:
    """Maximise the smallest finger transmission angle alone (geometry, no forces).

    Returns the :class:`PSOResult`; ``-fun`` is the largest angle found, in deg.
    """
    def negative_angle(x: FloatArray) -> FloatArray:
        result = evaluate(x, problem)
        return np.where(result.assembles, -np.degrees(result.finger_angle), INFEASIBLE)

    return minimize(negative_angle, SEARCH_BOUNDS, n_particles=n_particles, max_iter=max_iter,
                    tol=0.0, rng=seed)


def table(columns: dict[str, FloatArray], problem: DesignProblem) -> str:
    """Return the comparison table (paper units) of named 10-vectors."""
    names = list(columns)
    x = np.stack([columns[name] for name in names])
    result = evaluate(x, problem)
    units = ("mm", "mm", "mm", "N mm/rad", "N mm/rad", "N mm", "N mm", "mm", "mm", "deg")
    scale = (1e3,) * 9 + (180.0 / math.pi,)
    rows = [("design", *names)]
    for i, (name, unit) in enumerate(zip(NAMES, units, strict=True)):
        rows.append((f"{name} [{unit}]", *(f"{v * scale[i]:.2f}" for v in x[:, i])))
    rows += [
        ("assembles", *("yes" if v else "NO" for v in result.assembles)),
        ("min transmission angle, finger [deg]",
         *(f"{math.degrees(v):.1f}" for v in result.finger_angle)),
        ("min transmission angle, drive [deg]",
         *(f"{math.degrees(v):.1f}" for v in result.drive_angle)),
        ("scenarios pressing", *(f"{100 * v:.1f} %" for v in result.pressing_fraction)),
        ("force floor [N]", *(f"{v:.3f}" for v in result.floor)),
        ("mean shortfall / F_ref", *(f"{v:.3f}" for v in result.mean_shortfall)),
        ("worst spread (pressing)", *(f"{v:.3f}" for v in result.worst_spread)),
        ("smallest force [N]", *(f"{v:.1f}" for v in result.min_force)),
    ]
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    return "\n".join("  ".join(cell.rjust(w) if i else cell.ljust(w)
                               for i, (cell, w) in enumerate(zip(row, widths, strict=True)))
                     for row in rows)


def params_yaml(x: FloatArray, comment: str, name: str) -> str:
    """Return a params file adding group ``name`` and overriding ``finger:`` (SI)."""
    group = {field: float(value) for field, value in zip(DESIGN_NAMES, x[:7], strict=True)}
    finger = {field: float(value) for field, value in zip(LINKAGE_NAMES, x[7:], strict=True)}
    document = {"/**": {"ros__parameters": {
        "finger": finger, "gripper_groups": {name: group}}}}
    header = "".join(f"# {line}\n" for line in comment.splitlines())
    return header + yaml.safe_dump(document, sort_keys=False)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the search and print the best design beside groups A and B."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--particles", type=int, default=300)
    parser.add_argument("--generations", type=int, default=150)
    parser.add_argument("--angle-floor", type=float, default=30.0,
                        help="smallest transmission angle allowed, deg (default 30)")
    parser.add_argument("--largest-angle", action="store_true",
                        help="only maximise the smallest finger transmission angle (geometry)")
    parser.add_argument("--output", type=Path, default=None,
                        help=f"directory to write {OUTPUT_NAME} (group linkage<floor>) into")
    options = parser.parse_args(argv)
    params = load_parameters()
    problem = DesignProblem.from_parameters(params)
    start = time.perf_counter()
    if options.largest_angle:
        result = largest_angle(problem, seed=options.seed, n_particles=options.particles,
                               max_iter=options.generations)
        x = result.x
        print(f"largest smallest finger transmission angle {-result.fun:.2f} deg "
              f"({time.perf_counter() - start:.1f} s): l16, l21, l22 = "
              f"{', '.join(f'{v * 1e3:.2f}' for v in x[:3])} mm, l20 = {x[7] * 1e3:.2f}, "
              f"l23 = {x[8] * 1e3:.2f} mm, distal link angle {math.degrees(x[9]):.2f} deg")
        return 0
    angle_floor = math.radians(options.angle_floor)
    name = group_name(angle_floor)
    result = search(problem, seed=options.seed, n_particles=options.particles,
                    max_iter=options.generations, angle_floor=angle_floor)
    elapsed = time.perf_counter() - start
    print(f"seed {options.seed}, {options.particles} particles, {result.nit} generations, "
          f"{result.nfev} evaluations, {elapsed:.1f} s; best score {result.fun:.6g}")
    columns = {"A": full_vector(params.with_group("A")), "B": full_vector(params.with_group("B")),
               name: result.x}
    print(table(columns, problem))
    print("x =", np.array2string(result.x, precision=17, separator=", "))
    if result.fun >= PENALTY:
        print(f"no candidate keeps every transmission angle >= {options.angle_floor:g} deg; "
              "try --largest-angle for the largest reachable one")
        return 1
    if options.output is not None:
        options.output.mkdir(parents=True, exist_ok=True)
        path = options.output / OUTPUT_NAME
        comment = (
            f"Gripper group '{name}' and its finger linkage, written by "
            f"design/finger_linkage_search.py\n(seed {options.seed}, {options.particles} "
            f"particles, {result.nit} generations; score {result.fun:.6g}). SI units.\n"
            "It overrides finger: (l20, l23, distal_link_angle), shared by all groups: load it\n"
            "after config/umlm.yaml and only with its own group, e.g.\n"
            f"load_parameters([default_config_path(), 'config/{OUTPUT_NAME}'], "
            f"gripper_group='{name}')")
        path.write_text(params_yaml(result.x, comment, name))
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
