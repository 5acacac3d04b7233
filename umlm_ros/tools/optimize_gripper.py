"""Optimise the gripper's design vector with the particle swarm (paper Sec. 5).

``ros2 run umlm_ros optimize_gripper`` (or ``python -m umlm_ros.tools.optimize_gripper``)
runs ``--restarts`` independent swarms on the chosen objective (``robust`` by default, or
``paper``), prints the best and the worst run's groups beside the paper's groups A and B under
every objective, writes the best group as a ROS 2 params file that adds it to
``gripper_groups`` (load it after config/umlm.yaml and select it with ``gripper_group``), and
plots the convergence of every run and, with several restarts, the final design of every run
(the solution sets; both cf. the paper's Fig. 13).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TextIO

import numpy as np
import yaml

from umlm_ros.model import ModelError, UMLMKinematics
from umlm_ros.model.gripper_design import (
    BOUNDS,
    DESIGN_NAMES,
    OBJECTIVES,
    PAPER_UNIT_FACTOR,
    PAPER_UNITS,
    DesignProblem,
    design_vector,
    group_from_vector,
    paper_objective,
    printed_objective,
    robust_score,
)
from umlm_ros.model.pso import Generation, PSOResult, minimize
from umlm_ros.tools.cli import add_params_arguments, parameters_from_arguments
from umlm_ros.tools.figures import save_png


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="optimize_gripper",
        description="Optimise the gripper design vector (l16, l21, l22, k1, k2, tau_s1, tau_s2)"
                    " with a particle swarm.",
    )
    parser.add_argument("--objective", choices=sorted(OBJECTIVES), default="robust",
                        help="objective to minimise (default: robust)")
    parser.add_argument("--particles", type=int, default=1000,
                        help="swarm size (default 1000, as the paper)")
    parser.add_argument("--max-iter", type=int, default=200, help="generations per run")
    parser.add_argument("--tol", type=float, default=1e-6, help="relative stall tolerance")
    parser.add_argument("--restarts", type=int, default=1,
                        help="independent runs (the paper made 100)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first run")
    add_params_arguments(parser, gripper_group=False)  # it designs a group, it uses none
    parser.add_argument("--group-name", default=None,
                        help="name of the written group (default: pso_<objective>)")
    parser.add_argument("--output-dir", type=Path, default=Path("build/optimize_gripper"),
                        help="where the YAML and PNG go")
    parser.add_argument("--no-plot", action="store_true", help="skip the PNGs")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    return parser


class Progress:
    """A progress bar on a text stream: redrawn in place on a terminal, every 10 % otherwise."""

    def __init__(self, stream: TextIO, total: int, label: str, enabled: bool = True) -> None:
        self.stream, self.total, self.label, self.enabled = stream, total, label, enabled
        self.interactive = enabled and stream.isatty()
        self._next_report = 0.1

    def __call__(self, generation: Generation) -> None:
        """Show one generation."""
        if not self.enabled:
            return
        fraction = min(1.0, generation.iteration / self.total)
        filled = int(round(30 * fraction))
        line = (f"{self.label} [{'#' * filled}{'.' * (30 - filled)}] "
                f"{generation.iteration:4d}/{self.total} best {generation.best_fun:.6g}")
        if self.interactive:
            self.stream.write("\r" + line)
            self.stream.flush()
        elif fraction >= self._next_report:
            self.stream.write(line + "\n")
            self._next_report += 0.1

    def close(self) -> None:
        """End the bar's line."""
        if self.interactive:
            self.stream.write("\n")


@dataclass(frozen=True)
class Run:
    """One swarm run."""

    seed: int
    result: PSOResult
    seconds: float


def run_swarms(
    objective: str, problem: DesignProblem, options: argparse.Namespace, stream: TextIO
) -> list[Run]:
    """Run ``options.restarts`` swarms with consecutive seeds."""
    function = OBJECTIVES[objective]
    runs = []
    for index in range(options.restarts):
        seed = options.seed + index
        progress = Progress(stream, options.max_iter, f"run {index + 1}/{options.restarts}",
                            enabled=not options.quiet)
        start = time.perf_counter()
        result = minimize(
            lambda x, function=function: function(x, problem), BOUNDS,
            n_particles=options.particles, max_iter=options.max_iter, tol=options.tol,
            rng=seed, callback=progress,
        )
        progress.close()
        runs.append(Run(seed, result, time.perf_counter() - start))
    return runs


def evaluation_table(designs: dict[str, np.ndarray], problem: DesignProblem) -> str:
    """Return a text table of designs (paper units) and every objective."""
    names = list(designs)
    x = np.stack([designs[name] for name in names])
    score = robust_score(x, problem)
    rows = [("design", *names)]
    for index, (name, unit) in enumerate(zip(DESIGN_NAMES, PAPER_UNITS, strict=True)):
        rows.append((f"{name} [{unit}]", *(f"{v / PAPER_UNIT_FACTOR[index]:.2f}"
                                           for v in x[:, index])))
    rows.append(("Phi printed formulas [N]", *(f"{v:.4g}" for v in printed_objective(x, problem))))
    rows.append(("Phi our model [N]", *(f"{v:.4g}" for v in paper_objective(x, problem))))
    rows.append(("robust objective", *(f"{v:.4g}" for v in score.value)))
    rows.append(("  worst spread", *(f"{v:.3f}" for v in score.worst_spread)))
    rows.append(("  ejecting scenarios", *(f"{100 * v:.1f} %" for v in score.ejecting_fraction)))
    rows.append(("  smallest force [N]", *(f"{v:.1f}" for v in score.min_force)))
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    return "\n".join(
        "  ".join(cell.rjust(width) if i else cell.ljust(width)
                  for i, (cell, width) in enumerate(zip(row, widths, strict=True)))
        for row in rows
    )


def group_yaml(name: str, x: np.ndarray, comment: str) -> str:
    """Return a ROS 2 params file that adds group ``name`` (SI) to gripper_groups."""
    group = {field: float(value) for field, value in zip(DESIGN_NAMES, x, strict=True)}
    document = {"/**": {"ros__parameters": {"gripper_groups": {name: group}}}}
    header = "".join(f"# {line}\n" for line in comment.splitlines())
    return header + yaml.safe_dump(document, sort_keys=False)


def plot_convergence(path: Path, runs: list[Run], objective: str) -> None:
    """Best objective value per generation of every run (cf. Fig. 13)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axis = plt.subplots(figsize=(7, 4.5))
    for run in runs:
        history = np.asarray(run.result.history)
        values = np.maximum(history, 1e-16)
        axis.plot(np.arange(history.size), values, linewidth=1.0, label=f"seed {run.seed}")
    axis.set_yscale("log")
    axis.set_xlabel("generation")
    axis.set_ylabel(f"best {objective} objective")
    axis.set_title(f"Particle-swarm convergence, {len(runs)} run(s) (cf. paper Fig. 13)")
    axis.grid(alpha=0.3, which="both")
    if len(runs) <= 10:
        axis.legend(fontsize=8)
    fig.tight_layout()
    save_png(fig, path)
    plt.close(fig)


def plot_solutions(path: Path, runs: list[Run], objective: str,
                   references: dict[str, np.ndarray]) -> None:
    """Plot the final design of every run, each variable within its bounds (cf. Fig. 13).

    One line per run across the seven design variables, each scaled to [0, 1] between the
    paper's bounds and coloured by the run's objective value; ``references`` (groups A, B) are
    drawn over them.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm, Normalize

    lower, upper = BOUNDS
    x = np.stack([run.result.x for run in runs])
    values = np.array([max(run.result.fun, 1e-16) for run in runs])
    scaled = (x - lower) / (upper - lower)
    order = np.argsort(values)[::-1]  # the best drawn last, on top
    positions = np.arange(len(DESIGN_NAMES))
    fig, axis = plt.subplots(figsize=(8, 4.8))
    low, high = float(values.min()), float(values.max())
    # Coloured only where the values differ: every robust run may end on the same design.
    norm = (LogNorm(low, high) if high > 10.0 * low else
            Normalize(low, high) if high > low * (1.0 + 1e-3) else None)
    cmap = plt.get_cmap("viridis")
    for index in order:
        colour = cmap(norm(values[index])) if norm is not None else cmap(0.5)
        axis.plot(positions, scaled[index], color=colour, linewidth=0.6, marker="o",
                  markersize=2.0)
    for (name, design), style in zip(references.items(), ("--", ":"), strict=False):
        axis.plot(positions, (design - lower) / (upper - lower), color="black",
                  linestyle=style, linewidth=1.6, label=f"group {name}")
    if norm is not None:
        mappable = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
        fig.colorbar(mappable, ax=axis, label=f"{objective} objective of the run")
    axis.set_xticks(positions, [f"{name}\n[{lo / f:g}, {hi / f:g}]" for name, lo, hi, f in
                                zip(DESIGN_NAMES, lower, upper, PAPER_UNIT_FACTOR,
                                    strict=True)], fontsize=8)
    axis.set_ylim(-0.05, 1.05)
    axis.set_ylabel("position within the bounds")
    axis.set_title(f"Final designs of {len(runs)} particle-swarm runs (cf. paper Fig. 13): "
                   f"{objective} objective {low:.4g} to {high:.4g}", fontsize=10)
    axis.grid(alpha=0.3)
    axis.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    save_png(fig, path)
    plt.close(fig)


def main(args: Sequence[str] | None = None) -> int:
    """Run the optimiser; return the process exit code (2 on bad input)."""
    options = _parser().parse_args(args)
    for name in ("particles", "max_iter", "restarts"):
        if getattr(options, name) < (2 if name == "particles" else 1):
            print(f"optimize_gripper: --{name.replace('_', '-')} = {getattr(options, name)} is "
                  "too small", file=sys.stderr)
            return 2
    try:
        params = parameters_from_arguments(options)
    except ModelError as error:
        print(f"optimize_gripper: {error}", file=sys.stderr)
        return 2
    problem = DesignProblem.from_parameters(params)
    runs = run_swarms(options.objective, problem, options, sys.stderr)
    ordered = sorted(runs, key=lambda run: run.result.fun)
    best, worst = ordered[0], ordered[-1]
    print(f"{len(runs)} run(s) of {options.particles} particles, objective {options.objective}")
    for run in runs:
        r = run.result
        print(f"  seed {run.seed}: {r.fun:.6g} after {r.nit} generations, {r.nfev} evaluations, "
              f"{run.seconds:.1f} s; {r.message}")
    designs = {"A": design_vector(params.gripper_groups["A"]),
               "B": design_vector(params.gripper_groups["B"]),
               f"best (seed {best.seed})": best.result.x}
    if len(runs) > 1:
        designs[f"worst (seed {worst.seed})"] = worst.result.x
    print()
    print(evaluation_table(designs, problem))
    name = options.group_name or f"pso_{options.objective}"
    groups = {**params.gripper_groups, name: group_from_vector(best.result.x)}
    try:  # the simulator and estimator need the whole chain, not just the objective's poses
        UMLMKinematics(replace(params, gripper_groups=groups, gripper_group=name))
    except ModelError as error:
        print(f"optimize_gripper: the best design does not assemble: {error}", file=sys.stderr)
        return 1
    options.output_dir.mkdir(parents=True, exist_ok=True)
    yaml_path = options.output_dir / f"{name}.yaml"
    comment = (
        f"Gripper group {name!r} written by optimize_gripper: objective {options.objective} = "
        f"{best.result.fun:.6g}\n(seed {best.seed}, {options.particles} particles, "
        f"{best.result.nit} generations). SI units.\nUse: --params-file config/umlm.yaml "
        f"--params-file {yaml_path.name} -p gripper_group:={name}"
    )
    yaml_path.write_text(group_yaml(name, best.result.x, comment))
    print(f"\nwrote {yaml_path}")
    if not options.no_plot:
        png_path = options.output_dir / f"{name}_convergence.png"
        plot_convergence(png_path, runs, options.objective)
        print(f"wrote {png_path}")
        if len(runs) > 1:
            png_path = options.output_dir / f"{name}_solutions.png"
            plot_solutions(png_path, runs, options.objective,
                           {key: designs[key] for key in ("A", "B")})
            print(f"wrote {png_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
