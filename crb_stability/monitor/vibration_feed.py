"""
What the stability monitor hands the vibration monitor: each used sample's signal, commands.

The signal is the deflection angle beta where the source measures it (``dual_encoder``,
``torque_sensor``); with the ``model`` source, the link velocity (or, for a stream without
velocities, the position), which the vibration monitor differentiates to the link
acceleration, beta's shape by eq. (10). Commands are taken from the ``vibration.command_field``
of each ``command_topic`` message, laid out on the joints as joint states are.
"""

import numpy as np

from ..vibration import VibrationMonitor


class VibrationFeed:
    """
    The link between a StabilityMonitor and its VibrationMonitor.

    Parameters
    ----------
    settings : crb_stability.vibration.VibrationSettings or None
        None: no vibration monitoring.
    arm : crb_stability.params.ArmParams
    deflection_source : str
    stale_ns : int
        ``stale_timeout`` [ns].
    model_frequency : ndarray, shape (n,), optional
        The model's flexible mode [Hz].

    """

    def __init__(self, settings, arm, deflection_source, stale_ns, model_frequency):
        self.settings = settings
        self._arm = arm
        self._model_source = deflection_source == 'model'
        self._stale_ns = stale_ns
        self._model_frequency = model_frequency
        #: the VibrationMonitor (None: disabled; with ``model``, before the first sample)
        self.monitor = None
        self._keep_signal = False
        if settings is not None and not self._model_source:
            self.monitor = VibrationMonitor(settings, self._scale(), 'deflection', stale_ns,
                                            model_frequency)

    def _scale(self):
        """Tip displacement per unit of the signal [m] (n,) (see VibrationMonitor)."""
        arm = self._arm
        if self._model_source:
            return arm.link_length * arm.arm_inertia / arm.joint_stiffness
        return arm.link_length

    def reconfigure(self, arm, model_frequency):
        """Take a new arm (payload) and the model's mode for it."""
        self._arm, self._model_frequency = arm, model_frequency
        if self.monitor is not None:
            self.monitor.reconfigure(self._scale(), model_frequency)

    def keep_signal(self):
        """Keep the vibration signal's grid points for the analyser (now and once created)."""
        self._keep_signal = True
        if self.monitor is not None:
            self.monitor.keep_signal()

    def feed(self, rows, beta, samples, ready):
        """Give the vibration monitor the signal of used rows ``samples`` (used at ``ready``)."""
        if self.settings is None:
            return
        if beta is None:                       # model: the link velocity, or position
            if self.monitor is None:
                with_velocity = bool(np.isfinite(rows.velocity[samples]).any())
                self.monitor = VibrationMonitor(
                    self.settings, self._scale(), 'velocity' if with_velocity else 'position',
                    self._stale_ns, self._model_frequency)
                if self._keep_signal:
                    self.monitor.keep_signal()
            beta = rows.velocity if self.monitor.kind == 'velocity' else rows.position
        self.monitor.add(rows.stamp[samples], beta[samples], rows.restart[samples],
                         ready[samples])

    def add_commands(self, layouts, counts, messages):
        """Lay out command messages on the joints and keep them (counted as command_states)."""
        counts.received['command_states'] += messages.arrival_ns.size
        if not messages.arrival_ns.size:
            return
        field = self.settings.command_field if self.settings is not None else 'position'
        ok, stamps, values, present = layouts.scatter_field(messages, field)
        counts.accepted['command_states'] += int(ok.sum())
        if self.monitor is not None and ok.any():
            self.monitor.add_commands(stamps[ok], np.where(present[ok], values[ok], np.nan))
