"""Render offscreen PNG snapshots of a loading cycle's phases (no display needed).

:func:`render_cycle` runs the cycle of :mod:`umlm_ros.sim.cycle` and returns a snapshot at the
end of each phase: the pre-grasp pose, the slider half-way, the slider locked, and the lifted
object (``ros2 run umlm_ros render_cycle``, :mod:`umlm_ros.tools.render_cycle`, writes them to
one PNG). MuJoCo renders through EGL by default (``MUJOCO_GL=egl``); set ``MUJOCO_GL=osmesa``
on a machine with libosmesa6 and no EGL.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from umlm_ros.model.phases import Phase  # noqa: E402
from umlm_ros.sim.cycle import CycleCommands, run_loading_cycle  # noqa: E402
from umlm_ros.sim.scene import UMLMScene  # noqa: E402

SNAPSHOTS = ("pre-grasp", "closing", "slider locked", "lifted")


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
