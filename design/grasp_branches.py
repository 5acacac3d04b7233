"""Where along the descent the arm can grasp, on both assembly branches of topology 2.

docs/model.md ("Reachable intervals") and docs/grasp_branches.png. For every pre-grasp pose of
the descent (topology 1, slider at its left stop), theta0 is held and topology 2's loop
ABCP is solved on both assembly branches (C left (+1) or right (-1) of B -> P), straight from
circle intersections, independently of ``ArmKinematics``' branch choice:

* top: the theta4 each branch can reach (loop closed, 0 < theta2 < pi), the theta4 a fixed
  branch -1 (the old choice) gives at the pre-grasp theta1, and the smallest theta4 that
  the arm, on the branch through its pre-grasp pose, reaches on the way to the right stop
  (``ArmKinematics.grasp_reach``);
* bottom: the grasp interval in theta1 (``ArmKinematics.grasping_interval``) and the longest
  arc a fixed branch -1 kept between the stops.

Run ``python design/grasp_branches.py`` (writes docs/grasp_branches.png and prints the figures
docs/model.md quotes); ``--output`` writes elsewhere.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from umlm_ros.model import ArmKinematics, arm_direction, load_parameters
from umlm_ros.model.planar import FloatArray, circle_intersection, cross, polar

DOCS_FIGURE = Path(__file__).resolve().parents[1] / "docs" / "grasp_branches.png"
THETA1_SAMPLES = 7201  # over one turn of the motor: 0.05 deg apart


@dataclass(frozen=True)
class DescentBranches:
    """Topology 2 along the descent, per pre-grasp pose (arrays over the descent), rad.

    ``reach_low`` / ``reach_high``: smallest / largest theta4 of each branch (rows: branch
    +1, -1; NaN where none); ``old_theta4``: branch -1 at the pre-grasp theta1 (NaN where
    it does not close); ``old_interval``: the longest theta1 arc of branch -1 between the
    stops (NaN where none), as the fixed branch gave it; ``grasp_interval``: the arm's
    (NaN where it has none); ``reach_theta4``: the smallest theta4 the arm reaches from its
    pre-grasp pose; ``branch``: the arm's branch through the pre-grasp pose.
    """

    pregrasp_theta1: FloatArray
    theta0: FloatArray
    reach_low: FloatArray
    reach_high: FloatArray
    old_theta4: FloatArray
    old_interval: FloatArray
    grasp_interval: FloatArray
    reach_theta4: FloatArray
    reach_theta1: FloatArray
    branch: np.ndarray


def _topology2(arm: ArmKinematics, theta1: FloatArray, theta0: float, branch: int):
    """theta4, theta2 (rad) and whether the loop closes, on one branch (circle intersection)."""
    g = arm.geometry
    p = arm.pivot_g + g.l8 * arm_direction(theta0)
    b = polar(theta1, g.l2)
    c, closes = circle_intersection(b, g.l3, p, g.l7, branch)
    arm_link = c - p  # along u(theta0 - theta4)
    theta4 = theta0 - np.arctan2(arm_link[..., 0], -arm_link[..., 1])
    theta4 = np.mod(theta4 + math.pi, 2 * math.pi) - math.pi
    coupler = c - b  # along theta1 + theta2 + pi
    theta2 = np.mod(np.arctan2(-coupler[..., 1], -coupler[..., 0]) - theta1, 2 * math.pi)
    return theta4, theta2, closes & (theta2 > 0.0) & (theta2 < math.pi)


def _longest_run(mask: np.ndarray) -> tuple[int, int] | None:
    """First and last index of the longest run of True in a circular boolean array."""
    if not np.any(mask):
        return None
    if np.all(mask):
        return 0, mask.size - 1
    shift = int(np.argmin(mask))  # start the scan on a False
    rolled = np.roll(mask, -shift)
    best, start = (0, -1), None
    for index, flag in enumerate(rolled):
        if flag:
            start = index if start is None else start
            if index - start > best[1] - best[0]:
                best = (start, index)
        else:
            start = None
    return best[0] + shift, best[1] + shift


def descent_branches(arm: ArmKinematics, samples: int = 601) -> DescentBranches:
    """Topology 2 on both branches at ``samples`` pre-grasp poses spread over the descent."""
    g = arm.geometry
    low, high = arm.lifting_interval()
    pregrasp = np.linspace(low, high, samples)
    theta0 = arm.solve_lifting(pregrasp).theta0
    theta1 = np.linspace(0.0, 2 * math.pi, THETA1_SAMPLES)
    step = theta1[1] - theta1[0]
    n = pregrasp.size
    reach_low, reach_high = np.full((2, n), np.nan), np.full((2, n), np.nan)
    old_theta4, reach_theta4, reach_theta1 = (np.full(n, np.nan) for _ in range(3))
    old_interval, grasp_interval = np.full((n, 2), np.nan), np.full((n, 2), np.nan)
    branch = np.zeros(n, dtype=int)
    for i, (t1, t0) in enumerate(zip(pregrasp, theta0, strict=True)):
        t0 = float(t0)
        for row, sign in enumerate((1, -1)):
            theta4, _, closes = _topology2(arm, theta1, t0, sign)
            if np.any(closes):
                reach_low[row, i], reach_high[row, i] = theta4[closes].min(), theta4[closes].max()
        theta4, _, closes = _topology2(arm, np.array(t1), t0, -1)
        old_theta4[i] = float(theta4) if bool(closes) else np.nan
        theta4, _, closes = _topology2(arm, theta1, t0, -1)
        between = closes & (theta4 >= g.theta4_right_stop) & (theta4 <= g.theta4_left_stop)
        run = _longest_run(between)
        if run is not None:
            old_interval[i] = theta1[run[0]], theta1[run[0]] + step * (run[1] - run[0])
        reach = arm.grasp_reach(t0)
        reach_theta4[i], reach_theta1[i] = reach.theta4_end, reach.theta1_end
        branch[i] = reach.branch
        if reach.grasps:
            grasp_interval[i] = arm.grasping_interval(t0)
    return DescentBranches(pregrasp, theta0, reach_low, reach_high, old_theta4, old_interval,
                           grasp_interval, reach_theta4, reach_theta1, branch)


@dataclass(frozen=True)
class Summary:
    """The figures docs/model.md quotes, rad."""

    grasp_theta0: tuple[float, float]
    grasp_pregrasp_theta1: tuple[float, float]
    old_wrong_pregrasp_theta1: tuple[float, float]
    old_wrong_theta4: tuple[float, float]
    bottom_best_theta4: float


def summarise(arm: ArmKinematics, branches: DescentBranches) -> Summary:
    """Grasp range, where the fixed branch -1 gave another assembly, the bottom's best reach."""
    g = arm.geometry
    low, high = arm.grasping_theta0_interval()
    wrong = (
        np.isfinite(branches.old_theta4)
        & (np.abs(branches.old_theta4 - g.theta4_left_stop) > 1e-9)
        & np.isfinite(branches.old_interval[:, 0])
    )
    bottom = branches.theta0 < low
    return Summary(
        grasp_theta0=(low, high),
        grasp_pregrasp_theta1=(arm.pregrasp_theta1(high), arm.pregrasp_theta1(low)),
        old_wrong_pregrasp_theta1=(float(branches.pregrasp_theta1[wrong].min()),
                                   float(branches.pregrasp_theta1[wrong].max())),
        old_wrong_theta4=(float(branches.old_theta4[wrong].min()),
                          float(branches.old_theta4[wrong].max())),
        bottom_best_theta4=float(branches.reach_theta4[bottom].min()),
    )


def _switch_theta0(arm: ArmKinematics, branches: DescentBranches) -> float:
    """theta0 where the pre-grasp pose is topology 2's dead point (B, C, P aligned)."""
    g = arm.geometry
    changes = np.flatnonzero(np.diff(branches.branch) != 0)
    if changes.size == 0:
        return math.nan
    low, high = branches.pregrasp_theta1[changes[0]], branches.pregrasp_theta1[changes[0] + 1]

    def side(theta1: float) -> float:
        pose = arm.solve_lifting(theta1)
        points = arm.points(pose)
        return float(cross(points["P"] - points["B"], points["C"] - points["B"])) / g.l3

    while high - low > 1e-12:
        middle = 0.5 * (low + high)
        if np.sign(side(middle)) == np.sign(side(low)):
            low = middle
        else:
            high = middle
    return float(arm.solve_lifting(low).theta0)


def plot(path: Path, arm: ArmKinematics, branches: DescentBranches) -> None:
    """Write the figure to ``path`` (PNG, headless).

    theta4 (top) and theta1 (bottom) against theta0, over the whole descent (left) and near
    its bottom (right).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    g = arm.geometry
    deg = np.degrees
    theta0 = deg(branches.theta0)
    grasp_low, grasp_high = deg(arm.grasping_theta0_interval())
    switch = deg(_switch_theta0(arm, branches))
    no_grasp = ~np.isfinite(branches.grasp_interval[:, 0])
    fig, axes = plt.subplots(2, 2, figsize=(12.0, 8.0), sharex="col",
                             gridspec_kw={"width_ratios": (1.6, 1.0)})
    for column in (0, 1):
        top, bottom = axes[0, column], axes[1, column]
        for row, (sign, side, colour) in enumerate(((1, "left", "tab:orange"),
                                                     (-1, "right", "tab:blue"))):
            top.fill_between(theta0, deg(branches.reach_low[row]),
                             deg(branches.reach_high[row]), color=colour, alpha=0.18, lw=0,
                             label=f"theta4 that branch {sign:+d} reaches (C {side} of B->P)")
        for stop, name in ((g.theta4_left_stop, "left stop"),
                           (g.theta4_right_stop, "right stop")):
            top.axhline(deg(stop), color="0.3", lw=0.8, ls=":")
            top.annotate(name, (0.01, deg(stop) + 0.3), xycoords=("axes fraction", "data"),
                         fontsize=8, color="0.3")
        top.plot(theta0, deg(branches.old_theta4), color="tab:red", ls="--", lw=1.2,
                 label="fixed branch -1 at the pre-grasp theta1 (before the fix)")
        top.plot(theta0, deg(branches.reach_theta4), color="k", lw=1.5,
                 label="smallest theta4 the arm reaches from its pre-grasp pose")
        top.set_ylim(15.0, 45.0)
        bottom.plot(theta0, deg(branches.pregrasp_theta1), color="k", lw=1.2,
                    label="pre-grasp theta1 (descent, left stop)")
        bottom.plot(theta0, deg(branches.grasp_interval[:, 0]), color="tab:green", lw=1.8,
                    label="lock theta1 (right stop): the grasp interval's lower end")
        bottom.plot(theta0, deg(np.where(no_grasp, branches.reach_theta1, np.nan)),
                    color="k", ls=":", lw=1.5,
                    label="no grasp: theta1 where theta4 stops falling")
        bottom.plot(theta0, deg(branches.old_interval[:, 0]), color="tab:red", ls="--",
                    lw=1.0, label="fixed branch -1: ends of its longest arc between the stops")
        bottom.plot(theta0, deg(branches.old_interval[:, 1]), color="tab:red", ls="--", lw=1.0)
        bottom.set_xlabel("theta0 [deg] (held; the descent runs right to left)")
        for axis in (top, bottom):
            axis.axvspan(theta0.min(), grasp_low, color="0.88", zorder=0)
            axis.axvspan(grasp_high, theta0.max(), color="0.88", zorder=0)
            axis.axvline(switch, color="tab:purple", lw=0.8)
            axis.grid(alpha=0.3)
    axes[0, 0].set_ylabel("theta4 [deg]")
    axes[1, 0].set_ylabel("theta1 [deg]")
    axes[0, 0].set_xlim(theta0.min(), theta0.max())
    axes[0, 1].set_xlim(theta0.min(), switch + 2.5)
    axes[1, 1].set_ylim(230.0, 310.0)
    axes[0, 0].legend(loc="upper center", fontsize=7.5, framealpha=0.95)
    axes[1, 0].legend(loc="upper right", fontsize=7.5, framealpha=0.95)
    axes[0, 0].set_title(
        f"grasp (slider from left to right stop, theta1 falling) for theta0 in "
        f"[{grasp_low:.2f}, {grasp_high:.2f}] deg; grey: none", fontsize=9.5)
    axes[0, 1].set_title(f"bottom of the descent: B, C, P aligned at theta0 = {switch:.2f} deg",
                         fontsize=9.5)
    axes[0, 0].annotate("crank and coupler align\n(theta2 = 180 deg)\nbefore the right stop",
                        (grasp_high + 0.3, 17.0), fontsize=7.5)
    axes[0, 1].annotate("past topology 2's dead point:\ntheta4 falls only as theta1\nrises, "
                        "and not to the stop", (theta0.min() + 0.1, 17.0), fontsize=7.5)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> int:
    """Compute, print the quoted figures and write the PNG."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", type=Path, default=DOCS_FIGURE, help="PNG to write")
    parser.add_argument("--samples", type=int, default=601, help="pre-grasp poses")
    options = parser.parse_args(argv)
    arm = ArmKinematics(load_parameters().arm)
    branches = descent_branches(arm, options.samples)
    summary = summarise(arm, branches)
    deg = math.degrees
    print("grasp for theta0 in [{:.2f}, {:.2f}] deg (pre-grasp theta1 {:.2f} .. {:.2f} deg)"
          .format(*map(deg, summary.grasp_theta0 + summary.grasp_pregrasp_theta1)))
    print(f"on this grid of {options.samples} pre-grasp poses (theta1 {360 / THETA1_SAMPLES:.2f} "
          "deg apart in topology 2):")
    print("  fixed branch -1 gave another assembly for pre-grasp theta1 in [{:.2f}, {:.2f}] deg: "
          "theta4 = {:.2f} .. {:.2f} deg there, not the left stop"
          .format(*map(deg, summary.old_wrong_pregrasp_theta1 + summary.old_wrong_theta4)))
    print("  below the grasp range theta4 falls at best to "
          f"{deg(summary.bottom_best_theta4):.2f} deg")
    plot(options.output, arm, branches)
    print(f"wrote {options.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
