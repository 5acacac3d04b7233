"""Domain errors of the simulation layer (no ROS)."""

from __future__ import annotations


class SimulationError(RuntimeError):
    """Base class of every error the simulation layer raises on purpose."""


class SimulationDivergedError(SimulationError):
    """The physics produced a non-finite state (NaN or inf in qpos or qvel)."""

