"""Domain errors of the model layer (no ROS, no MuJoCo).

Every error is a ``ValueError`` so that callers that only know about bad values still catch it;
nodes catch the specific classes, log the message and drop the input.
"""

from __future__ import annotations

import math


class ModelError(ValueError):
    """Base class of every error the model layer raises on purpose."""


class CommandError(ModelError):
    """A command cannot be applied (wrong names, lengths, non-finite or senseless values)."""


class MeasurementError(ModelError):
    """A measurement cannot be used.

    Missing or unknown names, wrong lengths, non-finite values, values outside what the
    mechanism can reach, a pose in the wrong frame.
    """


class ParameterError(ModelError):
    """A parameter is missing, of the wrong type or outside its allowed range."""


class KinematicsError(ModelError):
    """A kinematic query has no solution on the mechanism's assembly branch."""


class OutOfReachError(KinematicsError):
    """An input lies outside the interval in which the mechanism can be assembled.

    Attributes
    ----------
    name : str
        Name of the offending input (``theta1``, ``theta4``, ``slider_travel`` ...).
    value : float
        The first offending value.
    interval : tuple of float
        The reachable interval ``(low, high)`` in the input's unit.
    unit : str
        Unit of ``value`` and ``interval``.
    """

    def __init__(
        self,
        name: str,
        value: float,
        interval: tuple[float, float],
        unit: str,
        context: str = "",
    ) -> None:
        self.name = name
        self.value = float(value)
        self.interval = (float(interval[0]), float(interval[1]))
        self.unit = unit
        low, high = self.interval
        shown = f"{self.value:.6g} {unit}"
        bounds = f"[{low:.6g}, {high:.6g}] {unit}"
        if unit == "rad":
            shown += f" ({math.degrees(self.value):.3f} deg)"
            bounds += f" ([{math.degrees(low):.3f}, {math.degrees(high):.3f}] deg)"
        where = f" {context}" if context else ""
        message = f"{name} = {shown} is outside the reachable interval {bounds}{where}"
        super().__init__(message)


def _shown(value: float, unit: str) -> str:
    """``value`` with its unit, and in degrees too where the unit is rad."""
    text = f"{value:.6g} {unit}" if unit else f"{value:.6g}"
    if unit == "rad":
        text += f" ({math.degrees(value):.3f} deg)"
    return text


class PlanningError(ModelError):
    """The vehicle-arm planner cannot give a plan for a target (Sec. 3)."""


class UnreachableTargetError(PlanningError):
    """A target needs a value beyond one of the mechanism's or the vehicle's limits.

    Attributes
    ----------
    quantity : str
        What the target needs (``theta0``, ``vehicle_x``, ``theta1_lift`` ...).
    value : float
        The value it needs, in ``unit``.
    limit : str
        Name of the limit it crosses (``vehicle.travel_max``, ``the servo's theta1 range`` ...).
    bound : float
        The limit's value, in ``unit``; NaN for a limit that is not one number (an assembly).
    unit : str
        Unit of ``value`` and ``bound``.
    """

    def __init__(
        self,
        quantity: str,
        value: float,
        limit: str,
        bound: float,
        unit: str,
        context: str = "",
    ) -> None:
        self.quantity = quantity
        self.value = float(value)
        self.limit = limit
        self.bound = float(bound)
        self.unit = unit
        needed = f"{quantity} = {_shown(self.value, unit)}"
        if math.isnan(self.bound):
            crossed = f"beyond {limit}"
        else:
            relation = "above" if self.value > self.bound else "below"
            crossed = f"{relation} {limit} = {_shown(self.bound, unit)}"
        where = f" {context}" if context else ""
        message = f"unreachable target: {needed}, {crossed}{where}"
        super().__init__(message)
