"""Benchmark: our particle swarm against pyswarms' GlobalBestPSO on the gripper objectives.

Both optimisers get the same problem in the same form: the design vector scaled to the unit
cube, the same swarm size and number of generations, the same coefficients (w = 0.7298,
c1 = c2 = 1.49618), velocities clamped to half the range, and positions clamped to the box.
Printed in one run, side by side: wall time and final value on the ``robust`` objective, and
the evaluations needed to reach Phi <= 1e-10 on the ``paper`` objective.
Run: ``python bench/pso.py`` or ``make bench``.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import tempfile
import time

import numpy as np

from umlm_ros.model import load_parameters
from umlm_ros.model.gripper_design import BOUNDS, DesignProblem, paper_objective, robust_objective
from umlm_ros.model.pso import SwarmOptions, minimize

INERTIA, COGNITIVE, SOCIAL, VELOCITY = 0.7298, 1.49618, 1.49618, 0.5


def _unit(objective, problem):
    lower, upper = BOUNDS

    def scaled(u):
        return objective(lower + np.asarray(u) * (upper - lower), problem)

    return scaled


@contextlib.contextmanager
def _quiet_pyswarms():
    """Pyswarms writes report.log into the working directory and logs every run."""
    old = os.getcwd()
    with tempfile.TemporaryDirectory() as scratch:
        os.chdir(scratch)
        try:
            import pyswarms  # noqa: F401

            logging.getLogger("pyswarms").setLevel(logging.ERROR)
            yield
        finally:
            os.chdir(old)


def ours(function, particles, iterations, seed, target=None):
    """Return (result, seconds) of our swarm with ``iterations`` evaluations of the swarm.

    Our count starts after the initial swarm (nfev = particles * (max_iter + 1)); pyswarms
    evaluates the swarm once per iteration. Both spend particles * iterations evaluations.
    """
    options = SwarmOptions(INERTIA, COGNITIVE, SOCIAL, VELOCITY, stall_iterations=10**9)
    stop = (lambda g: g.best_fun <= target) if target is not None else None
    start = time.perf_counter()
    result = minimize(function, [(0.0, 1.0)] * 7, n_particles=particles,
                      max_iter=iterations - 1, tol=0.0, rng=seed, options=options, callback=stop)
    return result, time.perf_counter() - start


def theirs(function, particles, iterations, seed):
    """Return (best value, cost history, seconds) of pyswarms' GlobalBestPSO."""
    from pyswarms.single import GlobalBestPSO

    np.random.seed(seed)
    optimizer = GlobalBestPSO(
        n_particles=particles, dimensions=7,
        options={"c1": COGNITIVE, "c2": SOCIAL, "w": INERTIA},
        bounds=(np.zeros(7), np.ones(7)), bh_strategy="nearest",
        velocity_clamp=(-VELOCITY, VELOCITY),
    )
    start = time.perf_counter()
    best, _ = optimizer.optimize(function, iters=iterations, verbose=False)
    return best, np.asarray(optimizer.cost_history), time.perf_counter() - start


def main() -> None:
    """Run both optimisers and print the figures side by side."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--particles", type=int, default=1000)
    parser.add_argument("--iterations", type=int, default=100, help="robust-objective budget")
    parser.add_argument("--target-iterations", type=int, default=800,
                        help="budget for reaching the paper-objective target")
    parser.add_argument("--target", type=float, default=1e-10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=2,
                        help="timed runs of each optimiser, interleaved; the fastest counts")
    options = parser.parse_args()
    problem = DesignProblem.from_parameters(load_parameters())
    robust = _unit(robust_objective, problem)
    paper = _unit(paper_objective, problem)

    def cheap(u):
        return np.sum((u - 0.3) ** 2, axis=1)

    our_times, their_times, our_cheap, their_cheap = [], [], [], []
    with _quiet_pyswarms():
        for _ in range(options.repeats):  # interleaved, so that machine load hits both
            result, seconds = ours(robust, options.particles, options.iterations, options.seed)
            our_times.append(seconds)
            their_best, _, seconds = theirs(robust, options.particles, options.iterations,
                                            options.seed)
            their_times.append(seconds)
            our_cheap.append(ours(cheap, options.particles, options.iterations, options.seed)[1])
            their_cheap.append(theirs(cheap, options.particles, options.iterations,
                                      options.seed)[2])
        target_ours, _ = ours(paper, options.particles, options.target_iterations,
                              options.seed, options.target)
        _, history, _ = theirs(paper, options.particles, options.target_iterations, options.seed)
    our_time, their_time = min(our_times), min(their_times)

    print(f"Robust objective, {options.particles} particles x {options.iterations} generations")
    print(f"{'optimizer':28s} {'wall time [s]':>14s} {'final objective':>16s}")
    print(f"{'umlm_ros.model.pso':28s} {our_time:14.2f} {result.fun:16.6g}")
    print(f"{'pyswarms GlobalBestPSO':28s} {their_time:14.2f} {their_best:16.6g}")
    print(f"wall-time ratio ours / pyswarms: {our_time / their_time:.3f}; "
          f"objective ratio ours / pyswarms: {result.fun / their_best:.4f}")
    print(f"optimiser's own time (cheap objective, same budget): ours {min(our_cheap):.3f} s, "
          f"pyswarms {min(their_cheap):.3f} s, ratio {min(our_cheap) / min(their_cheap):.2f}")
    print(f"\nPaper objective: evaluations to reach Phi <= {options.target:g} N "
          f"(budget {options.target_iterations} generations)")
    reached = np.flatnonzero(history <= options.target)
    their_nfev = (
        f"{options.particles * (reached[0] + 1)}" if reached.size
        else f"not reached (best {history.min():.3g})"
    )
    our_nfev = (
        f"{target_ours.nfev}" if target_ours.fun <= options.target
        else f"not reached (best {target_ours.fun:.3g})"
    )
    print(f"{'umlm_ros.model.pso':28s} {our_nfev:>20s}")
    print(f"{'pyswarms GlobalBestPSO':28s} {their_nfev:>20s}")


if __name__ == "__main__":
    main()
