"""The grid search that chose the bell crank of config/umlm.yaml (docs/model.md, gripper_input).

With the slider's right stop at theta4 = 27 deg, the bell crank is laid out so that the pusher
nears its dead point at the stop: h = l13 sin(theta6 + alpha) is largest at theta6 + alpha =
90 deg, placed at ``toggle_at`` x the stroke. For each (l11, l12) on a grid:

* alpha follows from that dead point;
* l13 from the wanted rise of theta9 over the stroke (group B);
* l14 keeps the drive pin where the configured design starts, so alpha1 still opens at 55 deg.

Designs that do not assemble over the stroke for every l16 in ``L16_CHECK``, or whose theta9 is
not monotonic, are dropped; the rest are ranked by their smallest transmission angle (bell
crank and drive coupler, group B). Run ``python design/gripper_input_search.py``.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from umlm_ros.model import load_parameters
from umlm_ros.model.arm import ArmKinematics
from umlm_ros.model.gripper import left_mcp_position, solve_gripper_input, transmission_angle
from umlm_ros.model.parameters import GripperInput, UMLMParameters

L16_CHECK = (0.0245, 0.02678, 0.02802, 0.030)  # m: PSO range, groups A and B
L13_GRID = np.arange(0.020, 0.0905, 0.001)  # m


@dataclass(frozen=True)
class Candidate:
    """One bell crank: its lengths (m), alpha (rad) and what it achieves (rad)."""

    gripper_input: GripperInput
    theta9_rise: float
    bell_crank_angle: float
    drive_angle: float

    @property
    def score(self) -> float:
        """Smallest transmission angle, rad: larger is better."""
        return min(self.bell_crank_angle, self.drive_angle)


def design(params: UMLMParameters, l11: float, l12: float, l13: float,
           toggle_at: float = 1.04) -> GripperInput:
    """Return the gripper input with this l11, l12, l13 (m) and alpha, l14 derived."""
    base = params.gripper_input
    stroke = ArmKinematics(params.arm).slider_stroke
    start, _ = solve_gripper_input(base, params.group.l16, 0.0)
    drive_pin_start = float(start.h) - base.l14
    trial = replace(base, l11=l11, l12=l12)
    state, _ = solve_gripper_input(trial, params.group.l16, np.array([0.0, toggle_at * stroke]))
    alpha = 0.5 * math.pi - float(state.theta6[1])
    l14 = l13 * math.sin(float(state.theta6[0]) + alpha) - drive_pin_start
    return replace(trial, alpha=alpha, l13=l13, l14=l14)


def evaluate(params: UMLMParameters, gripper_input: GripperInput) -> Candidate | None:
    """Return the candidate, or None if it fails to assemble or theta9 is not monotonic."""
    stroke = ArmKinematics(params.arm).slider_stroke
    travel = np.linspace(0.0, stroke, 121)
    l16 = np.asarray(L16_CHECK)[:, None]
    state, closes = solve_gripper_input(gripper_input, l16, travel)
    if gripper_input.l14 <= 0.0 or not np.all(closes):
        return None
    if not np.all(np.diff(state.theta9, axis=-1) > 0.0):
        return None
    row = L16_CHECK.index(params.group.l16) if params.group.l16 in L16_CHECK else 2
    pin = np.stack([np.zeros_like(state.l9), np.full_like(state.l9, gripper_input.l10)], -1)
    pivot = np.stack([state.l9, np.zeros_like(state.l9)], -1)
    bell = transmission_angle(state.bell_crank_joint - pin, state.bell_crank_joint - pivot)
    mcp = left_mcp_position(gripper_input)
    drive = transmission_angle(state.input_link_middle - state.drive_pin,
                               state.input_link_middle - mcp)
    return Candidate(gripper_input, float(state.theta9[row, -1] - state.theta9[row, 0]),
                     float(bell[row].min()), float(drive[row].min()))


def search(params: UMLMParameters, rise: float, l11_grid: Sequence[float],
           l12_grid: Sequence[float], tolerance: float = math.radians(1.0)) -> list[Candidate]:
    """Return the best candidate per (l11, l12) whose theta9 rise is within ``tolerance``."""
    best = []
    for l11 in l11_grid:
        for l12 in l12_grid:
            chosen = None
            for l13 in L13_GRID:
                try:
                    candidate = evaluate(params, design(params, float(l11), float(l12),
                                                        float(l13)))
                except ValueError:
                    candidate = None
                if candidate is None or abs(candidate.theta9_rise - rise) > tolerance:
                    continue
                if chosen is None or candidate.score > chosen.score:
                    chosen = candidate
            if chosen is not None:
                best.append(chosen)
    return sorted(best, key=lambda c: c.score, reverse=True)


def main(argv: Sequence[str] | None = None) -> int:
    """Print the best bell cranks of the grid."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rise", type=float, default=60.0,
                        help="wanted theta9 rise over the stroke, deg (default 60)")
    parser.add_argument("--top", type=int, default=10, help="candidates to print")
    options = parser.parse_args(argv)
    params = load_parameters()
    found = search(params, math.radians(options.rise), np.arange(0.040, 0.100, 0.002),
                   np.arange(0.020, 0.060, 0.002))
    print(f"{len(found)} bell cranks with theta9 rising {options.rise:g} +- 1 deg")
    for c in found[:options.top]:
        g = c.gripper_input
        print(f"min {math.degrees(c.score):5.1f} deg  bell {math.degrees(c.bell_crank_angle):5.1f}"
              f"  drive {math.degrees(c.drive_angle):5.1f} | l11 {g.l11 * 1e3:5.1f}"
              f"  l12 {g.l12 * 1e3:5.1f}  alpha {math.degrees(g.alpha):7.2f}"
              f"  l13 {g.l13 * 1e3:5.1f}  l14 {g.l14 * 1e3:6.2f} mm"
              f"  rise {math.degrees(c.theta9_rise):5.1f} deg")
    return 0


if __name__ == "__main__":
    sys.exit(main())
