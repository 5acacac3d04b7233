"""numpy <-> ROS messages: the one place the node layer builds or reads a message.

Quaternion order is named wherever one crosses this boundary: MuJoCo stores (w, x, y, z)
(``quat_wxyz``), ROS messages (x, y, z, w) (``xyzw``). Times are integer nanoseconds of
simulation time (``stamp_ns``), so that a stamp never suffers float rounding.

The ``*_message`` builders take an optional ``out`` message to fill in place: a node publishing
thousands of messages a second reuses one message per topic (``publish`` serialises at once,
so reuse is safe from the publishing thread).
"""

from __future__ import annotations

import array
import math
from collections.abc import Sequence

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, PoseStamped, Twist, WrenchStamped
from nav_msgs.msg import Odometry
from numpy.typing import ArrayLike
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker

from umlm_ros.model.commands import MotorCommand
from umlm_ros.nodes.errors import CommandError, MeasurementError

NS_PER_S = 1_000_000_000


# ---------------------------------------------------------------------- time
def time_message(stamp_ns: int, out: Time | None = None) -> Time:
    """Return ``builtin_interfaces/Time`` for ``stamp_ns`` (integer ns, >= 0)."""
    if stamp_ns < 0:
        raise ValueError(f"stamp_ns = {stamp_ns!r} must be >= 0")
    msg = Time() if out is None else out
    msg.sec, msg.nanosec = divmod(int(stamp_ns), NS_PER_S)
    return msg


def stamp_ns_of(msg: Time) -> int:
    """Integer nanoseconds of a ``builtin_interfaces/Time``."""
    return int(msg.sec) * NS_PER_S + int(msg.nanosec)


def seconds_to_ns(seconds: float) -> int:
    """Round a time in seconds to integer nanoseconds."""
    return round(seconds * NS_PER_S)


def clock_message(stamp_ns: int, out: Clock | None = None) -> Clock:
    """Return ``rosgraph_msgs/Clock`` holding ``stamp_ns``."""
    msg = Clock() if out is None else out
    time_message(stamp_ns, msg.clock)
    return msg


# ---------------------------------------------------------------------- arrays and quaternions
def _doubles(values: ArrayLike, length: int, name: str) -> array.array:
    """``array('d')`` of exactly ``length`` values: the fast path of rosidl's setters."""
    values = np.ascontiguousarray(values, dtype=np.float64).ravel()
    if values.size != length:
        raise ValueError(f"{name} has {values.size} values, expected {length}")
    return array.array("d", values.tobytes())


def quat_wxyz_to_xyzw(quat_wxyz: ArrayLike) -> np.ndarray:
    """Reorder a MuJoCo quaternion (w, x, y, z) to the ROS order (x, y, z, w)."""
    w, x, y, z = np.asarray(quat_wxyz, dtype=float)
    return np.array([x, y, z, w])


def quat_xyzw_to_wxyz(quat_xyzw: ArrayLike) -> np.ndarray:
    """Reorder a ROS quaternion (x, y, z, w) to the MuJoCo order (w, x, y, z)."""
    x, y, z, w = np.asarray(quat_xyzw, dtype=float)
    return np.array([w, x, y, z])


def _floats(values: ArrayLike, length: int) -> list[float]:
    # tolist() gives Python floats in one call: the message setters want float, not np.float64.
    items = np.asarray(values, dtype=np.float64).ravel().tolist()
    if len(items) != length:
        raise ValueError(f"expected {length} values, got {len(items)}")
    return items


def _set_vector(target: object, values: ArrayLike) -> None:
    target.x, target.y, target.z = _floats(values, 3)


def _set_quaternion(target: object, quat_wxyz: ArrayLike) -> None:
    w, x, y, z = _floats(quat_wxyz, 4)
    target.x, target.y, target.z, target.w = x, y, z, w


def vector_of(msg: object) -> np.ndarray:
    """(x, y, z) of a ``Vector3`` or ``Point``."""
    return np.array([msg.x, msg.y, msg.z])


def quat_wxyz_of(msg: object) -> np.ndarray:
    """Return a ``geometry_msgs/Quaternion`` in MuJoCo order (w, x, y, z)."""
    return quat_xyzw_to_wxyz([msg.x, msg.y, msg.z, msg.w])


# ---------------------------------------------------------------------- state messages
def joint_state_message(
    stamp_ns: int,
    names: Sequence[str],
    position: ArrayLike,
    velocity: ArrayLike,
    effort: ArrayLike,
    out: JointState | None = None,
) -> JointState:
    """Return ``sensor_msgs/JointState``; rad, m, rad/s, m/s, N*m, N in ``names`` order.

    With ``out``, its ``name`` is reused as is when it already equals ``names``.
    """
    msg = JointState() if out is None else out
    time_message(stamp_ns, msg.header.stamp)
    if out is None or list(msg.name) != list(names):
        msg.name = [str(name) for name in names]
    count = len(names)
    msg.position = _doubles(position, count, "position")
    msg.velocity = _doubles(velocity, count, "velocity")
    msg.effort = _doubles(effort, count, "effort")
    return msg


def joint_state_arrays(msg: JointState) -> dict[str, tuple[float, float, float]]:
    """Map each name of a complete ``JointState`` to (position, velocity, effort).

    Raises
    ------
    CommandError
        If a field's length differs from the number of names.
    """
    count = len(msg.name)
    for field in ("position", "velocity", "effort"):
        if len(getattr(msg, field)) != count:
            raise CommandError(
                f"JointState {field} has {len(getattr(msg, field))} values for {count} names"
            )
    return {
        name: (float(p), float(v), float(e))
        for name, p, v, e in zip(msg.name, msg.position, msg.velocity, msg.effort, strict=True)
    }


def joint_state_by_name(
    msg: JointState,
    expected: Sequence[str],
    fields: Sequence[str] = ("position", "effort"),
) -> dict[str, dict[str, float]]:
    """Read a complete ``JointState``: ``{field: {name: value}}`` for each of ``fields``.

    The names must be exactly ``expected`` (any order, each once). Each of ``fields`` must hold
    one finite value per name; a field not asked for may be empty (as ``JointState`` allows)
    or hold one finite value per name.

    Raises
    ------
    MeasurementError
        Naming the field and the value: no names, unknown, repeated or missing names, a field
        of the wrong length, a NaN or infinite value. Nothing of a refused message is used.
    """
    names = [str(name) for name in msg.name]
    if not names:
        raise MeasurementError("joint_states name is empty (expected "
                               f"{len(expected)} names: {' '.join(expected)})")
    repeated = sorted({name for name in names if names.count(name) > 1})
    if repeated:
        raise MeasurementError(f"joint_states name repeats {', '.join(map(repr, repeated))}")
    unknown = [name for name in names if name not in expected]
    if unknown:
        raise MeasurementError(f"joint_states name has unknown joint(s) "
                               f"{', '.join(map(repr, unknown))}")
    missing = [name for name in expected if name not in names]
    if missing:
        raise MeasurementError(f"joint_states name lacks {', '.join(map(repr, missing))}")
    count = len(names)
    for field in ("position", "velocity", "effort"):
        size = len(getattr(msg, field))
        if size != count and (field in fields or size != 0):
            raise MeasurementError(f"joint_states {field} has {size} values for {count} names")
    for field in ("position", "velocity", "effort"):
        if field in fields:
            continue
        for name, value in zip(names, getattr(msg, field), strict=False):
            if not math.isfinite(value):  # not used, but a NaN anywhere: the sender is broken
                raise MeasurementError(f"joint_states {field} of {name} = {float(value)!r} is "
                                       "not finite")
    out: dict[str, dict[str, float]] = {}
    for field in fields:
        values = dict(zip(names, (float(v) for v in getattr(msg, field)), strict=True))
        for name, value in values.items():
            if not math.isfinite(value):
                raise MeasurementError(f"joint_states {field} of {name} = {value!r} is not "
                                       "finite")
        out[field] = values
    return out


def pose_from_message(msg: PoseStamped, frame_id: str) -> tuple[np.ndarray, np.ndarray]:
    """Return the position (m) and ``quat_wxyz`` of a ``PoseStamped`` in ``frame_id``.

    Raises
    ------
    MeasurementError
        For another frame, a NaN or infinite value, or a quaternion of zero length.
    """
    if msg.header.frame_id != frame_id:
        raise MeasurementError(f"header.frame_id = {msg.header.frame_id!r}: expected "
                               f"{frame_id!r}")
    position = vector_of(msg.pose.position)
    quat_wxyz = quat_wxyz_of(msg.pose.orientation)
    for name, values in (("pose.position", position), ("pose.orientation", quat_wxyz)):
        if not np.all(np.isfinite(values)):
            raise MeasurementError(f"{name} = {values.tolist()} is not finite")
    if not float(np.linalg.norm(quat_wxyz)) > 1e-9:
        raise MeasurementError(f"pose.orientation = {quat_wxyz.tolist()} has zero length")
    return position, quat_wxyz


def pose_stamped_message(
    stamp_ns: int, frame_id: str, position: ArrayLike, quat_wxyz: ArrayLike,
    out: PoseStamped | None = None,
) -> PoseStamped:
    """Return ``geometry_msgs/PoseStamped`` from a position (m) and a MuJoCo quaternion."""
    msg = PoseStamped() if out is None else out
    time_message(stamp_ns, msg.header.stamp)
    msg.header.frame_id = frame_id
    _set_vector(msg.pose.position, position)
    _set_quaternion(msg.pose.orientation, quat_wxyz)
    return msg


def odometry_message(
    stamp_ns: int,
    frame_id: str,
    child_frame_id: str,
    position: ArrayLike,
    quat_wxyz: ArrayLike,
    linear_velocity: ArrayLike,
    angular_velocity: ArrayLike,
    out: Odometry | None = None,
) -> Odometry:
    """Return ``nav_msgs/Odometry``: pose in ``frame_id``, twist in ``child_frame_id`` (REP-105).

    Parameters
    ----------
    position : array (3,), m
    quat_wxyz : array (4,), MuJoCo order (w, x, y, z)
    linear_velocity, angular_velocity : array (3,), m/s and rad/s, in the child frame
    """
    msg = Odometry() if out is None else out
    time_message(stamp_ns, msg.header.stamp)
    msg.header.frame_id = frame_id
    msg.child_frame_id = child_frame_id
    _set_vector(msg.pose.pose.position, position)
    _set_quaternion(msg.pose.pose.orientation, quat_wxyz)
    _set_vector(msg.twist.twist.linear, linear_velocity)
    _set_vector(msg.twist.twist.angular, angular_velocity)
    return msg


def wrench_stamped_message(
    stamp_ns: int, frame_id: str, force: ArrayLike, torque: ArrayLike,
    out: WrenchStamped | None = None,
) -> WrenchStamped:
    """Return ``geometry_msgs/WrenchStamped``; force in N and torque in N*m, in ``frame_id``."""
    msg = WrenchStamped() if out is None else out
    time_message(stamp_ns, msg.header.stamp)
    msg.header.frame_id = frame_id
    _set_vector(msg.wrench.force, force)
    _set_vector(msg.wrench.torque, torque)
    return msg


# ---------------------------------------------------------------------- commands
def motor_command_from_joint_state(msg: JointState, joint_name: str = "theta1") -> MotorCommand:
    """Read a motor command: ``msg.name == [joint_name]``, each field empty or one value.

    Raises
    ------
    CommandError
        If the names are not exactly ``[joint_name]``, a field holds neither zero nor one value,
        or a value is NaN or infinite. Nothing of a refused message is applied.
    """
    names = list(msg.name)
    if names != [joint_name]:
        raise CommandError(f"motor command names {names!r}: expected exactly [{joint_name!r}]")
    values: dict[str, float | None] = {}
    for field in ("position", "velocity", "effort"):
        items = list(getattr(msg, field))
        if len(items) > 1:
            raise CommandError(
                f"motor command {field} has {len(items)} values for 1 name (0 keeps the last "
                "value, 1 sets it)"
            )
        value = float(items[0]) if items else None
        if value is not None and not math.isfinite(value):
            raise CommandError(f"motor command {field} = {value!r} is not finite")
        values[field] = value
    return MotorCommand(**values)


def motor_command_message(
    command: MotorCommand, joint_name: str = "theta1", stamp_ns: int = 0
) -> JointState:
    """Return the ``JointState`` that carries ``command`` (empty fields for None)."""
    msg = JointState()
    time_message(stamp_ns, msg.header.stamp)
    msg.name = [joint_name]
    for field in ("position", "velocity", "effort"):
        value = getattr(command, field)
        setattr(msg, field, [] if value is None else [float(value)])
    return msg


def vehicle_speed_from_twist(msg: Twist) -> tuple[float, tuple[str, ...]]:
    """Return ``linear.x`` (m/s) and the non-zero components the vehicle ignores.

    The ignored components come as ``'linear.y = 0.3'`` (name and value), for the warning.

    Raises
    ------
    CommandError
        If any component is NaN or infinite: the whole message is refused, as for every
        command (a NaN anywhere says the sender is broken).
    """
    for part, vector in (("linear", msg.linear), ("angular", msg.angular)):
        for axis in ("x", "y", "z"):
            value = float(getattr(vector, axis))
            if not math.isfinite(value):
                raise CommandError(f"cmd_vel {part}.{axis} = {value!r} is not finite")
    speed = float(msg.linear.x)
    ignored = tuple(
        f"{part}.{axis} = {float(getattr(vector, axis))!r}"
        for part, vector in (("linear", msg.linear), ("angular", msg.angular))
        for axis in ("x", "y", "z")
        if (part, axis) != ("linear", "x") and getattr(vector, axis) != 0.0
    )
    return speed, ignored


# ---------------------------------------------------------------------- the suite's messages
JOINT_NAMES: tuple[str, ...] = (
    "theta1", "theta0", "theta2", "theta4", "slider", "vehicle_x",
    "left_alpha1", "left_alpha2", "left_alpha3", "right_alpha1", "right_alpha2", "right_alpha3",
)
"""The names ``joint_states`` carries (docs/interfaces.md), in the simulator's order."""

PLAN_NAMES: tuple[str, ...] = (
    "vehicle_x", "theta0", "theta1_pregrasp", "theta1_lock", "theta1_lift")
"""The names of the planner's ``plan`` message (JointState positions: m, rad)."""


def measured_joints(
    msg: JointState, required: Sequence[str], known: Sequence[str] = JOINT_NAMES
) -> dict[str, tuple[float, float]]:
    """Return (position, velocity) of each ``required`` joint of a ``joint_states`` message.

    Raises
    ------
    CommandError
        Naming the field and the value: names not unique, unknown (not in ``known``) or
        missing (not all of ``required``); position or velocity of another length than the
        names (velocity may be empty: then zero), effort neither empty nor that length; a
        value that is NaN or infinite, in any field of any joint (a NaN anywhere says the
        sender is broken; nothing of the message is used).
    """
    names = list(msg.name)
    count = len(names)
    if not names:
        raise CommandError("joint_states has no names")
    if len(set(names)) != count:
        raise CommandError(f"joint_states names {names!r} are not unique")
    unknown = [name for name in names if name not in known]
    if unknown:
        raise CommandError(f"joint_states has unknown name(s) {unknown!r}")
    missing = [name for name in required if name not in names]
    if missing:
        raise CommandError(f"joint_states lacks {missing!r}")
    if len(msg.position) != count:
        raise CommandError(f"joint_states position has {len(msg.position)} values for "
                           f"{count} names")
    if len(msg.velocity) not in (0, count):
        raise CommandError(f"joint_states velocity has {len(msg.velocity)} values for "
                           f"{count} names")
    if len(msg.effort) not in (0, count):
        raise CommandError(f"joint_states effort has {len(msg.effort)} values for "
                           f"{count} names")
    for field in ("position", "velocity", "effort"):
        for name, value in zip(names, getattr(msg, field), strict=False):
            if not math.isfinite(value):
                raise CommandError(f"joint_states {name} {field} = {float(value)!r} is not "
                                   "finite")
    out = {}
    for name in required:
        index = names.index(name)
        position = float(msg.position[index])
        velocity = float(msg.velocity[index]) if len(msg.velocity) else 0.0
        out[name] = (position, velocity)
    return out


def plan_message(stamp_ns: int, values: Sequence[float]) -> JointState:
    """Return the ``plan`` message: :data:`PLAN_NAMES` with their values as positions."""
    msg = JointState()
    time_message(stamp_ns, msg.header.stamp)
    msg.name = list(PLAN_NAMES)
    msg.position = _doubles(values, len(PLAN_NAMES), "plan")
    return msg


def plan_values(msg: JointState) -> dict[str, float]:
    """Read a ``plan`` message into {name: value} (m, rad).

    Raises
    ------
    CommandError
        If the names are not exactly :data:`PLAN_NAMES` or a value is missing or not finite.
    """
    if tuple(msg.name) != PLAN_NAMES:
        raise CommandError(f"plan names {list(msg.name)!r}: expected {list(PLAN_NAMES)!r}")
    if len(msg.position) != len(PLAN_NAMES):
        raise CommandError(f"plan position has {len(msg.position)} values for "
                           f"{len(PLAN_NAMES)} names")
    values = {name: float(value) for name, value in zip(PLAN_NAMES, msg.position, strict=True)}
    for name, value in values.items():
        if not math.isfinite(value):
            raise CommandError(f"plan {name} = {value!r} is not finite")
    return values


def force_norm_of(msg: WrenchStamped) -> float:
    """Return the magnitude of a ``WrenchStamped``'s force, N (NaN if it is not finite)."""
    force = msg.wrench.force
    value = math.sqrt(force.x ** 2 + force.y ** 2 + force.z ** 2)
    return value if math.isfinite(value) else math.nan


# ---------------------------------------------------------------------- markers
def marker_message(
    ns: str, marker_id: int, marker_type: int, rgba: Sequence[float], scale: ArrayLike,
    frame_id: str,
) -> Marker:
    """Return a ``visualization_msgs/Marker`` with its fixed fields set (action ADD).

    ``scale`` (x, y, z) is in m as the marker type reads it (a line's width in x, an arrow's
    shaft and head diameters and head length); ``rgba`` in [0, 1]. Fill in the rest for each
    message with :func:`update_marker`.
    """
    msg = Marker()
    msg.header.frame_id = frame_id
    msg.ns = ns
    msg.id = int(marker_id)
    msg.type = int(marker_type)
    msg.action = Marker.ADD
    _set_vector(msg.scale, scale)
    msg.color.r, msg.color.g, msg.color.b, msg.color.a = _floats(rgba, 4)
    return msg


def update_marker(
    msg: Marker,
    stamp_ns: int,
    points: ArrayLike | None = None,
    position: ArrayLike | None = None,
    quat_wxyz: ArrayLike | None = None,
) -> Marker:
    """Stamp a marker and set its points (n, 3) and pose (m, MuJoCo-order quaternion), if given.

    The marker is shown (ADD); :func:`hide_marker` deletes it in the viewer instead.
    """
    time_message(stamp_ns, msg.header.stamp)
    msg.action = Marker.ADD
    if points is not None:
        rows = np.asarray(points, dtype=np.float64).reshape(-1, 3).tolist()
        msg.points = [Point(x=x, y=y, z=z) for x, y, z in rows]
    if position is not None:
        _set_vector(msg.pose.position, position)
    if quat_wxyz is not None:
        _set_quaternion(msg.pose.orientation, quat_wxyz)
    return msg


def hide_marker(msg: Marker, stamp_ns: int) -> Marker:
    """Stamp a marker with action DELETE: the viewer removes its ``ns`` and ``id``."""
    time_message(stamp_ns, msg.header.stamp)
    msg.action = Marker.DELETE
    return msg
