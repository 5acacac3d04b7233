"""Commands to the UMLM's motor and vehicle, and their limits (no ROS, no MuJoCo).

The simulator (``umlm_ros.sim.runner``) and the motor driver it stands for take a
:class:`MotorCommand`; the phase machine produces them. :func:`check_motor_command` and
:func:`check_vehicle_speed` are the one place that decides what a command may ask for.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from umlm_ros.model.errors import CommandError


@dataclass(frozen=True)
class MotorCommand:
    """One motor command; a field left None keeps its last value.

    ``position`` is the target theta1 (rad), ``velocity`` the speed limit (rad/s) and
    ``effort`` the torque limit (N*m), as ``sensor_msgs/JointState`` carries them.
    """

    position: float | None = None
    velocity: float | None = None
    effort: float | None = None

    @property
    def empty(self) -> bool:
        """True if the command sets no field."""
        return self.position is None and self.velocity is None and self.effort is None


@dataclass(frozen=True)
class MotorLimits:
    """What a command may ask for: the servo's range, the motor's peaks, the vehicle's speed."""

    position_low: float  # rad
    position_high: float  # rad
    peak_torque: float  # N*m
    peak_speed: float  # rad/s
    vehicle_speed: float  # m/s


def check_motor_command(
    command: MotorCommand, limits: MotorLimits
) -> tuple[MotorCommand, list[str]]:
    """Clamp a motor command to the motor's limits; return it and what was clamped.

    Raises
    ------
    CommandError
        For a non-finite value, a speed limit <= 0 or a negative torque limit (nothing of the
        command is applied).
    """
    for name, value in (("position", command.position), ("velocity", command.velocity),
                        ("effort", command.effort)):
        if value is not None and not math.isfinite(value):
            raise CommandError(f"motor command {name} = {value!r} is not finite")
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


def check_vehicle_speed(speed: float, limits: MotorLimits) -> tuple[float, list[str]]:
    """Clamp a vehicle speed (m/s) to the drive's limit; return it and what was clamped.

    Raises
    ------
    CommandError
        For a speed that is not finite.
    """
    if not math.isfinite(speed):
        raise CommandError(f"vehicle speed = {speed!r} m/s is not finite")
    limit = limits.vehicle_speed
    if abs(speed) <= limit:
        return speed, []
    clamped = math.copysign(limit, speed)
    return clamped, [f"vehicle speed = {speed!r} m/s is beyond the vehicle's {limit:g} m/s: "
                     f"clamped to {clamped:g} m/s"]
