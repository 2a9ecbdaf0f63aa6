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

from ..lazy import exports

#: The names of each submodule (imported on first use: :mod:`crb_stability.lazy`).
_EXPORTS = {
    'lean_executor': ('batched', 'LeanExecutor', 'unbatched'),
    'monitor_node': ('MonitorNode',),
    'node_support': ('declare_parameters', 'descriptor_for', 'main_for', 'run_nodes',
                     'ValidatedParameters'),
    'sim_node': ('SimNode',),
    'view': ('format_table', 'StabilityView'),
}

__all__ = [
    'LeanExecutor', 'MonitorNode', 'SimNode', 'StabilityView', 'ValidatedParameters', 'batched',
    'declare_parameters', 'descriptor_for', 'format_table', 'main_for', 'run_nodes',
    'unbatched',
]

__getattr__, __dir__ = exports(__name__, _EXPORTS)
