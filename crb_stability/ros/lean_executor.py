"""
A lean single-threaded executor: one wait set, whole batches of messages per wake-up.

rclpy's SingleThreadedExecutor builds a new wait set, a task and a coroutine for every message
it delivers: 0.2-0.4 ms of CPU per message on this machine, more than the monitor's own work on
it. :class:`LeanExecutor` waits on the same entities (subscriptions, timers, services, guard
conditions, waitables such as QoS event handlers) and runs their callbacks in the same thread,
but keeps one wait set and calls plain functions. Subscriptions registered as a
:func:`batched` group are drained completely at each wake-up and handed over as one batch of
serialized messages; a group may be *held* out of the wait set for a while after each batch, so
that messages coalesce in the DDS queue (bounded by the subscriptions' depth) and one wake-up
serves many. Everywhere else (any other executor) the same subscriptions deliver one message
per callback: a node works with either.

It uses rclpy API that is not public (the entities' ``handle`` objects and
``_rclpy.WaitSet``, as rclpy's own executors do); all of it is in this module and listed in
:data:`PRIVATE_API`, and ``test/test_lean_executor.py`` fails loudly when rclpy changes it.
Clients (service calls made by the node) are not supported: the package's nodes make none.
"""

import time

from rclpy.exceptions import InvalidHandle
from rclpy.guard_condition import GuardCondition
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.signals import SignalHandlerGuardCondition
from rclpy.utilities import get_default_context

#: The rclpy internals used here, checked by test_lean_executor.py.
PRIVATE_API = (
    '_rclpy.WaitSet(subscriptions, guards, timers, clients, services, events, context)',
    'WaitSet.clear_entities / add_subscription / add_guard_condition / add_timer / '
    'add_service / wait(timeout_ns) / get_ready_entities(kind)',
    'Subscription.handle.take_message(msg_type, raw) / .pointer',
    'Timer.handle.is_timer_ready() / call_timer() / .pointer',
    'Service.handle.service_take_request(request_type) / .pointer',
    'GuardCondition.handle / .pointer',
    'Waitable.add_to_wait_set / is_ready / take_data / execute (a coroutine) / '
    'get_num_entities',
    'Node.subscriptions / timers / services / guards / waitables / clients',
    'Subscription.event_handlers',
    'Context.handle',
)


class BatchGroup:
    """Subscriptions drained together; see :func:`batched`."""

    def __init__(self, subscriptions, callback, hold_s):
        self.subscriptions = tuple(subscriptions)
        self.callback = callback
        self.hold_ns = round(hold_s * 1e9)
        self.held_until = 0              # time.monotonic_ns() before which it is not waited on


def batched(node, subscriptions, callback, hold_s=0.0):
    """
    Register subscriptions of ``node`` to be taken as batches by a :class:`LeanExecutor`.

    Parameters
    ----------
    node : rclpy Node
        The node the subscriptions belong to.
    subscriptions : sequence of rclpy Subscription
        Raw subscriptions (``raw=True``) of the node.
    callback : callable
        ``callback({subscription: [bytes, ...]})`` with every message waiting on any of them,
        in the order each subscription received them.
    hold_s : float
        Take the group every ``hold_s`` [s] instead of waking at each message, so that
        messages coalesce (at most the subscriptions' queue depth of them; more are lost, as
        a slow subscriber loses them); the hold may be changed later (``hold_ns``). 0: wake at
        every message.

    Returns
    -------
    BatchGroup
        Replaces any group of the node with the same subscriptions.

    """
    groups = getattr(node, '_crb_batch_groups', [])
    group = BatchGroup(subscriptions, callback, hold_s)
    names = {id(s) for s in group.subscriptions}
    groups = [g for g in groups if not names & {id(s) for s in g.subscriptions}] + [group]
    node._crb_batch_groups = groups
    return group


def unbatched(node, subscriptions):
    """Remove the groups holding any of ``subscriptions`` (before destroying them)."""
    names = {id(s) for s in subscriptions}
    node._crb_batch_groups = [g for g in getattr(node, '_crb_batch_groups', [])
                              if not names & {id(s) for s in g.subscriptions}]


def _run(coroutine):
    """Run a coroutine that does not wait on anything (a waitable's execute)."""
    try:
        coroutine.send(None)
    except StopIteration:
        return
    coroutine.close()
    raise RuntimeError('a waitable awaited something; the lean executor cannot run it')


class LeanExecutor:
    """
    Runs nodes' callbacks in the calling thread; see the module docstring.

    ``spin()`` returns when the context is shut down (Ctrl-C: rclpy's signal handler shuts it
    down and wakes the wait) or :meth:`shutdown` is called.
    """

    def __init__(self, context=None):
        self._context = get_default_context() if context is None else context
        self._nodes = []
        self._sigint = SignalHandlerGuardCondition(self._context)
        self._wake = GuardCondition(None, None, self._context)
        self._stop = False
        self._dirty = True
        self._wait_sets = {}
        #: wake-ups so far (returns from the wait set)
        self.wakeups = 0
        #: messages taken so far, in batches and one at a time
        self.messages = 0

    def add_node(self, node):
        """Add a node whose entities are waited on."""
        self._nodes.append(node)
        self._dirty = True
        self._wake.trigger()

    def get_nodes(self):
        """Return the nodes."""
        return list(self._nodes)

    def shutdown(self, timeout_sec=None):
        """Stop spinning (at once) and release the executor's guard conditions."""
        self._stop = True
        try:
            self._wake.trigger()
        except InvalidHandle:
            pass
        return True

    def _collect(self):
        """Gather every entity of the nodes (after entities may have changed)."""
        subscriptions, timers, services, guards, waitables = [], [], [], [], []
        groups = []
        for node in self._nodes:
            if list(node.clients):
                raise NotImplementedError(f'{node.get_name()} has service clients; the lean '
                                          'executor does not run them')
            subscriptions += node.subscriptions
            timers += node.timers
            services += node.services
            guards += node.guards
            waitables += node.waitables
            groups += getattr(node, '_crb_batch_groups', [])
        in_group = {id(s) for g in groups for s in g.subscriptions}
        self._groups = groups
        self._single = [s for s in subscriptions if id(s) not in in_group]
        # A held group's subscriptions' QoS event handlers stay out of the wait with them:
        # their events keep waking an rmw wait set (seen with Fast DDS: 30 000 wake-ups a
        # second at 1 kHz input otherwise).
        self._group_events = [{id(h) for s in g.subscriptions for h in s.event_handlers}
                              for g in groups]
        self._timers, self._services, self._guards, self._waitables = (timers, services,
                                                                       guards, waitables)
        count = [len(subscriptions), len(guards) + 2, len(timers), 0, len(services), 0]
        for waitable in waitables:
            entities = waitable.get_num_entities()
            count[0] += entities.num_subscriptions
            count[1] += entities.num_guard_conditions
            count[2] += entities.num_timers
            count[3] += entities.num_clients
            count[4] += entities.num_services
            count[5] += entities.num_events
        self._count = count
        # One wait set per combination of waited groups: a subscription once attached to an
        # rmw wait set keeps waking it (seen with Fast DDS), even when left out of a later wait.
        self._wait_sets = {}
        self._by_pointer = {}
        for kind, entities in (('subscription', self._single), ('timer', timers),
                               ('service', services), ('guard', guards)):
            for entity in entities:
                self._by_pointer[(kind, entity.handle.pointer)] = entity
        self._group_of = {s.handle.pointer: g for g in groups for s in g.subscriptions}
        self._dirty = False

    def spin(self):
        """Wait and run callbacks until shutdown (see the class docstring)."""
        while not self._stop and self._context.ok():
            self.spin_once()

    def spin_once(self, timeout_sec=None):
        """Wait for work (at most ``timeout_sec``, None: no limit) and do all that is ready."""
        if self._dirty:
            self._collect()
        now = time.monotonic_ns()
        timeout_ns = -1 if timeout_sec is None else round(timeout_sec * 1e9)
        # A group with a hold is polled: drained when its hold is over, without waiting on it.
        for group in self._groups:
            if group.hold_ns and group.held_until <= now:
                self._take_group(group)
                now = time.monotonic_ns()
                if self._dirty:
                    return
        waited = tuple(not group.hold_ns and group.held_until <= now for group in self._groups)
        wait_set = self._wait_sets.get(waited)
        if wait_set is None:
            wait_set = self._wait_sets[waited] = _rclpy.WaitSet(*self._count,
                                                                self._context.handle)
        wait_set.clear_entities()
        waited_groups = []
        for group, waiting in zip(self._groups, waited):
            if waiting:
                waited_groups.append(group)
                for subscription in group.subscriptions:
                    wait_set.add_subscription(subscription.handle)
            else:
                left = max(group.held_until - now, 0)     # never negative: that waits forever
                timeout_ns = left if timeout_ns < 0 else min(timeout_ns, left)
        for subscription in self._single:
            wait_set.add_subscription(subscription.handle)
        for timer in self._timers:
            wait_set.add_timer(timer.handle)
        for service in self._services:
            wait_set.add_service(service.handle)
        for guard in self._guards:
            wait_set.add_guard_condition(guard.handle)
        wait_set.add_guard_condition(self._sigint.handle)
        wait_set.add_guard_condition(self._wake.handle)
        held = set().union(*(events for events, waiting in zip(self._group_events, waited)
                             if not waiting))
        waitables = [w for w in self._waitables if id(w) not in held] if held \
            else self._waitables
        for waitable in waitables:
            waitable.add_to_wait_set(wait_set)
        wait_set.wait(timeout_ns)
        self.wakeups += 1
        if self._stop or not self._context.ok():
            return
        self._run_ready(wait_set, waited_groups, waitables)

    def _run_ready(self, wait_set, waited_groups, waitables):
        ready = set(wait_set.get_ready_entities('subscription'))
        for group in waited_groups:
            if ready & {s.handle.pointer for s in group.subscriptions}:
                self._take_group(group)
        for timer_pointer in wait_set.get_ready_entities('timer'):
            timer = self._by_pointer.get(('timer', timer_pointer))
            if timer is not None and timer.handle.is_timer_ready():
                timer.handle.call_timer()
                timer.callback()
                self._dirty = True            # a timer callback may create or destroy entities
        for pointer in ready:
            subscription = self._by_pointer.get(('subscription', pointer))
            if subscription is not None:
                taken = subscription.handle.take_message(subscription.msg_type, subscription.raw)
                if taken is not None:
                    self.messages += 1
                    subscription.callback(taken[0])
        for pointer in wait_set.get_ready_entities('service'):
            service = self._by_pointer.get(('service', pointer))
            if service is None:
                continue
            request, header = service.handle.service_take_request(service.srv_type.Request)
            if header is not None:
                response = service.callback(request, service.srv_type.Response())
                service.send_response(response, header)
                self._dirty = True            # parameter changes may re-create timers
        for pointer in wait_set.get_ready_entities('guard_condition'):
            guard = self._by_pointer.get(('guard', pointer))
            if guard is not None and guard.callback is not None:
                guard.callback()
                self._dirty = True
        for waitable in waitables:
            if waitable.is_ready(wait_set):
                _run(waitable.execute(waitable.take_data()))

    def _take_group(self, group):
        """Drain every subscription of the group and hand the batch over."""
        batch = {}
        for subscription in group.subscriptions:
            messages = []
            take = subscription.handle.take_message
            while True:
                taken = take(subscription.msg_type, True)
                if taken is None:
                    break
                messages.append(taken[0])
            batch[subscription] = messages
            self.messages += len(messages)
        if group.hold_ns:
            group.held_until = time.monotonic_ns() + group.hold_ns
        if any(batch.values()):
            group.callback(batch)
