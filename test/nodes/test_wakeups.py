"""umlm_ros.nodes.wakeups: batched subscriptions and publishers without event handlers.

Every message still reaches its callback once, in arrival order; only the executor's wake-ups
are fewer. The executor is spun by hand, so each test counts what one wake-up delivers.
"""

import time

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import String

from umlm_ros.nodes.wakeups import (
    BatchedTopic,
    PolledCallbackGroup,
    SubscriptionBatch,
    Taken,
    create_quiet_publisher,
    dispatch,
)

DELIVERY_S = 0.5  # long enough for loopback DDS to queue what was published
DEPTH = 100


@pytest.fixture
def nodes(ros_context):
    """A publishing node, a subscribing node and an executor spinning only the subscriber."""
    talker = Node('wakeups_talker', context=ros_context)
    listener = Node('wakeups_listener', context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(listener)
    yield talker, listener, executor
    executor.shutdown(timeout_sec=1.0)
    listener.destroy_node()
    talker.destroy_node()


def connect(talker, listener, executor, topics):
    """Publishers for ``topics``, each matched with its subscription before returning."""
    publishers = {topic: talker.create_publisher(String, topic, DEPTH) for topic in topics}
    deadline = time.monotonic() + 10.0
    while any(publisher.get_subscription_count() == 0 for publisher in publishers.values()):
        assert time.monotonic() < deadline, 'the subscriptions were not matched'
        executor.spin_once(timeout_sec=0.05)
    return publishers


def publish(publisher, texts):
    for text in texts:
        publisher.publish(String(data=text))


def test_one_wake_up_hands_over_every_waiting_message_in_order(nodes):
    talker, listener, executor = nodes
    heard = []
    batch = SubscriptionBatch(listener)
    batch.subscribe(String, 'a', lambda msg: heard.append(('a', msg.data)), DEPTH)
    batch.subscribe(String, 'b', lambda msg: heard.append(('b', msg.data)), DEPTH)
    publishers = connect(talker, listener, executor, ['a', 'b'])
    for index in range(40):
        publishers['a'].publish(String(data=f'a{index}'))
        if index < 25:
            publishers['b'].publish(String(data=f'b{index}'))
    time.sleep(DELIVERY_S)
    executor.spin_once(timeout_sec=1.0)
    assert [text for topic, text in heard if topic == 'a'] == [f'a{i}' for i in range(40)]
    assert [text for topic, text in heard if topic == 'b'] == [f'b{i}' for i in range(25)]
    assert (batch.takes, batch.messages) == (1, 65)
    # In arrival order across the topics: b0 was published after a0 and before a1.
    assert heard.index(('a', 'a0')) < heard.index(('b', 'b0')) < heard.index(('a', 'a1'))


def test_a_subscription_that_does_not_wake_waits_for_the_next_that_does(nodes):
    talker, listener, executor = nodes
    heard = []
    batch = SubscriptionBatch(listener)
    batch.subscribe(String, 'wakes', lambda msg: heard.append(msg.data), DEPTH)
    quiet = batch.subscribe(String, 'quiet', lambda msg: heard.append(msg.data), DEPTH,
                            wakes=False)
    assert isinstance(quiet.callback_group, PolledCallbackGroup)
    assert quiet.event_handlers == []  # they could never run
    publishers = connect(talker, listener, executor, ['wakes', 'quiet'])
    publish(publishers['quiet'], ['q0', 'q1', 'q2'])
    time.sleep(DELIVERY_S)
    executor.spin_once(timeout_sec=0.3)  # nothing wakes it
    assert heard == []
    publish(publishers['wakes'], ['w0'])
    time.sleep(DELIVERY_S)
    executor.spin_once(timeout_sec=1.0)
    assert heard == ['q0', 'q1', 'q2', 'w0']  # those that came first are handed over first


def test_a_polled_batch_is_taken_by_its_timer(nodes):
    talker, listener, executor = nodes
    heard = []
    batch = SubscriptionBatch(listener, period=0.2)
    batch.subscribe(String, 'a', lambda msg: heard.append(msg.data), DEPTH)
    publishers = connect(talker, listener, executor, ['a'])
    publish(publishers['a'], [f'a{i}' for i in range(30)])
    time.sleep(0.05)
    start = time.monotonic()
    while len(heard) < 30 and time.monotonic() - start < 5.0:
        executor.spin_once(timeout_sec=0.05)
    assert heard == [f'a{i}' for i in range(30)]
    assert batch.takes <= 2  # one timer call took them (two if it fell mid-delivery)


def test_a_callback_that_raises_does_not_lose_the_others():
    heard = []

    def fail(message):
        raise RuntimeError(f'refused {message}')

    topic_ok, topic_bad = BatchedTopic(heard.append, False), BatchedTopic(fail, False)
    batch = [Taken(1, topic_ok, 'first', {}), Taken(2, topic_bad, 'bad', {}),
             Taken(3, topic_ok, 'last', {})]
    with pytest.raises(RuntimeError, match='refused bad'):
        dispatch(batch)
    assert heard == ['first', 'last']


def test_a_period_must_be_positive(nodes):
    _, listener, _ = nodes
    with pytest.raises(ValueError, match='period = 0'):
        SubscriptionBatch(listener, period=0.0)


def test_a_quiet_publisher_has_no_event_handlers_and_delivers(nodes):
    talker, listener, executor = nodes
    heard = []
    listener.create_subscription(String, 'out', lambda msg: heard.append(msg.data), DEPTH)
    quiet = create_quiet_publisher(talker, String, 'out', DEPTH)
    loud = talker.create_publisher(String, 'loud', DEPTH)
    assert quiet.event_handlers == [] and len(loud.event_handlers) > 0
    deadline = time.monotonic() + 10.0
    while quiet.get_subscription_count() == 0 and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    quiet.publish(String(data='hello'))
    deadline = time.monotonic() + 5.0
    while not heard and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    assert heard == ['hello']
