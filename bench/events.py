"""
The nodes on rclpy's own ``rclpy.experimental.EventsExecutor``, for issue 22's comparison.

``python -m bench.events monitor_node|relay [--ros-args ...]``: monitor_node, or the
benchmark's relay, spun by EventsExecutor instead of the LeanExecutor (monitor_node) or the
SingleThreadedExecutor (relay). Its ``spin()`` is not used: measured here (rclpy 7.1.6) with
sim_node at 1 kHz it spun at 100 % CPU, delivered no callback and ignored SIGTERM;
``spin_once(timeout_sec)`` in a loop works, so :class:`SpinOnceEventsExecutor` loops it until
the context shuts down (Ctrl-C: rclpy's handler shuts it down, which wakes the executor).
"""

import sys

from crb_stability.ros import MonitorNode, run_nodes
from rclpy.experimental import EventsExecutor
from rclpy.utilities import get_default_context

from .relay import Relay

#: The longest a spin_once waits [s]: how soon a shutdown is noticed if nothing wakes it.
SPIN_TIMEOUT_S = 0.1


class SpinOnceEventsExecutor:
    """EventsExecutor, spun with spin_once in a loop (the executor interface run_nodes uses)."""

    def __init__(self, context=None):
        self._context = get_default_context() if context is None else context
        self._executor = EventsExecutor(context=self._context)
        self._stop = False

    def add_node(self, node):
        """Add a node to the executor."""
        self._executor.add_node(node)

    def spin(self):
        """Run callbacks until the context shuts down or :meth:`shutdown` is called."""
        while not self._stop and self._context.ok():
            self._executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)

    def shutdown(self, timeout_sec=None):
        """Stop spinning and release the executor."""
        self._stop = True
        self._executor.shutdown()


def main(argv=None):
    """Run the named node on the EventsExecutor; returns the exit code."""
    argv = sys.argv[1:] if argv is None else argv
    node_class = {'monitor_node': MonitorNode, 'relay': Relay}[argv[0]]
    return run_nodes([node_class], ['python'] + argv[1:], SpinOnceEventsExecutor)


if __name__ == '__main__':
    sys.exit(main())
