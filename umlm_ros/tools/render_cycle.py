"""Render the simulated loading cycle to one PNG: ``ros2 run umlm_ros render_cycle``.

Runs :func:`umlm_ros.sim.render.render_cycle` (offscreen; EGL by default, ``MUJOCO_GL=osmesa``
where there is no EGL) and writes its four snapshots side by side.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported

import argparse  # noqa: E402
import sys  # noqa: E402
from collections.abc import Sequence  # noqa: E402
from pathlib import Path  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from umlm_ros.model import ModelError  # noqa: E402
from umlm_ros.sim.objects import OBJECT_NAMES  # noqa: E402
from umlm_ros.sim.render import render_cycle  # noqa: E402
from umlm_ros.sim.scene import UMLMScene  # noqa: E402
from umlm_ros.tools.cli import add_params_arguments, parameters_from_arguments  # noqa: E402

PROG = "render_cycle"


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROG, description="Render PNG snapshots of a simulated loading cycle."
    )
    parser.add_argument("--object", default="sphere", choices=OBJECT_NAMES,
                        help="grasped object (default: sphere)")
    add_params_arguments(parser)
    parser.add_argument("--output", type=Path, default=Path("build/cycle.png"),
                        help="PNG to write (default: build/cycle.png)")
    parser.add_argument("--width", type=int, default=400, help="width of one snapshot, px")
    parser.add_argument("--height", type=int, default=300, help="height of one snapshot, px")
    return parser


def main(args: Sequence[str] | None = None) -> int:
    """Render the snapshots; return the process exit code."""
    options = _parser().parse_args(args)
    try:
        params = parameters_from_arguments(options)
        scene = UMLMScene.from_parameters(params, object_name=options.object)
        images, captions = render_cycle(scene, options.width, options.height)
    except (ModelError, ValueError) as error:
        print(f"{PROG}: {error}", file=sys.stderr)
        return 2
    except mujoco.FatalError as error:
        print(f"{PROG}: MuJoCo cannot render offscreen ({error}); try MUJOCO_GL=osmesa",
              file=sys.stderr)
        return 1
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(images), figsize=(3.2 * len(images), 2.8))
    for axis, image, caption in zip(np.atleast_1d(axes), images, captions, strict=True):
        axis.imshow(image)
        axis.set_title(caption, fontsize=7)
        axis.axis("off")
    fig.suptitle(f"Simulated loading cycle, {options.object}", fontsize=9)
    fig.tight_layout()
    options.output.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(options.output, dpi=110)
    plt.close(fig)
    print(f"wrote {options.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
