"""Print and plot the UMLM's kinematics over one loading cycle (the paper's Fig. 3b).

``ros2 run umlm_ros kinematics_report`` (or ``python -m umlm_ros.tools.kinematics_report``)
solves the arm over descend (topology 1), grasp (topology 2) and lift (topology 1, slider
locked), prints theta1 -> theta0, theta4, slider travel, pusher height and the free finger
angle, and writes ``fig3b_angles.png`` and ``cycle.csv`` to the output directory.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from umlm_ros.model import (
    CycleSweep,
    ModelError,
    UMLMKinematics,
    loading_cycle_sweep,
)
from umlm_ros.model.parameters import flatten, spec_of
from umlm_ros.tools.cli import add_params_arguments, parameters_from_arguments


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="kinematics_report",
        description="Solve the UMLM's kinematics over a loading cycle and plot Fig. 3b.",
    )
    add_params_arguments(parser)
    parser.add_argument("--output-dir", type=Path, default=Path("build/report"),
                        help="where the PNG and CSV go (default: build/report)")
    parser.add_argument("--theta1-home", type=float, default=60.0,
                        help="motor angle of the start pose, deg (default 60)")
    parser.add_argument("--theta1-pregrasp", type=float, default=153.8,
                        help="motor angle of the pre-grasp pose, deg (default 153.8)")
    parser.add_argument("--theta1-lift", type=float, default=90.0,
                        help="motor angle at the end of the lift, deg (default 90)")
    parser.add_argument("--motor-speed", type=float, default=0.5,
                        help="constant motor speed |omega1|, rad/s (default 0.5)")
    parser.add_argument("--rows", type=int, default=6, help="table rows per phase (default 6)")
    parser.add_argument("--no-plot", action="store_true", help="skip the PNG")
    return parser


def _deg(value: float) -> str:
    return f"{math.degrees(value):8.2f}"


def _print_assumptions(kin: UMLMKinematics) -> None:
    print("Assumed values (the paper gives none; docs/model.md says why):")
    flat = flatten(kin.params)
    classes = {
        "arm": type(kin.params.arm),
        "gripper_input": type(kin.params.gripper_input),
        "finger": type(kin.params.finger),
    }
    for name, value in flat.items():
        section, _, field = name.partition(".")
        if section not in classes:
            continue
        spec = spec_of(classes[section], field)
        if not spec.source.startswith("assumption"):
            continue
        shown = f"{math.degrees(value):.2f} deg" if spec.unit == "rad" else f"{value * 1e3:.1f} mm"
        print(f"  {name:34s} {shown:>12s}  {spec.description}")
    print(f"  {'finger.l25 (Eq. 26, derived)':34s} {kin.finger.l25 * 1e3:9.1f} mm")


def _print_table(kin: UMLMKinematics, sweep: CycleSweep, rows: int) -> None:
    header = (
        f"{'phase':8s} {'t [s]':>6s} {'theta1':>8s} {'theta0':>8s} {'theta4':>8s} "
        f"{'slider':>8s} {'h':>7s} {'alpha1':>8s}"
    )
    print("\nLoading cycle at constant motor speed (angles in deg, lengths in mm):")
    print(header)
    print("-" * len(header))
    pusher_h = kin.gripper_input.solve(sweep.slider_travel).h
    for phase, name in enumerate(CycleSweep.PHASE_NAMES):
        indices = np.flatnonzero(sweep.phase == phase)
        for i in indices[np.linspace(0, indices.size - 1, rows).round().astype(int)]:
            print(
                f"{name:8s} {sweep.time[i]:6.2f} {_deg(sweep.theta1[i])} {_deg(sweep.theta0[i])} "
                f"{_deg(sweep.theta4[i])} {sweep.slider_travel[i] * 1e3:8.2f} "
                f"{pusher_h[i] * 1e3:7.2f} {_deg(sweep.alpha1_free[i])}"
            )


def _write_csv(path: Path, kin: UMLMKinematics, sweep: CycleSweep) -> None:
    pusher_h = kin.gripper_input.solve(sweep.slider_travel).h
    columns = np.column_stack([
        sweep.time, sweep.phase, sweep.theta1, sweep.theta0, sweep.theta4, sweep.slider_travel,
        pusher_h, sweep.alpha1_free,
    ])
    header = "time_s,phase,theta1_rad,theta0_rad,theta4_rad,slider_travel_m,h_m,alpha1_free_rad"
    np.savetxt(path, columns, delimiter=",", header=header, comments="", fmt="%.9g")


def _plot(path: Path, sweep: CycleSweep) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    for values, label in (
        (sweep.theta1, r"$\Delta\theta_1$ (motor)"),
        (sweep.theta0, r"$\Delta\theta_0$ (arm)"),
        (sweep.theta4, r"$\Delta\theta_4$ (slider link)"),
    ):
        top.plot(sweep.time, np.degrees(values - values[0]), label=label)
    bottom.plot(sweep.time, sweep.slider_travel * 1e3, color="tab:purple", label="slider travel")
    twin = bottom.twinx()
    twin.plot(sweep.time, np.degrees(sweep.alpha1_free), color="tab:gray", linestyle="--",
              label=r"$\alpha_1$ (free finger)")
    for axis in (top, bottom):
        for phase in (1, 2):
            start = sweep.time[np.flatnonzero(sweep.phase == phase)[0]]
            axis.axvline(start, color="black", linewidth=0.6, linestyle=":")
    names = ("i descend", "ii-iv grasp", "v lift")
    for phase, name in enumerate(names):
        times = sweep.time[sweep.phase == phase]
        top.text(times.mean(), 0.97, name, transform=top.get_xaxis_transform(), ha="center",
                 va="top", fontsize=9)
    top.set_ylabel("angle change [deg]")
    top.set_title("UMLM loading cycle (cf. paper Fig. 3b)")
    top.legend(loc="lower left", fontsize=8)
    top.grid(alpha=0.3)
    bottom.set_ylabel("slider travel [mm]")
    twin.set_ylabel(r"$\alpha_1$ [deg]")
    bottom.set_xlabel("time at constant motor speed [s]")
    bottom.grid(alpha=0.3)
    lines = bottom.get_lines()[:1] + twin.get_lines()
    bottom.legend(lines, [line.get_label() for line in lines], loc="center left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(args: Sequence[str] | None = None) -> int:
    """Run the report; return the process exit code (2 on a model error)."""
    options = _parser().parse_args(args)
    try:
        params = parameters_from_arguments(options)
        kin = UMLMKinematics(params)
        sweep = loading_cycle_sweep(
            kin,
            math.radians(options.theta1_home),
            math.radians(options.theta1_pregrasp),
            math.radians(options.theta1_lift),
            motor_speed=options.motor_speed,
        )
    except ModelError as error:
        print(f"kinematics_report: {error}", file=sys.stderr)
        return 2
    arm = kin.arm
    theta0_grasp = float(sweep.theta0[sweep.phase == 1][0])
    lift_low, lift_high = arm.lifting_interval()
    grasp_low, grasp_high = arm.grasping_interval(theta0_grasp)
    print(f"UMLM kinematics, gripper group {params.gripper_group}")
    _print_assumptions(kin)
    print("\nReachable ranges:")
    print(f"  topology 1 (slider at left stop): theta1 in [{_deg(lift_low)}, {_deg(lift_high)}]"
          " deg")
    print(f"  topology 2 at theta0 = {math.degrees(theta0_grasp):.2f} deg: theta1 in "
          f"[{_deg(grasp_low)}, {_deg(grasp_high)}] deg")
    print(f"  slider stroke {arm.slider_stroke * 1e3:.2f} mm between theta4 = "
          f"{math.degrees(params.arm.theta4_left_stop):.1f} and "
          f"{math.degrees(params.arm.theta4_right_stop):.1f} deg "
          f"(toggle at {math.degrees(arm.slider_toggle_theta4):.2f} deg)")
    state = kin.grasp(np.array([grasp_high, grasp_low]), theta0_grasp)
    ratio = kin.grasp_input_ratio(state)
    print(f"  finger input ratio d theta9 / d theta1: {ratio[0]:.2f} (open) .. "
          f"{ratio[1]:.2f} (closed)")
    _print_table(kin, sweep, options.rows)
    options.output_dir.mkdir(parents=True, exist_ok=True)
    csv_path = options.output_dir / "cycle.csv"
    _write_csv(csv_path, kin, sweep)
    print(f"\nwrote {csv_path}")
    if not options.no_plot:
        png_path = options.output_dir / "fig3b_angles.png"
        _plot(png_path, sweep)
        print(f"wrote {png_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
