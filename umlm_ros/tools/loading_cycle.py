"""One whole loading cycle of the composed suite, headless: ``ros2 run umlm_ros loading_cycle``.

Runs ``hardware_sim``, ``vehicle_arm_planner``, ``force_estimator``, ``phase_manager`` and
``markers`` in this process (as ``bringup`` does) beside a small driver node that stands in
for perception and an operator: it takes the object's pose from ``sim/object_pose``, publishes
it once as ``target_pose``, prints one line per phase, waits for HOLD, holds, optionally
releases, and prints a summary: phase durations, planned against reached theta0 and vehicle x,
estimated against simulated force per phalanx, and the lift height. Everything goes over the
suite's topics and services, as a user's script would. A ``bag_recorder`` in the same process
records the cycle (every topic of the suite, the markers' 3-D view too) to
``bags/<start time>/`` and the path is printed; ``--no-record`` leaves it out.

Exit code 0 when the object was lifted by at least ``--min-lift`` and held (and, with
``--release``, the cycle came back to IDLE); 1 with the reason otherwise (a refused target, a
FAULT, a drop, a timeout); 2 for refused arguments or parameters.
"""

from __future__ import annotations

import argparse
import gc
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.utilities import remove_ros_args
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger

from umlm_ros.model import ModelError, load_parameters
from umlm_ros.model.parameters import default_config_path
from umlm_ros.model.phases import CYCLE, Phase
from umlm_ros.nodes.bag_recorder import BagRecorder
from umlm_ros.nodes.bringup import SUITE
from umlm_ros.nodes.conversions import plan_values, stamp_ns_of, vector_of
from umlm_ros.nodes.force_estimator import ForceEstimator
from umlm_ros.nodes.launching import EXECUTORS, run_nodes
from umlm_ros.nodes.wakeups import SubscriptionBatch
from umlm_ros.sim.objects import OBJECT_NAMES
from umlm_ros.tools.cli import add_params_arguments

PROCESS_NAME = "loading_cycle"
PHALANGES = tuple(f"{side}_{index}" for side in ("left", "right") for index in (1, 2, 3))
LISTEN = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL)
STATE = QoSProfile(depth=10)
TAKE_PERIOD_S = 0.05  # the driver takes what it hears this often (steady time), s
STATE_IN = QoSProfile(depth=100)  # 1 s of the simulator's 100 Hz: more than a take's worth
RECORDER_CATCH_UP_S = 2.0  # longest wait for the recorder to have the last phase, s (wall)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="loading_cycle",
        description="Run one loading cycle of the composed umlm_ros suite in the simulator "
                    "and print a summary. ROS arguments follow --ros-args.",
    )
    parser.add_argument("--object", choices=OBJECT_NAMES, default="sphere",
                        help="the object to load (default: sphere)")
    add_params_arguments(parser)  # both go to every node, over the packaged defaults
    parser.add_argument("--release", action="store_true",
                        help="release the object after the hold and retract to IDLE")
    parser.add_argument("--hold-time", type=float, default=2.0,
                        help="simulated seconds to hold before the summary (default: 2)")
    parser.add_argument("--real-time-factor", type=float, default=1.0,
                        help="hardware_sim's real_time_factor (default: 1)")
    parser.add_argument("--min-lift", type=float, default=0.05,
                        help="lift height that counts as loaded, m (default: 0.05)")
    parser.add_argument("--executor", choices=EXECUTORS, default="per-node",
                        help="how the nodes are spun (bringup's option; default: per-node)")
    parser.add_argument("--timeout", type=float, default=120.0,
                        help="give up after this many wall-clock seconds (default: 120)")
    parser.add_argument("--bag-dir", default="bags",
                        help="directory of the recording, one bag directory per run named "
                             "after its start time (default: bags)")
    parser.add_argument("--no-record", action="store_true",
                        help="do not record the cycle")
    return parser


@dataclass
class CycleLog:
    """What the driver saw, by phase; times are simulation seconds."""

    entered: list[tuple[float, Phase]] = field(default_factory=list)
    reason: str = ""
    plan: dict[str, float] | None = None
    planner_status: str = ""
    theta0: float = math.nan
    vehicle_x: float = math.nan
    sim_time: float = 0.0
    object_z: list[tuple[float, float]] = field(default_factory=list)
    theta0_at: dict[Phase, float] = field(default_factory=dict)
    vehicle_at: dict[Phase, float] = field(default_factory=dict)
    estimated: dict[str, list[float]] = field(default_factory=dict)
    simulated: dict[str, list[float]] = field(default_factory=dict)


class CycleDriver(Node):
    """The user's side of the cycle: the target from the simulator, the phases, the summary."""

    def __init__(self, options: argparse.Namespace, **kwargs: object) -> None:
        kwargs.setdefault("namespace", "/umlm")
        super().__init__("loading_cycle", **kwargs)
        self.options = options
        self.log = CycleLog()
        self.target_sent = False
        self.hold_started: float | None = None
        self.released = False
        self.release_future = None
        self.failure: BaseException | None = None
        # The planner, and the recorder too: the target is in the bag.
        self.target_subscribers = 1 if options.no_record else 2
        self._target_pub = self.create_publisher(PoseStamped, "target_pose", STATE)
        # The state topics at the simulator's rate (the forces too, in the hold): taken every
        # TAKE_PERIOD_S, in their order of arrival, instead of a wake-up per message.
        self._inputs = SubscriptionBatch(self, period=TAKE_PERIOD_S)
        self._inputs.subscribe(String, "phase", self._on_phase, LISTEN)
        self._inputs.subscribe(JointState, "plan", self._on_plan, LISTEN)
        self._inputs.subscribe(String, "planner/status", self._on_status, LISTEN)
        self._inputs.subscribe(PoseStamped, "sim/object_pose", self._on_object, STATE_IN)
        self._inputs.subscribe(JointState, "joint_states", self._on_joints, STATE_IN)
        self._inputs.subscribe(Odometry, "odom", self._on_odom, STATE_IN)
        self._inputs.subscribe(DiagnosticArray, "/diagnostics", self._on_diagnostics, STATE_IN)
        for name in PHALANGES:
            self.log.estimated[name], self.log.simulated[name] = [], []
        self._release_client = self.create_client(Trigger, "release")

    # ------------------------------------------------------------------ state
    @property
    def phase(self) -> Phase | None:
        """The last phase the phase manager published."""
        return self.log.entered[-1][1] if self.log.entered else None

    def _holding(self) -> bool:
        return self.phase is Phase.HOLD and self.hold_started is not None

    # ------------------------------------------------------------------ callbacks
    def _on_phase(self, msg: String) -> None:
        try:
            phase = Phase(msg.data)
        except ValueError:
            return
        self.log.entered.append((self.log.sim_time, phase))
        self.log.theta0_at[phase] = self.log.theta0
        self.log.vehicle_at[phase] = self.log.vehicle_x
        print(f"[{self.log.sim_time:7.2f} s] {phase.value}", flush=True)
        if phase is Phase.HOLD:
            self.hold_started = self.log.sim_time
            self._listen_to_forces()

    def _listen_to_forces(self) -> None:
        """Subscribe to the twelve force topics, for the hold only.

        They carry 1200 messages a second, which would cost the composed process time it needs
        for the cycle.
        """
        for name in PHALANGES:
            self._inputs.subscribe(
                WrenchStamped, f"estimated_wrench/{name}",
                lambda msg, name=name: self._on_wrench(self.log.estimated, name, msg), STATE_IN)
            self._inputs.subscribe(
                WrenchStamped, f"sim/contact_wrench/{name}",
                lambda msg, name=name: self._on_wrench(self.log.simulated, name, msg), STATE_IN)

    def _on_plan(self, msg: JointState) -> None:
        try:
            self.log.plan = plan_values(msg)
        except ValueError:
            pass

    def _on_status(self, msg: String) -> None:
        self.log.planner_status = msg.data

    def _on_object(self, msg: PoseStamped) -> None:
        # Once the phase manager is up (its latched IDLE) and the planner listens: a message
        # sent before they are matched would be lost.
        if (not self.target_sent and self.log.entered
                and self._target_pub.get_subscription_count() >= self.target_subscribers):
            self._target_pub.publish(msg)  # perception stands here: the object's pose, once
            self.target_sent = True
            position = vector_of(msg.pose.position)
            print(f"target: the {self.options.object} at x {position[0]:.4f}, z "
                  f"{position[2]:.4f} m (sim/object_pose)", flush=True)
        self.log.object_z.append((stamp_ns_of(msg.header.stamp) / 1e9,
                                  float(msg.pose.position.z)))

    def _on_joints(self, msg: JointState) -> None:
        self.log.sim_time = stamp_ns_of(msg.header.stamp) / 1e9
        if "theta0" in msg.name:
            self.log.theta0 = float(msg.position[list(msg.name).index("theta0")])

    def _on_odom(self, msg: Odometry) -> None:
        self.log.vehicle_x = float(msg.pose.pose.position.x)

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name.endswith("phase_manager: phase"):
                values = {item.key: item.value for item in status.values}
                self.log.reason = values.get("reason", self.log.reason)

    def _on_wrench(self, store: dict[str, list[float]], name: str, msg: WrenchStamped) -> None:
        if self._holding():
            store[name].append(float(np.linalg.norm(vector_of(msg.wrench.force))))

    # ------------------------------------------------------------------ the job
    def verdict(self, started: float) -> int | None:
        """Return the exit code once the cycle is over (None while it goes on)."""
        options = self.options
        if time.monotonic() - started > options.timeout:
            return self._fail(f"timed out after {options.timeout:g} s of wall time in "
                              f"{self.phase.value if self.phase else 'start-up'}")
        if self.log.planner_status.startswith(("refused", "dropped")):
            return self._fail(f"the planner {self.log.planner_status}")
        if self.phase is Phase.FAULT:
            return self._fail(f"FAULT: {self.log.reason}")
        if not self._holding() or self.log.sim_time < self.hold_started + options.hold_time:
            if self.released and self.phase is Phase.IDLE:
                return self._summary()
            return None
        if not options.release:
            return self._summary()
        if not self.released:
            if not self._release_client.service_is_ready():
                return None
            self.release_future = self._release_client.call_async(Trigger.Request())
            self.released = True
            print(f"[{self.log.sim_time:7.2f} s] release requested", flush=True)
        return None

    def _fail(self, reason: str) -> int:
        print(f"loading_cycle failed: {reason}", flush=True)
        return 1

    def lift_height(self) -> float:
        """Rise of the object's centre from the start to the end of the hold, m."""
        if not self.log.object_z or self.hold_started is None:
            return math.nan
        start = self.log.object_z[0][1]
        held = [z for t, z in self.log.object_z if t <= self.hold_started
                + self.options.hold_time]
        return held[-1] - start

    def _summary(self) -> int:
        log, options = self.log, self.options
        print("\nsummary")
        times = [t for t, _ in log.entered] + [log.sim_time]
        print("  phase durations (simulated s):")
        for (start, phase), end in zip(log.entered, times[1:], strict=False):
            print(f"    {phase.value:9s} {end - start:7.2f}")
        if log.plan is not None:
            planned = log.plan
            print(f"  theta0: planned {math.degrees(planned['theta0']):.2f} deg, reached "
                  f"{math.degrees(log.theta0_at.get(Phase.GRASP, math.nan)):.2f} deg "
                  "(at GRASP)")
            print(f"  vehicle x: planned {planned['vehicle_x']:.4f} m, reached "
                  f"{log.vehicle_at.get(Phase.DESCEND, math.nan):.4f} m (at DESCEND)")
        print("  force per phalanx in HOLD, median (N):  estimated  simulated")
        for name in PHALANGES:
            estimated = np.median(log.estimated[name]) if log.estimated[name] else math.nan
            simulated = np.median(log.simulated[name]) if log.simulated[name] else math.nan
            print(f"    {name:8s} {estimated:33.2f} {simulated:10.2f}")
        lift = self.lift_height()
        print(f"  lift height: {lift * 1e3:.1f} mm (object centre, start to end of the hold)")
        phases = [phase for _, phase in log.entered]
        missing = [phase.value for phase in CYCLE if phase not in phases]
        if missing:
            return self._fail(f"phases never entered: {', '.join(missing)}")
        if not lift >= options.min_lift:
            return self._fail(f"the object rose {lift * 1e3:.1f} mm, less than "
                              f"{options.min_lift * 1e3:.0f} mm")
        print("loading_cycle: the object was loaded" + (" and released" if options.release
                                                         else ""), flush=True)
        return 0


def main(args: Sequence[str] | None = None) -> int:
    """Run the cycle; return the exit code (0 loaded, 1 not, with the reason; 2 bad input)."""
    argv = list(sys.argv if args is None else ["loading_cycle", *args])
    options = _parser().parse_args(remove_ros_args(argv)[1:])
    if not (math.isfinite(options.real_time_factor) and 0.0 <= options.real_time_factor <= 100):
        print("loading_cycle: --real-time-factor must be in [0, 100]", file=sys.stderr)
        return 2
    files = options.params_file or []
    try:  # what the nodes will declare: the packaged defaults, then the files, then the group
        params = load_parameters([default_config_path(), *files], options.gripper_group)
    except ModelError as error:
        print(f"loading_cycle: {error}", file=sys.stderr)
        return 2
    ros_args = [item for path in files for item in ("--params-file", str(path))]
    ros_args += ["-p", f"object:={options.object}",
                 "-p", f"real_time_factor:={options.real_time_factor:g}"]
    if options.gripper_group is not None:
        ros_args += ["-p", f"gripper_group:={options.gripper_group}"]
    if "--ros-args" in argv:
        index = argv.index("--ros-args")
        argv = argv[:index + 1] + ros_args + argv[index + 1:]
    else:
        argv = [*argv, "--ros-args", *ros_args]
    driver: list[CycleDriver] = []
    recorder: list[BagRecorder] = []
    started = time.monotonic()

    def make_driver() -> CycleDriver:
        driver.append(CycleDriver(options))
        return driver[0]

    def make_recorder() -> BagRecorder:
        recorder.append(BagRecorder(parameter_overrides=[
            Parameter("output_dir", value=options.bag_dir)]))
        print(f"loading_cycle: recording to {recorder[0].bag_path}", flush=True)
        return recorder[0]

    # The estimator's object contacts need the object where it is, also once it is lifted: its
    # target_pose is the simulator's object pose (perception tracking the object), while the
    # planner gets the one target the driver sends.
    factories = [
        (lambda: ForceEstimator(cli_args=["--ros-args", "-r", "target_pose:=sim/object_pose"]))
        if name == "force_estimator" else factory for name, factory in SUITE.values()
    ] + [make_driver]
    if not options.no_record:
        factories.insert(0, make_recorder)  # first: it subscribes as early as it can
    print(f"loading_cycle: the {options.object}, gripper group {params.gripper_group}, "
          f"real_time_factor {options.real_time_factor:g}", flush=True)
    verdict: list[int] = []

    def until() -> int | None:
        """Return the driver's verdict, once the recorder has every phase the driver saw.

        Both hear ``phase`` from the same publisher; without the wait the process could end
        between the driver's last phase and the recorder's (the bag then lacked the final IDLE
        about one run in ten).
        """
        if not driver:
            return None
        if not verdict:
            code = driver[0].verdict(started)
            if code is None:
                return None
            verdict.append(code)
            verdict.append(time.monotonic() + RECORDER_CATCH_UP_S)
        if recorder and time.monotonic() < verdict[1]:
            # One dict lookup (the recorder's thread may be adding a topic meanwhile).
            entry = recorder[0].recorded.get(f"{driver[0].get_namespace()}/phase")
            if (entry.count if entry is not None else 0) < len(driver[0].log.entered):
                return None
        return verdict[0]

    code = run_nodes(argv, factories, PROCESS_NAME, executor=options.executor, until=until)
    # The driver and recorder nodes, freed before the interpreter's finalization (run_nodes).
    driver.clear()
    recorder.clear()
    gc.collect()
    return code


if __name__ == "__main__":
    sys.exit(main())
