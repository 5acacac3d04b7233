"""One throttle for every node's bad-input warnings (wall clock, per kind)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable

WARNING_PERIOD_S = 2.0
"""At most one warning of a kind in this many seconds of wall time."""


class WarningThrottle:
    """Log at most one warning per kind and period; the next one says how many were held back.

    Parameters
    ----------
    logger : rclpy logger
        Where the warnings go (``node.get_logger()``).
    period_s : float
        Seconds of wall time between two warnings of the same kind.
    clock : callable
        Wall time in seconds (``time.monotonic``; a test may pass its own).
    """

    def __init__(self, logger: object, period_s: float = WARNING_PERIOD_S,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self._logger = logger
        self._period = period_s
        self._clock = clock
        self._last: dict[str, tuple[float, int]] = {}

    def __call__(self, kind: str, text: str) -> bool:
        """Warn ``text`` unless a warning of ``kind`` went out within the period.

        Returns whether it was logged.
        """
        now = self._clock()
        last, suppressed = self._last.get(kind, (-math.inf, 0))
        if now - last < self._period:
            self._last[kind] = (last, suppressed + 1)
            return False
        if suppressed:
            text += f" ({suppressed} similar warnings suppressed)"
        self._last[kind] = (now, 0)
        self._logger.warning(text)
        return True
