"""Benchmark: the whole suite under load, recorded, beside the simulator and the recorder alone.

Issue 10's load figures, measured in one run on one machine (read the ratios, not the absolute
figures). A separate script rather than a part of ``bench/pipeline.py``: pipeline.py feeds the
estimator from this process and drives loading cycles, where this one runs the deployment as it
is, ``bringup --record`` (every node and the recorder in one process, per-node executors),
with the simulator as the only source, idle, for a fixed time; the two share their helpers.

1. The suite: ``bringup --record`` with ``hardware_sim`` at ``publish_rate`` 100 Hz and
   ``real_time_factor`` 1, for ``--duration`` s (60) once the estimates flow. Beside it, the
   baseline: the same command with only the simulator and the recorder (``--no-planner
   --no-estimator --no-phase-manager --no-markers``), measured the same way.

   * Estimator drops: a listener in this process (deep queues, raw messages, stamps only)
     hears ``joint_states`` and ``estimated_wrench/right_3`` (the last of a sample's wrenches;
     an estimate carries its joint state's stamp); a joint state heard between the first and
     the last estimate ("samples") without its estimate is a drop. The same count over the bag ("in
     bag") tells the estimator's drops from a listener's: where both agree, the estimator
     skipped the sample.
   * Bag drops, per topic: ``hardware_sim`` stamps every message with its simulation time and
     publishes every state topic once a period while it has a subscriber (the recorder), so a
     topic's published count over the bag's span is (last - first) / period + 1, and the
     recorded count falls short of it by what the recorder lost. (Its /diagnostics count
     publications of all topics together, since its start, so they would not give one topic's
     count over the bag's span.) For the six estimated wrenches the published ones are those
     the listener heard inside the bag's span of that topic.
   * Memory: the resident set (``VmRSS``) of the bringup process, sampled every 0.5 s; growth
     is the mean of the last ``--window`` s (10) against the first, in %.
   * The estimator's latency: the estimate's DDS reception time here minus its joint state's
     DDS source time (its publication in the simulator; one host, one clock), median and p99;
     beside it, the bare hop of ``joint_states`` from the simulator to this process.

2. The highest rate with zero drops: the suite at ``publish_rate`` 100, 200, 400 and 1000 Hz
   (``--rates``) for ``--sweep-duration`` s (10) each, estimator and bag drops as above. A
   rate counts only where the simulator also keeps real time (sim/wall, the joint states'
   stamps against their reception here, within 2 %): one that cannot publish that fast slows
   its simulation down instead, and drops nothing because it sends less.

Every child runs in a random ``ROS_DOMAIN_ID`` on this host only and is ended on the way out.
Run: ``python bench/load.py [--quick]`` or ``make bench``.
"""

from __future__ import annotations

import argparse
import math
import os
import random
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # bench.pipeline, run as a script
from bench.pipeline import (  # noqa: E402
    LISTEN_DEPTH,
    NAMESPACE,
    Children,
    Probe,
    _reliable,
    _stamp_of_raw,
)

ESTIMATE_TOPIC = f"{NAMESPACE}/estimated_wrench/right_3"
ESTIMATE_TOPICS = [f"{NAMESPACE}/estimated_wrench/{side}_{index}"
                   for side in ("left", "right") for index in (1, 2, 3)]
SIM_TOPICS = ["/clock", f"{NAMESPACE}/joint_states", f"{NAMESPACE}/odom",
              f"{NAMESPACE}/sim/object_pose"] + [
    f"{NAMESPACE}/sim/contact_wrench/{side}_{index}" for side in ("left", "right")
    for index in (1, 2, 3)]
RECORDER_ONLY = ("--no-planner", "--no-estimator", "--no-phase-manager", "--no-markers")
MEMORY_PERIOD_S = 0.5
REAL_TIME_TOLERANCE = 0.02  # a rate counts only where the simulator keeps real time
START_TIMEOUT_S = 60.0


def rss_bytes(pid: int) -> int:
    """Resident set size of process ``pid``, bytes (``VmRSS`` of /proc/<pid>/status)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) * 1024
    raise RuntimeError(f"no VmRSS for process {pid}")


@dataclass
class LoadResult:
    """One run of the suite: what was heard here, the bag's stamps, the memory samples."""

    name: str
    rate_hz: float
    duration_s: float
    joint_sources: dict[int, int] = field(default_factory=dict)  # stamp -> source time ns
    joint_received: dict[int, int] = field(default_factory=dict)  # stamp -> reception ns
    estimates: dict[int, int] = field(default_factory=dict)  # stamp -> reception ns
    memory: list[tuple[float, int]] = field(default_factory=list)  # (s since start, bytes)
    bag: dict[str, list[int | None]] = field(default_factory=dict)  # topic -> stamps
    exit_code: int | None = None

    @property
    def period_ns(self) -> int:
        """The simulator's publishing period, ns."""
        return round(1e9 / self.rate_hz)

    @property
    def sim_over_wall(self) -> float:
        """Sim time over wall time: joint-state stamps against their reception here."""
        if len(self.joint_received) < 2:
            return math.nan
        stamps = sorted(self.joint_received)
        return (stamps[-1] - stamps[0]) / (self.joint_received[stamps[-1]]
                                           - self.joint_received[stamps[0]])

    def estimator_drops(self) -> tuple[int, int]:
        """(joint states heard between the first and last estimate, those without one)."""
        if not self.estimates:
            return len(self.joint_sources), len(self.joint_sources)
        low, high = min(self.estimates), max(self.estimates)
        inside = [s for s in self.joint_sources if low <= s <= high]
        return len(inside), sum(1 for s in inside if s not in self.estimates)

    def estimator_drops_in_bag(self) -> int:
        """Joint states in the bag between its first and last estimate without one there.

        The second view of :meth:`estimator_drops`: where both agree, the estimator skipped
        the sample (not this process's listener, nor the recorder, missing its estimate).
        """
        joints, estimates = self.bag.get(f"{NAMESPACE}/joint_states"), self.bag.get(
            ESTIMATE_TOPIC)
        if not joints or not estimates:
            return 0
        recorded = set(estimates)
        return sum(1 for s in joints if estimates[0] <= s <= estimates[-1]
                   and s not in recorded)

    def bag_drops(self) -> dict[str, tuple[int, int]]:
        """{topic: (published over the bag's span, recorded)} for the stamped topics."""
        out = {}
        for topic in SIM_TOPICS:
            stamps = self.bag.get(topic, [])
            published = (stamps[-1] - stamps[0]) // self.period_ns + 1 if stamps else 0
            out[topic] = (published, len(set(stamps)))
        for topic in ESTIMATE_TOPICS:
            stamps = self.bag.get(topic)
            if not stamps:
                if self.estimates:
                    out[topic] = (len(self.estimates), 0)
                continue
            heard = [s for s in self.estimates if stamps[0] <= s <= stamps[-1]]
            out[topic] = (len(heard), len(set(heard) & set(stamps)))
        return out

    def bag_dropped(self) -> int:
        """Messages the recorder lost, all topics together."""
        return sum(published - recorded for published, recorded in self.bag_drops().values())

    def memory_growth(self, window_s: float) -> tuple[float, float, float]:
        """(mean RSS of the first ``window_s``, of the last, growth in %); MiB."""
        times = np.array([t for t, _ in self.memory])
        values = np.array([v for _, v in self.memory], dtype=float) / 2**20
        first = values[times <= times[0] + window_s].mean()
        last = values[times >= times[-1] - window_s].mean()
        return float(first), float(last), 100.0 * (last / first - 1.0)

    def latencies_us(self) -> tuple[np.ndarray, np.ndarray]:
        """(joint state -> estimate, joint state's hop to this process), us."""
        estimate = [self.estimates[s] - t for s, t in self.joint_sources.items()
                    if s in self.estimates and t]
        hop = [self.joint_received[s] - t for s, t in self.joint_sources.items() if t]
        return np.array(estimate) / 1e3, np.array(hop) / 1e3


def read_bag_stamps(path: Path) -> dict[str, list[int | None]]:
    """{topic: [stamp ns or None]} of a closed bag (stamps of Header and Clock messages)."""
    from rosbags.highlevel import AnyReader

    from umlm_ros.nodes.bag_storage import jazzy_typestore

    stamped = set(SIM_TOPICS + ESTIMATE_TOPICS)
    out: dict[str, list[int | None]] = {}
    with AnyReader([path], default_typestore=jazzy_typestore()) as reader:
        for connection, _, raw in reader.messages():
            out.setdefault(connection.topic, []).append(
                _stamp_of_raw(raw) if connection.topic in stamped else None)
    return out


def run_suite(name: str, rate_hz: float, duration_s: float, extra: Sequence[str] = (),
              ) -> LoadResult:
    """``bringup --record`` at ``publish_rate`` ``rate_hz`` for ``duration_s`` once it flows."""
    from geometry_msgs.msg import WrenchStamped
    from sensor_msgs.msg import JointState

    result = LoadResult(name, rate_hz, duration_s)
    estimating = "--no-estimator" not in extra
    children = Children()
    probe = Probe("load_bench")
    node = probe.node

    def on_joints(raw: bytes, info: dict) -> None:
        stamp = _stamp_of_raw(raw)
        result.joint_sources.setdefault(stamp, info.get("source_timestamp") or 0)
        result.joint_received.setdefault(stamp, info.get("received_timestamp")
                                         or time.time_ns())

    def on_estimate(raw: bytes, info: dict) -> None:
        result.estimates.setdefault(_stamp_of_raw(raw), info.get("received_timestamp")
                                    or time.time_ns())

    # Deep queues: what this process misses must not count as the suite's.
    node.create_subscription(JointState, f"{NAMESPACE}/joint_states", on_joints,
                             _reliable(LISTEN_DEPTH), raw=True)
    node.create_subscription(WrenchStamped, ESTIMATE_TOPIC, on_estimate,
                             _reliable(LISTEN_DEPTH), raw=True)
    with tempfile.TemporaryDirectory(prefix="load_bench_") as directory:
        try:
            suite = children.start([
                sys.executable, "-m", "umlm_ros.nodes.bringup", "--record", *extra,
                "--ros-args", "-p", f"publish_rate:={rate_hz:g}", "-p",
                "real_time_factor:=1.0", "-p", f"output_dir:={directory}", "-p",
                "bag_name:=bag"])
            probe.spin_until(
                lambda: len(result.estimates if estimating else result.joint_sources) > 10,
                "the suite's " + ("estimates" if estimating else "joint states"),
                START_TIMEOUT_S, alive=[suite])
            started = time.monotonic()
            next_sample = started
            while (now := time.monotonic()) < started + duration_s:
                if now >= next_sample:
                    result.memory.append((now - started, rss_bytes(suite.pid)))
                    next_sample += MEMORY_PERIOD_S
                probe.executor.spin_once(timeout_sec=0.01)
            result.exit_code = children.stop(suite, timeout=30.0)
            if result.exit_code != 0:
                raise RuntimeError(f"bringup ended with {result.exit_code}:\n"
                                   + children.output(suite)[-2000:])
            probe.spin_for(0.2)
        finally:
            children.close()
            probe.close()
        result.bag = read_bag_stamps(Path(directory) / "bag")
    return result


def _print_suite(results: Sequence[LoadResult], window_s: float) -> None:
    print(f"{'run':<34}{'samples':>10}{'est. drops':>11}{'in bag':>7}{'bag msgs':>10}"
          f"{'bag drops':>10}{'sim/wall':>9}{'RSS first MiB':>15}{'RSS last MiB':>14}"
          f"{'growth %':>10}")
    for result in results:
        heard, dropped = result.estimator_drops()
        drops = result.bag_drops()
        recorded = sum(count for _, count in drops.values())
        first, last, growth = result.memory_growth(window_s)
        estimator = (f"{heard:>10}{dropped:>11}{result.estimator_drops_in_bag():>7}"
                     if result.estimates else f"{'-':>10}{'-':>11}{'-':>7}")
        print(f"{result.name:<34}{estimator}{recorded:>10}{result.bag_dropped():>10}"
              f"{result.sim_over_wall:>9.3f}{first:>15.1f}{last:>14.1f}{growth:>10.2f}")


def _print_per_topic(result: LoadResult) -> None:
    print(f"per topic ({result.name}): published over the bag's span / recorded")
    for topic, (published, recorded) in result.bag_drops().items():
        print(f"  {topic}: {published} / {recorded}")


def _options(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0,
                        help="s of the suite at 100 Hz, and of the baseline (default 60)")
    parser.add_argument("--window", type=float, default=10.0,
                        help="s at the start and at the end compared for memory (default 10)")
    parser.add_argument("--rates", type=float, nargs="*", default=[100.0, 200.0, 400.0, 1000.0],
                        help="publish rates of the sweep, Hz (default 100 200 400 1000)")
    parser.add_argument("--sweep-duration", type=float, default=10.0,
                        help="s at each rate of the sweep (default 10)")
    parser.add_argument("--quick", action="store_true",
                        help="5 s runs, 2 s windows, a sweep of 100 and 1000 Hz for 3 s")
    options = parser.parse_args(argv)
    if options.quick:
        options.duration, options.window = 5.0, 2.0
        options.rates, options.sweep_duration = [100.0, 1000.0], 3.0
    return options


def main(argv: Sequence[str] | None = None) -> None:
    """Run both parts and print the figures side by side."""
    options = _options(argv)
    os.environ["ROS_DOMAIN_ID"] = str(random.SystemRandom().randint(1, 101))
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    print(f"UMLM suite load bench, {time.strftime('%Y-%m-%d')}, {os.cpu_count()} cores, load "
          f"average {os.getloadavg()[0]:.1f} before, ROS_DOMAIN_ID "
          f"{os.environ['ROS_DOMAIN_ID']}; compare the rows of one run", flush=True)
    print(f"bringup --record, publish_rate 100 Hz, real_time_factor 1, {options.duration:g} s "
          f"once it flows; memory: VmRSS every {MEMORY_PERIOD_S:g} s, first against last "
          f"{options.window:g} s", flush=True)
    suite = run_suite("whole suite", 100.0, options.duration)
    baseline = run_suite("simulator + recorder alone", 100.0, options.duration, RECORDER_ONLY)
    _print_suite([suite, baseline], options.window)
    _print_per_topic(suite)
    estimate, hop = suite.latencies_us()
    _, hop_alone = baseline.latencies_us()
    print(f"estimator latency (joint_states published -> estimate here, by stamp): median "
          f"{np.median(estimate):.0f} us, p99 {np.percentile(estimate, 99):.0f} us over "
          f"{estimate.size}; joint_states' own hop here: median {np.median(hop):.0f} us, p99 "
          f"{np.percentile(hop, 99):.0f} us (simulator + recorder alone: median "
          f"{np.median(hop_alone):.0f} us, p99 {np.percentile(hop_alone, 99):.0f} us)")
    _, _, growth = suite.memory_growth(options.window)
    _, _, growth_alone = baseline.memory_growth(options.window)
    print(f"memory growth over {options.duration:g} s: whole suite {growth:.2f} %, simulator + "
          f"recorder alone {growth_alone:.2f} % (target < 10 %: "
          f"{'yes' if growth < 10.0 else 'NO'})", flush=True)
    print()
    print(f"Sweep: the whole suite at each publish_rate for {options.sweep_duration:g} s",
          flush=True)
    print(f"{'rate Hz':>8}{'samples':>10}{'est. drops':>11}{'in bag':>7}{'bag msgs':>10}"
          f"{'bag drops':>10}"
          f"{'sim/wall':>9}{'p99 us':>9}  zero drops, real time")
    clean = []
    for rate in options.rates:
        run = run_suite(f"{rate:g} Hz", rate, options.sweep_duration)
        heard, dropped = run.estimator_drops()
        recorded = sum(count for _, count in run.bag_drops().values())
        latency, _ = run.latencies_us()
        p99 = np.percentile(latency, 99) if latency.size else math.nan
        zero = dropped == 0 and run.bag_dropped() == 0
        real_time = abs(run.sim_over_wall - 1.0) <= REAL_TIME_TOLERANCE
        if zero and real_time:
            clean.append(rate)
        print(f"{rate:>8g}{heard:>10}{dropped:>11}{run.estimator_drops_in_bag():>7}"
              f"{recorded:>10}{run.bag_dropped():>10}"
              f"{run.sim_over_wall:>9.3f}{p99:>9.0f}  {'yes' if zero else 'NO'}, "
              f"{'yes' if real_time else 'NO'}", flush=True)
    print(f"highest publish_rate with zero drops in real time (sim/wall within "
          f"{100 * REAL_TIME_TOLERANCE:g} %): "
          + (f"{max(clean):g} Hz" if clean else "none of the rates"))
    print(f"load average {os.getloadavg()[0]:.1f} after")


if __name__ == "__main__":
    main()
