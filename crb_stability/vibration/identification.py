r"""
The flexible-joint model identified from ringdowns: stiffness and damping per joint.

The model's restored subsystem (:mod:`crb_stability.model.lyapunov`) has the characteristic
polynomial :math:`\lambda^3 + (c/I_1)\lambda^2 + S(1/I_1 + 1/I_{arm})\lambda + cS/(I_1 I_{arm})`,
c = Ct + k_e. For a measured flexible mode (natural frequency omega, damping ratio zeta) it must
factor as :math:`(\lambda - p)(\lambda^2 + 2\zeta\omega\lambda + \omega^2)` with a real pole p.
Matching the coefficients,

.. math:: c = I_1 (2\zeta\omega - p), \qquad
          S = \frac{\omega^2 - 2\zeta\omega p}{1/I_1 + 1/I_{arm}}, \qquad
          2\zeta\omega p^2 + \omega^2(\rho - 4\zeta^2) p + 2\zeta\omega^3 = 0,

with :math:`\rho = I_{arm}/I_1` (the third follows from the constant term). The quadratic has
real roots when :math:`\rho - 4\zeta^2 \ge 4\zeta`, two of them: a slow and a fast rigid-speed
pole, each giving a (c, S) that reproduces the mode exactly. Of the two, the one whose c is
nearer the configured one is kept (the motor's k_e is known from its constants, so c moves only
with Ct), among those with c >= k_e; then Ct = c - k_e. The inertias and the motor constants
are those configured.
"""

from typing import NamedTuple

import numpy as np

from .decays import Z90
from .estimate import RINGDOWN
from ..model import FlexibleJointArm


class Identified(NamedTuple):
    """Per joint (n,): the mode measured and the model's parameters that reproduce it."""

    frequency: np.ndarray          #: natural frequency [Hz], NaN: not identified
    frequency_half: np.ndarray     #: half-width of its 90 % interval
    damping_ratio: np.ndarray
    damping_half: np.ndarray
    ringdowns: np.ndarray          #: how many ringdowns it rests on
    cycles: np.ndarray             #: cycles of the longest of them
    joint_stiffness: np.ndarray    #: S [N m/rad], NaN where not identified
    joint_damping: np.ndarray      #: Ct [N m s/rad]
    reason: tuple                  #: '' where identified, else why not


class RingdownEpisodes:
    """
    Each joint's ringdown episodes, collected estimate by estimate (block by block).

    An episode is a run of consecutive ringdown estimates of a joint (a new one starts where
    the cycles it rests on fall: another onset); of each, the estimate on the most cycles is
    kept as (frequency, f_half, zeta, z_half, cycles), half-widths of the 90 % intervals.
    """

    def __init__(self, n):
        self.episodes = [[] for _ in range(n)]
        self._best = [None] * n
        self._cycles = [-np.inf] * n

    def add(self, assessments):
        """Take VibrationAssessments (in time order); return self."""
        a = assessments
        for j in range(len(self.episodes)):
            for k in range(len(a)):
                if a.estimate[k, j] != RINGDOWN or not np.isfinite(a.frequency[k, j]):
                    self._close(j)
                    continue
                cycles = float(a.cycles[k, j])
                if cycles < self._cycles[j]:
                    self._close(j)                      # the cycles fell: a new onset
                row = (float(a.frequency[k, j]),
                       0.5 * float(a.frequency_high[k, j] - a.frequency_low[k, j]),
                       float(a.damping_ratio[k, j]),
                       0.5 * float(a.damping_high[k, j] - a.damping_low[k, j]), cycles)
                if self._best[j] is None or cycles >= self._best[j][4]:
                    self._best[j] = row
                self._cycles[j] = cycles
        return self

    def _close(self, j):
        if self._best[j] is not None:
            self.episodes[j].append(self._best[j])
        self._best[j], self._cycles[j] = None, -np.inf

    def finish(self):
        """Close the episodes still running; return the episodes per joint."""
        for j in range(len(self.episodes)):
            self._close(j)
        return self.episodes


def ringdowns(assessments):
    """Return each joint's ringdown episodes of a whole stream's estimates (RingdownEpisodes)."""
    n = assessments.level.shape[1]
    return RingdownEpisodes(n).add(assessments).finish()


def combine(episodes, min_cycles):
    """
    Combine a joint's ringdowns (each resting on at least ``min_cycles`` cycles).

    Inverse-variance weighted means of frequency and damping ratio (the 90 % half-widths
    taken as 1.645 standard deviations); returns (f, f_half, zeta, z_half, count, cycles) or
    None.
    """
    kept = [e for e in episodes if e[4] >= min_cycles and e[1] > 0 and e[3] > 0]
    if not kept:
        return None
    f, f_half, z, z_half, cycles = (np.array(v) for v in zip(*kept))
    wf, wz = (Z90 / f_half) ** 2, (Z90 / z_half) ** 2
    return (float(np.sum(wf * f) / wf.sum()), float(Z90 / np.sqrt(wf.sum())),
            float(np.sum(wz * z) / wz.sum()), float(Z90 / np.sqrt(wz.sum())), len(kept),
            float(cycles.max()))


def stiffness_and_damping(model, frequency, damping_ratio):
    """
    Return (S, Ct, reason) per joint that give the model the flexible mode measured.

    Parameters
    ----------
    model : crb_stability.params.ModelParams
        The configured arm: its inertias (the case in force) and motor constants are kept.
    frequency : ndarray, shape (n,)
        Natural frequency of the mode [Hz] (NaN: skip the joint).
    damping_ratio : ndarray, shape (n,)
        Its damping ratio.

    Returns
    -------
    joint_stiffness, joint_damping : ndarray, shape (n,)
        [N m/rad], [N m s/rad]; NaN where the mode cannot be reproduced.
    reason : tuple of str
        '' where it can, else why not.

    """
    arm = FlexibleJointArm(model)
    i1, i_arm = model.motor_side_inertia, model.arm_inertia
    k_e = arm.back_emf_damping
    configured = model.joint_damping + k_e
    omega = 2 * np.pi * np.asarray(frequency, dtype=float)
    zeta = np.asarray(damping_ratio, dtype=float)
    n = omega.size
    stiffness, damping = np.full(n, np.nan), np.full(n, np.nan)
    reasons = []
    for j in range(n):
        if not (np.isfinite(omega[j]) and np.isfinite(zeta[j])):
            reasons.append('no mode measured')
            continue
        if zeta[j] <= 0:
            reasons.append(f'damping ratio {zeta[j]:.3g} is not positive: the model (c > 0) '
                           'cannot grow or ring undamped')
            continue
        rho = i_arm[j] / i1[j]
        b = rho - 4 * zeta[j] ** 2
        discriminant = b ** 2 - 16 * zeta[j] ** 2
        if discriminant < 0:
            reasons.append(f'damping ratio {zeta[j]:.3g} too large for I_arm / I1 = {rho:.3g} '
                           f'(the model reaches zeta (1 + zeta) <= {rho / 4:.3g})')
            continue
        roots = omega[j] * (-b + np.array([1.0, -1.0]) * np.sqrt(discriminant)) / (4 * zeta[j])
        c = i1[j] * (2 * zeta[j] * omega[j] - roots)
        if np.all(c < k_e[j]):
            reasons.append(f'the mode needs c = Ct + k_e = {c.max():.3g} N m s/rad at most, '
                           f"below the motor's k_e {k_e[j]:.3g}: Ct would be negative (are the "
                           "motor constants the arm's?)")
            continue
        pick = int(np.argmin(np.where(c >= k_e[j], np.abs(c - configured[j]), np.inf)))
        pole = roots[pick]
        damping[j] = c[pick] - k_e[j]
        stiffness[j] = (omega[j] ** 2 - 2 * zeta[j] * omega[j] * pole) / (1 / i1[j] + 1 / i_arm[j])
        reasons.append('')
    return stiffness, damping, tuple(reasons)


def identify(model, assessments, min_cycles):
    """
    Identify each joint's stiffness and damping from the ringdowns of a stream's estimates.

    ``model`` the configured ModelParams, ``assessments`` all VibrationAssessments of a
    recording (or a RingdownEpisodes that collected them), ``min_cycles`` the fewest cycles a
    ringdown must rest on. Returns Identified.
    """
    n = model.n_joints
    episodes = assessments.finish() if isinstance(assessments, RingdownEpisodes) else \
        ringdowns(assessments)
    measured = [combine(joint, min_cycles) for joint in episodes]
    measured += [None] * (n - len(measured))
    columns = [np.array([np.nan if m is None else m[i] for m in measured]) for i in range(6)]
    stiffness, damping, reasons = stiffness_and_damping(model, columns[0], columns[2])
    reasons = tuple(f'no ringdown of {min_cycles:g} cycles or more in the recording'
                    if m is None else r for m, r in zip(measured, reasons))
    return Identified(columns[0], columns[1], columns[2], columns[3],
                      np.nan_to_num(columns[4]).astype(int), columns[5], stiffness, damping,
                      reasons)
