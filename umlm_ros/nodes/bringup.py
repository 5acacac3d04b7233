"""The whole suite in one process: ``ros2 run umlm_ros bringup [--no-sim ...] [--ros-args ...]``.

Composes ``hardware_sim``, ``vehicle_arm_planner``, ``force_estimator``, ``phase_manager`` and
``markers`` (the 3-D view for RViz and Foxglove) in one process, as rclcpp's component
containers do for C++. By default each node spins on a SingleThreadedExecutor of its own, on a
thread of its own: a node that computes for a while
(the planner, up to a second) delays only itself, and each node's callbacks stay mutually
exclusive, as a MultiThreadedExecutor with one mutually exclusive callback group per node would
have them. rclpy's MultiThreadedExecutor itself (``--executor multi``) is the least
predictable: flat out it left the simulator anywhere between 0.3x and 2.6x real time, with the
machine's other load, and the estimator skipping half of the samples (``bench/pipeline.py``,
docs/interfaces.md). Every node also runs alone (``ros2 run umlm_ros NAME``) and separate
processes interoperate over the same topics.

The ``--ros-args`` reach every node of the process: ``-p object:=cylinder`` and a params file's
``/**`` entry set the parameter on each node that declares it, ``-p use_sim_time:=true``
makes every node but the simulator follow ``/clock`` (the simulator is the clock), and
``-r __ns:=/other`` moves the whole suite. ``--record`` adds ``bag_recorder`` (every topic of
the suite into ``bags/<start time>``). A flag leaves a node out, so hardware (a motor driver
behind the same topics) or a simulator on another host can replace ``hardware_sim``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from rclpy.node import Node
from rclpy.utilities import remove_ros_args

from umlm_ros.nodes.bag_recorder import BagRecorder
from umlm_ros.nodes.force_estimator import ForceEstimator
from umlm_ros.nodes.hardware_sim import HardwareSim
from umlm_ros.nodes.launching import EXECUTORS, run_nodes
from umlm_ros.nodes.markers import Markers
from umlm_ros.nodes.phase_manager import PhaseManager
from umlm_ros.nodes.vehicle_arm_planner import VehicleArmPlannerNode

PROCESS_NAME = "bringup"

SUITE: dict[str, tuple[str, Callable[[], Node]]] = {
    "sim": ("hardware_sim", lambda: HardwareSim(autostart=False)),
    "planner": ("vehicle_arm_planner", VehicleArmPlannerNode),
    "estimator": ("force_estimator", ForceEstimator),
    "phase-manager": ("phase_manager", PhaseManager),
    "markers": ("markers", Markers),
}
"""The composed nodes by flag (``--no-sim`` ...): executable name and factory."""

RECORDER: tuple[str, Callable[[], Node]] = ("bag_recorder", BagRecorder)
"""Added by ``--record``, first, so that it subscribes as early as it can."""


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="bringup",
        description="Run the umlm_ros node suite composed in one process. ROS arguments "
                    "follow --ros-args and reach every node.",
    )
    for flag, (name, _) in SUITE.items():
        parser.add_argument(f"--no-{flag}", action="store_true",
                            help=f"leave {name} out (to run it elsewhere" + (
                                ", or hardware behind its topics)" if flag == "sim" else ")"))
    parser.add_argument("--record", action="store_true",
                        help="add bag_recorder: the suite's topics to a rosbag2 directory "
                             "(bags/<start time> unless -p output_dir:=, bag_name:=)")
    parser.add_argument("--executor", choices=EXECUTORS, default="per-node",
                        help="per-node (default): a SingleThreadedExecutor and a thread per "
                             "node; single: one SingleThreadedExecutor; multi: one "
                             "MultiThreadedExecutor (much slower in rclpy: docs/interfaces.md)")
    return parser


def selected(options: argparse.Namespace) -> list[tuple[str, Callable[[], Node]]]:
    """Return the (name, factory) of each node the flags keep, in start order."""
    kept = [entry for flag, entry in SUITE.items()
            if not getattr(options, f"no_{flag.replace('-', '_')}")]
    return [RECORDER, *kept] if getattr(options, "record", False) else kept


def main(args: Sequence[str] | None = None) -> int:
    """Run the selected nodes until SIGINT or SIGTERM; 0 then, 2 for refused arguments."""
    argv = list(sys.argv if args is None else ["bringup", *args])
    options = _parser().parse_args(remove_ros_args(argv)[1:])
    nodes = selected(options)
    if not nodes:
        print("bringup: every node is left out; nothing to run", file=sys.stderr)
        return 2
    return run_nodes(argv, [factory for _, factory in nodes], PROCESS_NAME,
                     executor=options.executor)


if __name__ == "__main__":
    sys.exit(main())
