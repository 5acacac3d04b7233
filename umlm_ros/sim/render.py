"""Render offscreen PNG snapshots of a loading cycle's phases (no display needed).

``ros2 run umlm_ros render_cycle`` (or ``python -m umlm_ros.sim.render``) runs the cycle of
:mod:`umlm_ros.sim.cycle` and writes one PNG with a snapshot at the end of each phase: the
pre-grasp pose, the slider half-way, the slider locked, and the lifted object. MuJoCo renders
through EGL by default (``MUJOCO_GL=egl``); set ``MUJOCO_GL=osmesa`` on a machine with
libosmesa6 and no EGL.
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

from umlm_ros.model import ModelError, load_parameters  # noqa: E402
from umlm_ros.model.phases import Phase  # noqa: E402
from umlm_ros.sim.cycle import CycleCommands, run_loading_cycle  # noqa: E402
from umlm_ros.sim.objects import OBJECT_NAMES  # noqa: E402
from umlm_ros.sim.scene import UMLMScene  # noqa: E402

SNAPSHOTS = ("pre-grasp", "closing", "slider locked", "lifted")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="render_cycle", description="Render PNG snapshots of a simulated loading cycle."
    )
    parser.add_argument("--object", default="sphere", choices=OBJECT_NAMES,
                        help="grasped object (default: sphere)")
    parser.add_argument("--params-file", type=Path, action="append", default=None,
                        help="ROS 2 params file(s), may be repeated "
                             "(default: the packaged config/umlm.yaml)")
    parser.add_argument("--gripper-group", default=None, help="gripper group (A, B, ...)")
    parser.add_argument("--output", type=Path, default=Path("build/cycle.png"),
                        help="PNG to write (default: build/cycle.png)")
    parser.add_argument("--width", type=int, default=400, help="width of one snapshot, px")
    parser.add_argument("--height", type=int, default=300, help="height of one snapshot, px")
    return parser


def _camera(lookat: np.ndarray, azimuth: float) -> mujoco.MjvCamera:
    camera = mujoco.MjvCamera()
    camera.lookat[:] = lookat
    camera.distance = 0.8
    camera.azimuth = azimuth
    camera.elevation = -12.0
    return camera


def render_cycle(
    scene: UMLMScene, width: int = 400, height: int = 300, commands: CycleCommands | None = None
) -> tuple[list[np.ndarray], list[str]]:
    """Run the cycle on ``scene``; return one RGB image per snapshot and its caption."""
    images: list[np.ndarray] = []
    captions: list[str] = []
    renderer = mujoco.Renderer(scene.model, height, width)
    stroke = float(scene.model.jnt_range[scene.model.joint("slider_joint").id][1])
    state = {"phase": Phase.DESCEND, "closing": False, "locked": False}

    def snap(caption: str) -> None:
        lookat = 0.5 * (scene.data.body("palm").xpos + scene.data.body("object").xpos)
        renderer.update_scene(scene.data, _camera(lookat, 135.0))
        images.append(renderer.render().copy())
        q = scene.joint_positions()
        captions.append(f"{caption}: theta1 {np.degrees(q['theta1']):.0f} deg, "
                        f"slider {round(q['slider'] * 1e3):d} mm")

    def on_sample(_: UMLMScene, phase: Phase) -> None:
        slider = scene.joint_positions()["slider"]
        if state["phase"] is Phase.DESCEND and phase is not Phase.DESCEND:
            snap(SNAPSHOTS[0])
        if not state["closing"] and slider > 0.5 * stroke:
            state["closing"] = True
            snap(SNAPSHOTS[1])
        if not state["locked"] and slider > stroke - 0.5e-3:
            state["locked"] = True
            snap(SNAPSHOTS[2])
        state["phase"] = phase

    try:
        run_loading_cycle(scene, commands, on_sample=on_sample)
        snap(SNAPSHOTS[3])
    finally:
        renderer.close()
    return images, captions


def main(args: Sequence[str] | None = None) -> int:
    """Render the snapshots; return the process exit code."""
    options = _parser().parse_args(args)
    try:
        params = load_parameters(options.params_file, options.gripper_group)
        scene = UMLMScene.from_parameters(params, object_name=options.object)
        images, captions = render_cycle(scene, options.width, options.height)
    except (ModelError, ValueError) as error:
        print(f"render_cycle: {error}", file=sys.stderr)
        return 2
    except mujoco.FatalError as error:
        print(f"render_cycle: MuJoCo cannot render offscreen ({error}); try MUJOCO_GL=osmesa",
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
