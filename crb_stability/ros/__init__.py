"""
The ROS 2 shell: the nodes, the live table, one-process bringup, and their executor.

Everything here only translates messages, parameters and timers for the core (the other
subpackages, which import no rclpy):

- :mod:`.sim_node`: :class:`SimNode`; :mod:`.monitor_node`: :class:`MonitorNode`;
  :mod:`.view`: :class:`StabilityView` (``stability_view``); :mod:`.bringup`: both nodes in
  one process;
- :mod:`.node_support`: parameters declared from the specs and validated at runtime
  (:func:`declare_parameters`, :class:`ValidatedParameters`), :func:`run_nodes`,
  :func:`main_for`;
- :mod:`.lean_executor`: :class:`LeanExecutor`, the only module that uses rclpy's private API.

Topics and their messages: ``doc/topics.md``.
"""

from .lean_executor import batched, LeanExecutor, unbatched
from .monitor_node import MonitorNode
from .node_support import declare_parameters, descriptor_for, main_for, run_nodes, \
    ValidatedParameters
from .sim_node import SimNode
from .view import format_table, StabilityView

__all__ = [
    'LeanExecutor', 'MonitorNode', 'SimNode', 'StabilityView', 'ValidatedParameters', 'batched',
    'declare_parameters', 'descriptor_for', 'format_table', 'main_for', 'run_nodes',
    'unbatched',
]
