"""Benchmark: vectorised closed-form arm solves against a per-sample fsolve loop on Eq. 2.

Both solve the same problem (topology 1, theta4 at the left stop: theta0 and theta2 from
theta1) on the same samples; fsolve gets the best help a loop can have (warm start from the
previous sample's solution and the analytic Jacobian). Prints solves per second of each,
their ratio and the largest disagreement between the two answers.
Run: ``python bench/kinematics.py`` or ``make bench``.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from scipy.optimize import fsolve

from umlm_ros.model import ArmKinematics, load_parameters


def _best_of(repeats: int, function) -> float:
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    """Run the benchmark and print the figures side by side."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=100_000, help="theta1 samples")
    parser.add_argument("--fsolve-samples", type=int, default=5_000,
                        help="samples for the fsolve loop (its rate is per sample)")
    parser.add_argument("--repeats", type=int, default=5)
    options = parser.parse_args()

    arm = ArmKinematics(load_parameters().arm)
    g = arm.geometry
    theta4 = g.theta4_left_stop
    low, high = arm.lifting_interval()
    theta1 = np.linspace(low + 1e-3, high - 1e-3, options.samples)

    vectorised_s = _best_of(options.repeats, lambda: arm.solve_lifting(theta1))
    ours = arm.solve_lifting(theta1)

    def residual(unknowns: np.ndarray, angle: float) -> list[float]:
        theta0, theta2 = unknowns
        return [
            g.l2 * math.cos(angle) - g.l3 * math.cos(angle + theta2)
            - g.l7 * math.sin(theta0 - theta4) + g.l1 - g.l8 * math.sin(theta0),
            g.l2 * math.sin(angle) - g.l3 * math.sin(angle + theta2)
            + g.l7 * math.cos(theta0 - theta4) - g.l0 + g.l8 * math.cos(theta0),
        ]

    def jacobian(unknowns: np.ndarray, angle: float) -> list[list[float]]:
        theta0, theta2 = unknowns
        return [
            [-g.l7 * math.cos(theta0 - theta4) - g.l8 * math.cos(theta0),
             g.l3 * math.sin(angle + theta2)],
            [-g.l7 * math.sin(theta0 - theta4) - g.l8 * math.sin(theta0),
             -g.l3 * math.cos(angle + theta2)],
        ]

    subset = np.linspace(0, options.samples - 1, options.fsolve_samples).astype(int)
    baseline = np.empty((subset.size, 2))

    def fsolve_loop() -> None:
        guess = np.array([ours.theta0[0], ours.theta2[0]])
        for row, index in enumerate(subset):
            guess = fsolve(
                residual, guess, args=(float(theta1[index]),), fprime=jacobian, xtol=1e-12
            )
            baseline[row] = guess

    fsolve_s = _best_of(max(1, options.repeats // 2), fsolve_loop)
    disagreement = max(
        np.max(np.abs(baseline[:, 0] - ours.theta0[subset])),
        np.max(np.abs(np.mod(baseline[:, 1] - ours.theta2[subset] + math.pi, 2 * math.pi)
                      - math.pi)),
    )
    ours_rate = options.samples / vectorised_s
    fsolve_rate = subset.size / fsolve_s
    print("Arm kinematics, topology 1: theta0, theta2 from theta1 (Eq. 2)")
    print(f"{'method':45s} {'samples':>9s} {'solves/s':>12s}")
    print(f"{'closed form, vectorised (ours)':45s} {options.samples:9d} {ours_rate:12.3e}")
    baseline_name = "fsolve loop (warm start, analytic Jacobian)"
    print(f"{baseline_name:45s} {subset.size:9d} {fsolve_rate:12.3e}")
    print(f"ratio ours / fsolve: {ours_rate / fsolve_rate:.0f}x")
    print(f"largest disagreement between the two: {disagreement:.2e} rad")


if __name__ == "__main__":
    main()
