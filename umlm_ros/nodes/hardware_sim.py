"""The MuJoCo simulator behind the hardware's topics: ``ros2 run umlm_ros hardware_sim``.

A real motor driver could replace this node behind the same topics (docs/interfaces.md,
section ``hardware_sim``). Default namespace ``/umlm``; every name is relative except
``/clock``, so ``--ros-args -r __ns:=/other`` moves the whole interface.

The node is a thin adapter: parameters, topics and services. The simulation runs in
:class:`~umlm_ros.sim.runner.SimulationRunner` (ROS-free: a physics thread with a request
queue, pacing to ``real_time_factor``, pause and reset, divergence handling, throughput
counters). The executor thread runs the subscriptions and services: they check their input
and post a request to the runner, which applies it between two blocks of at most 10 ms of
simulation time; a service answers once its request has been applied. The runner calls back
every publish period on its thread, where the node reads the scene (``SceneReadout``) and
publishes.

Simulation time is published on ``/clock`` and stamps every message; it keeps running across
``sim/reset`` (the physics restarts from its keyframe, the clock never jumps back), so nodes
with ``use_sim_time`` need no reset handling. The simulator never follows ``use_sim_time``
itself: it is the clock.

Parameters: the node's own (:data:`PARAMETERS`) and every UMLM parameter of the packaged
``config/umlm.yaml``, declared read-only from the model's schema
(:func:`~umlm_ros.nodes.parameters.declare_umlm_parameters`), so ``--params-file`` works.
"""

from __future__ import annotations

import collections
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, Twist, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock as RclpyClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger

from umlm_ros.model import ModelError, UMLMParameters
from umlm_ros.model.commands import check_motor_command, check_vehicle_speed
from umlm_ros.nodes.conversions import (
    clock_message,
    joint_state_message,
    motor_command_from_joint_state,
    odometry_message,
    pose_stamped_message,
    vehicle_speed_from_twist,
    wrench_stamped_message,
)
from umlm_ros.nodes.errors import CommandError, ConfigurationError
from umlm_ros.nodes.health import (
    DIAGNOSTICS_PERIOD_S,
    DIAGNOSTICS_TOPIC,
    InputHealth,
    publish_statuses,
    status,
)
from umlm_ros.nodes.launching import run_nodes
from umlm_ros.nodes.parameters import (
    NodeParameter,
    RefusedChangesLogged,
    declare,
    declare_umlm_parameters,
)
from umlm_ros.nodes.throttle import WarningThrottle
from umlm_ros.sim.objects import OBJECT_NAMES
from umlm_ros.sim.readout import PHALANX_BODIES, SceneReadout
from umlm_ros.sim.runner import CMD_VEL_TIMEOUT_S, Request, SimulationRunner, Throughput
from umlm_ros.sim.scene import UMLMScene
from umlm_ros.sim.scene_options import SceneOptions

NODE_NAME = "hardware_sim"
DEFAULT_NAMESPACE = "/umlm"

# Topic and service names (relative: they follow the node's namespace), docs/interfaces.md.
CLOCK_TOPIC = "/clock"
JOINT_STATES_TOPIC = "joint_states"
ODOM_TOPIC = "odom"
OBJECT_POSE_TOPIC = "sim/object_pose"
CONTACT_WRENCH_TOPIC = "sim/contact_wrench/{name}"  # name: left_1 ... right_3
MOTOR_COMMAND_TOPIC = "motor_command"
CMD_VEL_TOPIC = "cmd_vel"
RESET_SERVICE = "sim/reset"
PAUSE_SERVICE = "sim/pause"
DROP_OBJECT_SERVICE = "sim/drop_object"

MOTOR_JOINT = "theta1"
WORLD_FRAME = "world"
ODOM_FRAME = "odom"
BASE_FRAME = "base_link"

REQUEST_TIMEOUT_S = 5.0  # a service gives up waiting for the physics thread after this, s
QOS_DEPTH = 10
SERVICE_QOS = QoSProfile(depth=100)


# ---------------------------------------------------------------------- parameters
SEED_MAX = 2**31 - 1
OBJECT_XY_LIMIT = 3.0  # m: the ground plane's half size
OBJECT_Z_LIMIT = 2.0  # m
OBJECT_BELOW_LIMIT = 0.5  # m below the ground: fallen off the plane's edge

PARAMETERS: dict[str, NodeParameter] = {
    item.name: item
    for item in (
        NodeParameter(
            "object", "sphere", "grasped object (Table 1)",
            constraints=f"one of {', '.join(OBJECT_NAMES)}",
        ),
        NodeParameter(
            "object_position", Parameter.Type.DOUBLE_ARRAY,
            "object position (x, y, z) in the world frame; not set: on the support below the "
            "open fingertips at the pre-grasp pose", unit="m",
            constraints=f"3 values, |x|, |y| <= {OBJECT_XY_LIMIT:g} m, "
                        f"0 <= z <= {OBJECT_Z_LIMIT:g} m",
        ),
        NodeParameter(
            "support_height", Parameter.Type.DOUBLE,
            "height of a fixed pedestal under the object, 0: none; not set: the simulator's "
            "default (umlm_ros.sim.scene_options.SceneOptions.support_height)",
            unit="m", low=0.0, high=1.0,
        ),
        NodeParameter(
            "timestep", SceneOptions.timestep, "simulation time step", unit="s",
            low=1e-4, high=2e-3,
        ),
        NodeParameter(
            "real_time_factor", 1.0,
            "simulated seconds per wall-clock second; 0: as fast as possible. May be changed "
            "at run time", low=0.0, high=100.0, read_only=False,
        ),
        NodeParameter(
            "publish_rate", 100.0,
            "rate of /clock and of every state topic, per second of simulation time; rounded "
            "to a whole number of time steps", unit="Hz", low=1.0, high=1000.0,
        ),
        NodeParameter(
            "seed", 0, "seed of the simulation's randomness (the irregular object's shape)",
            low=0, high=SEED_MAX, integer=True,
        ),
        NodeParameter(
            "cmd_vel_timeout", CMD_VEL_TIMEOUT_S,
            "a moving vehicle stops (speed 0, with a warning) when no cmd_vel came for this "
            "long, in simulation time: a lost link or a dead controller cannot leave it "
            "driving; the motor holds its last target", unit="s", low=0.01, high=10.0,
        ),
    )
}


@dataclass(frozen=True)
class HardwareSimConfig:
    """The node's own parameters, read once at start-up (SI units, see :data:`PARAMETERS`).

    The ranges were checked by rclpy against the descriptors; this checks what a descriptor
    cannot express (the object's name, the position's length, the rate against the step).
    """

    gripper_group: str
    object_name: str = "sphere"
    object_position: tuple[float, float, float] | None = None
    support_height: float | None = None
    timestep: float = SceneOptions.timestep
    real_time_factor: float = 1.0
    publish_rate: float = 100.0
    seed: int = 0
    cmd_vel_timeout: float = CMD_VEL_TIMEOUT_S

    def __post_init__(self) -> None:
        if self.object_name not in OBJECT_NAMES:
            raise PARAMETERS["object"].refused(self.object_name)
        if self.object_position is not None:
            position = tuple(self.object_position)
            if len(position) != 3 or not all(math.isfinite(v) for v in position) or not (
                abs(position[0]) <= OBJECT_XY_LIMIT and abs(position[1]) <= OBJECT_XY_LIMIT
                and 0.0 <= position[2] <= OBJECT_Z_LIMIT
            ):
                raise PARAMETERS["object_position"].refused(list(position))
        if self.publish_rate * self.timestep > 1.0:
            raise ConfigurationError(
                f"parameter publish_rate = {self.publish_rate!r} Hz is faster than one message "
                f"per time step: allowed [{PARAMETERS['publish_rate'].low:g}, "
                f"{1.0 / self.timestep:g}] Hz with timestep = {self.timestep!r} s"
            )

    @property
    def steps_per_publish(self) -> int:
        """Time steps between two publications (publish_rate rounded to whole steps)."""
        return max(1, round(1.0 / (self.publish_rate * self.timestep)))


# ---------------------------------------------------------------------- the node
class HardwareSim(RefusedChangesLogged, Node):
    """The UMLM on its vehicle in MuJoCo, behind the topics and services of the hardware.

    Parameters
    ----------
    autostart : bool
        Start the physics thread at once; with False, call :meth:`start`.
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``cli_args``,
        ``parameter_overrides``, ...). ``namespace`` defaults to ``/umlm``.

    Raises
    ------
    ConfigurationError
        If a parameter is refused; the message names it and gives the allowed values.
    """

    def __init__(self, *, autostart: bool = True, **kwargs: object) -> None:
        kwargs.setdefault("namespace", DEFAULT_NAMESPACE)
        super().__init__(NODE_NAME, **kwargs)
        if self.get_parameter("use_sim_time").value:
            # The simulator is the clock: it paces itself and must never wait for its own
            # /clock (in bringup a global use_sim_time:=true reaches every node).
            self.set_parameters([Parameter("use_sim_time", value=False)])
            self.get_logger().info("use_sim_time ignored: hardware_sim publishes /clock")
        self.rejected: collections.Counter[str] = collections.Counter()
        self.health = InputHealth((MOTOR_COMMAND_TOPIC, CMD_VEL_TOPIC))
        self.divergence_resets = 0  # divergences, each answered by a reset and a pause
        self.published = 0  # state publications (physics thread)
        self.object_outside = False  # the object's centre is off the ground plane
        self._warn = WarningThrottle(self.get_logger())
        try:
            self.params = declare_umlm_parameters(self)
            self.config = self._read_parameters(self.params)
            self._scene = self._build_scene(self.config, self.params)
        except ConfigurationError:
            self.destroy_node()
            raise
        self._readout = SceneReadout(self._scene)
        effective = 1.0 / (self.config.steps_per_publish * self.config.timestep)
        if not math.isclose(effective, self.config.publish_rate, rel_tol=1e-6):
            self.get_logger().info(
                f"publish_rate = {self.config.publish_rate:g} Hz is not a whole number of "
                f"time steps: publishing every {self.config.steps_per_publish} steps "
                f"({effective:.6g} Hz)"
            )

        qos = QoSProfile(depth=QOS_DEPTH)
        self._clock_pub = self.create_publisher(Clock, CLOCK_TOPIC, qos)
        self._joint_pub = self.create_publisher(JointState, JOINT_STATES_TOPIC, qos)
        self._odom_pub = self.create_publisher(Odometry, ODOM_TOPIC, qos)
        self._object_pub = self.create_publisher(PoseStamped, OBJECT_POSE_TOPIC, qos)
        self._wrench_pubs = [
            self.create_publisher(WrenchStamped, CONTACT_WRENCH_TOPIC.format(name=name), qos)
            for name in PHALANX_BODIES
        ]
        self._clock_msg = Clock()
        self._joint_msg = JointState()
        self._odom_msg = Odometry()
        self._object_msg = PoseStamped()
        self._wrench_msgs = [WrenchStamped() for _ in PHALANX_BODIES]

        self.runner = SimulationRunner(
            self._scene,
            steps_per_state=self.config.steps_per_publish,
            real_time_factor=self.config.real_time_factor,
            on_state=self._publish_state,
            warn=self._runner_warning,
            error=self._runner_error,
            on_failure=self._on_failure,
            cmd_vel_timeout=self.config.cmd_vel_timeout,
        )
        self.limits = self.runner.limits

        self.create_subscription(JointState, MOTOR_COMMAND_TOPIC, self._on_motor_command, qos)
        self.create_subscription(Twist, CMD_VEL_TOPIC, self._on_cmd_vel, qos)
        # A service answers once the physics thread has applied its request, so callbacks wait
        # (about a millisecond each); a deep request queue keeps a burst of calls from being
        # dropped by the default depth of 10 while they do.
        self.create_service(Trigger, RESET_SERVICE, self._on_reset, qos_profile=SERVICE_QOS)
        self.create_service(SetBool, PAUSE_SERVICE, self._on_pause, qos_profile=SERVICE_QOS)
        self.create_service(Trigger, DROP_OBJECT_SERVICE, self._on_drop_object,
                            qos_profile=SERVICE_QOS)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, qos)
        self._diagnostics_mark = (time.monotonic(), 0, 0)  # wall s, sim ns, publications
        self.create_timer(DIAGNOSTICS_PERIOD_S, self.publish_diagnostics,
                          clock=RclpyClock(clock_type=ClockType.STEADY_TIME))

        self.get_logger().info(
            f"simulating object {self.config.object_name!r}, gripper group "
            f"{self.config.gripper_group!r}, timestep {self.config.timestep:g} s, "
            f"real_time_factor {self.config.real_time_factor:g}, publishing at "
            f"{effective:g} Hz of sim time; the vehicle stops after "
            f"{self.config.cmd_vel_timeout:g} s of sim time without cmd_vel"
        )
        if autostart:
            self.start()

    def start(self) -> None:
        """Start the physics thread (once; the constructor does it unless ``autostart=False``)."""
        self.runner.start()

    # ------------------------------------------------------------------ start-up
    def _read_parameters(self, params: UMLMParameters) -> HardwareSimConfig:
        position = declare(self, PARAMETERS["object_position"])
        return HardwareSimConfig(
            gripper_group=params.gripper_group,
            object_name=declare(self, PARAMETERS["object"]),
            object_position=None if position is None else tuple(float(v) for v in position),
            support_height=declare(self, PARAMETERS["support_height"]),
            timestep=declare(self, PARAMETERS["timestep"]),
            real_time_factor=declare(self, PARAMETERS["real_time_factor"]),
            publish_rate=declare(self, PARAMETERS["publish_rate"]),
            seed=declare(self, PARAMETERS["seed"]),
            cmd_vel_timeout=declare(self, PARAMETERS["cmd_vel_timeout"]),
        )

    @staticmethod
    def _build_scene(config: HardwareSimConfig, params: UMLMParameters) -> UMLMScene:
        # Options left unset take the simulator's defaults (SceneOptions).
        options: dict[str, object] = {}
        if config.object_position is not None:
            options["object_pos"] = config.object_position
        if config.support_height is not None:
            options["support_height"] = config.support_height
        try:
            return UMLMScene.from_parameters(
                params,
                object_name=config.object_name,
                irregular_seed=config.seed,
                timestep=config.timestep,
                **options,
            )
        except (ModelError, ValueError) as error:
            raise ConfigurationError(f"cannot build the scene from the parameters: {error}") \
                from error

    # ------------------------------------------------------------------ parameters at run time
    def _on_parameters_set(self, parameters: Sequence[Parameter]) -> None:
        # rclpy has already checked the value against the descriptor's range (NaN and inf
        # are out of every range); only real_time_factor is not read-only.
        for parameter in parameters:
            if parameter.name == "real_time_factor":
                self.config = replace(self.config, real_time_factor=float(parameter.value))
                self.runner.set_real_time_factor(self.config.real_time_factor)

    # ------------------------------------------------------------------ public read-outs
    @property
    def failure(self) -> BaseException | None:
        """Why the physics thread stopped, or None while it runs or after a clean stop."""
        return self.runner.failure

    @property
    def motor_target(self) -> float:
        """The target theta1 the servo moves towards, rad."""
        return self.runner.motor_target

    @property
    def motor_torque_limit(self) -> float:
        """The torque limit in force, N*m."""
        return self.runner.motor_torque_limit

    @property
    def vehicle_command(self) -> float:
        """The commanded vehicle speed, m/s."""
        return self.runner.vehicle_command

    @property
    def vehicle_timeouts(self) -> list[int]:
        """Simulation times (ns) at which the cmd_vel timeout stopped the vehicle."""
        return list(self.runner.vehicle_timeouts)

    @property
    def paused(self) -> bool:
        """Whether the physics is paused."""
        return self.runner.paused

    def sim_time_ns(self) -> int:
        """Return the simulation time on /clock, integer ns (it keeps running across resets)."""
        return self.runner.sim_time_ns()

    @property
    def last_reset_ns(self) -> int:
        """Simulation time of the last reset (0: none), ns; later stamps are after it."""
        return self.runner.last_reset_ns

    def throughput(self) -> Throughput:
        """Return the simulated time and the wall time spent on it, so far."""
        return self.runner.throughput()

    # ------------------------------------------------------------------ executor callbacks

    def _runner_warning(self, kind: str, text: str) -> None:
        self.health.error(text)
        if kind == "cmd_vel_timeout":  # one event a stop: never throttled
            self.get_logger().warning(f"{CMD_VEL_TOPIC} timeout: {text}")
        else:
            self._warn(kind, text)

    def _runner_error(self, kind: str, text: str) -> None:
        if kind == "diverged":
            self.divergence_resets += 1
            text += f" (call {PAUSE_SERVICE} with data: false)"
        self.health.error(text.splitlines()[0])
        self.get_logger().error(text)

    def diagnostics_status(self) -> DiagnosticStatus:
        """Return the simulator's health: real-time factor, divergence resets, inputs, errors.

        The measured factor and the publication rate span the time since the previous call.
        """
        now, sim_ns, published = time.monotonic(), self.sim_time_ns(), self.published
        then, sim_then, published_then = self._diagnostics_mark
        self._diagnostics_mark = (now, sim_ns, published)
        elapsed = now - then
        measured = (sim_ns - sim_then) / 1e9 / elapsed if elapsed > 0.0 else 0.0
        asked = self.runner.real_time_factor
        done = self.throughput()
        if self.failure is not None:
            level, message = DiagnosticStatus.ERROR, f"the physics thread failed: {self.failure!r}"
        elif self.paused:
            level = DiagnosticStatus.WARN
            message = "paused" + (f" ({self.divergence_resets} divergence resets)"
                                  if self.divergence_resets else "")
        elif asked > 0.0 and measured < 0.9 * asked:
            level = DiagnosticStatus.WARN
            message = f"real_time_factor {asked:g} not reached: {measured:.3f}"
        else:
            level, message = DiagnosticStatus.OK, f"running at {measured:.3f}x real time"
        values = {
            "real_time_factor": f"{asked:g}",
            "real_time_factor_measured": f"{measured:.4f}",
            "capacity": f"{done.capacity:.3f}",
            "sim_time_s": f"{sim_ns / 1e9:.3f}",
            "paused": str(self.paused).lower(),
            "divergence_resets": str(self.divergence_resets),
            "published": str(published),
            "rate_published_Hz": f"{(published - published_then) / elapsed:.2f}"
                                 if elapsed > 0.0 else "0.00",
            **self.health.values(),
            "clamped_motor_command": str(self.rejected[MOTOR_COMMAND_TOPIC + ":clamped"]),
            "clamped_cmd_vel": str(self.rejected[CMD_VEL_TOPIC + ":clamped"]),
        }
        return status(level, f"{NODE_NAME}: simulation", message, values)

    def publish_diagnostics(self) -> None:
        """Publish :meth:`diagnostics_status` on /diagnostics (every second, steady clock)."""
        publish_statuses(self, self._diagnostics_pub, [self.diagnostics_status()])

    def _on_failure(self, error: BaseException) -> None:
        if self.context.ok():
            self.get_logger().fatal(f"the physics thread failed: {error!r}; shutting down")
            self.context.try_shutdown()

    def _parse_or_drop(self, topic: str, key: str, parse: Callable, msg: object) -> object:
        """Return ``parse(msg)``, or None after a throttled warning if the message is bad.

        Nothing escapes an executor callback: an unexpected error drops the message too.
        """
        try:
            return parse(msg)
        except CommandError as error:
            reason = str(error)
        except Exception as error:  # noqa: BLE001 - nothing escapes an executor callback
            reason = f"unreadable ({error!r})"
        self.rejected[topic] += 1
        self.health.dropped(topic, reason)
        self._warn(key, f"{topic} dropped: {reason}")
        return None

    def _on_motor_command(self, msg: JointState) -> None:
        self.health.received(MOTOR_COMMAND_TOPIC)
        parsed = self._parse_or_drop(
            MOTOR_COMMAND_TOPIC, "motor_command",
            lambda m: check_motor_command(motor_command_from_joint_state(m, MOTOR_JOINT),
                                          self.limits),
            msg,
        )
        if parsed is None:
            return
        command, notes = parsed
        if notes:  # one warning per message, naming every clamped field
            self.rejected[MOTOR_COMMAND_TOPIC + ":clamped"] += 1
            self.health.error(f"{MOTOR_COMMAND_TOPIC}: {'; '.join(notes)}")
            self._warn("motor_command_clamped", "; ".join(notes))
        if not command.empty:
            self.runner.command_motor(command)

    def _on_cmd_vel(self, msg: Twist) -> None:
        self.health.received(CMD_VEL_TOPIC)
        parsed = self._parse_or_drop(CMD_VEL_TOPIC, "cmd_vel", vehicle_speed_from_twist, msg)
        if parsed is None:
            return
        speed, ignored = parsed
        if ignored:
            self._warn("cmd_vel_ignored",
                       f"{CMD_VEL_TOPIC}: the vehicle moves along x only; ignored "
                       f"{', '.join(ignored)}")
        speed, notes = check_vehicle_speed(speed, self.limits)
        if notes:
            self.rejected[CMD_VEL_TOPIC + ":clamped"] += 1
            self.health.error(f"{CMD_VEL_TOPIC} linear.x: {'; '.join(notes)}")
            self._warn("cmd_vel_clamped", f"{CMD_VEL_TOPIC} linear.x: {'; '.join(notes)}")
        self.runner.command_vehicle(speed)

    def _answer(self, request: Request, response: object) -> object:
        if not self.runner.running:
            response.success, response.message = False, "the physics thread is not running"
            return response
        if not request.wait(REQUEST_TIMEOUT_S):
            response.success = False
            response.message = f"the physics thread did not answer within {REQUEST_TIMEOUT_S} s"
            return response
        response.success, response.message = request.success, request.message
        return response

    def _on_reset(self, _request: Trigger.Request, response: Trigger.Response) -> object:
        try:
            self._answer(self.runner.reset(), response)
            if response.success:
                response.message += f", object {self.config.object_name!r} re-placed"
            return response
        except Exception as error:  # noqa: BLE001 - nothing escapes an executor callback
            response.success, response.message = False, f"reset failed: {error!r}"
            return response

    def _on_drop_object(self, _request: Trigger.Request, response: Trigger.Response) -> object:
        def drop() -> str:  # on the physics thread, between two blocks
            x, y, z = self._scene.remove_object()
            return (f"object {self.config.object_name!r} taken out of the gripper at sim time "
                    f"{self.runner.sim_time_ns() / 1e9:.4f} s: put at ({x:.3f}, {y:.3f}, "
                    f"{z:.3f}) m, it falls to the ground there; sim/reset puts it back")

        try:
            return self._answer(self.runner.post(drop), response)
        except Exception as error:  # noqa: BLE001 - nothing escapes an executor callback
            response.success, response.message = False, f"drop_object failed: {error!r}"
            return response

    def _on_pause(self, request: SetBool.Request, response: SetBool.Response) -> object:
        try:
            return self._answer(self.runner.set_paused(bool(request.data)), response)
        except Exception as error:  # noqa: BLE001 - nothing escapes an executor callback
            response.success, response.message = False, f"pause failed: {error!r}"
            return response

    # ------------------------------------------------------------------ physics thread
    def _publish_state(self, stamp: int) -> None:
        """Publish the state on every topic that has a subscriber (on the physics thread).

        A topic nobody listens to is neither read out nor built (0.7 us to ask, against 10
        to 150 us to build and publish): with ``real_time_factor`` 0 that is the difference
        between a consumer of /clock and joint_states slowing the physics by half or by a
        fifth. A new subscriber gets the next message, at most one publish period later.
        """
        readout = self._readout
        self.published += 1
        self._check_workspace(readout)
        if self._clock_pub.get_subscription_count():
            self._clock_pub.publish(clock_message(stamp, self._clock_msg))
        if self._joint_pub.get_subscription_count():
            joints = readout.joints()
            self._joint_pub.publish(joint_state_message(
                stamp, readout.names, joints.position, joints.velocity, joints.effort,
                self._joint_msg))
        if self._odom_pub.get_subscription_count():
            position, quat_wxyz = readout.body_pose(readout.vehicle_body)
            linear, angular = readout.body_velocity_local(readout.vehicle_body)
            self._odom_pub.publish(odometry_message(
                stamp, ODOM_FRAME, BASE_FRAME, position, quat_wxyz, linear, angular,
                self._odom_msg))
        if self._object_pub.get_subscription_count():
            position, quat_wxyz = readout.body_pose(readout.object_body)
            self._object_pub.publish(pose_stamped_message(
                stamp, WORLD_FRAME, position, quat_wxyz, self._object_msg))
        listened = [publisher.get_subscription_count() > 0 for publisher in self._wrench_pubs]
        if any(listened):
            wrenches = readout.phalanx_wrenches()
            for row, (body, publisher, msg) in enumerate(zip(
                    PHALANX_BODIES.values(), self._wrench_pubs, self._wrench_msgs,
                    strict=True)):
                if listened[row]:
                    publisher.publish(wrench_stamped_message(
                        stamp, body, wrenches.force[row], wrenches.torque[row], msg))

    def _check_workspace(self, readout: SceneReadout) -> None:
        """Warn once when the object leaves the ground plane (and once when it is back)."""
        position, _ = readout.body_pose(readout.object_body)
        outside = bool(abs(position[0]) > OBJECT_XY_LIMIT or abs(position[1]) > OBJECT_XY_LIMIT
                       or position[2] < -OBJECT_BELOW_LIMIT)
        if outside != self.object_outside:
            self.object_outside = outside
            where = f"({position[0]:.3f}, {position[1]:.3f}, {position[2]:.3f}) m"
            if outside:
                self.get_logger().warning(
                    f"the object left the workspace (|x|, |y| <= {OBJECT_XY_LIMIT:g} m, the "
                    f"ground plane): it is at {where}; sim/reset puts it back")
            else:
                self.get_logger().info(f"the object is back in the workspace at {where}")

    # ------------------------------------------------------------------ shutdown
    def stop(self, timeout: float = 5.0) -> None:
        """Stop the physics thread (idempotent); its pending requests are answered."""
        runner = getattr(self, "runner", None)
        if runner is not None:
            runner.stop(timeout)

    def destroy_node(self) -> None:
        """Stop the physics thread, then destroy the node."""
        self.stop()
        super().destroy_node()

    def on_exit(self) -> None:
        """Log what the physics thread did (called on the way out of the process)."""
        if self.failure is None:
            done = self.throughput()
            rclpy.logging.get_logger(NODE_NAME).info(
                f"simulated {done.simulated:.3f} s; stepping took {done.stepping:.3f} s and "
                f"publishing {done.publishing:.3f} s of wall time (capacity "
                f"{done.capacity:.2f}x real time)")


def main(args: list[str] | None = None) -> int:
    """Run the node until SIGINT or SIGTERM; return the exit code.

    0 on a signal, 2 for a refused parameter or command line (the message names it), 1 if
    the physics thread failed (:func:`umlm_ros.nodes.launching.run_nodes`).
    """
    return run_nodes(args, [lambda: HardwareSim(autostart=False)], NODE_NAME)


if __name__ == "__main__":
    sys.exit(main())
