"""What every node reports of its inputs on ``/diagnostics``: counts, rates, drops, last error.

One :class:`InputHealth` per node counts, per topic, the messages received and the ones
dropped as bad input, and keeps the last error; :meth:`InputHealth.values` gives the
``diagnostic_msgs/KeyValue`` pairs (docs/interfaces.md, "Diagnostics"), with each topic's rate
over the wall time since the previous call. Thread-safe: hardware_sim counts on its physics
thread and on the executor's.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

HARDWARE_ID = "umlm"
DIAGNOSTICS_TOPIC = "/diagnostics"
DIAGNOSTICS_PERIOD_S = 1.0
"""Steady-clock period of the nodes' /diagnostics timers (force_estimator: its parameter)."""


class InputHealth:
    """Counts per topic (received, dropped), their rates and the last error.

    Parameters
    ----------
    topics : iterable of str
        The topics to report, in the order of the keys (more may be counted later).
    clock : callable
        Wall time in seconds (``time.monotonic``; a test may pass its own).
    """

    def __init__(self, topics: Iterable[str], clock: Callable[[], float] = time.monotonic) -> None:
        self._clock = clock
        self._lock = threading.Lock()
        self._received: dict[str, int] = dict.fromkeys(topics, 0)
        self._dropped: dict[str, int] = dict.fromkeys(self._received, 0)
        self._mark = (clock(), dict(self._received))
        self._rates: dict[str, float] = {}
        self.last_error = ""

    def received(self, topic: str) -> None:
        """Count one message on ``topic`` (every message, good or bad)."""
        with self._lock:
            self._received[topic] = self._received.get(topic, 0) + 1
            self._dropped.setdefault(topic, 0)

    def dropped(self, topic: str, reason: str) -> None:
        """Count one message on ``topic`` dropped for ``reason``; it becomes the last error."""
        with self._lock:
            self._dropped[topic] = self._dropped.get(topic, 0) + 1
            self._received.setdefault(topic, 0)
            self.last_error = f"{topic}: {reason}"

    def error(self, text: str) -> None:
        """Keep ``text`` as the last error (one that is no dropped message)."""
        with self._lock:
            self.last_error = text

    def count(self, topic: str) -> tuple[int, int]:
        """Messages received and dropped on ``topic`` so far."""
        with self._lock:
            return self._received.get(topic, 0), self._dropped.get(topic, 0)

    def values(self, advance: bool = True) -> dict[str, str]:
        """Return ``received_T``, ``rate_T_Hz``, ``dropped_T`` per topic T and ``last_error``.

        The rate is messages received per second of wall time since the previous call with
        ``advance`` (the periodic one); a call without it (a status published on an event)
        repeats the rates of the last periodic one, so that they always span a period.
        """
        now = self._clock()
        with self._lock:
            if advance:
                then, before = self._mark
                elapsed = now - then
                self._rates = {
                    topic: (count - before.get(topic, 0)) / elapsed if elapsed > 0.0 else 0.0
                    for topic, count in self._received.items()}
                self._mark = (now, dict(self._received))
            out: dict[str, str] = {}
            for topic, count in self._received.items():
                out[f"received_{topic}"] = str(count)
                out[f"rate_{topic}_Hz"] = f"{self._rates.get(topic, 0.0):.2f}"
                out[f"dropped_{topic}"] = str(self._dropped[topic])
            out["last_error"] = self.last_error or "none"
        return out


def status(level: bytes, name: str, message: str, values: dict[str, str]) -> DiagnosticStatus:
    """Return a ``DiagnosticStatus`` of the suite (``hardware_id`` ``umlm``)."""
    return DiagnosticStatus(level=level, name=name, message=message, hardware_id=HARDWARE_ID,
                            values=[KeyValue(key=k, value=v) for k, v in values.items()])


def publish_statuses(node, publisher, statuses: list[DiagnosticStatus]) -> None:
    """Publish ``statuses`` as one ``DiagnosticArray`` stamped with ``node``'s clock.

    Called from executor callbacks (timers, subscriptions): nothing escapes, a failure is
    logged as an error of ``node``.
    """
    try:
        array = DiagnosticArray(status=statuses)
        array.header.stamp = node.get_clock().now().to_msg()
        publisher.publish(array)
    except Exception as error:  # noqa: BLE001 - nothing escapes an executor callback
        node.get_logger().error(f"publishing the diagnostics failed: {error!r}")
