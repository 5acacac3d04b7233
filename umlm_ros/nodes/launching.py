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

import signal
import sys
from collections.abc import Callable, Sequence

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

SIGNAL_POLL_S = 0.1  # longest executor wait, so that a signal is seen in time, s


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def run_nodes(
    args: Sequence[str] | None,
    factories: Sequence[Callable[[], Node]],
    process_name: str,
    *,
    multithreaded: bool = False,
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
    multithreaded : bool
        Spin on a MultiThreadedExecutor (each node's callbacks stay mutually exclusive in its
        default callback group), else on a SingleThreadedExecutor.
    """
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
    executor: Executor | None = None
    try:
        for factory in factories:
            nodes.append(factory())
        report_unused_overrides(nodes, logger)
        executor = MultiThreadedExecutor() if multithreaded else SingleThreadedExecutor()
        for node in nodes:
            executor.add_node(node)
        for node in nodes:
            start = getattr(node, "start", None)
            if callable(start):
                start()
        while rclpy.ok():
            executor.spin_once(timeout_sec=SIGNAL_POLL_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ConfigurationError as error:
        logger.fatal(str(error))
        code = 2
    finally:
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
        for node in reversed(nodes):
            node.destroy_node()
            if getattr(node, "failure", None) is not None:
                code = 1
            on_exit = getattr(node, "on_exit", None)
            if callable(on_exit):
                on_exit()
        rclpy.try_shutdown()
    return code
