"""Record the suite's topics into a rosbag2 directory: ``ros2 run umlm_ros bag_recorder``.

What ``ros2 bag record`` does, from PyPI alone (rosbag2_py is not there): a rosbag2 directory
with MCAP storage in Jazzy's format (metadata version 8), written with the ``rosbags`` library
(:class:`~umlm_ros.nodes.bag_storage.ChunkedBagWriter`).

- **What:** ``topics`` (exact names; relative ones in the node's namespace), or by default
  every topic under the node's namespace (``/umlm/...``) plus ``/clock`` and ``/diagnostics``.
  A discovery poll every ``discovery_period`` subscribes to topics that appear later, as
  ``ros2 bag record`` does; a topic is subscribed once it has a publisher.
- **How:** raw subscriptions, so the bag holds the exact CDR bytes of each message (never
  ``serialize_message``'s, which for variable-size messages carries trailing bytes that rosbags
  refuses). The subscription's reliability and durability match the publishers' (from
  ``get_publishers_info_by_topic``, as rosbag2 adapts them): reliable if every publisher is,
  transient_local if every publisher is, so a latched topic's last message is recorded too.
  Every publisher's offered QoS goes into the metadata, so ``ros2 bag play`` latches those
  topics again. Keep-last ``queue_depth`` (1000) lets the writer fall behind for a while
  without a drop. What waits on every topic is taken and written in one go every
  ``take_period`` (0.05 s; :class:`~umlm_ros.nodes.wakeups.SubscriptionBatch`), not at each
  message: a wake-up of rclpy's executor costs more than writing the message.
- **Time:** a message's bag time is its reception time: the middleware's (system time), or
  ``/clock`` when the recorder takes it with ``use_sim_time``; never before the previous
  message's.
- **Closing:** SIGINT and SIGTERM close the bag (the MCAP summary and ``metadata.yaml``) and log
  the path and the count per topic. Before it closes, the recorder writes what is still queued
  in its subscriptions (:meth:`BagRecorder.drain`, at most 10 s): a recorder that fell behind
  under load loses nothing it had received. After a SIGKILL the MCAP file has every chunk written
  before it; ``bag_recover`` rewrites it as a complete bag.

Exit codes: 0 after SIGINT or SIGTERM, 2 for a refused parameter (also a bag directory that
exists), 1 if writing failed.
"""

from __future__ import annotations

import datetime
import importlib
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.subscription import Subscription
from rosbags.interfaces import (
    Connection,
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import WriterError

from umlm_ros.nodes.bag_storage import (
    MIN_CHUNK_SIZE,
    ROSBAGS_CHUNK_SIZE,
    ChunkedBagWriter,
    jazzy_typestore,
)
from umlm_ros.nodes.errors import ConfigurationError
from umlm_ros.nodes.health import (
    DIAGNOSTICS_PERIOD_S,
    DIAGNOSTICS_TOPIC,
    publish_statuses,
    status,
)
from umlm_ros.nodes.launching import run_nodes
from umlm_ros.nodes.parameters import NodeParameter, RefusedChangesLogged, declare
from umlm_ros.nodes.wakeups import SubscriptionBatch, Taken

NODE_NAME = "bag_recorder"
DEFAULT_NAMESPACE = "/umlm"
OUTSIDE_NAMESPACE = ("/clock", "/diagnostics")
DRAIN_TIMEOUT_S = 10.0  # longest the recorder writes what is still queued on the way out, s
DRAIN_QUIET_S = 0.2  # the queues are taken as empty once no message came for this long, s
"""Recorded by default beside every topic under the node's namespace."""
BAG_NAME_FORMAT = "%Y-%m-%d_%H-%M-%S"

PARAMETERS: dict[str, NodeParameter] = {
    item.name: item
    for item in (
        NodeParameter(
            "topics", Parameter.Type.STRING_ARRAY,
            "topics to record, exact names (relative ones in the node's namespace); not set: "
            "every topic under the node's namespace, /clock and /diagnostics",
            constraints="one or more topic names",
        ),
        NodeParameter("output_dir", "bags", "directory the bag directory is created in",
                      constraints="a path, not empty"),
        NodeParameter(
            "bag_name", Parameter.Type.STRING,
            "name of the bag directory (it must not exist); not set or empty: the start "
            "time, YYYY-MM-DD_HH-MM-SS", constraints="a directory name, without /",
        ),
        NodeParameter(
            "discovery_period", 0.1,
            "period of the poll for new topics and publishers (ros2 bag record's default)",
            unit="s", low=0.01, high=60.0,
        ),
        NodeParameter(
            "chunk_size", ROSBAGS_CHUNK_SIZE,
            "MCAP chunk size: a chunk is written to disk once it holds more than this; a "
            "kill loses the chunk in memory", unit="bytes", low=MIN_CHUNK_SIZE,
            high=ROSBAGS_CHUNK_SIZE, integer=True,
        ),
        NodeParameter(
            "max_chunk_age", 0.0,
            "also write the chunk in memory once its first message is this old, so that a "
            "kill loses at most this long; 0: by chunk_size only", unit="s", low=0.0,
            high=3600.0,
        ),
        NodeParameter(
            "queue_depth", 1000,
            "keep-last depth of each subscription: messages that may wait for the writer",
            low=1, high=100000, integer=True,
        ),
        NodeParameter(
            "take_period", 0.05,
            "how often the messages waiting on every topic are taken and written (steady "
            "time); 0: at each message's arrival. With use_sim_time each arrival is taken, "
            "so that its bag time is /clock then", unit="s", low=0.0, high=1.0,
        ),
    )
}


@dataclass(frozen=True)
class BagRecorderConfig:
    """The node's parameters, read once at start-up (see :data:`PARAMETERS`)."""

    topics: tuple[str, ...] | None
    bag_path: Path
    discovery_period: float = 0.1
    chunk_size: int = ROSBAGS_CHUNK_SIZE
    max_chunk_age: float = 0.0
    queue_depth: int = 1000
    take_period: float = 0.05


@dataclass
class RecordedTopic:
    """A topic being recorded: its bag connection, subscription QoS and message count."""

    name: str
    msgtype: str
    connection: Connection
    qos: QoSProfile
    count: int = 0
    publishers: int = 0  # at the last check of their QoS
    subscription: Subscription | None = None


def message_class(msgtype: str) -> type:
    """Return the Python class of ``pkg/msg/Name`` (rosidl_runtime_py's ``get_message``)."""
    package, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


def _qos_time(duration: Duration) -> QosTime:
    sec, nsec = divmod(duration.nanoseconds, 10**9)
    return QosTime(sec, nsec)


def offered_qos(profile: QoSProfile) -> Qos:
    """Return a publisher's offered QoS profile as rosbags writes it into the metadata."""
    return Qos(
        history=QosHistory(int(profile.history)),
        depth=int(profile.depth),
        reliability=QosReliability(int(profile.reliability)),
        durability=QosDurability(int(profile.durability)),
        deadline=_qos_time(profile.deadline),
        lifespan=_qos_time(profile.lifespan),
        liveliness=QosLiveliness(int(profile.liveliness)),
        liveliness_lease_duration=_qos_time(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )


def subscription_qos(offered: Sequence[QoSProfile], depth: int) -> QoSProfile:
    """Return the QoS that receives from every publisher, as rosbag2's recorder adapts it.

    Reliable if every publisher is reliable (a reliable subscription does not match a
    best-effort publisher), else best effort; transient_local if every publisher is, so the
    latched message is received, else volatile. Keep last ``depth``.
    """
    reliable = all(p.reliability == ReliabilityPolicy.RELIABLE for p in offered)
    latched = all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in offered)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def default_bag_name(now: datetime.datetime | None = None) -> str:
    """Return the start time as the bag's name, ``YYYY-MM-DD_HH-MM-SS`` (local time)."""
    return (now or datetime.datetime.now()).strftime(BAG_NAME_FORMAT)


class BagRecorder(RefusedChangesLogged, Node):
    """Record topics into a rosbag2 directory (MCAP, Jazzy's format) from raw subscriptions.

    Parameters
    ----------
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``cli_args``,
        ``parameter_overrides``, ...). ``namespace`` defaults to ``/umlm``.

    Raises
    ------
    ConfigurationError
        If a parameter is refused or the bag directory exists.
    """

    def __init__(self, **kwargs: object) -> None:
        kwargs.setdefault("namespace", DEFAULT_NAMESPACE)
        super().__init__(NODE_NAME, **kwargs)
        self.failure: BaseException | None = None
        self.recorded: dict[str, RecordedTopic] = {}
        self._skipped: set[str] = set()  # topics refused once, with a warning
        self._mismatch_warned: set[str] = set()
        self._lock = threading.Lock()
        self._last_stamp = 0
        self._typestore = jazzy_typestore()
        try:
            self.config = self._read_parameters()
            self.writer = self._open_writer(self.config)
        except ConfigurationError:
            self.destroy_node()
            raise
        # Taken every take_period (a wake-up per message costs more than writing it), or at
        # each arrival: with use_sim_time a message's bag time is /clock when it is taken.
        sim_time = bool(self.get_parameter("use_sim_time").value)
        self._inputs = SubscriptionBatch(
            self, on_batch=self._write,
            period=self.config.take_period if self.config.take_period > 0 and not sim_time
            else None)
        what = ", ".join(self.config.topics) if self.config.topics is not None else \
            f"every topic under {self._prefix() or '/'}, {', '.join(OUTSIDE_NAMESPACE)}"
        self.get_logger().info(f"recording {what} to {self.bag_path}")
        self.create_timer(self.config.discovery_period, self.discover)
        self.last_error = ""
        self._diagnostics_mark = (time.monotonic(), 0)  # wall s, messages recorded
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, 10)
        self.create_timer(DIAGNOSTICS_PERIOD_S, self.publish_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    # ------------------------------------------------------------------ start-up
    def _read_parameters(self) -> BagRecorderConfig:
        topics = declare(self, PARAMETERS["topics"])
        output_dir = declare(self, PARAMETERS["output_dir"])
        bag_name = declare(self, PARAMETERS["bag_name"]) or default_bag_name()
        if not output_dir:
            raise PARAMETERS["output_dir"].refused(output_dir)
        if Path(bag_name).name != bag_name or bag_name in (".", ".."):
            raise PARAMETERS["bag_name"].refused(bag_name)
        resolved = None
        if topics is not None:
            if not topics or not all(topics):
                raise PARAMETERS["topics"].refused(list(topics))
            resolved = tuple(dict.fromkeys(self.resolve_topic_name(name) for name in topics))
        return BagRecorderConfig(
            topics=resolved,
            bag_path=Path(output_dir) / bag_name,
            discovery_period=declare(self, PARAMETERS["discovery_period"]),
            chunk_size=declare(self, PARAMETERS["chunk_size"]),
            max_chunk_age=declare(self, PARAMETERS["max_chunk_age"]),
            queue_depth=declare(self, PARAMETERS["queue_depth"]),
            take_period=declare(self, PARAMETERS["take_period"]),
        )

    @staticmethod
    def _open_writer(config: BagRecorderConfig) -> ChunkedBagWriter:
        if config.bag_path.exists():
            raise ConfigurationError(
                f"parameter bag_name: the bag directory {config.bag_path.resolve()} exists "
                "already; not overwriting")
        try:
            config.bag_path.parent.mkdir(parents=True, exist_ok=True)
            writer = ChunkedBagWriter(config.bag_path, chunk_size=config.chunk_size)
            writer.open()
        except (OSError, WriterError) as error:
            raise ConfigurationError(
                f"cannot create the bag {config.bag_path.resolve()}: {error}") from error
        return writer

    def _prefix(self) -> str:
        namespace = self.get_namespace()
        return "" if namespace == "/" else namespace

    @property
    def bag_path(self) -> Path:
        """The bag directory (absolute)."""
        return self.config.bag_path.resolve()

    def wanted(self, topic: str) -> bool:
        """Whether ``topic`` is to be recorded."""
        if self.config.topics is not None:
            return topic in self.config.topics
        return topic.startswith(self._prefix() + "/") or topic in OUTSIDE_NAMESPACE

    # ------------------------------------------------------------------ discovery (timer)
    def discover(self) -> None:
        """Subscribe to every wanted topic that has a publisher and is not recorded yet."""
        try:
            if self.max_chunk_age_reached():
                self.get_logger().debug("chunk written by age")
            for topic, types in self.get_topic_names_and_types():
                if topic in self._skipped or not self.wanted(topic):
                    continue
                if topic in self.recorded:
                    self._check_publishers(self.recorded[topic])
                    continue
                self._subscribe(topic, types)
        except Exception as error:  # noqa: BLE001 - nothing escapes an executor callback
            self._fail(error)

    def max_chunk_age_reached(self) -> bool:
        """Write the chunk in memory if ``max_chunk_age`` says so; return whether it did."""
        if self.config.max_chunk_age <= 0.0:
            return False
        with self._lock:
            return self.writer.storage is not None and \
                self.writer.close_chunk_if_older(self.config.max_chunk_age)

    def _skip(self, topic: str, reason: str) -> None:
        self._skipped.add(topic)
        self.last_error = f"not recording {topic}: {reason}"
        self.get_logger().warning(self.last_error)

    def _subscribe(self, topic: str, types: Sequence[str]) -> None:
        if len(types) != 1:
            self._skip(topic, f"it has several types ({', '.join(types)})")
            return
        msgtype = types[0]
        publishers = self.get_publishers_info_by_topic(topic)
        if not publishers:
            return  # only subscribers so far: wait for a publisher and its QoS
        try:
            cls = message_class(msgtype)
        except (ImportError, AttributeError, ValueError) as error:
            self._skip(topic, f"its type {msgtype} cannot be imported ({error})")
            return
        if msgtype not in self._typestore.fielddefs:
            self._skip(topic, f"its type {msgtype} is not in rosbags' Jazzy typestore")
            return
        offered = [info.qos_profile for info in publishers]
        qos = subscription_qos(offered, self.config.queue_depth)
        with self._lock:
            connection = self.writer.add_connection(
                topic, msgtype, typestore=self._typestore,
                offered_qos_profiles=[offered_qos(profile) for profile in offered])
            entry = RecordedTopic(topic, msgtype, connection, qos, publishers=len(publishers))
            self.recorded[topic] = entry
        # No QoS event handlers: _check_publishers warns of a publisher the subscription
        # cannot hear, and rclpy's default handlers (two per subscription) are rebuilt into
        # the wait set at every wake-up, a third of this node's time at 30 topics.
        entry.subscription = self._inputs.subscribe(
            cls, topic, None, qos, raw=True, default_event_handlers=False, key=entry)
        self.get_logger().info(
            f"recording {topic} ({msgtype}, {qos.reliability.name.lower()}, "
            f"{qos.durability.name.lower()})")

    def _check_publishers(self, entry: RecordedTopic) -> None:
        """Warn once if a later publisher cannot reach the subscription (QoS mismatch).

        The publishers' QoS is asked for only when their number changed (a cheap count).
        """
        if entry.name in self._mismatch_warned:
            return
        count = self.count_publishers(entry.name)
        if count == entry.publishers:
            return
        entry.publishers = count
        for info in self.get_publishers_info_by_topic(entry.name):
            offered = info.qos_profile
            if (entry.qos.reliability == ReliabilityPolicy.RELIABLE
                    and offered.reliability != ReliabilityPolicy.RELIABLE) or (
                    entry.qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
                    and offered.durability != DurabilityPolicy.TRANSIENT_LOCAL):
                self._mismatch_warned.add(entry.name)
                self.last_error = (
                    f"{entry.name}: the publisher "
                    f"{info.node_namespace.rstrip('/')}/{info.node_name} "
                    f"offers {offered.reliability.name.lower()}, "
                    f"{offered.durability.name.lower()}; the recording subscribed "
                    f"{entry.qos.reliability.name.lower()}, "
                    f"{entry.qos.durability.name.lower()} and misses its messages")
                self.get_logger().warning(self.last_error)
                return

    # ------------------------------------------------------------------ messages
    def _write(self, batch: list[Taken]) -> None:
        """Write one take of messages: every message waiting on any recorded topic.

        The executor hands over one message per subscription per wake-up, and a wake-up costs
        more than a message (rclpy rebuilds its wait set in Python: about 40 entities here).
        Composed with the simulator, the recorder took about half of the suite's 2500
        messages/s that way and fell behind until its queues overflowed; taking what waits in
        one go (:class:`~umlm_ros.nodes.wakeups.SubscriptionBatch`) keeps it level. The
        batch comes in the order the middleware received it, with its reception times
        (system time), so bag times do not depend on when this thread got to run; with
        ``use_sim_time`` every message's bag time is ``/clock`` now.
        """
        try:
            with self._lock:
                if self.writer.storage is None:
                    return  # closed
                sim_time = self.get_clock().ros_time_is_active
                now = self.get_clock().now().nanoseconds
                for item in batch:
                    each: RecordedTopic = item.topic.key
                    received = item.received
                    stamp = max(now if sim_time or received <= 0 else received,
                                self._last_stamp)
                    self.writer.write(each.connection, stamp, item.message)
                    self._last_stamp = stamp
                    each.count += 1
        except Exception as error:  # noqa: BLE001 - nothing escapes an executor callback
            self._fail(error)

    def _fail(self, error: BaseException) -> None:
        if self.failure is None:
            self.failure = error
            self.last_error = f"recording failed: {error!r}"
            self.get_logger().fatal(f"recording to {self.bag_path} failed: {error!r}")
            self.context.try_shutdown()

    def counts(self) -> dict[str, int]:
        """Messages recorded per topic so far."""
        return {name: entry.count for name, entry in sorted(self.recorded.items())}

    def diagnostics_status(self) -> DiagnosticStatus:
        """Return the recording's health: topics, messages and their rate, the last error.

        ERROR once writing failed, WARN while a topic is not recorded (several types, a type
        rosbags lacks) or a publisher's QoS cannot reach the subscription, else OK. The rate
        spans the time since the previous call.
        """
        counts = self.counts()
        total = sum(counts.values())
        now = time.monotonic()
        then, before = self._diagnostics_mark
        self._diagnostics_mark = (now, total)
        rate = (total - before) / (now - then) if now > then else 0.0
        if self.failure is not None:
            level, message = DiagnosticStatus.ERROR, self.last_error
        elif self._skipped or self._mismatch_warned:
            level = DiagnosticStatus.WARN
            missing = sorted(self._skipped | self._mismatch_warned)
            message = f"recording {self.bag_path}; not all of {', '.join(missing)}"
        else:
            level, message = DiagnosticStatus.OK, f"recording {self.bag_path}"
        values = {
            "bag": str(self.bag_path),
            "topics": str(len(counts)),
            "messages": str(total),
            "rate_messages_Hz": f"{rate:.2f}",
            "not_recorded": " ".join(sorted(self._skipped)) or "none",
            "last_error": self.last_error or "none",
            **{f"recorded_{name}": str(count) for name, count in counts.items()},
        }
        return status(level, f"{NODE_NAME}: recording", message, values)

    def publish_diagnostics(self) -> None:
        """Publish :meth:`diagnostics_status` on /diagnostics (every second, steady clock)."""
        publish_statuses(self, self._diagnostics_pub, [self.diagnostics_status()])

    # ------------------------------------------------------------------ shutdown
    def drain(self, timeout: float = DRAIN_TIMEOUT_S, quiet: float = DRAIN_QUIET_S) -> int:
        """Write the messages still waiting in the subscriptions; return how many.

        Called on the way out (:func:`umlm_ros.nodes.launching.run_nodes`), once this node's
        executor has stopped and, composed, after the process's other nodes are gone: what a
        recorder that fell behind still has queued (up to ``queue_depth`` per topic) goes into
        the bag instead of being lost with the subscriptions. It spins this node alone until
        no message came for ``quiet`` seconds, or for ``timeout`` seconds at most (publishers
        in other processes may go on publishing).
        """
        if self.failure is not None or not self.context.ok():
            return 0
        if getattr(self, "writer", None) is None or self.writer.storage is None:
            return 0
        before = last = sum(self.counts().values())
        executor = SingleThreadedExecutor(context=self.context)
        executor.add_node(self)
        now = time.monotonic()
        deadline, quiet_since = now + timeout, now
        try:
            while now < deadline and now - quiet_since < quiet:
                executor.spin_once(timeout_sec=quiet / 4)
                self._inputs.poll()  # not only at take_period, which may exceed ``quiet``
                now = time.monotonic()
                total = sum(self.counts().values())
                if total != last:
                    last, quiet_since = total, now
        finally:
            executor.remove_node(self)
            executor.shutdown(timeout_sec=1.0)
        return last - before

    def close(self) -> None:
        """Close the bag: the MCAP summary and metadata.yaml (idempotent)."""
        writer = getattr(self, "writer", None)
        if writer is None:
            return
        with self._lock:
            if writer.storage is None:
                return
            try:
                writer.close()
            except Exception as error:  # noqa: BLE001 - reported as the node's failure
                self.failure = self.failure or error
                rclpy.logging.get_logger(NODE_NAME).fatal(
                    f"closing {self.bag_path} failed: {error!r}")

    def destroy_node(self) -> None:
        """Close the bag, then destroy the node."""
        self.close()
        super().destroy_node()

    def on_exit(self) -> None:
        """Log the bag's path and the count per topic (on the way out of the process)."""
        if getattr(self, "writer", None) is None:
            return
        counts = self.counts()
        lines = "".join(f"\n  {name}: {count}" for name, count in counts.items())
        rclpy.logging.get_logger(NODE_NAME).info(
            f"recorded {sum(counts.values())} messages on {len(counts)} topics to "
            f"{self.bag_path}{lines}")


def main(args: list[str] | None = None) -> int:
    """Record until SIGINT or SIGTERM; return the exit code.

    0 on a signal (the bag closed), 2 for a refused parameter or command line, 1 if writing
    failed (:func:`umlm_ros.nodes.launching.run_nodes`).
    """
    return run_nodes(args, [BagRecorder], NODE_NAME)


if __name__ == "__main__":
    sys.exit(main())
