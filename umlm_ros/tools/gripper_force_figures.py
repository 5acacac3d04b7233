"""Plot the contact forces f1, f2 over the contact locations (d2, d3): the paper's Figs. 11-12.

``ros2 run umlm_ros gripper_force_figures`` writes ``fig11_f1.png`` and ``fig12_f2.png``:
each shows our force model (transmission through the finger loops) beside the paper's printed
closed form, for one gripper group at the PSO pose (alpha2 = alpha3 = 45 deg, tau1 = 1 N m,
d1 at the middle of the proximal phalanx).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from umlm_ros.model import FingerKinematics, ModelError
from umlm_ros.model.gripper_design import PAPER_TAU1
from umlm_ros.model.kinetostatics import contact_forces, contact_jacobian, spring_torques
from umlm_ros.model.paper_printed import contact_forces_as_printed
from umlm_ros.tools.cli import add_params_arguments, parameters_from_arguments


def force_maps(params, angle: float, tau1: float, samples: int = 41):
    """Return d2, d3 grids (m) and the forces (ours, printed), each (samples, samples, 3)."""
    f, g = params.finger, params.group
    d2 = np.linspace(0.1, 0.9, samples) * f.l19
    d3 = np.linspace(0.1, 0.9, samples) * f.l20
    grid2, grid3 = np.meshgrid(d2, d3, indexing="ij")
    d = np.stack([np.full_like(grid2, 0.5 * f.l18), grid2, grid3], axis=-1)
    finger = FingerKinematics(f, g)
    transmission = finger.transmission_matrix(finger.solve(angle, angle))
    tau2, tau3 = spring_torques(angle, angle, g.k1, g.k2, g.tau_s1, g.tau_s2)
    jacobian = contact_jacobian(angle, angle, d, f.l18, f.l19)
    ours = contact_forces(jacobian, np.broadcast_to(transmission, jacobian.shape),
                          np.array([tau1, tau2, tau3]))
    printed = contact_forces_as_printed(tau1, tau2, tau3, angle, angle, d, f.l18, f.l19)
    return grid2, grid3, ours, printed


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="gripper_force_figures",
        description="Plot f1 and f2 over (d2, d3): our model beside the printed formula.",
    )
    add_params_arguments(parser)
    parser.add_argument("--angle", type=float, default=45.0, help="alpha2 = alpha3, deg")
    parser.add_argument("--output-dir", type=Path, default=Path("build/figures"))
    return parser


def main(args: Sequence[str] | None = None) -> int:
    """Write the two figures; return the process exit code."""
    options = _parser().parse_args(args)
    try:
        params = parameters_from_arguments(options)
        grid2, grid3, ours, printed = force_maps(params, math.radians(options.angle), PAPER_TAU1)
    except ModelError as error:
        print(f"gripper_force_figures: {error}", file=sys.stderr)
        return 2
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    options.output_dir.mkdir(parents=True, exist_ok=True)
    for index, figure_name in ((0, "fig11_f1"), (1, "fig12_f2")):
        fig, axes = plt.subplots(1, 2, figsize=(10, 4.2), sharey=True)
        for axis, forces, title in ((axes[0], ours, "our model (loops, closing +)"),
                                    (axes[1], printed, "paper's printed formula (its signs)")):
            levels = 20
            filled = axis.contourf(grid2 * 1e3, grid3 * 1e3, forces[..., index], levels=levels,
                                   cmap="viridis")
            axis.contour(grid2 * 1e3, grid3 * 1e3, forces[..., index], levels=[0.0],
                         colors="white", linewidths=1.2)
            fig.colorbar(filled, ax=axis, label=f"f{index + 1} [N]")
            axis.set_title(title, fontsize=10)
            axis.set_xlabel("d2 [mm]")
        axes[0].set_ylabel("d3 [mm]")
        fig.suptitle(f"f{index + 1} over (d2, d3), group {params.gripper_group}, "
                     f"alpha2 = alpha3 = {options.angle:g} deg, tau1 = {PAPER_TAU1:g} N m "
                     f"(white: f = 0)", fontsize=10)
        fig.tight_layout()
        path = options.output_dir / f"{figure_name}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
