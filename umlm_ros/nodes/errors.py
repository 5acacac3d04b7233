"""Domain errors of the node layer."""

from __future__ import annotations

from umlm_ros.model.errors import CommandError, MeasurementError

__all__ = ["CommandError", "ConfigurationError", "MeasurementError", "NodeError"]


class NodeError(RuntimeError):
    """Base class of every error the node layer raises on purpose."""


class ConfigurationError(NodeError, ValueError):
    """A ROS parameter is missing, of the wrong type or outside its allowed range.

    The message names the parameter and gives the allowed values.
    """
