"""Serve a node's subscriptions together: one wake-up takes every waiting message.

rclpy's executor hands over one message per subscription per wake-up, and a wake-up costs far
more than a message: it rebuilds its wait set in Python (every subscription, timer, service
and QoS event handler of the node) under the GIL. ``bench/wakeups.py`` measures a node that
hears 8 topics at 100 Hz: its executor thread spent 260–290 µs of CPU per message handed over
one at a time, 160–190 µs without the QoS event handlers, 95–153 µs with one topic waking it
and the rest taken along, and 27–33 µs taken by a 10 Hz timer (three runs). Composed, the
nodes that hear many topics at the simulator's 100 Hz (``markers``: 14, ``phase_manager``: 8,
the ``loading_cycle`` driver: 19, ``bag_recorder``: every topic) spent most of the process's
GIL in their executors, and the simulator fell below real time (docs/interfaces.md, "Wake-ups").

:class:`SubscriptionBatch` subscribes as ``Node.create_subscription`` does, with two changes:

- the callback of whichever message wakes the executor also takes the messages waiting on
  every subscription of the batch (``Subscription.handle.take_message``, as the executor takes
  one), and hands them all to their callbacks in the order the middleware received them
  (``received_timestamp``; each topic's own order is kept);
- a subscription may not wake the executor at all (:class:`PolledCallbackGroup`): its messages
  are taken with the next waking one's, or by the batch's timer (``period``).

Every message still reaches its callback, once, on the node's callback thread, in reception
order; only the wake-ups are fewer, and a message that does not wake waits for the next take.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from rclpy.callback_groups import CallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.exceptions import InvalidHandle
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile
from rclpy.subscription import Subscription

TAKE_BATCH = 100  # messages taken per subscription and round beside the executor's one
TAKE_ROUNDS = 10  # rounds over the subscriptions per wake-up at most (bounds its time)


def create_quiet_publisher(node: Node, msg_type: type, topic: str,
                           qos: QoSProfile | int) -> Publisher:
    """Create a publisher without rclpy's default QoS event handlers.

    Those (incompatible QoS, incompatible type: two waitables per publisher) are rebuilt into
    the node's wait set at every wake-up, whatever the publisher's rate: with 8 subscriptions
    and 6 publishers, the handlers (the subscriptions' with the publishers') were a third of
    the cost of a message (``bench/wakeups.py``). A subscriber that asks for an incompatible
    QoS still says so itself (rclpy, rclcpp and the ROS tools warn on the subscription's side
    by default); only this node's echo of it is gone.
    """
    return node.create_publisher(
        msg_type, topic, qos,
        event_callbacks=PublisherEventCallbacks(use_default_callbacks=False))


def received_ns(info: dict) -> int:
    """Return the middleware's reception time of a message (system time, ns; 0 if not given)."""
    return int(info.get("received_timestamp") or 0)


@dataclass
class BatchedTopic:
    """One subscription of a batch: its callback and whether it wants the message info."""

    callback: Callable[..., None] | None  # None where the batch's on_batch handles it
    with_info: bool
    subscription: Subscription | None = None
    key: Any = None  # the owner's tag (bag_recorder: its RecordedTopic)


@dataclass(frozen=True)
class Taken:
    """One message taken: reception time (ns), its topic in the batch, message and info."""

    received: int
    topic: BatchedTopic
    message: Any
    info: dict


class PolledCallbackGroup(CallbackGroup):
    """A callback group the executor never waits on: its subscriptions' messages are taken.

    :class:`SubscriptionBatch` takes them with a waking subscription's, or by its timer.

    rclpy leaves an entity out of the wait set while its group cannot execute it
    (``Executor.can_execute``); this group never can, so its subscriptions cost no wake-up.
    """

    def can_execute(self, entity: object) -> bool:
        """Never: the executor leaves the entity out of its wait set."""
        return False

    def beginning_execution(self, entity: object) -> bool:
        """Never (the executor does not get this far)."""
        return False

    def ending_execution(self, entity: object) -> None:
        """Nothing to release."""


class SubscriptionBatch:
    """Subscriptions of one node whose waiting messages are taken together.

    A subscription *wakes* the executor (its message is handed over as usual, and its callback
    takes what waits on the whole batch), or does not: then the executor never waits on it
    (:class:`PolledCallbackGroup`), and its messages are taken with those of the next waking
    subscription, or by the batch's timer. So a node that needs only the newest odometry at
    each joint state wakes once per joint state, not once per message.

    Parameters
    ----------
    node : Node
        The node that owns the subscriptions (their callbacks run on its callback thread).
    on_batch : callable, optional
        Handles one take's messages, sorted by reception time. By default each goes to its
        topic's callback (:func:`dispatch`); ``bag_recorder`` writes them as one batch.
    period : float, optional
        Take what waits every ``period`` s of steady time too (a timer of the node). With a
        period, a subscription wakes the executor only if it asks to: ``markers`` draws at
        10 Hz, so it takes its 14 topics ten times a second.
    take_batch, take_rounds : int
        At most ``take_batch`` messages per subscription and round, ``take_rounds`` rounds.
    """

    def __init__(self, node: Node, on_batch: Callable[[list[Taken]], None] | None = None, *,
                 period: float | None = None, take_batch: int = TAKE_BATCH,
                 take_rounds: int = TAKE_ROUNDS) -> None:
        if period is not None and not period > 0.0:
            raise ValueError(f"period = {period} s: must be above 0")
        self.node = node
        self.topics: list[BatchedTopic] = []
        self.on_batch = on_batch or dispatch
        self.period = period
        self.take_batch = take_batch
        self.take_rounds = take_rounds
        self.takes = 0  # takes that found messages (wake-ups and timer calls)
        self.messages = 0  # messages handed over
        self._polled_group = PolledCallbackGroup()
        if period is not None:
            node.create_timer(period, self.poll, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def subscribe(self, msg_type: type, topic: str, callback: Callable[..., None] | None,
                  qos: QoSProfile | int, *, wakes: bool | None = None, raw: bool = False,
                  with_info: bool = False, default_event_handlers: bool = True,
                  key: Any = None) -> Subscription:
        """Subscribe ``callback`` to ``topic`` as ``Node.create_subscription`` does, batched.

        ``wakes`` (default: True without a period, False with one) says whether a message
        on this topic wakes the executor. A subscription that does not wake has no QoS event
        handlers (they would never run); ``default_event_handlers=False`` leaves rclpy's
        default ones (which log an incompatible publisher) out of a waking one too, two
        waitables less in every wake-up, for a node that checks its publishers' QoS itself
        (``bag_recorder``). The queue (``qos`` depth) must hold what comes between two takes.
        """
        if wakes is None:
            wakes = self.period is None
        entry = BatchedTopic(callback, with_info, key=key)
        kwargs: dict[str, Any] = {"raw": raw}
        if not wakes:
            kwargs["callback_group"] = self._polled_group
        if not (wakes and default_event_handlers):
            kwargs["event_callbacks"] = SubscriptionEventCallbacks(use_default_callbacks=False)
        entry.subscription = self.node.create_subscription(
            msg_type, topic, lambda message, info, entry=entry: self._on_message(
                entry, message, info), qos, **kwargs)
        self.topics.append(entry)
        return entry.subscription

    def take_waiting(self) -> list[Taken]:
        """Take what waits on every subscription (the rounds and caps above), unsorted."""
        taken: list[Taken] = []
        for _ in range(self.take_rounds):
            count = len(taken)
            for entry in list(self.topics):
                self._take(entry, taken)
            if len(taken) == count:
                break
        return taken

    def poll(self) -> int:
        """Take what waits and hand it over; return how many messages (the timer's call)."""
        return self._hand_over(self.take_waiting())

    def _take(self, entry: BatchedTopic, taken: list[Taken]) -> None:
        subscription = entry.subscription
        if subscription is None:
            return
        try:
            with subscription.handle:
                for _ in range(self.take_batch):
                    message = subscription.handle.take_message(subscription.msg_type,
                                                               subscription.raw)
                    if message is None:
                        return
                    taken.append(Taken(received_ns(message[1]), entry, *message))
        except InvalidHandle:  # destroyed meanwhile (shutting down)
            return

    def _on_message(self, entry: BatchedTopic, message: Any, info: dict) -> None:
        self._hand_over([Taken(received_ns(info), entry, message, info), *self.take_waiting()])

    def _hand_over(self, batch: list[Taken]) -> int:
        if not batch:
            return 0
        batch.sort(key=lambda item: item.received)  # stable: each topic's order is kept
        self.takes += 1
        self.messages += len(batch)
        self.on_batch(batch)
        return len(batch)


def dispatch(batch: list[Taken]) -> None:
    """Hand each message to its topic's callback, in order; every one, even if one raises.

    The first exception is raised again once all are handed over (the executor reports it as
    it would a callback's own).
    """
    first: BaseException | None = None
    for item in batch:
        try:
            if item.topic.with_info:
                item.topic.callback(item.message, item.info)
            else:
                item.topic.callback(item.message)
        except Exception as error:  # noqa: BLE001 - raised again below
            first = first or error
    if first is not None:
        raise first
