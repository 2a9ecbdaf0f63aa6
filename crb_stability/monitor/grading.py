"""
Grading: per joint, the fuzzy stability of its acceleration, inertia and deflection, or STALE.

The tip acceleration is |alpha| L [m/s^2] and the tip deflection |beta| L [m] (Table 2:
delta = beta x L), with beta from the deflection source, or, for the ``model`` source, from
eq. (10): I_arm (gamma'' + beta'') + S beta = 0, so beta = -I_arm alpha / S. A joint is valid
while its last valid sample, and the samples its acceleration rests on, arrived less than
``stale_timeout`` ago and its values are not frozen (``doc/input-rules.md``).

With the arm's URDF (an :class:`~crb_stability.model.description.ArmDescription`) the moment
of inertia is M_ii(q) at the pose of each assessment, and the deflection angle is split into
its static part under gravity, g(q) / S, and the dynamic rest: ``torque_sensor`` (tau - g) / S,
``model`` the rigid-body torque without gravity M(q) alpha + C(q, dq) dq over S (eq. 10 for
coupled links), ``dual_encoder`` beta + g / S: the motor winds its spring ahead of the link by
the torque it delivers, so at rest link - motor = -g / S (a twin's, a real arm's).
``deflection_includes_gravity`` grades the whole.
"""

import numpy as np

from .assessments import Assessments
from ..fuzzy import stability_index
from ..params import NEVER


class Grader:
    """
    The assessments of n joints at K instants.

    Parameters
    ----------
    arm : crb_stability.params.ArmParams
        Link lengths, the inertia in force and (``model``) the stiffness.
    classifier : crb_stability.fuzzy.StabilityClassifier
    joint_scale : tuple of 3 arrays (n,)
        The fuzzy system sees acceleration, moment of inertia and deflection divided by these.
    stale_ns : int
        ``stale_timeout`` [ns].
    deflection_source : str
        ``deflection_source``: ``model`` (from the acceleration), ``torque_sensor`` (tau / S)
        or ``dual_encoder`` (link - motor, -tau / S).
    description : crb_stability.model.description.ArmDescription or None
        The arm from its URDF, its payload in force; None: the constant inertia of ``arm``.
    includes_gravity : bool
        With ``description``: grade the whole deflection (static part included).
    awaiting : bool
        The arm's URDF is awaited on its topic: no joint is valid until it comes.

    """

    def __init__(self, arm, classifier, joint_scale, stale_ns, deflection_source, description,
                 includes_gravity, awaiting):
        self.arm, self.classifier = arm, classifier
        self._scale = tuple(np.asarray(s, dtype=float) for s in joint_scale)
        self._stale_ns = stale_ns
        self._model_deflection = deflection_source == 'model'
        #: the static part's sign in the angle: tau / S holds +g / S, link - motor -g / S
        self._static_sign = -1.0 if deflection_source == 'dual_encoder' else 1.0
        self.description, self._includes_gravity = description, includes_gravity
        self._awaiting = awaiting

    def grade(self, nows, last_arrival, angle, frozen_for, stamp_ns, alpha, estimated_at,
              requested, pose=None):
        """
        Grade at K instants.

        Parameters
        ----------
        nows : ndarray, shape (K,)
            When each assessment holds [ns].
        last_arrival, angle, frozen_for : ndarray, shape (K, n)
            Per joint as of each instant: arrival of its last valid sample [ns] (NEVER: none),
            its deflection angle [rad], how long its values are frozen [s] (NaN: not).
        stamp_ns : ndarray, shape (K,)
            Stamp of the newest joint state used [ns].
        alpha, estimated_at : ndarray, shape (K, n)
            The link acceleration [rad/s^2] and the arrival of its newest sample [ns].
        requested : ndarray, shape (K,)
            At an ``assess_at`` instant (else: after a joint state).
        pose : (ndarray, ndarray), optional
            With a ``description``: the joint positions [rad] and velocities [rad/s], (K, n)
            each, of the newest sample as of each instant (finite: the caller fills gaps).

        Returns
        -------
        Assessments

        """
        K, n = alpha.shape
        arm = self.arm
        acceleration = np.abs(alpha) * arm.link_length
        gravity = static = None
        if self.description is not None:
            inertia, deflection, gravity, static = self._described(angle, alpha, *pose)
        else:
            inertia = np.broadcast_to(arm.arm_inertia, (K, n))
            if self._model_deflection:
                # Eq. (10): I_arm (gamma'' + beta'') + S beta = 0, so beta = -I_arm alpha / S.
                deflection = arm.arm_inertia * acceleration / arm.joint_stiffness
            else:
                deflection = np.abs(angle) * arm.link_length
        scale_acc, scale_mi, scale_def = self._scale
        # The index is of the unscaled inputs (the classifier's would be of the scaled ones).
        score, grade = self.classifier.score_and_grade(acceleration / scale_acc,
                                                       inertia / scale_mi, deflection / scale_def)
        never = last_arrival == NEVER
        age_ns = nows[:, None] - last_arrival
        valid = ((age_ns <= self._stale_ns) & np.isfinite(acceleration) & (not self._awaiting)
                 & np.isfinite(deflection) & np.isfinite(inertia) & np.isnan(frozen_for)
                 & ~never & (nows[:, None] - estimated_at <= self._stale_ns))
        return Assessments(valid=valid, acceleration=acceleration, deflection=deflection,
                           moment_of_inertia=np.array(inertia), score=score, grade=grade,
                           index=stability_index(acceleration, inertia, deflection),
                           age=np.where(never, np.inf, age_ns * 1e-9), frozen_for=frozen_for,
                           stamp_ns=stamp_ns, now_ns=nows, requested=requested,
                           gravity_torque=gravity, static_deflection=static)

    def _described(self, angle, alpha, q, dq):
        """Return M_ii(q), the graded tip deflection, g(q) and the static tip deflection."""
        arm, description = self.arm, self.description
        inertia, gravity = description.inertia_and_gravity(q)
        stiffness = arm.joint_stiffness
        # dual_encoder needs no stiffness: without one the static part is unknown (NaN)
        static_angle = gravity / stiffness if stiffness is not None else np.full(q.shape, np.nan)
        if self._model_deflection:
            torque = description.rigid_torque(q, dq, np.where(np.isfinite(alpha), alpha, 0.0))
            if not self._includes_gravity:
                torque = torque - gravity                  # g(q) is at hand: no second call
            angle = np.where(np.isfinite(alpha), torque / stiffness, np.nan)
        elif not self._includes_gravity and stiffness is not None:
            angle = angle - self._static_sign * static_angle
        return (inertia, np.abs(angle) * arm.link_length, gravity,
                np.abs(static_angle) * arm.link_length)
