"""The loading cycle's phase machine as a ROS node: ``ros2 run umlm_ros phase_manager``.

A thin adapter around :class:`~umlm_ros.model.phases.PhaseMachine` (docs/interfaces.md,
section ``phase_manager``): it turns ``joint_states``, ``odom`` and the estimator's
``estimated_wrench/*`` into :class:`~umlm_ros.model.phases.Measurement` samples, feeds them
and the ``plan`` to the machine, and publishes what the machine decides (``motor_command``,
``cmd_vel``) and where it is (``phase``, ``topology``, ``/diagnostics``).

Time: the machine runs on the stamps of ``joint_states`` (simulation time with the
simulator), so its guards and timeouts are the same whether or not the node uses
``use_sim_time``. The watchdog alone runs on the steady clock: a dead simulator stops
``/clock`` as well, so simulation time cannot time it out. A paused simulator is silent too:
after ``watchdog_timeout`` of pause the machine goes to FAULT (resume, then ``reset_fault``).
A restarted simulator begins its stamps again: in FAULT after such a silence the node takes
them as the new time (elsewhere a stamp that goes back is dropped).

Inputs: a ``joint_states`` message wakes the node; the ``odom`` and ``estimated_wrench/*``
messages that arrived before it are taken and handled first, in their order of arrival
(:class:`~umlm_ros.nodes.wakeups.SubscriptionBatch`), so eight topics at the simulator's
rate cost one executor wake-up per joint state.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Twist, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String, UInt8
from std_srvs.srv import Trigger

from umlm_ros.model import ArmKinematics, UMLMParameters
from umlm_ros.model.errors import ModelError
from umlm_ros.model.phases import (
    FINGER_JOINTS,
    IN_HAND,
    Measurement,
    Phase,
    PhaseError,
    PhaseMachine,
    PhaseSettings,
    PlannedCycle,
    Step,
)
from umlm_ros.nodes.conversions import (
    force_norm_of,
    measured_joints,
    motor_command_message,
    plan_values,
    stamp_ns_of,
)
from umlm_ros.nodes.errors import CommandError, ConfigurationError
from umlm_ros.nodes.health import InputHealth
from umlm_ros.nodes.launching import run_nodes
from umlm_ros.nodes.parameters import (
    NodeParameter,
    RefusedChangesLogged,
    declare,
    declare_umlm_parameters,
    settings_parameters,
)
from umlm_ros.nodes.throttle import WarningThrottle
from umlm_ros.nodes.wakeups import SubscriptionBatch, create_quiet_publisher

NODE_NAME = "phase_manager"
DEFAULT_NAMESPACE = "/umlm"

PLAN_TOPIC = "plan"
JOINT_STATES_TOPIC = "joint_states"
ODOM_TOPIC = "odom"
ESTIMATED_WRENCH_TOPIC = "estimated_wrench/{name}"  # name: left_1 ... right_3
PHASE_TOPIC = "phase"
TOPOLOGY_TOPIC = "topology"
DIAGNOSTICS_TOPIC = "/diagnostics"
MOTOR_COMMAND_TOPIC = "motor_command"
CMD_VEL_TOPIC = "cmd_vel"
START_SERVICE = "start"
RELEASE_SERVICE = "release"
ABORT_SERVICE = "abort"
RESET_FAULT_SERVICE = "reset_fault"

PHALANGES = tuple(f"{side}_{index}" for side in ("left", "right") for index in (1, 2, 3))
MEASURED = ("theta1", "theta0", "slider")
PHASE_ACK_TIMEOUT = Duration(seconds=0.2)
DIAGNOSTICS_PERIOD_S = 1.0
STATE_QOS = QoSProfile(depth=10)
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)

PARAMETERS: dict[str, NodeParameter] = {
    item.name: item
    for item in (
        NodeParameter("auto_start", True,
                      "a plan that arrives in IDLE starts a cycle; false: call the start "
                      "service"),
        NodeParameter("watchdog_timeout", 0.5,
                      "FAULT after this long without joint_states (steady clock), armed by "
                      "the first message", unit="s", low=0.05, high=10.0),
        NodeParameter("estimator_timeout", 0.5,
                      "an estimate older than this (steady clock) counts as absent: the "
                      "kinematic guards alone decide", unit="s", low=0.05, high=10.0),
    )
}


class PhaseManager(RefusedChangesLogged, Node):
    """The phase machine behind ``plan``, ``joint_states`` and its services.

    Parameters
    ----------
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``cli_args``,
        ``parameter_overrides``, ...). ``namespace`` defaults to ``/umlm``.

    Raises
    ------
    ConfigurationError
        If a parameter is refused; the message names it and gives the allowed values.
    """

    def __init__(self, **kwargs: object) -> None:
        kwargs.setdefault("namespace", DEFAULT_NAMESPACE)
        super().__init__(NODE_NAME, **kwargs)
        self._warn = WarningThrottle(self.get_logger())
        try:
            self.params: UMLMParameters = declare_umlm_parameters(self)
            self.settings = self._read_settings()
            self.auto_start = bool(declare(self, PARAMETERS["auto_start"]))
            self.watchdog_timeout = float(declare(self, PARAMETERS["watchdog_timeout"]))
            self.estimator_timeout = float(declare(self, PARAMETERS["estimator_timeout"]))
            arm = ArmKinematics(self.params.arm)
            stroke = float(arm.slider_travel(self.params.arm.theta4_right_stop))
            self.machine = PhaseMachine(self.settings, stroke,
                                        lambda theta0: arm.grasping_interval(theta0)[1])
        except (ConfigurationError, ModelError) as error:
            self.destroy_node()
            if isinstance(error, ConfigurationError):
                raise
            raise ConfigurationError(f"the UMLM parameters are refused: {error}") from error
        self.rejected: dict[str, int] = {}
        # /diagnostics: the six estimated_wrench topics count as one.
        self.health = InputHealth((JOINT_STATES_TOPIC, ODOM_TOPIC, PLAN_TOPIC, "estimated_wrench"))
        self._plan: PlannedCycle | None = None
        self._plan_stamp_ns: int | None = None
        self._last: Measurement | None = None
        self._last_stamp_ns: int | None = None
        self._last_joint_states_wall: float | None = None  # steady clock, s
        self._odom: tuple[float, float] | None = None  # vehicle x (m), speed (m/s)
        self._forces: dict[str, tuple[float, float]] = {}  # phalanx -> (N, steady time)
        self._topology = 1

        self._phase_pub = create_quiet_publisher(self, String, PHASE_TOPIC, LATCHED_QOS)
        self._topology_pub = create_quiet_publisher(self, UInt8, TOPOLOGY_TOPIC, LATCHED_QOS)
        self._diagnostics_pub = create_quiet_publisher(self, DiagnosticArray, DIAGNOSTICS_TOPIC,
                                                      STATE_QOS)
        self._motor_pub = create_quiet_publisher(self, JointState, MOTOR_COMMAND_TOPIC, STATE_QOS)
        self._cmd_vel_pub = create_quiet_publisher(self, Twist, CMD_VEL_TOPIC, STATE_QOS)
        self.create_subscription(JointState, PLAN_TOPIC, self._on_plan, LATCHED_QOS)
        # Eight topics at the simulator's rate: a joint state wakes the node, and the odometry
        # and estimates that came before it are taken with it (umlm_ros.nodes.wakeups).
        self._inputs = SubscriptionBatch(self)
        self._inputs.subscribe(JointState, JOINT_STATES_TOPIC, self._on_joint_states,
                               STATE_QOS)
        self._inputs.subscribe(Odometry, ODOM_TOPIC, self._on_odom, STATE_QOS, wakes=False)
        for name in PHALANGES:
            self._inputs.subscribe(
                WrenchStamped, ESTIMATED_WRENCH_TOPIC.format(name=name),
                lambda msg, name=name: self._on_wrench(name, msg), STATE_QOS, wakes=False)
        self.create_service(Trigger, START_SERVICE, self._on_start)
        self.create_service(Trigger, RELEASE_SERVICE, self._on_release)
        self.create_service(Trigger, ABORT_SERVICE, self._on_abort)
        self.create_service(Trigger, RESET_FAULT_SERVICE, self._on_reset_fault)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(min(0.05, self.watchdog_timeout / 5.0), self._check_watchdog,
                          clock=steady)
        self.create_timer(DIAGNOSTICS_PERIOD_S, lambda: self._publish_diagnostics(advance=True),
                          clock=steady)
        self._publish_phase([Phase.IDLE], ["start-up"])

    # ------------------------------------------------------------------ start-up
    def _read_settings(self) -> PhaseSettings:
        values = {spec.name: declare(self, spec) for spec in settings_parameters(PhaseSettings)}
        try:
            return PhaseSettings(**values)
        except ValueError as error:
            raise ConfigurationError(f"parameter {error}") from error

    # ------------------------------------------------------------------ read-outs
    @property
    def phase(self) -> Phase:
        """The machine's phase."""
        return self.machine.phase

    def estimator_available(self) -> bool:
        """Whether every phalanx has a fresh estimate (within ``estimator_timeout``)."""
        now = time.monotonic()
        return len(self._forces) == len(PHALANGES) and all(
            now - received <= self.estimator_timeout for _, received in self._forces.values())

    # ------------------------------------------------------------------ helpers

    def _drop(self, topic: str, reason: str, counted_as: str | None = None) -> None:
        self.rejected[topic] = self.rejected.get(topic, 0) + 1
        self.health.dropped(counted_as or topic, reason if counted_as is None else
                            f"{topic}: {reason}")
        self._warn(topic, f"{topic} dropped: {reason}")

    def _publish_phase(self, entered: list[Phase], reasons: list[str]) -> None:
        for index, (phase, reason) in enumerate(zip(entered, reasons, strict=True)):
            if index:
                # Depth 1 keeps only the newest for a late subscriber; a phase left in the same
                # step must still reach the live ones: wait until they have it.
                self._phase_pub.wait_for_all_acked(PHASE_ACK_TIMEOUT)
            self._phase_pub.publish(String(data=phase.value))
            line = f"phase {phase.value}" + (f": {reason}" if reason else "")
            if phase is Phase.FAULT:
                self.get_logger().error(line)
            else:
                self.get_logger().info(line)
        if entered:
            self._publish_diagnostics()

    def _apply(self, step: Step) -> None:
        """Publish what a machine step decided: phases, motor command, vehicle speed."""
        self._publish_phase(list(step.entered), list(step.reasons))
        if step.motor is not None:
            self._motor_pub.publish(motor_command_message(step.motor))
        if step.vehicle_speed is not None:
            twist = Twist()
            twist.linear.x = float(step.vehicle_speed)
            self._cmd_vel_pub.publish(twist)
        if self._last is not None:
            topology = self.machine.topology(self._last.slider_travel)
            if topology != self._topology or step.entered:
                self._topology = topology
                self._topology_pub.publish(UInt8(data=topology))

    def _grasp_force(self) -> float | None:
        if not self.estimator_available():
            return None
        return float(sum(force for force, _ in self._forces.values()))

    def _run(self, action: Callable[[], Step]) -> str | None:
        """Run a machine request; publish its step; return why it was refused, or None."""
        try:
            self._apply(action())
        except PhaseError as error:
            return str(error)
        return None

    def _restarted(self) -> bool:
        """Whether a ``joint_states`` stamp that goes back is a restarted source.

        Its stamps (simulation time for the simulator) begin again after a restart. After a
        silence that tripped the watchdog, in FAULT (no timeout and no guard runs there, and
        ``reset_fault`` then starts afresh), the new time is taken; otherwise such a stamp is
        dropped.
        """
        return self.phase is Phase.FAULT and self._silence() > self.watchdog_timeout

    # ------------------------------------------------------------------ subscriptions
    def _on_plan(self, msg: JointState) -> None:
        self.health.received(PLAN_TOPIC)
        try:
            values = plan_values(msg)
            stamp = stamp_ns_of(msg.header.stamp)
            plan = PlannedCycle(**values)
        except (CommandError, ValueError) as error:
            self._drop(PLAN_TOPIC, str(error))
            return
        except Exception as error:  # noqa: BLE001 - nothing escapes an executor callback
            self._drop(PLAN_TOPIC, f"unreadable ({error!r})")
            return
        if self.phase is not Phase.IDLE:
            if plan != self._plan:
                self._warn("plan_ignored", f"plan ignored (vehicle_x = {plan.vehicle_x:.4f} m, "
                           f"theta0 = {plan.theta0:.4f} rad): the phase is {self.phase.value} "
                           "(a cycle starts in IDLE only; this one goes on)")
            return
        self._plan, self._plan_stamp_ns = plan, stamp
        if not self.auto_start:
            self.get_logger().info(f"plan received (auto_start is false): call "
                                   f"{START_SERVICE} to run it")
            return
        self._start()

    def _start(self) -> str | None:
        if self._plan is None:
            return "no plan has been received"
        if self._last is None:
            return "no joint_states yet: the machine needs a measurement to start"
        plan = self._plan
        refused = self._run(lambda: self.machine.start(plan, self._last))
        self._plan = None  # consumed: the same plan does not start a second cycle
        return refused

    def _on_odom(self, msg: Odometry) -> None:
        self.health.received(ODOM_TOPIC)
        x = float(msg.pose.pose.position.x)
        speed = float(msg.twist.twist.linear.x)
        if not (math.isfinite(x) and math.isfinite(speed)):
            self._drop(ODOM_TOPIC, f"position.x = {x!r}, linear.x = {speed!r} not finite")
            return
        self._odom = (x, speed)

    def _on_wrench(self, name: str, msg: WrenchStamped) -> None:
        self.health.received("estimated_wrench")
        force = force_norm_of(msg)
        if not math.isfinite(force):
            given = msg.wrench.force
            self._drop(ESTIMATED_WRENCH_TOPIC.format(name=name),
                       f"wrench.force = [{given.x!r}, {given.y!r}, {given.z!r}] is not finite",
                       counted_as="estimated_wrench")
            return
        self._forces[name] = (force, time.monotonic())

    def _on_joint_states(self, msg: JointState) -> None:
        self.health.received(JOINT_STATES_TOPIC)
        try:
            # The finger angles are optional (HOLD watches them where they are measured).
            fingers = FINGER_JOINTS if set(FINGER_JOINTS) <= set(msg.name) else ()
            joints = measured_joints(msg, MEASURED + fingers)
            stamp = stamp_ns_of(msg.header.stamp)
        except CommandError as error:
            self._drop(JOINT_STATES_TOPIC, str(error))
            return
        except Exception as error:  # noqa: BLE001 - nothing escapes an executor callback
            self._drop(JOINT_STATES_TOPIC, f"unreadable ({error!r})")
            return
        if self._last_stamp_ns is not None and stamp < self._last_stamp_ns:
            if not self._restarted():
                self._drop(JOINT_STATES_TOPIC, f"stamp {stamp / 1e9:.4f} s goes back from "
                           f"{self._last_stamp_ns / 1e9:.4f} s")
                return
            self.get_logger().warning(
                f"{JOINT_STATES_TOPIC} restarted: stamp {stamp / 1e9:.4f} s after "
                f"{self._last_stamp_ns / 1e9:.4f} s and a silence that tripped the watchdog "
                "(a restarted simulator or driver); its time is taken from here on")
        self._last_joint_states_wall = time.monotonic()
        self._last_stamp_ns = stamp
        vehicle_x, vehicle_speed = self._odom if self._odom is not None else (math.nan, 0.0)
        self._last = Measurement(
            time=stamp / 1e9, theta1=joints["theta1"][0], theta0=joints["theta0"][0],
            slider_travel=joints["slider"][0], vehicle_x=vehicle_x,
            theta1_velocity=joints["theta1"][1], slider_velocity=joints["slider"][1],
            vehicle_velocity=vehicle_speed, grasp_force=self._grasp_force(),
            finger_angles=tuple(joints[name][0] for name in fingers),
        )
        if self.phase is Phase.IDLE and self._plan is not None and self.auto_start:
            self._start()  # a plan that came before the first measurement
            return
        self._apply(self.machine.update(self._last))

    # ------------------------------------------------------------------ services
    def _answer(self, response: Trigger.Response, refused: str | None,
                done: str) -> Trigger.Response:
        response.success = refused is None
        response.message = done if refused is None else refused
        if refused is not None:
            self.health.error(f"request refused: {refused}")
            self.get_logger().warning(f"request refused: {refused}")
        return response

    def _on_start(self, _request: Trigger.Request, response: Trigger.Response) -> object:
        if self.phase is not Phase.IDLE:
            return self._answer(response, f"a cycle starts in IDLE only; the phase is "
                                f"{self.phase.value}", "")
        return self._answer(response, self._start(), f"started: {self.phase.value}")

    def _on_release(self, _request: Trigger.Request, response: Trigger.Response) -> object:
        # The phase first: outside HOLD the answer is the same with or without a measurement
        # (HOLD is reached on measurements, so it always has one).
        refused = self._run(lambda: self.machine.release(self._last))
        return self._answer(response, refused, f"releasing: {self.phase.value}")

    def _on_abort(self, _request: Trigger.Request, response: Trigger.Response) -> object:
        self._apply(self.machine.fault("abort requested", self._last))
        return self._answer(response, None, "aborted: vehicle stopped, motor holding, FAULT")

    def _on_reset_fault(self, _request: Trigger.Request,
                        response: Trigger.Response) -> object:
        silent = self._silence()
        if self.phase is Phase.FAULT and silent > self.watchdog_timeout:
            # IDLE would trip the watchdog again at once.
            return self._answer(response, f"no joint_states for {silent:.2f} s (watchdog_timeout "
                                f"{self.watchdog_timeout:g} s): start or resume the simulator "
                                "(or driver) first", "")
        refused = self._run(lambda: self.machine.reset_fault(self._last))
        return self._answer(response, refused, "fault reset: IDLE")

    # ------------------------------------------------------------------ steady-clock timers
    def _silence(self) -> float:
        """Seconds (steady clock) since the last accepted ``joint_states``; 0 before the first."""
        if self._last_joint_states_wall is None:
            return 0.0
        return time.monotonic() - self._last_joint_states_wall

    def _check_watchdog(self) -> None:
        if self._last_joint_states_wall is None or self.phase is Phase.FAULT:
            return
        silent = self._silence()
        if silent > self.watchdog_timeout:
            self._apply(self.machine.fault(
                f"watchdog: no joint_states for {silent:.2f} s (watchdog_timeout "
                f"{self.watchdog_timeout:g} s)", self._last))

    def _publish_diagnostics(self, advance: bool = False) -> None:
        phase = self.phase
        estimator = self.estimator_available()
        # As the guards see it now: none while the estimate is absent (as force_estimate).
        grasp_force = self._grasp_force() if estimator else None
        status = DiagnosticStatus(name=f"{self.get_name()}: phase", hardware_id="umlm")
        if phase is Phase.FAULT:
            status.level, status.message = DiagnosticStatus.ERROR, f"FAULT: {self.machine.reason}"
        elif not estimator and phase in IN_HAND:
            status.level = DiagnosticStatus.WARN
            status.message = (f"{phase.value}, degraded: no force estimate, kinematic guards "
                              "alone")
        else:
            status.level, status.message = DiagnosticStatus.OK, phase.value
        status.values = [
            KeyValue(key="phase", value=phase.value),
            KeyValue(key="reason", value=self.machine.reason),
            KeyValue(key="topology", value=str(self._topology)),
            KeyValue(key="force_estimate", value="available" if estimator else "absent"),
            KeyValue(key="grasp_force", value="none" if grasp_force is None else
                     f"{grasp_force:.2f}"),
            KeyValue(key="joint_states", value="never" if self._last_stamp_ns is None else
                     f"{time.monotonic() - self._last_joint_states_wall:.3f} s ago"),
            *(KeyValue(key=key, value=value)
              for key, value in self.health.values(advance=advance).items()),
        ]
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics_pub.publish(array)


def main(args: list[str] | None = None) -> int:
    """Run the node until SIGINT or SIGTERM; 0 then, 2 for a refused parameter."""
    return run_nodes(args, [PhaseManager], NODE_NAME)


if __name__ == "__main__":
    sys.exit(main())
