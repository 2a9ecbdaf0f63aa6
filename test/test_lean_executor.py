"""The lean executor: the rclpy internals it uses, and what it does, with real rclpy entities."""

import threading
import time

from crb_stability.ros import batched, LeanExecutor
from crb_stability.ros.lean_executor import PRIVATE_API
import pytest

pytestmark = pytest.mark.ros


def test_the_rclpy_internals_it_uses_are_there(rclpy_context):
    """Fails loudly when rclpy changes what crb_stability.ros.lean_executor relies on."""
    from rclpy.event_handler import EventHandler
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    from rclpy.node import Node
    from rclpy.waitable import Waitable
    from std_msgs.msg import String
    from std_srvs.srv import Empty
    assert PRIVATE_API                                   # what is listed is what is checked
    node = Node('internals_probe')
    try:
        subscription = node.create_subscription(String, 'probe', lambda m: None, 10, raw=True)
        timer = node.create_timer(10.0, lambda: None)
        service = node.create_service(Empty, 'probe_service', lambda req, res: res)
        missing = []
        wait_set = _rclpy.WaitSet(1, 1, 1, 0, 1, 0, node.context.handle)
        for method in ('clear_entities', 'add_subscription', 'add_guard_condition',
                       'add_timer', 'add_service', 'add_event', 'wait', 'get_ready_entities',
                       'is_ready'):
            if not hasattr(wait_set, method):
                missing.append(f'WaitSet.{method}')
        for entity, methods in ((subscription.handle, ('take_message', 'pointer')),
                                (timer.handle, ('is_timer_ready', 'call_timer', 'pointer')),
                                (service.handle, ('service_take_request', 'pointer'))):
            missing += [f'{type(entity).__name__}.{m}' for m in methods
                        if not hasattr(entity, m)]
        if not isinstance(subscription.event_handlers, list):
            missing.append('Subscription.event_handlers (a list)')
        for method in ('add_to_wait_set', 'is_ready', 'take_data', 'execute',
                       'get_num_entities'):
            if not hasattr(Waitable, method):
                missing.append(f'Waitable.{method}')
        if not issubclass(EventHandler, Waitable):
            missing.append('EventHandler is a Waitable')
        for attribute in ('subscriptions', 'timers', 'services', 'guards', 'waitables',
                          'clients'):
            if not hasattr(node, attribute):
                missing.append(f'Node.{attribute}')
        assert not missing, f'rclpy changed what crb_stability.ros.lean_executor uses: {missing}'
        # The calls work as used: an empty wait with a timeout returns, a raw take of nothing
        # gives None.
        wait_set.clear_entities()
        wait_set.add_subscription(subscription.handle)
        wait_set.wait(1_000_000)
        assert subscription.handle.take_message(String, True) is None
        assert wait_set.get_ready_entities('subscription') == []
    finally:
        node.destroy_node()


@pytest.fixture
def nodes(rclpy_context):
    from rclpy.node import Node
    made = []

    def make(name):
        made.append(Node(f'{name}_{time.monotonic_ns()}'))
        return made[-1]

    yield make
    for node in made:
        node.destroy_node()


def _spin_until(executor, condition, limit=2000, timeout=0.05):
    """Spin until ``condition()``; return the number of spin_once calls (fails at ``limit``)."""
    for calls in range(1, limit + 1):
        executor.spin_once(timeout)
        if condition():
            return calls
    raise AssertionError('condition never met')


def test_batches_carry_every_message_in_order(nodes):
    from std_msgs.msg import String
    sink, source = nodes('sink'), nodes('source')
    batches = []
    subscription = sink.create_subscription(String, 'lean_topic', lambda m: None, 100, raw=True)
    batched(sink, [subscription], lambda batch: batches.append(batch[subscription]))
    publisher = source.create_publisher(String, 'lean_topic', 100)
    executor = LeanExecutor()
    executor.add_node(sink)
    executor.add_node(source)
    _spin_until(executor, lambda: publisher.get_subscription_count() > 0)
    from rclpy.serialization import deserialize_message
    for k in range(50):
        publisher.publish(String(data=str(k)))
    _spin_until(executor, lambda: sum(map(len, batches)) == 50)
    received = [deserialize_message(raw, String).data for batch in batches for raw in batch]
    assert received == [str(k) for k in range(50)]
    assert all(batches) and executor.messages == 50


def test_a_held_group_is_taken_in_few_wakeups(nodes):
    """Held, a group is polled: messages coalesce, and nothing wakes the wait in between."""
    from std_msgs.msg import String
    sink, source = nodes('held_sink'), nodes('held_source')
    batches = []
    subscription = sink.create_subscription(String, 'held_topic', lambda m: None, 100, raw=True)
    group = batched(sink, [subscription], lambda batch: batches.append(len(batch[subscription])),
                    hold_s=0.2)
    publisher = source.create_publisher(String, 'held_topic', 100)
    executor = LeanExecutor()
    executor.add_node(sink)
    _spin_until(executor, lambda: publisher.get_subscription_count() > 0)
    before = executor.wakeups
    for k in range(40):
        publisher.publish(String(data=str(k)))
    _spin_until(executor, lambda: sum(batches) == 40, limit=20, timeout=2.0)
    # One poll per hold: the 40 messages arrive in one or two batches, and the wait woke
    # about once per batch (its subscriptions' events do not wake it while held).
    assert len(batches) <= 2
    assert executor.wakeups - before <= 2 * len(batches) + 2
    assert group.hold_ns == 200_000_000


def test_timers_fire_and_an_idle_executor_sleeps(nodes):
    node = nodes('timed')
    fired = []
    node.create_timer(0.02, lambda: fired.append(1))
    executor = LeanExecutor()
    executor.add_node(node)
    executor.spin_once(0.05)                     # the wait set is built on the first call
    before = executor.wakeups
    _spin_until(executor, lambda: len(fired) >= 10, limit=40, timeout=2.0)
    # With nothing but a timer, the executor wakes once per expiry (not in a busy loop).
    assert executor.wakeups - before <= len(fired) + 2


def test_services_are_answered_while_spinning(nodes, listener):
    node = nodes('served')
    node.declare_parameter('gain', 1.0)
    executor = LeanExecutor()
    executor.add_node(node)
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            executor.spin_once(0.05)

    thread = threading.Thread(target=spin)
    thread.start()
    try:
        result, = listener.set_parameters('/' + node.get_name(), gain=2.5)
        assert result.successful
        assert node.get_parameter('gain').value == 2.5
    finally:
        stop.set()
        thread.join(timeout=5)


def test_shutdown_stops_spin_and_clients_are_refused(nodes):
    from std_srvs.srv import Empty
    node = nodes('stopped')
    executor = LeanExecutor()
    executor.add_node(node)
    thread = threading.Thread(target=executor.spin)
    thread.start()
    executor.shutdown()
    thread.join(timeout=5)
    assert not thread.is_alive()
    other = nodes('with_client')
    other.create_client(Empty, 'anything')
    executor = LeanExecutor()
    executor.add_node(other)
    with pytest.raises(NotImplementedError, match='service clients'):
        executor.spin_once(0.01)


def test_a_group_slower_than_its_hold_is_still_polled(nodes):
    """A batch that takes longer than the hold must not make the next wait endless."""
    from std_msgs.msg import String
    sink, source = nodes('slow_sink'), nodes('slow_source')
    taken = []

    def slow(batch):
        time.sleep(0.03)                                    # longer than the 10 ms hold
        taken.extend(batch[subscription])

    subscription = sink.create_subscription(String, 'slow_topic', lambda m: None, 100, raw=True)
    batched(sink, [subscription], slow, hold_s=0.01)
    publisher = source.create_publisher(String, 'slow_topic', 100)
    executor = LeanExecutor()
    executor.add_node(sink)
    executor.add_node(source)
    _spin_until(executor, lambda: publisher.get_subscription_count() > 0)
    done = threading.Event()

    def spin():
        # No timer anywhere and no timeout: only the hold can end each wait.
        while len(taken) < 20:
            executor.spin_once(None)
        done.set()

    thread = threading.Thread(target=spin, daemon=True)
    thread.start()
    for k in range(20):
        publisher.publish(String(data=str(k)))
        time.sleep(0.005)
    thread.join(timeout=20.0)                               # a guard against a hang only
    assert done.is_set(), 'the executor stopped polling the held group'
    assert len(taken) == 20
