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
