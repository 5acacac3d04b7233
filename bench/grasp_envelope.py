"""Benchmark: the grasp envelope of the simulated UMLM (issue 11; paper Sec. 6, "diverse sizes").

Each case is one object placed by the scene (the open fingers clear it by 1 mm at its grasp
pose, on a pedestal) and one loading cycle by motor positions (``run_loading_cycle``: descend,
close and lift in one command, hold 2 s), classified by :mod:`umlm_ros.sim.envelope`: held
(lifted >= 50 mm, <= 3 mm of motion of any of its points in the palm over the hold), or the
reason it failed (missed, ejected, slid out, slipping, overload of the motor, not placed).

The cases, with the shipped gripper group (``gripper_group`` of the params files, B):

* the irregular object (Table 1's 0.65 kg, 90 mm) with seeds 0-31;
* spheres of 60-140 mm and cylinders (600 mm long) of 40-120 mm in diameter, 1-8 kg;
* the Table 1 objects at their own size and every mass of the grid (the prism and the irregular
  object's seed 0 too) and at Table 1's mass: where each stops being held, and why.

Printed: one row per case (the object's rise at the end and at most, its slip in the hold, the
slider's travel when the arm lifted against the 21.4 mm stroke, the motor's peak torque
against its 60 N*m, why) and a summary per family; ``--figure PATH`` writes the map (PNG),
``--markdown`` prints the tables for docs/simulation.md. Cases run in ``--jobs`` processes
(the machine's cores). Run: ``python bench/grasp_envelope.py`` or ``make bench``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections import Counter
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run as a script

from umlm_ros.model import UMLMParameters  # noqa: E402
from umlm_ros.model.parameters import default_config_path, load_parameters  # noqa: E402
from umlm_ros.sim.envelope import (  # noqa: E402
    OUTCOMES,
    EnvelopeCase,
    GraspOutcome,
    run_case,
)

DIAMETERS = {"sphere": (0.060, 0.080, 0.100, 0.120, 0.140),
             "cylinder": (0.040, 0.060, 0.080, 0.100, 0.120)}
MASSES = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0)
SEEDS = tuple(range(32))
COLOURS = {"held": "#2ca02c", "slipping": "#bcbd22", "slid out": "#ff7f0e",
           "ejected": "#d62728", "overload": "#9467bd", "missed": "#7f7f7f",
           "not placed": "#000000"}


def cases(params: UMLMParameters, seeds: Sequence[int], diameters: dict[str, Sequence[float]],
          masses: Sequence[float]) -> list[EnvelopeCase]:
    """Return the cases: irregular seeds, the two grids, the Table 1 objects' masses."""
    objects = params.objects
    table1 = {"sphere": objects.sphere_mass, "cylinder": objects.cylinder_mass,
              "prism": objects.prism_mass, "irregular": objects.irregular_mass}
    found = [EnvelopeCase("irregular", objects.irregular_mass, seed=seed) for seed in seeds]
    for name in ("sphere", "cylinder"):
        found += [EnvelopeCase(name, mass, diameter) for diameter in diameters[name]
                  for mass in masses]
    for name in ("sphere", "cylinder", "prism", "irregular"):
        for mass in (table1[name], *masses):
            case = EnvelopeCase(name, mass)
            grid = EnvelopeCase(name, mass, getattr(objects, f"{name}_diameter", None))
            if case not in found and grid not in found:
                found.append(case)
    return found


def _run(job: tuple[list[str], str, EnvelopeCase, float, float | None],
         ) -> tuple[GraspOutcome, float]:
    params_files, group, case, hold_time, friction = job
    params = load_parameters(params_files, gripper_group=group)
    started = time.perf_counter()
    outcome = run_case(params, case, hold_time=hold_time,
                       **({} if friction is None else {"friction": friction}))
    return outcome, time.perf_counter() - started


def _mm(value: float) -> str:
    return "-" if value != value else f"{value * 1e3:.1f}"


def row(outcome: GraspOutcome) -> list[str]:
    """Return one table row of ``outcome``.

    Its cells: case, outcome, lift, peak lift, slip, slider at the lift (mm), peak torque
    (N*m), why.
    """
    torque = "-" if outcome.peak_torque != outcome.peak_torque else f"{outcome.peak_torque:.1f}"
    # The slip of an object that has left the hand says nothing: "-".
    slip = outcome.slip if outcome.outcome in ("held", "slipping") else float("nan")
    return [outcome.case.label, outcome.outcome, _mm(outcome.lift), _mm(outcome.peak_lift),
            _mm(slip), _mm(outcome.slider_at_lift), torque, outcome.detail]


HEADER = ["case", "outcome", "lift mm", "peak lift mm", "slip mm", "slider at lift mm",
          "peak torque N*m", "why"]


def format_table(rows: list[list[str]], markdown: bool) -> str:
    """Return the rows as plain columns or as a markdown table."""
    if markdown:
        lines = ["| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER)]
        lines += ["| " + " | ".join(cells) + " |" for cells in rows]
        return "\n".join(lines)
    widths = [max(len(cells[i]) for cells in [HEADER, *rows]) for i in range(len(HEADER))]
    lines = ["  ".join(cell.ljust(width)
                       for cell, width in zip(cells, widths, strict=True)).rstrip()
             for cells in [HEADER, *rows]]
    lines.insert(1, "  ".join("-" * width for width in widths))
    return "\n".join(lines)


def family(outcome: GraspOutcome, seed_mass: float) -> str:
    """Return the summary's family of a case (the seeds: irregular objects of ``seed_mass``)."""
    case = outcome.case
    if case.object_name == "irregular" and case.mass == seed_mass:
        return "irregular seeds"
    if case.diameter is not None:
        return f"{case.object_name} grid"
    return f"{case.object_name} (Table 1 size)"


def summary(outcomes: Sequence[GraspOutcome], seed_mass: float) -> list[str]:
    """Return one line per family: held / all, and the failures by reason."""
    lines = []
    families: dict[str, list[GraspOutcome]] = {}
    for outcome in outcomes:
        families.setdefault(family(outcome, seed_mass), []).append(outcome)
    for name, members in families.items():
        counts = Counter(o.outcome for o in members)
        held = counts.pop("held", 0)
        failures = ", ".join(f"{counts[reason]} {reason}" for reason in OUTCOMES if counts[reason])
        lines.append(f"{name}: {held} of {len(members)} held ({100 * held / len(members):.0f} %)"
                     + (f"; {failures}" if failures else ""))
    return lines


def write_figure(outcomes: Sequence[GraspOutcome], path: Path, params: UMLMParameters,
                 group: str) -> None:
    """Draw the map to ``path``.

    The outcome per diameter and mass (sphere, cylinder), per seed (irregular) and per mass
    (the prism and the irregular object's seed 0).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    from umlm_ros.tools.figures import save_png

    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2),
                             gridspec_kw={"width_ratios": [1, 1, 1.15]})
    for ax, name in zip(axes[:2], ("sphere", "cylinder"), strict=True):
        grid = [o for o in outcomes if o.case.object_name == name and o.case.diameter is not None]
        for o in grid:
            ax.scatter(o.case.diameter * 1e3, o.case.mass, s=260, marker="s",
                       color=COLOURS[o.outcome], edgecolors="white")
        default = getattr(params.objects, f"{name}_diameter") * 1e3
        ax.axvline(default, color="0.6", lw=0.8, ls="--")
        ax.set_title(f"{name}{' (600 mm long)' if name == 'cylinder' else ''}")
        ax.set_xlabel("diameter, mm")
        ax.set_ylabel("mass, kg")
        ax.margins(0.12)
    ax = axes[2]
    seed_mass = params.objects.irregular_mass
    seeds = [o for o in outcomes if family(o, seed_mass) == "irregular seeds"]
    for o in seeds:
        ax.scatter(o.case.seed % 8, 4 - o.case.seed // 8, s=260, marker="s",
                   color=COLOURS[o.outcome], edgecolors="white")
        ax.annotate(str(o.case.seed), (o.case.seed % 8, 4 - o.case.seed // 8), ha="center",
                    va="center", fontsize=7, color="white")
    table1 = {name: sorted((o for o in outcomes if o.case.object_name == name
                            and o.case.diameter is None
                            and family(o, seed_mass) != "irregular seeds"),
                           key=lambda o: o.case.mass) for name in ("prism", "irregular")}
    for offset, (name, members) in enumerate(table1.items()):
        for index, o in enumerate(members):
            ax.scatter(index, -0.5 - offset, s=140, marker="o", color=COLOURS[o.outcome])
        if members:
            ax.annotate(f"{name}: {', '.join(f'{o.case.mass:g}' for o in members)} kg",
                        (-0.4, -0.95 - offset), fontsize=7)
    ax.set_title(f"irregular, seeds 0-{max((o.case.seed for o in seeds), default=0)} "
                 "(squares); prism and irregular seed 0 by mass (dots)", fontsize=9)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_ylim(-2.3, 4.6)
    fig.legend(handles=[Patch(color=COLOURS[k], label=k) for k in OUTCOMES
                        if any(o.outcome == k for o in outcomes)],
               loc="lower center", ncol=len(OUTCOMES), frameon=False)
    fig.suptitle(f"Grasp envelope in MuJoCo, gripper group {group}: grasped, lifted >= 50 mm, "
                 "held 2 s")
    fig.tight_layout(rect=(0, 0.07, 1, 0.95))
    save_png(fig, path)
    plt.close(fig)


def _parser() -> argparse.ArgumentParser:
    from umlm_ros.tools.cli import add_params_arguments

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_params_arguments(parser)
    parser.add_argument("--seeds", type=int, default=len(SEEDS),
                        help="irregular seeds 0 .. N-1 (default %(default)s)")
    parser.add_argument("--diameters", choices=("all", "table1"), default="all",
                        help="the grid's diameters, or only Table 1's (default %(default)s)")
    parser.add_argument("--masses", type=float, nargs="*", default=list(MASSES),
                        help="the grid's masses, kg (default 1 .. 8)")
    parser.add_argument("--hold-time", type=float, default=2.0, help="s (default 2)")
    parser.add_argument("--friction", type=float, default=None,
                        help="phalanx-object friction mu (default: the params' "
                        "dynamics.static_friction, Table 1's 0.2)")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                        help="worker processes (default: the machine's cores)")
    parser.add_argument("--figure", type=Path, help="write the map to this PNG")
    parser.add_argument("--markdown", action="store_true", help="markdown tables")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the cases, print the table and the summary, draw the map; exit code 0."""
    args = _parser().parse_args(argv)
    params_files = [str(path) for path in (args.params_file or [default_config_path()])]
    params = load_parameters(params_files, gripper_group=args.gripper_group)
    group = args.gripper_group or params.gripper_group
    diameters = DIAMETERS if args.diameters == "all" else {
        name: (getattr(params.objects, f"{name}_diameter"),) for name in DIAMETERS}
    todo = cases(params, range(args.seeds), diameters, args.masses)
    friction = params.dynamics.static_friction if args.friction is None else args.friction
    print(f"Grasp envelope in MuJoCo, gripper group {group}: {len(todo)} cases in {args.jobs} "
          f"processes; held: lifted >= 50 mm, held {args.hold_time:g} s, <= 3 mm in the palm; "
          f"friction {friction:g}", flush=True)
    started = time.perf_counter()
    jobs = [(params_files, group, case, args.hold_time, args.friction) for case in todo]
    if args.jobs > 1:
        with ProcessPoolExecutor(args.jobs) as pool:
            results = list(pool.map(_run, jobs))
    else:
        results = [_run(job) for job in jobs]
    outcomes = [outcome for outcome, _ in results]
    wall = sum(seconds for _, seconds in results)
    sim = sum(o.sim_time for o in outcomes if o.sim_time == o.sim_time)
    print(format_table([row(o) for o in outcomes], args.markdown))
    print()
    for line in summary(outcomes, params.objects.irregular_mass):
        print(line)
    print(f"{sim:.0f} s simulated in {wall:.0f} s of worker time "
          f"({time.perf_counter() - started:.0f} s wall); sim / worker time {sim / wall:.1f}")
    if args.figure is not None:
        write_figure(outcomes, args.figure, params, group)
        print(f"map: {args.figure}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
