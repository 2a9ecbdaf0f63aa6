"""
The monitor's core: joint states in, per-joint stability grades out (no rclpy).

- :mod:`.core`: :class:`StabilityMonitor`, what monitor_node and ``stability_analyze`` run;
- its jobs: :mod:`.admission` (the input rules, with :mod:`.layouts` and :mod:`.frozen`),
  :mod:`.pairing` (motor states by stamp), :mod:`.estimator` (link accelerations, on
  :mod:`.estimation`'s local polynomial fits), :mod:`.state` (each joint's state),
  :mod:`.grading` (the fuzzy grade, or STALE);
- what it takes and gives: :mod:`.messages` (:class:`Messages`, :func:`batch_of`),
  :mod:`.assessments` (:class:`Assessments`, :class:`WindowAdvice`), :mod:`.statuses` (as
  ``diagnostic_msgs/DiagnosticStatus`` fields);
- :mod:`.rules` and :mod:`.settings`: the rules' names and counts, settings and parameters;
- :mod:`.urdf_arm`: the arm from its URDF as the parameters give it (``robot_description``).

The input rules, once, in words: ``doc/input-rules.md``.
"""

from ..lazy import exports

#: The names of each submodule (imported on first use: :mod:`crb_stability.lazy`).
_EXPORTS = {
    'assessments': ('acceleration_band_note', 'Assessments', 'WindowAdvice'),
    'core': ('acceleration_note', 'StabilityMonitor'),
    'estimation': ('accept_stamps', 'LocalPolynomial', 'SampleHistory', 'SlidingPolynomialFit',
                   'true_up_to_hz'),
    'layouts': ('Layouts',),
    'messages': ('batch_of', 'Messages'),
    'rules': ('InputCounts', 'PAIRINGS', 'REJECTION_REASONS'),
    'settings': ('check_declared', 'DECLARED_PARAMETERS', 'joint_scale', 'MONITOR_PARAMETERS',
                 'MonitorSettings', 'seconds_to_ns', 'VIEW_PERIOD', 'VIEW_SHOW_STAMP',
                 'watchdog_period_ns'),
    'urdf_arm': ('arm_description', 'described_values', 'with_description'),
    'statuses': ('array_stamp', 'as_faults', 'ERROR', 'IGNORED', 'ignored_names_note',
                 'input_counts', 'input_status', 'joint_statuses', 'levels_in_force', 'OK',
                 'stability_array', 'stability_scores', 'STALE', 'stale_action', 'STALE_ACTIONS',
                 'STALE_HINTS', 'stale_hints', 'stale_reason', 'WARN', 'with_modal_analysis'),
}

__all__ = [
    'Assessments', 'DECLARED_PARAMETERS', 'ERROR', 'IGNORED', 'InputCounts', 'Layouts',
    'LocalPolynomial', 'MONITOR_PARAMETERS', 'Messages', 'MonitorSettings', 'OK', 'PAIRINGS',
    'REJECTION_REASONS', 'STALE', 'STALE_ACTIONS', 'STALE_HINTS', 'SampleHistory',
    'SlidingPolynomialFit', 'StabilityMonitor', 'VIEW_PERIOD', 'VIEW_SHOW_STAMP', 'WARN',
    'WindowAdvice', 'acceleration_band_note', 'acceleration_note', 'accept_stamps',
    'arm_description', 'described_values',
    'array_stamp', 'as_faults', 'batch_of', 'check_declared', 'ignored_names_note',
    'input_counts', 'input_status', 'joint_scale', 'joint_statuses', 'levels_in_force',
    'seconds_to_ns', 'stability_array', 'stability_scores', 'stale_action', 'stale_hints',
    'stale_reason', 'true_up_to_hz', 'watchdog_period_ns', 'with_description',
    'with_modal_analysis',
]

__getattr__, __dir__ = exports(__name__, _EXPORTS)
