"""Benchmark: real-time factor of the bare MuJoCo stepping and of the hardware_sim node.

One loading cycle of scripted motor commands, run twice on the same scene:

* bare: :meth:`UMLMScene.step` in a loop, no ROS. That is ``mj_step`` plus the servo's
  speed-limited set-point (ramped inside MuJoCo, one call per block), the exact physics the
  node runs;
  plain ``mujoco.mj_step(nstep=...)`` with the set-point jumping to each target is printed for
  reference;
* node: ``python -m umlm_ros.nodes.hardware_sim`` as its own process with
  ``real_time_factor`` 0, publishing every topic at 100 Hz of sim time, while this process
  listens to ``/clock`` and ``joint_states`` and sends the motor commands on ``motor_command``.
  Its real-time factor is measured from the ``/clock`` stamps against their arrival times; the
  node's own counters (time spent stepping and publishing) are printed beside it.

The cycle (Fig. 3b): descend from theta1 = 60 deg to 150 deg, then drive theta1 down towards
the lower end of the grasping interval (the slider-lock angle), then on down to 90 deg to lift.
It drives the motor only and does not check the grasp (test/sim/test_cycle.py does); with the
calibrated defaults the slider travels and locks as in a real grasp.
Run: ``python bench/sim.py`` or ``make bench``.
"""

from __future__ import annotations

import argparse
import math
import os
import random
import re
import signal
import subprocess
import sys
import time
from dataclasses import dataclass

import mujoco

from umlm_ros.model import UMLMKinematics, load_parameters
from umlm_ros.model.phases import Phase
from umlm_ros.sim.scene import UMLMScene
from umlm_ros.sim.scene_options import SceneOptions

THETA1_HOME_DEG = 60.0
THETA1_PREGRASP_DEG = 150.0
THETA1_LIFT_DEG = 90.0
TARGET_BARE = 10.0
TARGET_RATIO = 0.7


@dataclass(frozen=True)
class ScriptedCommand:
    """One phase's scripted motor command and how long (s of sim time) it is held."""

    name: Phase
    theta1: float  # rad
    duration: float  # s


def loading_cycle(speed: float, hold: float) -> list[ScriptedCommand]:
    """Descend, grasp (down to the grasping interval's lower end), lift; at ``speed`` rad/s."""
    kinematics = UMLMKinematics(load_parameters())
    pregrasp = math.radians(THETA1_PREGRASP_DEG)
    theta0 = float(kinematics.arm.solve_lifting(pregrasp).theta0)
    lock = kinematics.arm.grasping_interval(theta0)[0]
    lift = math.radians(THETA1_LIFT_DEG)
    home = math.radians(THETA1_HOME_DEG)
    return [
        ScriptedCommand(Phase.DESCEND, pregrasp, (pregrasp - home) / speed + hold),
        ScriptedCommand(Phase.GRASP, lock, (pregrasp - lock) / speed + hold),
        ScriptedCommand(Phase.LIFT, lift, (lock - lift) / speed + hold),
    ]


def bare(cycle: list[ScriptedCommand], speed: float, timestep: float, steps: int,
         raw: bool = False) -> tuple[float, dict[str, tuple[float, float]]]:
    """Run the cycle without ROS; return the wall time (s) and the pose after each phase.

    The pose is (theta1 in deg, slider travel in mm).

    ``raw`` calls ``mujoco.mj_step`` directly with the servo's set-point (its activation) put
    on each target at once, no ramp.
    """
    scene = UMLMScene.from_parameters(timestep=timestep)
    motor = scene.model.actuator("theta1_motor").id
    setpoint = scene.model.actuator_actadr[motor]
    ends = {}
    started = time.perf_counter()
    for phase in cycle:
        scene.command_motor(position=phase.theta1, velocity=speed)
        if raw:
            scene.data.act[setpoint] = phase.theta1
            scene.data.ctrl[motor] = 0.0
        chunks = max(1, round(phase.duration / (steps * timestep)))
        for _ in range(chunks):
            if raw:
                mujoco.mj_step(scene.model, scene.data, nstep=steps)
            else:
                scene.step(steps)
        ends[phase.name] = (math.degrees(scene.joint_position("theta1")),
                            1e3 * scene.joint_position("slider"))
    return time.perf_counter() - started, ends


def _best_bare(cycle, speed, timestep, steps, repeats, raw=False):
    runs = [bare(cycle, speed, timestep, steps, raw) for _ in range(repeats)]
    return min(run[0] for run in runs), runs[0][1]


def node_run(cycle: list[ScriptedCommand], speed: float, timestep: float, publish_rate: float,
             timeout: float, listen_joint_states: bool, repeats: int) -> dict[str, object]:
    """Run the cycle through the node in its own process; return the measurements.

    The cycle runs ``repeats`` times (pause, reset, resume, cycle); the best real-time factor
    is kept. This process listens to ``/clock`` and, with ``listen_joint_states``, to
    ``joint_states`` (raw: decoded only at the phase ends, as a light consumer would). The
    node builds and publishes only the topics somebody listens to.
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.serialization import deserialize_message
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_srvs.srv import SetBool, Trigger

    from umlm_ros.nodes.conversions import (
        MotorCommand,
        joint_state_arrays,
        motor_command_message,
        stamp_ns_of,
    )

    namespace = "/umlm_bench"
    command = [
        sys.executable, "-m", "umlm_ros.nodes.hardware_sim", "--ros-args",
        "-r", f"__ns:={namespace}", "-p", "real_time_factor:=0.0",
        "-p", f"publish_rate:={publish_rate!r}", "-p", f"timestep:={timestep!r}",
    ]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
    context = rclpy.Context()
    rclpy.init(context=context)
    probe = rclpy.create_node("sim_bench", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(probe)
    deadline = time.monotonic() + timeout
    clocks: list[tuple[int, float]] = []  # (stamp ns, arrival s)
    joints: dict[str, bytes] = {}

    def on_clock(msg):
        clocks.append((stamp_ns_of(msg.clock), time.perf_counter()))

    def on_joints(raw):  # CDR bytes, decoded only at the phase ends
        joints["latest"] = raw

    def spin_until(condition, what):
        while not condition():
            if time.monotonic() > deadline or process.poll() is not None:
                raise RuntimeError(f"gave up waiting for {what} (node exit code "
                                   f"{process.poll()})")
            executor.spin_once(timeout_sec=0.01)

    def call(srv_type, name, request):
        client = probe.create_client(srv_type, f"{namespace}/{name}")
        spin_until(client.service_is_ready, f"service {name}")
        future = client.call_async(request)
        spin_until(future.done, f"an answer of {name}")
        return future.result()

    def cycle_once():
        # Pause, back to the keyframe, first command queued: the cycle then starts at once.
        call(SetBool, "sim/pause", SetBool.Request(data=True))
        call(Trigger, "sim/reset", Trigger.Request())
        publisher.publish(motor_command_message(
            MotorCommand(position=cycle[0].theta1, velocity=speed)))
        executor.spin_once(timeout_sec=0.2)
        clocks.clear()
        joints.clear()
        call(SetBool, "sim/pause", SetBool.Request(data=False))
        spin_until(lambda: clocks, "/clock after resuming")
        ends = {}
        boundary_ns = clocks[0][0]
        for index, phase in enumerate(cycle):
            if index:
                publisher.publish(motor_command_message(
                    MotorCommand(position=phase.theta1, velocity=speed)))
            boundary_ns += round(phase.duration * 1e9)
            spin_until(lambda b=boundary_ns: clocks[-1][0] >= b, f"the end of {phase.name}")
            if listen_joint_states:
                spin_until(lambda: "latest" in joints, "joint_states")
                latest = joint_state_arrays(deserialize_message(joints["latest"], JointState))
                ends[phase.name] = (math.degrees(latest["theta1"][0]),
                                    1e3 * latest["slider"][0])
        (first_ns, first_wall), (last_ns, last_wall) = clocks[0], clocks[-1]
        return ends, (last_ns - first_ns) / 1e9 / (last_wall - first_wall)

    try:
        probe.create_subscription(Clock, "/clock", on_clock, 10)
        if listen_joint_states:
            probe.create_subscription(JointState, f"{namespace}/joint_states", on_joints, 10,
                                      raw=True)
        publisher = probe.create_publisher(JointState, f"{namespace}/motor_command", 10)
        spin_until(lambda: publisher.get_subscription_count() > 0, "motor_command")
        spin_until(lambda: clocks, "/clock")
        best = 0.0
        for _ in range(repeats):
            ends, measured = cycle_once()
            best = max(best, measured)
        process.send_signal(signal.SIGINT)
        _, stderr = process.communicate(timeout=15)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
        executor.shutdown()
        probe.destroy_node()
        rclpy.try_shutdown(context=context)
    own = re.search(r"stepping took ([0-9.]+) s and publishing ([0-9.]+) s .*capacity "
                    r"([0-9.]+)x real time", stderr)
    return {
        "rtf": best,
        "own": float(own.group(3)) if own else math.nan,
        "publishing_share": (float(own.group(2)) / (float(own.group(1)) + float(own.group(2)))
                             if own else math.nan),
        "ends": ends,
        "clock_messages": len(clocks),
        "exit_code": process.returncode,
    }


def main() -> None:
    """Run both and print the real-time factors side by side."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timestep", type=float, default=SceneOptions.timestep,
                        help="simulation time step, s (default: the scene's)")
    parser.add_argument("--publish-rate", type=float, default=100.0,
                        help="node publish rate, Hz of sim time")
    parser.add_argument("--speed", type=float, default=1.0, help="motor speed limit, rad/s")
    parser.add_argument("--hold", type=float, default=0.5,
                        help="sim time held at each phase's target, s")
    parser.add_argument("--repeats", type=int, default=3,
                        help="cycles of each run, bare and node (the best is kept)")
    parser.add_argument("--timeout", type=float, default=60.0,
                        help="give up on the node after this many wall seconds")
    options = parser.parse_args()
    # Our own DDS domain on this host only: the bench must not talk to a running system.
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(1, 101)))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

    cycle = loading_cycle(options.speed, options.hold)
    simulated = sum(phase.duration for phase in cycle)
    steps = max(1, round(1.0 / (options.publish_rate * options.timestep)))
    legs = " -> ".join(f"{p.name} to {math.degrees(p.theta1):.1f} deg" for p in cycle)
    print(f"UMLM loading cycle: {legs}")
    print(f"  {simulated:.2f} s of sim time, timestep {options.timestep * 1e3:g} ms, motor "
          f"speed {options.speed:g} rad/s. Scripted motor commands only; the grasp itself is "
          "checked by test/sim/test_cycle.py.")
    bare_s, bare_ends = _best_bare(cycle, options.speed, options.timestep, steps,
                                   options.repeats)
    raw_s, _ = _best_bare(cycle, options.speed, options.timestep, steps, options.repeats,
                          raw=True)
    runs = {
        "/clock": node_run(cycle, options.speed, options.timestep, options.publish_rate,
                           options.timeout, listen_joint_states=False,
                           repeats=options.repeats),
        "/clock + joint_states": node_run(cycle, options.speed, options.timestep,
                                          options.publish_rate, options.timeout,
                                          listen_joint_states=True, repeats=options.repeats),
    }
    bare_rtf, raw_rtf = simulated / bare_s, simulated / raw_s
    primary = runs["/clock"]
    ratio = primary["rtf"] / bare_rtf
    print(f"{'run':66s} {'x real time':>11s}")
    print(f"{'bare: UMLMScene.step (mj_step + servo set-point), no ROS':66s} {bare_rtf:11.1f}"
          f"  (best of {options.repeats})")
    print(f"{'  for reference: mj_step(nstep), set-point jumps to target':66s} {raw_rtf:11.1f}")
    for listened, run in runs.items():
        label = f"node, real_time_factor 0, {options.publish_rate:g} Hz, listened: {listened}"
        print(f"{label:66s} {run['rtf']:11.1f}  (best of {options.repeats}, from /clock)")
        print(f"{'  its own counters over its whole run (busy time only)':66s} {run['own']:11.1f}"
              f"  (publishing {100 * run['publishing_share']:.0f} % of the busy time)")
    print("The node builds and publishes only the topics that have a subscriber.")
    print(f"ratio node / bare: {ratio:.2f} listened to on /clock, "
          f"{runs['/clock + joint_states']['rtf'] / bare_rtf:.2f} on /clock + joint_states "
          f"(target >= {TARGET_RATIO})")
    print(f"bare >= {TARGET_BARE:g}x real time: {'yes' if bare_rtf >= TARGET_BARE else 'NO'}; "
          f"node >= {TARGET_RATIO} x bare: {'yes' if ratio >= TARGET_RATIO else 'NO'}")
    for name, ends in (("bare", bare_ends), ("node", runs["/clock + joint_states"]["ends"])):
        print(f"end of each phase, {name}: " + "; ".join(
            f"{phase} theta1 {theta1:.1f} deg, slider {slider:.1f} mm"
            for phase, (theta1, slider) in ends.items()))
    print("node exit codes after SIGINT: "
          + ", ".join(str(run["exit_code"]) for run in runs.values()))


if __name__ == "__main__":
    main()
