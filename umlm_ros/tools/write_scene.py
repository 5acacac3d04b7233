"""Write the UMLM's MuJoCo scene (MJCF) for the viewer: ``ros2 run umlm_ros write_scene``.

``python -m umlm_ros.tools.write_scene --output build/umlm_scene.xml [--object prism]`` writes
the text of :func:`umlm_ros.sim.mjcf.build_mjcf` (``MjSpec.to_xml``, 6 significant digits) for
``python -m mujoco.viewer --mjcf=build/umlm_scene.xml``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from umlm_ros.model import ModelError
from umlm_ros.sim.mjcf import build_mjcf
from umlm_ros.sim.objects import OBJECT_NAMES
from umlm_ros.sim.scene_options import SceneOptions
from umlm_ros.tools.cli import add_params_arguments, parameters_from_arguments

PROG = "write_scene"


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Write the UMLM MuJoCo scene (MJCF) generated from the parameters.",
    )
    parser.add_argument("--output", type=Path, default=Path("build/umlm_scene.xml"),
                        help="MJCF file to write (default: build/umlm_scene.xml)")
    add_params_arguments(parser)
    parser.add_argument("--object", default="sphere", choices=OBJECT_NAMES,
                        help="grasped object (default: sphere)")
    parser.add_argument("--object-pos", type=float, nargs=3, default=None,
                        metavar=("X", "Y", "Z"),
                        help="position of the object's centre in the world, m")
    parser.add_argument("--support-height", type=float, default=None,
                        help="pedestal height under the object, m (default: the height that "
                             "puts the object at the grasp centre; 0: none)")
    parser.add_argument("--slider-preload", type=float, default=SceneOptions.slider_preload,
                        help="slider spring preload at the left stop, N")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Write the scene; return the exit code (0 written, 2 bad arguments or parameters)."""
    args = _parser().parse_args(argv)
    try:
        params = parameters_from_arguments(args)
        xml = build_mjcf(
            params,
            object_name=args.object,
            object_pos=None if args.object_pos is None else tuple(args.object_pos),
            support_height=args.support_height,
            slider_preload=args.slider_preload,
        )
    except (ModelError, ValueError) as error:
        print(f"{PROG}: {error}", file=sys.stderr)
        return 2
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(xml, encoding="utf-8")
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
