"""Run one or several nodes in this process: the ``main`` of every executable and of ``bringup``.

One place for what every executable must do the same way:

- ``rclpy.init`` inside the error handling: a command line rcl refuses (``--params-file`` of
  a missing file, ``-p name:=`` without a value) ends with exit code 2 and one line that names
  it, not a traceback.
- A refused parameter (:class:`~umlm_ros.nodes.errors.ConfigurationError`) ends with exit code
  2 and the one line that names the parameter and the allowed values.
- SIGINT and SIGTERM end with exit code 0. rclpy's own signal handlers would shut the context
  down at once, under threads that publish outside the executor (``hardware_sim``'s physics: a
  publish racing the shutdown crashed the process with SIGSEGV). So here a signal only raises
  KeyboardInterrupt in the main thread, and the ``finally`` clause destroys the nodes (which
  stops their threads) before it shuts rclpy down.
- Once every node is up, the parameter overrides that no node of the process declares are
  reported in one warning (:func:`~umlm_ros.nodes.parameters.report_unused_overrides`).
- Exit code 1 if a node reports a ``failure`` (``hardware_sim``'s physics thread).
"""

from __future__ import annotations

import gc
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from pathlib import Path

import rclpy
from rclpy.executors import (
    Executor,
    ExternalShutdownException,
    MultiThreadedExecutor,
    SingleThreadedExecutor,
)
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from umlm_ros.nodes.errors import ConfigurationError
from umlm_ros.nodes.parameters import report_unused_overrides

SIGNAL_POLL_S = 0.1  # how often the main thread looks at the signals and ``until``, s


def command_line_error(argv: Sequence[str]) -> str | None:
    """Return why rcl would refuse the ``--ros-args`` of ``argv``, in one line, or None.

    Checked before ``rclpy.init``, so that the common mistakes end in one line that names the
    argument (rcl itself logs "Failed to parse global arguments" and raises): a params file
    that is missing, unreadable, not YAML or not in the params-file format, and a ``-p``
    without ``NAME:=VALUE``. Anything else rcl refuses is caught after ``rclpy.init``.
    """
    import yaml

    inside = False
    items = list(argv)
    for index, item in enumerate(items):
        if item == "--ros-args":
            inside = True
            continue
        if item == "--":
            inside = False
            continue
        if not inside:
            continue
        value = items[index + 1] if index + 1 < len(items) else None
        if item == "--params-file":
            if value is None:
                return "--params-file needs a file"
            try:
                document = yaml.safe_load(Path(value).read_text())
            except OSError as error:
                return f"--params-file {value}: {error.strerror or error}"
            except yaml.YAMLError as error:
                return f"--params-file {value}: not YAML ({str(error).splitlines()[0]})"
            if not isinstance(document, dict) or not all(
                    isinstance(entry, dict) and "ros__parameters" in entry
                    for entry in document.values()):
                return (f"--params-file {value}: not a ROS 2 params file (every entry needs "
                        "'ros__parameters')")
        elif item in ("-p", "--param"):
            name, separator, text = (value or "").partition(":=")
            if not (name and separator and text.strip()):
                return f"{item} {value or ''}: expected NAME:=VALUE".replace("  ", " ")
    return None


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


EXECUTORS = ("per-node", "single", "multi")
"""How :func:`run_nodes` spins several nodes (see there)."""


def run_nodes(
    args: Sequence[str] | None,
    factories: Sequence[Callable[[], Node]],
    process_name: str,
    *,
    executor: str = "per-node",
    until: Callable[[], int | None] | None = None,
) -> int:
    """Create the nodes, spin them until SIGINT or SIGTERM, and return the exit code.

    Parameters
    ----------
    args : sequence of str, optional
        The command line (``sys.argv`` when None), with its ``--ros-args``.
    factories : sequence of callables
        Each makes one node (on the default context). A node with a ``start()`` method is
        started once all are made, and stopped by ``destroy_node``.
    process_name : str
        The logger name of the process's own messages.
    executor : str
        ``per-node`` (default): each node on a SingleThreadedExecutor of its own, on a thread
        of its own, so a node that computes for a while (the planner) delays only itself, and
        each node's callbacks stay mutually exclusive. ``single``: one SingleThreadedExecutor
        for all. ``multi``: one MultiThreadedExecutor. ``bench/pipeline.py`` compares them
        (docs/interfaces.md, ``bringup``): flat out, ``single`` and ``multi`` starve the
        estimator (it skips about half of the samples), and ``multi`` left the simulator
        anywhere between 0.3x and 2.6x real time; ``per-node`` answers every sample at 80 %
        of its flat-out factor.
    until : callable, optional
        Checked between waits; once it returns an exit code, the process ends with it (a tool
        that runs the nodes for one job, like ``loading_cycle``).
    """
    if executor not in EXECUTORS:
        raise ValueError(f"executor = {executor!r} is not one of {', '.join(EXECUTORS)}")
    refused = command_line_error(sys.argv if args is None else args)
    if refused is not None:
        print(f"[FATAL] [{process_name}]: cannot start: {refused}", file=sys.stderr)
        return 2
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as error:  # noqa: BLE001 - rcl refused the command line
        first = str(error).split(", at ")[0]
        print(f"[FATAL] [{process_name}]: cannot start: {first}", file=sys.stderr)
        return 2
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)
    logger = rclpy.logging.get_logger(process_name)
    nodes: list[Node] = []
    code = 0
    executors: list[Executor] = []
    spinners: list[threading.Thread] = []
    failure: list[BaseException] = []

    def spin(each: Executor) -> None:
        try:
            each.spin()
        except ExternalShutdownException:
            pass
        except BaseException as error:  # noqa: BLE001 - reported by the main thread
            failure.append(error)

    try:
        for factory in factories:
            nodes.append(factory())
        report_unused_overrides(nodes, logger)
        if executor == "per-node":
            groups = [[node] for node in nodes]
        else:
            groups = [nodes]
        for group in groups:
            each = MultiThreadedExecutor() if executor == "multi" else SingleThreadedExecutor()
            for node in group:
                each.add_node(node)
            executors.append(each)
        for node in nodes:
            start = getattr(node, "start", None)
            if callable(start):
                start()
        # The executors spin on threads of their own; the main thread keeps the signals (a
        # signal handler runs only there) and checks ``until``.
        for index, each in enumerate(executors):
            thread = threading.Thread(target=spin, args=(each,), daemon=True,
                                      name=f"{process_name}_executor_{index}")
            thread.start()
            spinners.append(thread)
        while rclpy.ok() and all(thread.is_alive() for thread in spinners):
            spinners[0].join(SIGNAL_POLL_S)
            if until is not None:
                done = until()
                if done is not None:
                    code = done
                    break
        if failure:
            logger.fatal(f"an executor failed: {failure[0]!r}")
            code = 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ConfigurationError as error:
        logger.fatal(str(error))
        code = 2
    finally:
        # On the way out for good: a second signal must not cut a recorder's drain or the
        # closing of its bag short (the shutdown below is bounded: drain 10 s, joins 2 s).
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        for each in executors:
            each.shutdown(timeout_sec=1.0)
        for thread in spinners:
            thread.join(2.0)
        for node in reversed(nodes):
            # A node that keeps messages queued (bag_recorder) writes them now, after the
            # nodes made after it (the publishers, in bringup) are gone.
            drain = getattr(node, "drain", None)
            if callable(drain):
                drain()
            node.destroy_node()
            if getattr(node, "failure", None) is not None:
                code = 1
            on_exit = getattr(node, "on_exit", None)
            if callable(on_exit):
                on_exit()
        rclpy.try_shutdown()
        # Free the executors and nodes now, while the interpreter is whole. Their callbacks
        # hold them in reference cycles, which otherwise the interpreter's finalization frees:
        # with an executor spun on a thread, that ended about one run in five in
        # "terminate called without an active exception" (SIGABRT) under traffic.
        executors.clear()
        spinners.clear()
        nodes.clear()
        gc.collect()
    return code
