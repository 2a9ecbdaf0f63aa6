"""Shared fixtures: an isolated DDS domain per test run, node subprocesses, a listening node."""

import contextlib
import locale
import os
from pathlib import Path
import subprocess
import sys
import time

import pytest

PACKAGE_ROOT = Path(__file__).resolve().parent.parent

# A DDS domain of this run's own, on loopback only, so parallel runs never hear each other.
# Subprocesses inherit it. Domains 1..100 avoid 0, the default every other ROS user is on.
os.environ['ROS_DOMAIN_ID'] = str(1 + os.getpid() % 100)
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.pop('ROS_STATIC_PEERS', None)
os.environ['PYTHONPATH'] = os.pathsep.join(
    [str(PACKAGE_ROOT)] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p])
os.environ['PYTHONUNBUFFERED'] = '1'

# Under mutation testing (make mutation: mutmut forks its workers, so it is imported) a failing
# example is enough: Hypothesis need not shrink it, and the fastest tests run first, so a killed
# mutant costs the least (mutmut stops at the first failure). What a test checks is unchanged.
UNDER_MUTMUT = 'mutmut' in sys.modules
if UNDER_MUTMUT:
    from hypothesis import Phase, settings
    settings.register_profile('mutation', phases=[Phase.explicit, Phase.reuse, Phase.generate])
    settings.load_profile('mutation')


def vibration_assessments(now_ns, **fields):
    """
    Return VibrationAssessments of K instants ``now_ns`` (K,) [ns] and n joints.

    ``fields`` are (K, n) arrays by name; the others NaN (0 where integer), every level OK,
    each stamp 5 ms before its instant.
    """
    import numpy as np
    from crb_stability.serde import OK
    from crb_stability.vibration import VibrationAssessments
    now_ns = np.asarray(now_ns, dtype=np.int64)
    k = now_ns.size
    n = np.asarray(next(iter(fields.values()))).shape[1]
    empty = VibrationAssessments.empty(n)
    values = {name: np.full((k, n), np.nan if getattr(empty, name).dtype.kind == 'f' else 0,
                            dtype=getattr(empty, name).dtype)
              for name in empty._fields if getattr(empty, name).ndim == 2}
    values['level'][:] = OK
    for name, value in fields.items():
        values[name] = np.asarray(value, dtype=values[name].dtype)
    return VibrationAssessments(**values, stamp_ns=now_ns - 5_000_000, now_ns=now_ns)


def stamp_ns(msg):
    """Return ``msg.header.stamp`` as integer nanoseconds."""
    return msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec


def stamp_steps_ns(received):
    """Return the differences between consecutive header stamps [ns] of ``(t, msg)`` pairs."""
    stamps = [stamp_ns(m) for _, m in received]
    return [b - a for a, b in zip(stamps, stamps[1:])]


def most_common_step_ns(received):
    """Return the most frequent stamp step [ns]: the period, whatever the machine's load."""
    steps = stamp_steps_ns(received)
    return max(set(steps), key=steps.count)


class NodeProcess:
    """
    A node run as a real process: ``python -m crb_stability.ros.<module> [args]``.

    A dotted ``module`` is taken as it is (``bench.events``: the nodes on EventsExecutor).
    """

    def __init__(self, module, *args, cwd=None):
        module = module if '.' in module else f'crb_stability.ros.{module}'
        self.command = [sys.executable, '-m', module, *args]
        self.process = subprocess.Popen(self.command, stdout=subprocess.PIPE,
                                        stderr=subprocess.PIPE, text=True, cwd=cwd)

    def alive(self):
        """Return True while the process runs."""
        return self.process.poll() is None

    def wait(self, timeout=20.0):
        """Wait for exit; return (returncode, stdout, stderr)."""
        out, err = self.process.communicate(timeout=timeout)
        return self.process.returncode, out, err

    def stop(self):
        """
        Stop with SIGINT (as Ctrl-C), kill if it does not stop; return the exit code.

        What the process printed is kept in ``stdout`` and ``stderr``.
        """
        if self.alive():
            self.process.send_signal(2)
            try:
                self.stdout, self.stderr = self.process.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.stdout, self.stderr = self.process.communicate()
        return self.process.returncode


@pytest.fixture
def start_node():
    """Start package nodes as processes; all are stopped at the end of the test."""
    started = []

    def start(module, *args):
        node = NodeProcess(module, *args)
        started.append(node)
        return node

    yield start
    for node in started:
        node.stop()


@pytest.fixture
def c_locale(tmp_path):
    """Give a context manager that runs its block under the C locale (ASCII outside UTF-8 mode)."""
    @contextlib.contextmanager
    def switched():
        before = locale.setlocale(locale.LC_CTYPE)
        locale.setlocale(locale.LC_CTYPE, 'C')
        try:
            with pytest.raises(UnicodeEncodeError):       # the locale's encoding is ASCII
                (tmp_path / 'locale_probe.txt').write_text('ä')
            yield
        finally:
            locale.setlocale(locale.LC_CTYPE, before)
    return switched


@pytest.fixture(scope='session')
def rclpy_context():
    """Initialise rclpy once for the test process."""
    import rclpy
    rclpy.init()
    try:
        yield
    finally:
        rclpy.try_shutdown()


@pytest.fixture
def listener(rclpy_context):
    """Give a node in the test process with helpers to collect messages and call services."""
    from rclpy.node import Node

    node = Node(f'test_listener_{os.getpid()}_{time.monotonic_ns()}')
    helper = Listener(node)
    yield helper
    node.destroy_node()


class Listener:
    """Collects messages of topics with their arrival times (time.monotonic)."""

    def __init__(self, node):
        self.node = node
        self.messages = {}

    def subscribe(self, msg_type, topic, qos=10):
        """Collect ``(arrival_time, msg)`` of ``topic``; return the list that fills up."""
        received = self.messages.setdefault(topic, [])
        self.node.create_subscription(msg_type, topic,
                                      lambda msg: received.append((time.monotonic(), msg)), qos)
        return received

    def spin_for(self, seconds):
        """Process callbacks for ``seconds``."""
        import rclpy
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(self.node, timeout_sec=0.01)

    def spin_until(self, condition, timeout):
        """Process callbacks until ``condition()`` is true; return whether it became true."""
        import rclpy
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if condition():
                return True
            rclpy.spin_once(self.node, timeout_sec=0.01)
        return condition()

    def wait_for_subscribers(self, *publishers, timeout=20.0):
        """
        Return whether every publisher has been matched with a subscription.

        Discovery is per pair of processes: a node that already talks to another may not have
        matched this test's publisher yet, and what is published before then is lost.
        """
        return self.spin_until(
            lambda: all(p.get_subscription_count() > 0 for p in publishers), timeout)

    def replay(self, publishers, recorded, period_s):
        """Publish recorded ``(topic, raw bytes)`` in order, one every ``period_s``, spinning."""
        begin = time.monotonic()
        for k, (topic, raw) in enumerate(recorded):
            publishers[topic].publish(bytes(raw))
            self.spin_until(lambda: time.monotonic() - begin >= (k + 1) * period_s, 1.0)

    @staticmethod
    def by_stamp(arrays):
        """Return received arrays keyed by their header stamp as exact decimal seconds."""
        return {f'{a.header.stamp.sec}.{a.header.stamp.nanosec:09d}': a for _, a in arrays}

    def collect(self, received, count, timeout=30.0):
        """Clear ``received`` and spin until it holds ``count`` messages (hang guard only)."""
        received.clear()
        return self.spin_until(lambda: len(received) >= count, timeout)

    def call(self, srv_type, name, request, timeout=10.0, attempts=3):
        """
        Call a service and return its response (fails the test on timeout).

        A parameter service is idempotent, and a request sent right after the service is seen
        can lose its response while the client's response reader is not yet matched (Fast
        DDS: ros2/rmw_fastrtps#418; seen once in CI, 2026-12-24): asked again, up to
        ``attempts`` times, each waiting ``timeout`` [s].
        """
        import rclpy
        client = self.node.create_client(srv_type, name)
        try:
            assert client.wait_for_service(timeout_sec=timeout), f'service {name} not available'
            for _ in range(attempts):
                future = client.call_async(request)
                rclpy.spin_until_future_complete(self.node, future, timeout_sec=timeout)
                if future.done():
                    return future.result()
                client.remove_pending_request(future)
            raise AssertionError(f'service {name} did not answer {attempts} requests')
        finally:
            self.node.destroy_client(client)

    def set_parameters(self, node_name, **values):
        """Set parameters of a remote node (what ``ros2 param set`` does); return the results."""
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter
        request = SetParameters.Request()
        request.parameters = [Parameter(name, value=value).to_parameter_msg()
                              for name, value in values.items()]
        return self.call(SetParameters, f'{node_name}/set_parameters', request).results


def pytest_collection_modifyitems(items):
    """Under mutmut, run the tests fastest first (durations from mutmut's statistics run)."""
    stats = Path('mutmut-stats.json')
    if UNDER_MUTMUT and stats.exists():
        import json
        duration = json.loads(stats.read_text()).get('duration_by_test', {})
        items.sort(key=lambda item: duration.get(item.nodeid, 0.0))
