"""Benchmark: what a node pays per message, handed over by rclpy's executor or taken in batches.

The composed suite's situation, one node of it: ``--topics`` topics (8: ``phase_manager``'s
inputs) at ``--rate`` Hz each (100: the simulator's), published by a child process, heard by
a node with ``--publishers`` publishers of its own (6) and rclpy's default parameter services.
The node is spun by a ``SingleThreadedExecutor`` in another child process, one way per run:

* ``executor`` (the baseline): ``create_subscription`` and ``create_publisher`` as they come,
  one message per wake-up, rclpy's default QoS event handlers on every entity;
* ``no event handlers``: the same without those handlers (the ``bag_recorder``'s
  subscriptions, ``create_quiet_publisher``);
* ``batch, one topic wakes``: :class:`~umlm_ros.nodes.wakeups.SubscriptionBatch`, one topic
  waking the node and the rest taken with it (``phase_manager``: the joint states wake it);
* ``batch, polled 0.1 s``: every topic taken by a 10 Hz timer (``markers``).

Printed per way: messages heard (all of them, or the count says what was lost), executor
wake-ups, and CPU time per message with the ratio against the baseline: of the thread that
spins the node (rclpy's Python and the callbacks, which only count: the GIL's share, what the
composed suite runs short of) with its share of one core, and of the whole process (the
middleware's threads too). One run, one machine: read the ratios. Every child runs in a
random ``ROS_DOMAIN_ID`` on this host only. Run: ``python bench/wakeups.py`` or
``make bench``.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import subprocess
import sys
import time
from pathlib import Path

WAYS = ("executor", "no event handlers", "batch, one topic wakes", "batch, polled 0.1 s")
POLL_PERIOD_S = 0.1
DEPTH = 100


def talk(topics: int, rate: float, duration: float) -> None:
    """Publish ``topics`` String topics at ``rate`` Hz each for ``duration`` s (a child)."""
    import signal

    import rclpy
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions
    from std_msgs.msg import String

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(True))
    node = Node("wakeups_bench_talker")
    publishers = [node.create_publisher(String, f"topic_{index}", DEPTH)
                  for index in range(topics)]
    message = String(data="x" * 64)
    period = 1.0 / rate
    start = time.monotonic()
    tick = 0
    while time.monotonic() - start < duration and not stop:
        for publisher in publishers:  # one burst per period, as the simulator publishes
            publisher.publish(message)
        tick += 1
        time.sleep(max(0.0, start + tick * period - time.monotonic()))
    node.destroy_node()
    rclpy.try_shutdown()


def listen(way: str, topics: int, publishers: int, duration: float) -> dict:
    """Hear the topics one way for ``duration`` s once the first arrives (a child)."""
    import rclpy
    from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from std_msgs.msg import String

    from umlm_ros.nodes.wakeups import SubscriptionBatch, create_quiet_publisher

    rclpy.init()
    node = Node("wakeups_bench_listener")
    heard = [0]
    wakeups = [0]

    def on_message(message: String) -> None:
        heard[0] += 1

    names = [f"topic_{index}" for index in range(topics)]
    batch = None
    if way in ("executor", "no event handlers"):
        def counted(message: String) -> None:  # one message per callback, as handed over
            wakeups[0] += 1
            on_message(message)

        quiet = way == "no event handlers"
        sub_events = {"event_callbacks": SubscriptionEventCallbacks(
            use_default_callbacks=False)} if quiet else {}
        pub_events = {"event_callbacks": PublisherEventCallbacks(
            use_default_callbacks=False)} if quiet else {}
        for name in names:
            node.create_subscription(String, name, counted, DEPTH, **sub_events)
        for index in range(publishers):
            node.create_publisher(String, f"out_{index}", 10, **pub_events)
    else:
        polled = way.startswith("batch, polled")
        batch = SubscriptionBatch(node, period=POLL_PERIOD_S if polled else None)
        for index, name in enumerate(names):
            batch.subscribe(String, name, on_message, DEPTH,
                            wakes=not polled and index == 0)
        for index in range(publishers):
            create_quiet_publisher(node, String, f"out_{index}", 10)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    deadline = time.monotonic() + 30.0
    while heard[0] == 0 and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)
    heard[0] = wakeups[0] = 0
    if batch is not None:
        batch.takes = batch.messages = 0
    cpu, thread, wall = time.process_time(), time.thread_time(), time.monotonic()
    while time.monotonic() - wall < duration:
        executor.spin_once(timeout_sec=0.1)
    cpu, thread = time.process_time() - cpu, time.thread_time() - thread
    wall = time.monotonic() - wall
    if batch is not None:
        wakeups[0] = batch.takes
    executor.shutdown(timeout_sec=1.0)
    node.destroy_node()
    rclpy.try_shutdown()
    return {"heard": heard[0], "wakeups": wakeups[0], "cpu": cpu, "thread": thread,
            "wall": wall}


def run_way(way: str, args: argparse.Namespace) -> dict:
    """One way: the talker and the listener as child processes; the listener's figures."""
    script = str(Path(__file__).resolve())
    talker = subprocess.Popen(
        [sys.executable, script, "--child", "talk", "--topics", str(args.topics),
         "--rate", str(args.rate), "--duration", str(args.duration + 6.0)])
    try:
        result = subprocess.run(
            [sys.executable, script, "--child", "listen", "--way", way,
             "--topics", str(args.topics), "--publishers", str(args.publishers),
             "--duration", str(args.duration)],
            capture_output=True, text=True, timeout=args.duration + 60.0, check=True)
    finally:
        talker.terminate()
        talker.wait(timeout=10.0)
    return json.loads(result.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> None:
    """Run every way in turn and print the table with the ratios to the baseline."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--topics", type=int, default=8, help="topics heard (default 8)")
    parser.add_argument("--rate", type=float, default=100.0,
                        help="rate of each topic, Hz (default 100)")
    parser.add_argument("--publishers", type=int, default=6,
                        help="the node's own publishers (default 6)")
    parser.add_argument("--duration", type=float, default=5.0,
                        help="seconds heard per way (default 5)")
    parser.add_argument("--child", choices=("talk", "listen"), help=argparse.SUPPRESS)
    parser.add_argument("--way", choices=WAYS, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child == "talk":
        talk(args.topics, args.rate, args.duration)
        return
    if args.child == "listen":
        print(json.dumps(listen(args.way, args.topics, args.publishers, args.duration)))
        return
    os.environ["ROS_DOMAIN_ID"] = str(random.SystemRandom().randint(1, 101))
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    print(f"wake-ups bench, {time.strftime('%Y-%m-%d')}, {os.cpu_count()} cores, load average "
          f"{os.getloadavg()[0]:.1f} before: {args.topics} topics at {args.rate:g} Hz, "
          f"{args.publishers} publishers, {args.duration:g} s per way")
    print(f"{'':26}{'':18}{'executor thread':>22}{'whole process':>22}")
    print(f"{'way':26}{'heard':>8}{'wake-ups':>10}{'us/msg':>10}{'ratio':>8}{'core %':>8}"
          f"{'us/msg':>10}{'ratio':>8}")
    baseline = None
    for way in WAYS:
        row = run_way(way, args)
        heard = max(row["heard"], 1)
        figures = (1e6 * row["thread"] / heard, 1e6 * row["cpu"] / heard)
        baseline = baseline or figures
        label = f"{way} (baseline)" if way == WAYS[0] else way
        print(f"{label:26}{row['heard']:8d}{row['wakeups']:10d}{figures[0]:10.0f}"
              f"{figures[0] / baseline[0]:8.2f}{100.0 * row['thread'] / row['wall']:8.1f}"
              f"{figures[1]:10.0f}{figures[1] / baseline[1]:8.2f}")
    print("executor thread: the CPU time of the thread that spins the node (rclpy's Python, "
          "which holds the GIL, and the callbacks); whole process: with the middleware's "
          "threads. ratio: against the baseline (lower is cheaper)")


if __name__ == "__main__":
    main()
