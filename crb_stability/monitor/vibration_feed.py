"""
What the stability monitor hands the vibration monitor: each used sample's signal, commands.

The signal is the deflection angle beta where the source measures it (``dual_encoder``,
``torque_sensor``); with the ``model`` source, the link velocity (or, for a stream without
velocities, the position), which the vibration monitor differentiates to the link
acceleration, beta's shape by eq. (10). Commands are taken from the ``vibration.command_field``
of each ``command_topic`` message, laid out on the joints as joint states are.

A command coherent with an oscillation is its cause only if it could produce the amplitude
measured (:func:`command_response`): through the model's voltage-to-deflection response where
the command is an ``effort`` and the model is configured (sim_node's ``applied_voltages``), a
stated bound for a ``position`` or ``velocity`` command (the mode's resonant gain), none
otherwise (the cause is then ``unknown``).

With the arm's URDF, the model's mode is the pose's (:func:`~crb_stability.model.pose_modes`
against M_ii(q) at each block's last finite position, the payload in force): the vibration
estimates' ``model_natural_frequency`` and their ``mechanical`` cause follow the pose, and
:attr:`VibrationFeed.pose_modes` gives it to the node's ``/diagnostics``. The analyser's
``--identify`` asks for M_ii at each estimate's own pose (:meth:`VibrationFeed.keep_poses`,
:meth:`VibrationFeed.arm_inertia_at`).
"""

import numpy as np

from .estimation import last_finite_rows
from ..model import pose_modes
from ..vibration import resonant_gain, VibrationMonitor


def command_response(field, arm, models):
    """
    Return ``response(frequency, damping_ratio, joints)`` [m per command unit], or None.

    The largest tip amplitude a unit of the command's ``field`` can produce at ``frequency``
    [Hz] on ``joints`` (all (R,)): ``effort`` (volts) through ``models[payload_attached]``
    (:class:`~crb_stability.model.FlexibleJointArm`, |beta / V_a| L); ``position`` [rad]: the
    resonant gain Q L; ``velocity`` [rad/s]: Q L / (2 pi f). None where nothing bounds it.
    """
    length = arm.link_length
    if field == 'effort':
        if models is None:
            return None
        model = models[bool(arm.payload_attached)]
        return lambda f, ratio, joints: model.deflection_per_volt(f, joints) * length[joints]
    if field == 'position':
        return lambda f, ratio, joints: resonant_gain(ratio) * length[joints]
    return lambda f, ratio, joints: resonant_gain(ratio) * length[joints] / (2 * np.pi * f)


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
    models : (FlexibleJointArm, FlexibleJointArm), optional
        The model without and with the payload (the cause's voltage response).
    description : crb_stability.model.description.ArmDescription, optional
        The arm's URDF with the payload in force: the model's mode at the pose (needs
        ``models``).

    """

    def __init__(self, settings, arm, deflection_source, stale_ns, model_frequency, models=None,
                 description=None):
        self.settings = settings
        self._arm = arm
        self._models = models
        self._description = description
        #: the model's mode at the last pose fed, (natural frequency [rad/s], damping ratio)
        #: (n,) each; None without a URDF and the model, or before a position
        self.pose_modes = None
        self._pose = np.zeros(arm.n_joints)      # each joint's last finite position [rad]
        # The used samples' stamps [ns] and positions since arm_inertia_at last asked
        # (None: not kept; the live node never asks).
        self._poses = None
        self._model_source = deflection_source == 'model'
        self._stale_ns = stale_ns
        self._model_frequency = model_frequency
        #: the VibrationMonitor (None: disabled; with ``model``, before the first sample)
        self.monitor = None
        self._keep_signal = False
        if settings is not None and not self._model_source:
            self.monitor = VibrationMonitor(settings, self._scale(), 'deflection', stale_ns,
                                            model_frequency, self._response())

    def _scale(self):
        """Tip displacement per unit of the signal [m] (n,) (see VibrationMonitor)."""
        arm = self._arm
        if self._model_source:
            return arm.link_length * arm.arm_inertia / arm.joint_stiffness
        return arm.link_length

    def _response(self):
        return command_response(self.settings.command_field, self._arm, self._models)

    def reconfigure(self, arm, model_frequency, description=None):
        """Take a new arm (payload), the model's mode for it and the URDF's (None: as before)."""
        self._arm, self._model_frequency = arm, model_frequency
        if description is not None:
            self._description = description
        if self.monitor is not None:
            self.monitor.reconfigure(self._scale(), model_frequency, self._response())
        if self.pose_modes is not None:
            self._at_pose()

    def _follow_pose(self, positions):
        """Hold each joint's last finite position of ``positions`` (u, n); the mode there."""
        if self._description is None or self._models is None:
            return
        last = positions[last_finite_rows(positions)[-1], np.arange(positions.shape[1])]
        self._pose = np.where(np.isfinite(last), last, self._pose)
        self._at_pose()

    def _at_pose(self):
        inertia = self._description.moment_of_inertia(self._pose[None, :])[0]
        self.pose_modes = pose_modes(self._models[0].params, inertia)
        if self.monitor is not None:
            self.monitor.model_frequency = self.pose_modes[0] / (2 * np.pi)

    def keep_poses(self):
        """Keep the used samples' poses until :meth:`arm_inertia_at` asks (with a URDF)."""
        if self._description is not None and self._poses is None:
            self._poses = ([np.zeros(0, dtype=np.int64)],
                           [np.full((0, self._pose.size), np.nan)])

    def arm_inertia_at(self, stamps_ns):
        """
        Return M_ii [kg m^2] (K, n) at the pose of the last sample up to each stamp (K,).

        The pose holds each joint's last finite position (as :meth:`_follow_pose`); NaN
        without kept poses, before any sample, or while any joint has had no position (M_ii
        depends on them all). The samples before the last one up to the newest stamp are then
        forgotten. Stamps come in order; a sample whose stamp goes back (a restart) starts
        the poses anew.
        """
        stamps_ns = np.asarray(stamps_ns, dtype=np.int64)
        out = np.full((stamps_ns.size, self._pose.size), np.nan)
        if self._poses is None:
            return out
        times, positions = (np.concatenate(part) for part in self._poses)
        back = np.flatnonzero(np.diff(times) < 0)
        if back.size:
            times, positions = times[back[-1] + 1:], positions[back[-1] + 1:]
        filled = positions[last_finite_rows(positions), np.arange(positions.shape[1])] \
            if times.size else positions
        at = np.searchsorted(times, stamps_ns, side='right') - 1
        rows = np.flatnonzero(at >= 0)
        pose = filled[at[rows]]
        known = np.isfinite(pose).all(axis=1)       # M_ii depends on the other joints too
        if known.any():
            out[rows[known]] = self._description.moment_of_inertia(pose[known])
        # Later estimates are of later stamps: the pose at the newest one asked is kept.
        keep = max(0, int(at.max())) if at.size else 0
        self._poses = ([times[keep:]], [filled[keep:]])
        return out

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
                    self._stale_ns, self._model_frequency, self._response())
                if self._keep_signal:
                    self.monitor.keep_signal()
            beta = rows.velocity if self.monitor.kind == 'velocity' else rows.position
        self._follow_pose(rows.position[samples])
        if self._poses is not None:
            self._poses[0].append(rows.stamp[samples])
            self._poses[1].append(rows.position[samples])
        self.monitor.add(rows.stamp[samples], beta[samples], rows.restart[samples],
                         ready[samples])

    def add_commands(self, layouts, counts, messages):
        """Lay out command messages on the joints and keep them (counted as command_states)."""
        counts.received['command_states'] += messages.arrival_ns.size
        if not messages.arrival_ns.size:
            return
        field = self.settings.command_field if self.settings is not None else 'position'
        ok, stamps, values = layouts.scatter_field(messages, field)
        counts.accepted['command_states'] += int(ok.sum())
        if self.monitor is not None and ok.any():
            self.monitor.add_commands(stamps[ok], values[ok])
