"""
The monitor's settings and parameters, and the time conventions shared by node and analyser.

Times are integer nanoseconds inside the monitor (:func:`seconds_to_ns`); parameters are in
seconds. :data:`MONITOR_PARAMETERS` is every parameter monitor_node declares and
``stability_analyze`` takes: one table for both (``doc/parameters.md``).
"""

from dataclasses import dataclass, field, replace

from .urdf_arm import DESCRIBED
from ..fuzzy import FUZZY_METHOD_SPECS, FUZZY_SPECS
from ..params import (ARM_SPECS, DESCRIPTION_SPECS, MODEL_ONLY_SPECS, MONITOR_SPECS, NODE_SPECS,
                      ParameterFileError, read_params_file, ROBOT_SPECS, seconds_to_ns, SIM_SPECS,
                      unknown_parameter_text, unknown_parameters)
from ..vibration.settings import VIBRATION_SPECS

#: Every parameter of the monitor (monitor_node declares them; stability_analyze takes them).
#: The model's own parameters are optional: without them there is no modal analysis.
#: What a URDF gives (robot_description) is optional here: without one, StabilityMonitor asks
#: for it (:func:`~crb_stability.monitor.urdf_arm.require_undescribed`).
MONITOR_PARAMETERS = (tuple(replace(spec, required=False) if spec.name in DESCRIBED else spec
                            for spec in ARM_SPECS)
                      + tuple(replace(spec, required=False) for spec in MODEL_ONLY_SPECS)
                      + MONITOR_SPECS + DESCRIPTION_SPECS + NODE_SPECS + FUZZY_SPECS
                      + FUZZY_METHOD_SPECS + VIBRATION_SPECS)

#: stability_view's own parameters: how often it redraws [s]; whether it shows each array's
#: header stamp beside the time since its first.
VIEW_PERIOD, VIEW_SHOW_STAMP = 'period', 'show_stamp'
#: Every parameter a node of the package declares (sim_node, monitor_node, stability_view):
#: a name in a parameters file that is none of them is a typo or another package's.
DECLARED_PARAMETERS = frozenset(spec.name for spec in ROBOT_SPECS + SIM_SPECS
                                + MONITOR_PARAMETERS) | {VIEW_PERIOD, VIEW_SHOW_STAMP}


def check_declared(paths, overrides=()):
    """
    Raise ParameterFileError for the first name no node declares, in a file or a ``-p``.

    What the command-line tools take as monitor_node would (the ``/**`` and ``monitor_node``
    sections, then ``NAME:=VALUE`` overrides); the nodes warn instead (they ignore it).
    """
    for path in paths:
        found = unknown_parameters(read_params_file(path, 'monitor_node', any_namespace=True),
                                   DECLARED_PARAMETERS)
        if found:
            raise ParameterFileError(path, unknown_parameter_text(*found[0]))
    found = unknown_parameters([text.partition(':=')[0] for text in overrides],
                               DECLARED_PARAMETERS)
    if found:
        raise ParameterFileError('-p', unknown_parameter_text(*found[0]))


#: Most motor states kept for pairing (at 1 kHz with the defaults about 550 are needed).
MOTOR_HISTORY = 16384


#: Samples a fit window holds at most.
WINDOW_CAPACITY = 256


def watchdog_period_ns(stale_timeout):
    """
    Return the period [ns] of the watchdog that publishes when nothing else did.

    ``min(0.5, stale_timeout / 2)`` s for ``stale_timeout`` [s]: half the timeout, so a joint
    shows STALE at most half a timeout late; at most 0.5 s, so /stability comes at 2 Hz or more
    when no joint state drives it. monitor_node and stability_analyze both use it.
    """
    return seconds_to_ns(min(0.5, stale_timeout / 2))


@dataclass(frozen=True)
class MonitorSettings:
    """Settings of :class:`StabilityMonitor`; times in seconds (see MONITOR_SPECS)."""

    stale_timeout: float = 1.0
    deflection_source: str = 'dual_encoder'
    estimation_window: float = 0.1
    estimation_polyorder: int = 2
    max_sample_gap: float = 0.5
    motor_state_max_age: float = 0.05
    frozen_timeout: float = 2.0
    #: the URDF (empty: none) and its tool frame: a change restarts the windows
    robot_description: str = field(default='', repr=False)
    robot_description_topic: str = ''
    tool_frame: str = ''
    deflection_includes_gravity: bool = False

    @property
    def awaited_topic(self):
        """Return the topic the URDF is awaited on ('' none: given, or no topic)."""
        return '' if self.robot_description else self.robot_description_topic

    @classmethod
    def from_values(cls, values):
        """Take the settings from validated parameter values."""
        return cls(**{name: values[name] for name in cls.__dataclass_fields__})


def joint_scale(values):
    """Return the three ``fuzzy.<input>.joint_scale`` arrays of validated values."""
    return tuple(values[f'fuzzy.{name}.joint_scale']
                 for name in ('acceleration', 'moment_of_inertia', 'deflection'))
