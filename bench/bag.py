"""Benchmark: bag_recorder at 1 kHz (throughput, drops, CPU) beside rosbags' own write speed.

``hardware_sim`` publishes ``joint_states`` at ``publish_rate`` 1000 Hz in real time, as its own
process, and ``bag_recorder`` records that one topic (``-p topics:=[joint_states]``), as its own
process, for ``--duration`` s (60). Then, from the bag:

* drops: hardware_sim stamps each message with its simulation time, one every 1 ms, so every
  gap between two consecutive stamps larger than 1 ms is a message the recording missed;
* throughput: messages and kB per second recorded;
* the recorder's CPU share: its user + system time (``/proc/<pid>/stat``) over the recording,
  in percent of one core;
* rosbags' own write speed: the same messages (the CDR bytes read back from the bag) written
  into a new bag in this process with the recorder's writer, no ROS: what the writing alone
  costs, against the 1 ms between two messages;
* what a SIGKILL would lose: one chunk (``chunk_size``), in seconds at this byte rate.

Run: ``python bench/bag.py [--duration 60]`` or ``make bench``.
"""

from __future__ import annotations

import argparse
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from rosbags.highlevel import AnyReader

from umlm_ros.nodes.bag_storage import ROSBAGS_CHUNK_SIZE, ChunkedBagWriter, jazzy_typestore

JOINTS = "sensor_msgs/msg/JointState"


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of process ``pid`` so far, s."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def record(directory: Path, duration: float, rate: float, chunk_size: int) -> dict[str, float]:
    """Run hardware_sim and bag_recorder for ``duration`` s; return the recorder's figures."""
    python = [sys.executable, "-m"]
    sim = subprocess.Popen(
        python + ["umlm_ros.nodes.hardware_sim", "--ros-args", "-p", f"publish_rate:={rate}",
                  "-p", "real_time_factor:=1.0"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    recorder = subprocess.Popen(
        python + ["umlm_ros.nodes.bag_recorder", "--ros-args", "-p", f"output_dir:={directory}",
                  "-p", "bag_name:=bag", "-p", "topics:=[joint_states]", "-p",
                  f"chunk_size:={chunk_size}"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        mcap = directory / "bag" / "bag.mcap"
        deadline = time.monotonic() + 30.0
        while not (mcap.exists() and mcap.stat().st_size > 0):
            if time.monotonic() > deadline or recorder.poll() is not None:
                raise RuntimeError(f"no recording: {recorder.stderr.read()}")
            time.sleep(0.05)
        time.sleep(1.0)  # discovery done, the topic subscribed
        cpu0, wall0 = cpu_seconds(recorder.pid), time.monotonic()
        time.sleep(duration)
        cpu1, wall1 = cpu_seconds(recorder.pid), time.monotonic()
        recorder.send_signal(signal.SIGINT)
        _, stderr = recorder.communicate(timeout=30)
        if recorder.returncode != 0:
            raise RuntimeError(f"bag_recorder exited {recorder.returncode}: {stderr}")
    finally:
        for process in (recorder, sim):
            if process.poll() is None:
                process.send_signal(signal.SIGINT)
                try:
                    process.communicate(timeout=30)
                except subprocess.TimeoutExpired:
                    process.kill()
                    process.communicate()
    return {"cpu": (cpu1 - cpu0) / (wall1 - wall0)}


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print its figures."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=60.0,
                        help="seconds of recording measured (default: 60)")
    parser.add_argument("--rate", type=float, default=1000.0,
                        help="joint_states rate, Hz (default: 1000)")
    parser.add_argument("--chunk-size", type=int, default=ROSBAGS_CHUNK_SIZE,
                        help="the recorder's chunk_size, bytes (default: 1 MiB)")
    options = parser.parse_args(argv)
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(1, 101)))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    store = jazzy_typestore()
    period_ns = round(1e9 / options.rate)
    with tempfile.TemporaryDirectory(prefix="bench_bag_") as scratch:
        directory = Path(scratch)
        figures = record(directory, options.duration, options.rate, options.chunk_size)
        with AnyReader([directory / "bag"], default_typestore=store) as reader:
            connection, = reader.connections
            raws = [(bag_time, raw) for _, bag_time, raw in reader.messages()]
            stamps = []
            for _, raw in raws:
                stamp = reader.deserialize(raw, JOINTS).header.stamp
                stamps.append(stamp.sec * 10**9 + stamp.nanosec)
        span_s = (stamps[-1] - stamps[0]) / 1e9
        expected = (stamps[-1] - stamps[0]) // period_ns + 1
        missed = sum((b - a) // period_ns - 1 for a, b in zip(stamps, stamps[1:], strict=False))
        size = (directory / "bag" / "bag.mcap").stat().st_size
        byte_rate = size / span_s

        started = time.perf_counter()
        writer = ChunkedBagWriter(directory / "rewrite", chunk_size=options.chunk_size)
        writer.open()
        again = writer.add_connection(connection.topic, JOINTS, typestore=store)
        for bag_time, raw in raws:
            writer.write(again, bag_time, raw)
        writer.close()
        rewrite_s = time.perf_counter() - started

    print(f"bag_recorder: {connection.topic} at {options.rate:g} Hz, {span_s:.1f} s of "
          f"simulation time in the bag, chunk_size {options.chunk_size} bytes")
    print(f"  recorded {len(stamps)} of {expected} messages, missed {missed} "
          f"({100.0 * missed / expected:.3f} %)")
    print(f"  throughput {len(stamps) / span_s:.0f} messages/s, {byte_rate / 1e3:.0f} kB/s; "
          f"bag {size / 1e6:.2f} MB")
    print(f"  recorder CPU {100.0 * figures['cpu']:.1f} % of one core over the "
          f"{options.duration:g} s measured ({1e6 * figures['cpu'] / options.rate:.0f} us per "
          "message, with the discovery poll)")
    print(f"rosbags alone (the same {len(raws)} messages into a new bag, this process): "
          f"{len(raws) / rewrite_s:.0f} messages/s, {size / rewrite_s / 1e6:.1f} MB/s, "
          f"{1e6 * rewrite_s / len(raws):.1f} us per message")
    print(f"a SIGKILL loses at most one chunk: {options.chunk_size / byte_rate:.1f} s at this "
          "byte rate")
    return 0


if __name__ == "__main__":
    sys.exit(main())
