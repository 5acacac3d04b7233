"""The MuJoCo simulator behind the hardware's topics: ``ros2 run umlm_ros hardware_sim``.

A real motor driver could replace this node behind the same topics (docs/interfaces.md,
section ``hardware_sim``). Default namespace ``/umlm``; every name is relative except
``/clock``, so ``--ros-args -r __ns:=/other`` moves the whole interface.

Threading and pacing
--------------------
One dedicated *physics thread* owns the :class:`~umlm_ros.sim.scene.UMLMScene`: it alone
steps it, reads it and publishes the state. The executor thread (``rclpy.spin`` in
:func:`main`) runs the subscriptions and services. Those never touch the scene; they check
their input and post a request to the physics thread's queue, which applies it between two
blocks of at most 10 ms of simulation time, so commands land in a deterministic order and
MuJoCo is never entered from two threads. A service answers once its request has been applied.

Why a thread rather than a timer: with ``real_time_factor`` 0 the physics must run flat out.
A timer would put the rclpy executor's own overhead (a wait-set round trip per callback) into
every block and would have to bound its work by hand to keep the services responsive. In a
thread, ``mj_step`` releases the GIL, so the executor thread wakes within microseconds of a
message while the physics keeps one core busy; there is no lock for the executor to wait on.

Pacing with ``real_time_factor`` r > 0: before each block the thread waits until the wall
clock has caught up with ``t_sim / r`` since an anchor (set at start, on resume and when r
changes), so the simulation leads real time by at most one block. If it falls behind by more
than 0.5 s (r too high for the machine) it warns, re-anchors and does not try to catch up in a
burst. The waits are on an event that any request sets, so a pause or reset is served at once
even at a small r.

Simulation time is published on ``/clock`` and stamps every message; it keeps running across
``sim/reset`` (the physics restarts from its keyframe, the clock never jumps back), so nodes
with ``use_sim_time`` need no reset handling.
"""

from __future__ import annotations

import collections
import math
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import rclpy
from geometry_msgs.msg import PoseStamped, Twist, WrenchStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterUninitializedException,
)
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger

from umlm_ros.model import ModelError, UMLMParameters, load_parameters
from umlm_ros.model.parameters import default_config_path
from umlm_ros.nodes.conversions import (
    MotorCommand,
    clock_message,
    joint_state_message,
    motor_command_from_joint_state,
    odometry_message,
    pose_stamped_message,
    seconds_to_ns,
    vehicle_speed_from_twist,
    wrench_stamped_message,
)
from umlm_ros.nodes.errors import CommandError, ConfigurationError
from umlm_ros.sim.errors import SimulationDivergedError
from umlm_ros.sim.mjcf import MOTOR_ACTUATOR, VEHICLE_ACTUATOR, SceneOptions
from umlm_ros.sim.objects import OBJECT_NAMES
from umlm_ros.sim.readout import PHALANX_BODIES, SceneReadout
from umlm_ros.sim.scene import UMLMScene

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

MOTOR_JOINT = "theta1"
WORLD_FRAME = "world"
ODOM_FRAME = "odom"
BASE_FRAME = "base_link"

MAX_BLOCK_S = 0.01  # longest stretch of sim time stepped between two looks at the queue, s
MAX_LAG_S = 0.5  # behind real time by more than this: warn and re-anchor the pacing, s
MAX_WAIT_S = 0.1  # longest single wait of the physics thread, s
REQUEST_TIMEOUT_S = 5.0  # a service gives up waiting for the physics thread after this, s
WARNING_PERIOD_S = 2.0  # throttle of the bad-input warnings, per kind, s
QOS_DEPTH = 10
SIGNAL_POLL_S = 0.1  # longest executor wait in main(), so that a signal is seen in time, s


# ---------------------------------------------------------------------- parameters
@dataclass(frozen=True)
class _Declared:
    """One ROS parameter of the node: default, unit, range and whether it is read-only."""

    name: str
    default: object  # a value, or a Parameter.Type for "declared, not set"
    description: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    read_only: bool = True
    constraints: str = ""
    integer: bool = False

    def range_text(self) -> str:
        if self.low is None:
            return self.constraints
        if self.integer:
            return f"[{int(self.low)}, {int(self.high)}]"
        return f"[{self.low:g}, {self.high:g}] {self.unit}".rstrip()

    def descriptor(self) -> ParameterDescriptor:
        descriptor = ParameterDescriptor(
            name=self.name,
            description=f"{self.description} ({self.unit})" if self.unit else self.description,
            read_only=self.read_only,
            additional_constraints=self.constraints,
        )
        if self.low is not None and self.integer:
            descriptor.integer_range = [
                IntegerRange(from_value=int(self.low), to_value=int(self.high), step=1)
            ]
        elif self.low is not None:
            descriptor.floating_point_range = [
                FloatingPointRange(from_value=float(self.low), to_value=float(self.high),
                                   step=0.0)
            ]
        return descriptor


SEED_MAX = 2**31 - 1
OBJECT_XY_LIMIT = 3.0  # m: the ground plane's half size
OBJECT_Z_LIMIT = 2.0  # m

PARAMETERS: dict[str, _Declared] = {
    item.name: item
    for item in (
        _Declared(
            "params_files", Parameter.Type.STRING_ARRAY,
            "ROS 2 params files with the UMLM parameters, merged in order (later files "
            "override earlier ones); default: the packaged config/umlm.yaml. Add an "
            "optimiser's group file after it to select its group",
            constraints="existing files in the ROS 2 params-file format",
        ),
        _Declared(
            "gripper_group", Parameter.Type.STRING,
            "gripper design group: A, B or a name under gripper_groups in params_files; "
            "default: the files' gripper_group",
            constraints="a name under gripper_groups in params_files",
        ),
        _Declared(
            "object", "sphere", "grasped object (Table 1)",
            constraints=f"one of {', '.join(OBJECT_NAMES)}",
        ),
        _Declared(
            "object_position", Parameter.Type.DOUBLE_ARRAY,
            "object position (x, y, z) in the world frame; not set: on the support below the "
            "open fingertips at the pre-grasp pose", unit="m",
            constraints=f"3 values, |x|, |y| <= {OBJECT_XY_LIMIT:g} m, "
                        f"0 <= z <= {OBJECT_Z_LIMIT:g} m",
        ),
        _Declared(
            "support_height", Parameter.Type.DOUBLE,
            "height of a fixed pedestal under the object, 0: none; not set: the simulator's "
            "default (umlm_ros.sim.mjcf.SceneOptions.support_height)",
            unit="m", low=0.0, high=1.0,
        ),
        _Declared(
            "timestep", SceneOptions.timestep, "simulation time step", unit="s",
            low=1e-4, high=2e-3,
        ),
        _Declared(
            "real_time_factor", 1.0,
            "simulated seconds per wall-clock second; 0: as fast as possible. May be changed "
            "at run time", low=0.0, high=100.0, read_only=False,
        ),
        _Declared(
            "publish_rate", 100.0,
            "rate of /clock and of every state topic, per second of simulation time; rounded "
            "to a whole number of time steps", unit="Hz", low=1.0, high=1000.0,
        ),
        _Declared(
            "seed", 0, "seed of the simulation's randomness (the irregular object's shape)",
            low=0, high=SEED_MAX, integer=True,
        ),
    )
}


@dataclass(frozen=True)
class HardwareSimConfig:
    """The node's parameters, read once at start-up (SI units, see :data:`PARAMETERS`)."""

    params_files: tuple[str, ...]
    gripper_group: str
    object_name: str = "sphere"
    object_position: tuple[float, float, float] | None = None
    support_height: float | None = None
    timestep: float = SceneOptions.timestep
    real_time_factor: float = 1.0
    publish_rate: float = 100.0
    seed: int = 0

    def __post_init__(self) -> None:
        if self.object_name not in OBJECT_NAMES:
            raise _refused("object", self.object_name)
        if self.object_position is not None:
            position = tuple(self.object_position)
            if len(position) != 3 or not all(math.isfinite(v) for v in position) or not (
                abs(position[0]) <= OBJECT_XY_LIMIT and abs(position[1]) <= OBJECT_XY_LIMIT
                and 0.0 <= position[2] <= OBJECT_Z_LIMIT
            ):
                raise _refused("object_position", list(position))
        if self.support_height is not None:
            check_range("support_height", self.support_height)
        for name, value in (("timestep", self.timestep),
                            ("real_time_factor", self.real_time_factor),
                            ("publish_rate", self.publish_rate), ("seed", self.seed)):
            check_range(name, value)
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


def _refused(name: str, value: object, detail: str = "") -> ConfigurationError:
    spec = PARAMETERS[name]
    text = f"parameter {name} = {value!r} is refused: allowed {spec.range_text()}"
    return ConfigurationError(text + (f" ({detail})" if detail else ""))


def check_range(name: str, value: float) -> None:
    """Raise :class:`ConfigurationError` unless ``value`` is finite and in ``name``'s range."""
    spec = PARAMETERS[name]
    if isinstance(value, bool) or not isinstance(value, int | float) or not (
        math.isfinite(value) and spec.low <= value <= spec.high
    ):
        raise ConfigurationError(
            f"parameter {name} = {value!r} is outside the allowed range {spec.range_text()} "
            f"({spec.description})"
        )


# ---------------------------------------------------------------------- commands
@dataclass(frozen=True)
class MotorLimits:
    """What a motor command may ask for: the servo's ctrlrange and the motor's peaks."""

    position_low: float  # rad
    position_high: float  # rad
    peak_torque: float  # N*m
    peak_speed: float  # rad/s
    vehicle_speed: float  # m/s

    @classmethod
    def of(cls, scene: UMLMScene) -> MotorLimits:
        """Read the limits of a scene's motor servo and vehicle drive."""
        model = scene.model
        low, high = model.actuator_ctrlrange[model.actuator(MOTOR_ACTUATOR).id]
        vehicle = model.actuator_ctrlrange[model.actuator(VEHICLE_ACTUATOR).id]
        return cls(float(low), float(high), scene.peak_torque, scene.peak_speed,
                   float(min(abs(vehicle[0]), abs(vehicle[1]))))


def check_motor_command(
    command: MotorCommand, limits: MotorLimits
) -> tuple[MotorCommand, list[str]]:
    """Clamp a motor command to the motor's limits; return it and what was clamped.

    Raises
    ------
    CommandError
        For a speed limit <= 0 or a negative torque limit (nothing is applied).
    """
    notes = []
    position, velocity, effort = command.position, command.velocity, command.effort
    if velocity is not None and not velocity > 0.0:
        raise CommandError(
            f"motor command velocity (speed limit) = {velocity!r} rad/s must be > 0; to hold, "
            "command the current position"
        )
    if effort is not None and effort < 0.0:
        raise CommandError(f"motor command effort (torque limit) = {effort!r} N*m must be >= 0")
    if position is not None and not limits.position_low <= position <= limits.position_high:
        clamped = min(max(position, limits.position_low), limits.position_high)
        notes.append(
            f"motor command position = {position!r} rad is outside the servo's range "
            f"[{limits.position_low:.4f}, {limits.position_high:.4f}] rad: clamped to "
            f"{clamped:.4f} rad"
        )
        position = clamped
    if velocity is not None and velocity > limits.peak_speed:
        notes.append(
            f"motor command velocity = {velocity!r} rad/s is beyond the motor's "
            f"{limits.peak_speed:g} rad/s: clamped to {limits.peak_speed:g} rad/s"
        )
        velocity = limits.peak_speed
    if effort is not None and effort > limits.peak_torque:
        notes.append(
            f"motor command effort = {effort!r} N*m is beyond the motor's peak torque "
            f"{limits.peak_torque:g} N*m: clamped to {limits.peak_torque:g} N*m"
        )
        effort = limits.peak_torque
    return MotorCommand(position, velocity, effort), notes


@dataclass(frozen=True)
class Throughput:
    """Simulated time and the wall time the physics thread spent on it, s."""

    simulated: float
    stepping: float  # in UMLMScene.step
    publishing: float  # reading the scene, building and publishing the messages

    @property
    def capacity(self) -> float:
        """Real-time factor the thread reaches flat out (simulated / busy wall time)."""
        busy = self.stepping + self.publishing
        return self.simulated / busy if busy > 0.0 else math.nan


class _Request:
    """Work for the physics thread; ``done`` is set once it ran, with its answer."""

    def __init__(self, apply: Callable[[], str | None]) -> None:
        self.apply = apply
        self.done = threading.Event()
        self.success = False
        self.message = ""


# ---------------------------------------------------------------------- the node
class HardwareSim(Node):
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
        self.failure: BaseException | None = None
        self.rejected: collections.Counter[str] = collections.Counter()
        self._last_warning: dict[str, tuple[float, int]] = {}
        try:
            self.config, self.params = self._read_parameters()
            self._scene = self._build_scene(self.config, self.params)
        except ConfigurationError:
            self.destroy_node()
            raise
        self._readout = SceneReadout(self._scene)
        self.limits = MotorLimits.of(self._scene)
        self._steps_per_publish = self.config.steps_per_publish
        self._block_steps = max(1, min(self._steps_per_publish,
                                       round(MAX_BLOCK_S / self.config.timestep)))
        self._steps_left = self._steps_per_publish
        effective = 1.0 / (self._steps_per_publish * self.config.timestep)
        if not math.isclose(effective, self.config.publish_rate, rel_tol=1e-6):
            self.get_logger().info(
                f"publish_rate = {self.config.publish_rate:g} Hz is not a whole number of "
                f"time steps: publishing every {self._steps_per_publish} steps "
                f"({effective:.6g} Hz)"
            )

        # Physics-thread state (touched by that thread only once it runs).
        self._time_offset_ns = 0
        self._paused = False
        self._anchor: tuple[float, int, float] | None = None
        self._stepped = 0
        self._wall_stepping = 0.0  # s of wall time in UMLMScene.step
        self._wall_publishing = 0.0  # s of wall time reading the scene and publishing
        self._requests: collections.deque[_Request] = collections.deque()
        self._wake = threading.Event()
        self._stop = threading.Event()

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
        self.create_subscription(JointState, MOTOR_COMMAND_TOPIC, self._on_motor_command, qos)
        self.create_subscription(Twist, CMD_VEL_TOPIC, self._on_cmd_vel, qos)
        self.create_service(Trigger, RESET_SERVICE, self._on_reset)
        self.create_service(SetBool, PAUSE_SERVICE, self._on_pause)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._on_parameters_set)

        self.get_logger().info(
            f"simulating object {self.config.object_name!r}, gripper group "
            f"{self.config.gripper_group!r}, timestep {self.config.timestep:g} s, "
            f"real_time_factor {self.config.real_time_factor:g}, publishing at "
            f"{effective:g} Hz of sim time"
        )
        self._thread = threading.Thread(target=self._run, name="hardware_sim_physics",
                                        daemon=True)
        if autostart:
            self.start()

    def start(self) -> None:
        """Start the physics thread (once; the constructor does it unless ``autostart=False``)."""
        if not self._thread.is_alive() and not self._stop.is_set():
            self._thread.start()

    # ------------------------------------------------------------------ start-up
    def _declare(self, spec: _Declared, default: object | None = None) -> object:
        """Declare one parameter and return its value (None if declared but not set)."""
        value = spec.default if default is None else default
        try:
            self.declare_parameter(spec.name, value, spec.descriptor())
            return self.get_parameter(spec.name).value
        except ParameterUninitializedException:
            return None
        except InvalidParameterTypeException as error:
            kind = spec.default if isinstance(spec.default, Parameter.Type) else \
                Parameter.Type.from_parameter_value(spec.default)
            override = self._override(spec.name)
            given = f" = {override.value!r} ({override.type_.name})" if override else ""
            raise ConfigurationError(
                f"parameter {spec.name}{given} has the wrong type: expected {kind.name} "
                f"({spec.descriptor().description})"
            ) from error
        except InvalidParameterValueException as error:
            override = self._override(spec.name)
            shown = override.value if override is not None else value
            raise ConfigurationError(
                f"parameter {spec.name} = {shown!r} is outside the allowed range "
                f"{spec.range_text()} ({spec.description})"
            ) from error

    def _override(self, name: str) -> Parameter | None:
        # rclpy keeps the --ros-args / parameter_overrides values here, before any declare.
        return getattr(self, "_parameter_overrides", {}).get(name)

    def _read_parameters(self) -> tuple[HardwareSimConfig, UMLMParameters]:
        try:
            packaged = str(default_config_path())
        except ModelError as error:
            raise ConfigurationError(f"parameter params_files: {error}") from error
        files = self._declare(PARAMETERS["params_files"], [packaged])
        if not files:
            raise _refused("params_files", files, "give at least one file")
        try:
            params = load_parameters([Path(item) for item in files])
        except ModelError as error:
            raise ConfigurationError(
                f"parameter params_files = {list(files)!r}: {error}"
            ) from error
        group = self._declare(PARAMETERS["gripper_group"], params.gripper_group)
        try:
            params = params.with_group(group)
        except ModelError as error:
            raise _refused("gripper_group", group,
                           f"groups in params_files: {', '.join(sorted(params.gripper_groups))}"
                           ) from error
        position = self._declare(PARAMETERS["object_position"])
        config = HardwareSimConfig(
            params_files=tuple(files),
            gripper_group=group,
            object_name=self._declare(PARAMETERS["object"]),
            object_position=None if position is None else tuple(float(v) for v in position),
            support_height=self._declare(PARAMETERS["support_height"]),
            timestep=self._declare(PARAMETERS["timestep"]),
            real_time_factor=self._declare(PARAMETERS["real_time_factor"]),
            publish_rate=self._declare(PARAMETERS["publish_rate"]),
            seed=self._declare(PARAMETERS["seed"]),
        )
        return config, params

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
    def _on_set_parameters(self, parameters: Sequence[Parameter]) -> SetParametersResult:
        for parameter in parameters:
            if parameter.name == "real_time_factor":
                try:
                    check_range(parameter.name, parameter.value)
                except ConfigurationError as error:
                    return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def _on_parameters_set(self, parameters: Sequence[Parameter]) -> None:
        for parameter in parameters:
            if parameter.name == "real_time_factor":
                # The physics thread re-anchors its pacing when it sees the new factor.
                self.config = replace(self.config, real_time_factor=float(parameter.value))
                self._wake.set()

    # ------------------------------------------------------------------ public read-outs
    @property
    def motor_target(self) -> float:
        """The target theta1 the servo moves towards, rad."""
        return self._scene.motor_target

    @property
    def motor_torque_limit(self) -> float:
        """The torque limit in force, N*m."""
        model = self._scene.model
        return float(model.actuator_forcerange[model.actuator(MOTOR_ACTUATOR).id][1])

    @property
    def vehicle_command(self) -> float:
        """The commanded vehicle speed, m/s."""
        return float(self._scene.data.ctrl[self._scene.model.actuator(VEHICLE_ACTUATOR).id])

    @property
    def paused(self) -> bool:
        """Whether the physics is paused."""
        return self._paused

    def sim_time_ns(self) -> int:
        """Return the simulation time on /clock, integer ns (it keeps running across resets)."""
        return self._time_offset_ns + seconds_to_ns(self._scene.time)

    @property
    def last_reset_ns(self) -> int:
        """Simulation time of the last reset (0: none), ns; later stamps are after it."""
        return self._time_offset_ns

    def throughput(self) -> Throughput:
        """Return the simulated time and the wall time spent on it, so far."""
        return Throughput(self._stepped * self.config.timestep, self._wall_stepping,
                          self._wall_publishing)

    # ------------------------------------------------------------------ executor callbacks
    def _warn(self, kind: str, text: str) -> None:
        """Log a warning throttled per ``kind``; the next one says how many were suppressed."""
        now = time.monotonic()
        last, suppressed = self._last_warning.get(kind, (-math.inf, 0))
        if now - last < WARNING_PERIOD_S:
            self._last_warning[kind] = (last, suppressed + 1)
            return
        if suppressed:
            text += f" ({suppressed} similar warnings suppressed)"
        self._last_warning[kind] = (now, 0)
        self.get_logger().warning(text)

    def _post(self, apply: Callable[[], str | None]) -> _Request:
        request = _Request(apply)
        self._requests.append(request)
        self._wake.set()
        return request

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
        self._warn(key, f"{topic} dropped: {reason}")
        return None

    def _on_motor_command(self, msg: JointState) -> None:
        parsed = self._parse_or_drop(
            MOTOR_COMMAND_TOPIC, "motor_command",
            lambda m: check_motor_command(motor_command_from_joint_state(m, MOTOR_JOINT),
                                          self.limits),
            msg,
        )
        if parsed is None:
            return
        command, notes = parsed
        for note in notes:
            self.rejected[MOTOR_COMMAND_TOPIC + ":clamped"] += 1
            self._warn("motor_command_clamped", note)
        if not command.empty:
            self._post(lambda: self._scene.command_motor(
                position=command.position, velocity=command.velocity, effort=command.effort))

    def _on_cmd_vel(self, msg: Twist) -> None:
        parsed = self._parse_or_drop(CMD_VEL_TOPIC, "cmd_vel", vehicle_speed_from_twist, msg)
        if parsed is None:
            return
        speed, ignored = parsed
        if ignored:
            self._warn("cmd_vel_ignored",
                       f"{CMD_VEL_TOPIC}: the vehicle moves along x only; ignored "
                       f"{', '.join(ignored)}")
        limit = self.limits.vehicle_speed
        if abs(speed) > limit:
            clamped = math.copysign(limit, speed)
            self.rejected[CMD_VEL_TOPIC + ":clamped"] += 1
            self._warn("cmd_vel_clamped", f"{CMD_VEL_TOPIC} linear.x = {speed!r} m/s is beyond "
                       f"the vehicle's {limit:g} m/s: clamped to {clamped:g} m/s")
            speed = clamped
        self._post(lambda: self._scene.command_vehicle(speed))

    def _answer(self, request: _Request, response: object) -> object:
        if not self._thread.is_alive():
            response.success, response.message = False, "the physics thread is not running"
            return response
        if not request.done.wait(REQUEST_TIMEOUT_S):
            response.success = False
            response.message = f"the physics thread did not answer within {REQUEST_TIMEOUT_S} s"
            return response
        response.success, response.message = request.success, request.message
        return response

    def _on_reset(self, _request: Trigger.Request, response: Trigger.Response) -> object:
        try:
            return self._answer(self._post(self._reset), response)
        except Exception as error:  # noqa: BLE001 - nothing escapes an executor callback
            response.success, response.message = False, f"reset failed: {error!r}"
            return response

    def _on_pause(self, request: SetBool.Request, response: SetBool.Response) -> object:
        try:
            pause = bool(request.data)
            return self._answer(self._post(lambda: self._set_paused(pause)), response)
        except Exception as error:  # noqa: BLE001 - nothing escapes an executor callback
            response.success, response.message = False, f"pause failed: {error!r}"
            return response

    # ------------------------------------------------------------------ physics thread
    def _reset(self) -> str:
        self._time_offset_ns = self.sim_time_ns()
        self._scene.reset()
        self._steps_left = self._steps_per_publish
        return (f"reset to the initial keyframe at sim time {self.sim_time_ns() / 1e9:.4f} s, "
                f"object {self.config.object_name!r} re-placed")

    def _set_paused(self, pause: bool) -> str:
        was = self._paused
        self._paused = pause
        self._anchor = None
        state = "paused" if pause else "running"
        at = f"at sim time {self.sim_time_ns() / 1e9:.4f} s"
        return f"already {state} {at}" if was == pause else f"{state} {at}"

    def _drain_requests(self) -> None:
        while self._requests:
            request = self._requests.popleft()
            try:
                request.message = request.apply() or ""
                request.success = True
            except Exception as error:  # noqa: BLE001 - answered, logged, never fatal
                request.message = f"{type(error).__name__}: {error}"
                self.get_logger().error(f"request failed: {request.message}")
            finally:
                request.done.set()

    def _pacing_delay(self) -> float:
        """Seconds to wait before the next block so that sim time keeps to real time."""
        factor = self.config.real_time_factor
        if factor <= 0.0:
            self._anchor = None
            return 0.0
        now = time.monotonic()
        sim_ns = self.sim_time_ns()
        if self._anchor is None or self._anchor[2] != factor:
            self._anchor = (now, sim_ns, factor)
            return 0.0
        wall, sim, _ = self._anchor
        delay = wall + (sim_ns - sim) / 1e9 / factor - now
        if delay < -MAX_LAG_S:
            self._warn("pacing", f"real_time_factor = {factor:g} is not reached: the "
                       f"simulation is {-delay:.2f} s behind; pacing restarts from now")
            self._anchor = (now, sim_ns, factor)
            return 0.0
        return delay

    def _run(self) -> None:
        try:
            self._publish_state()
            while not self._stop.is_set():
                self._wake.clear()
                self._drain_requests()
                if self._paused:
                    self._wake.wait(MAX_WAIT_S)
                    continue
                delay = self._pacing_delay()
                if delay > 0.0:
                    self._wake.wait(min(delay, MAX_WAIT_S))
                    continue
                self._step_block()
        except Exception as error:  # noqa: BLE001 - reported; main() exits non-zero
            if self._stop.is_set() or not self.context.ok():
                return  # shutting down: a publish on a dead context is expected
            self.failure = error
            self.get_logger().fatal(
                f"the physics thread failed: {error!r}\n{traceback.format_exc()}")
            self.context.try_shutdown()
        finally:
            self._drain_requests()  # answer what is left (their services then return)

    def _step_block(self) -> None:
        count = min(self._block_steps, self._steps_left)
        started = time.perf_counter()
        try:
            self._scene.step(count)
        except SimulationDivergedError as error:
            self._reset()
            self._paused = True
            self._anchor = None
            self.get_logger().error(
                f"{error}; reset to the initial keyframe and paused: call {PAUSE_SERVICE} "
                "with data: false to resume"
            )
            return
        stepped = time.perf_counter()
        self._wall_stepping += stepped - started
        self._stepped += count
        self._steps_left -= count
        if self._steps_left == 0:
            self._steps_left = self._steps_per_publish
            self._publish_state()
            self._wall_publishing += time.perf_counter() - stepped

    def _publish_state(self) -> None:
        """Publish the state on every topic that has a subscriber.

        A topic nobody listens to is neither read out nor built (0.7 us to ask, against 10
        to 150 us to build and publish): with ``real_time_factor`` 0 that is the difference
        between a consumer of /clock and joint_states slowing the physics by half or by a
        fifth. A new subscriber gets the next message, at most one publish period later.
        """
        stamp = self.sim_time_ns()
        readout = self._readout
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

    # ------------------------------------------------------------------ shutdown
    def stop(self, timeout: float = 5.0) -> None:
        """Stop the physics thread (idempotent); its pending requests are answered."""
        self._stop.set()
        self._wake.set()
        thread = getattr(self, "_thread", None)
        if thread is not None and thread.is_alive() and thread is not threading.current_thread():
            thread.join(timeout)

    def destroy_node(self) -> None:
        """Stop the physics thread, then destroy the node."""
        if hasattr(self, "_stop"):
            self.stop()
        super().destroy_node()


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def main(args: list[str] | None = None) -> int:
    """Run the node until SIGINT or SIGTERM; return the exit code.

    0 on a signal, 2 for a refused parameter (the message names it), 1 if the physics thread
    failed. Shuts down like demo_nodes_py's talker, with one change: rclpy's own signal
    handlers would shut the context down at once, under the physics thread, which publishes
    outside the executor (a publish racing the shutdown crashed the process with SIGSEGV). So
    here a signal only raises KeyboardInterrupt in the main thread, and the ``finally`` clause
    stops the physics thread before it shuts rclpy down.
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)
    logger = rclpy.logging.get_logger(NODE_NAME)
    node = None
    code = 0
    try:
        node = HardwareSim(autostart=False)
        # Started only once ``node`` is bound: a signal during start() still reaches the
        # finally clause with the node to stop.
        node.start()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        # A bounded wait returns to Python now and then, so that the signal handler runs.
        while rclpy.ok():
            executor.spin_once(timeout_sec=SIGNAL_POLL_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ConfigurationError as error:
        logger.fatal(str(error))
        code = 2
    finally:
        if node is not None:
            node.destroy_node()
            if node.failure is not None:
                code = 1
            else:
                done = node.throughput()
                logger.info(
                    f"simulated {done.simulated:.3f} s; stepping took {done.stepping:.3f} s "
                    f"and publishing {done.publishing:.3f} s of wall time (capacity "
                    f"{done.capacity:.2f}x real time)")
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
