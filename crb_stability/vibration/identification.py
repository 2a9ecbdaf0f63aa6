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

With the arm's URDF each ringdown comes with the arm's inertia about its joint at its pose,
M_ii(q): its own (S, Ct) is solved with that I_arm (the mode moves with the pose; the joint's
spring does not), its 90 % half-widths by the delta method from the mode's (both derivatives
by central differences), and the joint's S and Ct are the inverse-variance means over its
ringdowns (:func:`per_pose`).
"""

from typing import NamedTuple

import numpy as np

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
    joint_stiffness_half: np.ndarray  #: half-width of S's 90 % interval [N m/rad]
    joint_damping_half: np.ndarray    #: half-width of Ct's [N m s/rad]
    inertia_low: np.ndarray        #: the lowest I_arm of the poses [kg m^2] (NaN: no URDF)
    inertia_high: np.ndarray       #: the highest
    poses: np.ndarray              #: how many ringdowns came with their pose's I_arm
    pose_frequency: np.ndarray     #: (n, 2) their lowest and highest frequency [Hz] (NaN: none)
    pose_damping_ratio: np.ndarray  #: (n, 2) their lowest and highest damping ratio


class RingdownEpisodes:
    """
    Each joint's ringdown episodes, collected estimate by estimate (block by block).

    An episode is a run of consecutive ringdown estimates of a joint (a new one starts where
    the cycles it rests on fall: another onset); of each, the estimate on the most cycles is
    kept as (frequency, f_half, zeta, z_half, cycles, arm_inertia), half-widths of the 90 %
    intervals, and the arm's inertia about the joint at that estimate's pose [kg m^2] (None:
    not given).
    """

    def __init__(self, n):
        self.episodes = [[] for _ in range(n)]
        self._best = [None] * n
        self._cycles = [-np.inf] * n

    def add(self, assessments, arm_inertia=None):
        """
        Take VibrationAssessments (in time order); return self.

        ``arm_inertia`` (K, n): M_ii at each estimate's pose [kg m^2] (NaN: none known).
        """
        a = assessments
        for j in range(len(self.episodes)):
            for k in range(len(a)):
                if a.estimate[k, j] != RINGDOWN or not np.isfinite(a.frequency[k, j]):
                    self._close(j)
                    continue
                cycles = float(a.cycles[k, j])
                if cycles < self._cycles[j]:
                    self._close(j)                      # the cycles fell: a new onset
                inertia = None if arm_inertia is None or not np.isfinite(
                    arm_inertia[k, j]) else float(arm_inertia[k, j])
                row = (float(a.frequency[k, j]),
                       0.5 * float(a.frequency_high[k, j] - a.frequency_low[k, j]),
                       float(a.damping_ratio[k, j]),
                       0.5 * float(a.damping_high[k, j] - a.damping_low[k, j]), cycles, inertia)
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


def usable(episodes, min_cycles):
    """Return the episodes on ``min_cycles`` cycles or more with both intervals."""
    return [e for e in episodes if e[4] >= min_cycles and e[1] > 0 and e[3] > 0]


def combine(episodes, min_cycles):
    """
    Combine a joint's ringdowns (each resting on at least ``min_cycles`` cycles).

    Inverse-variance weighted means of frequency and damping ratio (the 90 % half-widths
    taken as 1.645 standard deviations); returns (f, f_half, zeta, z_half, count, cycles) or
    None.
    """
    kept = usable(episodes, min_cycles)
    if not kept:
        return None
    f, f_half, z, z_half, cycles = (np.array(v) for v in list(zip(*kept))[:5])
    return (*inverse_variance_mean(f, f_half), *inverse_variance_mean(z, z_half), len(kept),
            float(cycles.max()))


def inverse_variance_mean(values, halves):
    """
    Return the inverse-variance weighted mean of ``values`` (k,) and its 90 % half-width.

    ``halves`` (k,) are the values' 90 % half-widths, each 1.645 standard deviations: the weights
    are 1 / half^2 and the mean's half-width 1 / sqrt(sum of the weights) (the 1.645 cancels).
    """
    weights = 1.0 / np.asarray(halves) ** 2
    return (float(np.sum(weights * np.asarray(values)) / weights.sum()),
            float(1.0 / np.sqrt(weights.sum())))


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
    constants = _constants(model)
    omega = 2 * np.pi * np.asarray(frequency, dtype=float)
    zeta = np.asarray(damping_ratio, dtype=float)
    solved = [_invert(omega[j], zeta[j], model.arm_inertia[j], *constants[j])
              for j in range(omega.size)]
    stiffness, damping, reasons = zip(*solved) if solved else ((), (), ())
    return np.array(stiffness, dtype=float), np.array(damping, dtype=float), tuple(reasons)


def _constants(model):
    """Return per joint (I1, k_e, the configured c = Ct + k_e): what the inversion keeps."""
    k_e = FlexibleJointArm(model).back_emf_damping
    return list(zip(model.motor_side_inertia, k_e, model.joint_damping + k_e))


def _invert(omega, zeta, i_arm, i1, k_e, configured):
    """Return (S, Ct, reason) of one joint whose mode is omega [rad/s], zeta (module text)."""
    nan = float('nan')
    if not (np.isfinite(omega) and np.isfinite(zeta)):
        return nan, nan, 'no mode measured'
    if zeta <= 0:
        return nan, nan, (f'damping ratio {zeta:.3g} is not positive: the model (c > 0) '
                          'cannot grow or ring undamped')
    rho = i_arm / i1
    b = rho - 4 * zeta ** 2
    discriminant = b ** 2 - 16 * zeta ** 2
    if discriminant < 0:
        return nan, nan, (f'damping ratio {zeta:.3g} too large for I_arm / I1 = {rho:.3g} '
                          f'(the model reaches zeta (1 + zeta) <= {rho / 4:.3g})')
    roots = omega * (-b + np.array([1.0, -1.0]) * np.sqrt(discriminant)) / (4 * zeta)
    c = i1 * (2 * zeta * omega - roots)
    if np.all(c < k_e):
        return nan, nan, (f'the mode needs c = Ct + k_e = {c.max():.3g} N m s/rad at most, '
                          f"below the motor's k_e {k_e:.3g}: Ct would be negative (are the "
                          "motor constants the arm's?)")
    pick = int(np.argmin(np.where(c >= k_e, np.abs(c - configured), np.inf)))
    stiffness = (omega ** 2 - 2 * zeta * omega * roots[pick]) / (1 / i1 + 1 / i_arm)
    return float(stiffness), float(c[pick] - k_e), ''


#: The step of the delta method's central differences, a share of the frequency and damping.
DELTA_STEP = 1e-6


def _solved(mode, i_arm, constants):
    """
    Return (S, S_half, Ct, Ct_half, reason) of one joint's mode at arm inertia ``i_arm``.

    ``mode`` (f [Hz], f_half, zeta, z_half, ...): the 90 % half-widths of S and Ct are the
    mode's through the inversion's derivatives (central differences, the delta method; the two
    taken as independent). NaN half-widths where a step leaves the model's reach.
    """
    omega, omega_half, zeta, zeta_half = 2 * np.pi * mode[0], 2 * np.pi * mode[1], mode[2], \
        mode[3]
    stiffness, damping, reason = _invert(omega, zeta, i_arm, *constants)
    if reason:
        return stiffness, np.nan, damping, np.nan, reason
    slopes = []
    for d_omega, d_zeta in ((DELTA_STEP * omega, 0.0), (0.0, DELTA_STEP * zeta)):
        up = _invert(omega + d_omega, zeta + d_zeta, i_arm, *constants)
        down = _invert(omega - d_omega, zeta - d_zeta, i_arm, *constants)
        slopes.append([(u - v) / (2 * (d_omega + d_zeta)) for u, v in zip(up[:2], down[:2])])
    (s_omega, c_omega), (s_zeta, c_zeta) = slopes
    return (stiffness, float(np.hypot(s_omega * omega_half, s_zeta * zeta_half)), damping,
            float(np.hypot(c_omega * omega_half, c_zeta * zeta_half)), '')


def per_pose(episodes, constants):
    """
    Return one joint's (S, S_half, Ct, Ct_half, reason) from ringdowns each at its own pose.

    ``episodes``: (f, f_half, zeta, z_half, cycles, arm_inertia) each (:class:`RingdownEpisodes`,
    the inertia given); ``constants`` the joint's (I1, k_e, configured c). Each ringdown's S
    and Ct with its own I_arm (:func:`_solved`), then their inverse-variance means; a ringdown
    the model cannot have, or without a finite half-width, is left out (the first reason is
    given where none is left).
    """
    solved = [_solved(e, e[5], constants) for e in episodes]
    good = [r for r in solved if not r[4] and r[1] > 0 and r[3] > 0]
    if not good:
        reasons = [r[4] for r in solved if r[4]]
        return (np.nan, np.nan, np.nan, np.nan,
                reasons[0] if reasons else 'no interval from its ringdowns')
    stiffness, s_half, damping, c_half = (np.array(v) for v in list(zip(*good))[:4])
    return (*inverse_variance_mean(stiffness, s_half), *inverse_variance_mean(damping, c_half),
            '')


def identify(model, assessments, min_cycles):
    """
    Identify each joint's stiffness and damping from the ringdowns of a stream's estimates.

    ``model`` the configured ModelParams, ``assessments`` all VibrationAssessments of a
    recording (or a RingdownEpisodes that collected them, with their poses' I_arm), ``min_cycles``
    the fewest cycles a ringdown must rest on. A joint whose ringdowns came with their pose's
    I_arm is identified pose by pose (:func:`per_pose`, those without one left out), else from
    the combined mode at the configured inertia. Returns Identified.
    """
    n = model.n_joints
    episodes = assessments.finish() if isinstance(assessments, RingdownEpisodes) else \
        ringdowns(assessments)
    episodes = list(episodes) + [[]] * (n - len(episodes))
    measured = [combine(joint, min_cycles) for joint in episodes]
    columns = [np.array([np.nan if m is None else m[i] for m in measured]) for i in range(6)]
    constants = _constants(model)
    names = ('stiffness', 's_half', 'damping', 'c_half', 'low', 'high')
    out = {name: np.full(n, np.nan) for name in names}
    poses = np.zeros(n, dtype=int)
    spans = np.full((2, n, 2), np.nan)             # the posed ringdowns' f and zeta ranges
    reasons = []
    for j in range(n):
        posed = [e for e in usable(episodes[j], min_cycles) if e[5] is not None]
        if measured[j] is None:
            reasons.append(f'no ringdown of {min_cycles:g} cycles or more in the recording')
            continue
        if posed:
            result = per_pose(posed, constants[j])
            inertia = [e[5] for e in posed]
            out['low'][j], out['high'][j], poses[j] = min(inertia), max(inertia), len(posed)
            for span, column in zip(spans, (0, 2)):
                span[j] = min(e[column] for e in posed), max(e[column] for e in posed)
        else:
            result = _solved(measured[j], model.arm_inertia[j], constants[j])
        for name, value in zip(('stiffness', 's_half', 'damping', 'c_half'), result[:4]):
            out[name][j] = value
        reasons.append(result[4])
    return Identified(columns[0], columns[1], columns[2], columns[3],
                      np.nan_to_num(columns[4]).astype(int), columns[5], out['stiffness'],
                      out['damping'], tuple(reasons), out['s_half'], out['c_half'],
                      out['low'], out['high'], poses, spans[0], spans[1])
