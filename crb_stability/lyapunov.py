r"""
Lyapunov and modal analysis of the flexible-joint model (the paper's future work, section 5).

Per joint the model (:mod:`crb_stability.dynamics`) has the state
:math:`x = [\gamma, \beta, \dot\gamma, \dot\beta]`. The motor angle :math:`\gamma` appears in no
equation but its own derivative, so nothing restores it: A has the eigenvalue 0 (the rigid-body
mode: the arm stays wherever it was driven), and stability is a property of the subsystem that
is restored, :math:`x_r = [\beta, \dot\gamma, \dot\beta]`, with :math:`A_r` = A without its
first row and column. Its characteristic polynomial, with :math:`c = C_t + k_e`, is

.. math:: \lambda^3 + \frac{c}{I_1}\lambda^2 + S\Big(\frac{1}{I_1} + \frac{1}{I_{arm}}\Big)\lambda
          + \frac{c S}{I_1 I_{arm}},

Hurwitz (Routh) exactly when c > 0 for positive S, I1, I_arm. Its roots are one real pole (the
decay of the rigid-body speed, near :math:`-c/(I_1 + I_{arm})` for small c) and the flexible
mode, a complex pair :math:`-\zeta\omega_n \pm j\omega_n\sqrt{1-\zeta^2}` (if all three roots
are real, the flexible mode is the two other than the root nearest :math:`-c/(I_1+I_{arm})`).
Limits: :math:`c \to 0` gives :math:`\omega_n \to \sqrt{S(1/I_1 + 1/I_{arm})}`, :math:`\zeta
\to 0`; :math:`I_1 \to \infty` (a locked motor) gives :math:`\omega_n \to \sqrt{S/I_{arm}}`.

A quadratic certificate: P solving :math:`A_r^T P + P A_r = -Q` with Q the stored-energy matrix
E below (so that :math:`x_r^T Q x_r` is in joules and the rate does not depend on the units of
the states). If P is positive definite, :math:`W = x_r^T P x_r` falls at least at the rate
:math:`\lambda_{min}(P^{-1}Q)`, so :math:`\|x_r\|` decays at least at half of it: the certified
decay rate, never above the true one (:math:`-\max \mathrm{Re}\,\lambda`).

The physical Lyapunov function is the stored energy

.. math:: V = \tfrac12 I_1 \dot\gamma^2 + \tfrac12 I_{arm}(\dot\gamma + \dot\beta)^2
              + \tfrac12 S \beta^2 = \tfrac12 x_r^T E x_r, \qquad
          \dot V = -c\,\dot\gamma^2 + b V_a \dot\gamma,

(substitute eqs. 14, 15): the input power :math:`b V_a\dot\gamma` minus what damping and
back-EMF dissipate, so with the input off V never rises. V alone only proves stability (its
rate is zero whenever :math:`\dot\gamma = 0`); LaSalle's principle or P gives the asymptotic
part.

No rclpy here: the monitor node, stability_report and tests share these functions.
"""

import dataclasses
from typing import NamedTuple

import numpy as np
import scipy.linalg

from .dynamics import FlexibleJointArm
from .params import MODEL_SPECS, ModelParams

#: A certificate whose Lyapunov residual ||A_r^T P + P A_r + Q|| / ||Q|| exceeds this is refused.
RESIDUAL_TOLERANCE = 1e-8


class ModalAnalysis(NamedTuple):
    """
    Modes and Lyapunov certificate of every joint's restored subsystem; arrays of shape (n,).

    ``natural_frequency`` [rad/s] and ``damping_ratio`` of the flexible mode, ``decay_rate``
    [1/s] = -max Re(poles), ``certified_decay_rate`` [1/s] what P guarantees for ||x_r|| (0 when
    not certified), ``certified`` (bool) whether P is a verified certificate (positive definite,
    residual below :data:`RESIDUAL_TOLERANCE`), ``P`` (n, 3, 3), ``poles`` (n, 3) complex
    [1/s] (real pole first, then the flexible pair), ``rigid_pole`` [1/s] the real pole,
    ``residual`` the relative Lyapunov residual, ``p_min_eigenvalue`` the smallest eigenvalue of
    P, ``damping`` [N m s/rad] c = Ct + k_e, ``reason`` one string per joint: '' when
    certified, else why not.
    """

    natural_frequency: np.ndarray
    damping_ratio: np.ndarray
    decay_rate: np.ndarray
    certified_decay_rate: np.ndarray
    certified: np.ndarray
    P: np.ndarray
    poles: np.ndarray
    rigid_pole: np.ndarray
    residual: np.ndarray
    p_min_eigenvalue: np.ndarray
    damping: np.ndarray
    reason: tuple


def with_payload(robot, payload_attached):
    """Return ``robot`` with ``payload_attached`` set (None: unchanged)."""
    if payload_attached is None or payload_attached == robot.payload_attached:
        return robot
    return dataclasses.replace(robot, payload_attached=bool(payload_attached))


def energy_matrix(robot, payload_attached=None):
    """
    Return the stored-energy matrix E, shape (n, 3, 3).

    V = 1/2 x_r^T E x_r is the stored energy [J] for x_r = [beta, gamma_dot, beta_dot] in
    [rad, rad/s, rad/s].
    """
    robot = with_payload(robot, payload_attached)
    i1, i_arm = robot.motor_side_inertia, robot.arm_inertia
    energy = np.zeros((robot.n_joints, 3, 3))
    energy[:, 0, 0] = robot.joint_stiffness
    energy[:, 1, 1] = i1 + i_arm
    energy[:, 1, 2] = energy[:, 2, 1] = i_arm
    energy[:, 2, 2] = i_arm
    return energy


def stored_energy(robot, state):
    """Return V [J], shape (..., n), of states [gamma, beta, gamma_dot, beta_dot] (..., n, 4)."""
    state = np.asarray(state, dtype=float)
    link_speed = state[..., 2] + state[..., 3]
    return 0.5 * (robot.motor_side_inertia * state[..., 2] ** 2
                  + robot.arm_inertia * link_speed ** 2
                  + robot.joint_stiffness * state[..., 1] ** 2)


def energy_rate(robot, state, voltage):
    """
    Return dV/dt [W], shape (..., n): -(Ct + k_e) gamma_dot^2 + b Va gamma_dot.

    ``state`` (..., n, 4) as :func:`stored_energy`, ``voltage`` (..., n) [V] held constant.
    """
    arm = FlexibleJointArm(robot)
    speed = np.asarray(state, dtype=float)[..., 2]
    damping = arm.back_emf_damping + robot.joint_damping
    return -damping * speed ** 2 + arm.torque_per_volt * np.asarray(voltage) * speed


def reduced_matrix(robot, payload_attached=None):
    """Return A_r, shape (n, 3, 3): the state matrix of x_r = [beta, gamma_dot, beta_dot]."""
    return FlexibleJointArm(with_payload(robot, payload_attached)).A[:, 1:, 1:].copy()


def _flexible_pair(poles, rigid_limit):
    """Order one joint's three poles: the real (rigid-speed) pole, then the flexible pair."""
    complex_poles = poles[np.abs(poles.imag) > 0]
    if len(complex_poles) == 2:
        real = poles[np.abs(poles.imag) == 0][0]
        pair = complex_poles[np.argsort(-complex_poles.imag)]
    else:
        poles = poles.real
        k = int(np.argmin(np.abs(poles - rigid_limit)))
        real, pair = poles[k], np.delete(poles, k)
    return np.array([real, *pair], dtype=complex)


def analyze(robot, payload_attached=None):
    """
    Modal analysis and Lyapunov certificate of every joint.

    Parameters
    ----------
    robot : crb_stability.params.ModelParams or RobotParams
        Uses joint_stiffness (S), motor_side_inertia (I1), the two inertia columns,
        joint_damping (Ct) and the motor constants (k_e, see
        :class:`~crb_stability.dynamics.FlexibleJointArm`).
    payload_attached : bool, optional
        The inertia case; None: the robot's own ``payload_attached``.

    Returns
    -------
    ModalAnalysis

    """
    robot = with_payload(robot, payload_attached)
    a_r = reduced_matrix(robot)
    q = energy_matrix(robot)
    n = robot.n_joints
    damping = FlexibleJointArm(robot).back_emf_damping + robot.joint_damping
    rigid_limit = -damping / (robot.motor_side_inertia + robot.arm_inertia)
    poles = np.empty((n, 3), dtype=complex)
    p = np.full((n, 3, 3), np.nan)
    residual = np.full(n, np.inf)
    p_min = np.full(n, np.nan)
    certified_rate = np.zeros(n)
    certified = np.zeros(n, dtype=bool)
    reasons = []
    for j in range(n):
        raw = np.linalg.eigvals(a_r[j])
        # A pair whose imaginary parts vanish to rounding is a real double root.
        raw = np.where(np.abs(raw.imag) <= 1e-12 * np.abs(raw), raw.real, raw)
        poles[j] = _flexible_pair(raw, rigid_limit[j])
        reason = ''
        try:
            candidate = scipy.linalg.solve_continuous_lyapunov(a_r[j].T, -q[j])
        except (np.linalg.LinAlgError, ValueError) as err:
            candidate, reason = None, f'no Lyapunov solution ({err})'
        if candidate is not None and np.all(np.isfinite(candidate)):
            candidate = 0.5 * (candidate + candidate.T)
            p[j] = candidate
            residual[j] = (np.linalg.norm(a_r[j].T @ candidate + candidate @ a_r[j] + q[j])
                           / np.linalg.norm(q[j]))
            p_min[j] = np.linalg.eigvalsh(candidate)[0]
            if p_min[j] > 0 and residual[j] <= RESIDUAL_TOLERANCE:
                certified[j] = True
                # The rate of W = x^T P x is at least min eig(P^-1 Q); ||x|| decays at half.
                rates = scipy.linalg.eigh(q[j], candidate, eigvals_only=True)
                certified_rate[j] = 0.5 * rates[0]
        elif candidate is not None:
            reason = 'no finite Lyapunov solution'
        if not certified[j]:
            worst = poles[j][np.argmax(poles[j].real)]
            reason = reason or (f'P is not positive definite (smallest eigenvalue '
                                f'{p_min[j]:.3g})' if p_min[j] <= 0 else
                                f'Lyapunov residual {residual[j]:.3g}')
            reason = (f'not asymptotically stable: pole {worst:.4g} 1/s, damping Ct + k_e = '
                      f'{damping[j]:.4g} N m s/rad (must be > 0); {reason}')
        reasons.append(reason)
    pair = poles[:, 1]
    # Complex pair: |lambda|; real pair: the geometric mean of the two (zeta >= 1 then).
    natural = np.where(np.abs(pair.imag) > 0, np.abs(pair),
                       np.sqrt(np.abs(poles[:, 1].real * poles[:, 2].real)))
    ratio = -0.5 * (poles[:, 1].real + poles[:, 2].real) / natural
    return ModalAnalysis(
        natural_frequency=natural, damping_ratio=ratio,
        decay_rate=-poles.real.max(axis=1), certified_decay_rate=certified_rate,
        certified=certified, P=p, poles=poles, rigid_pole=poles[:, 0].real.copy(),
        residual=residual, p_min_eigenvalue=p_min, damping=damping, reason=tuple(reasons))


def analyze_values(values):
    """
    Return the analysis of a monitor's validated parameter values, or None and what is missing.

    ``values`` holds the monitor's parameters, where those of the model
    (:data:`~crb_stability.params.MODEL_SPECS`) may be None: a monitor-only configuration.
    Returns ``(ModalAnalysis, ())`` or ``(None, names of the missing parameters)``.
    """
    missing = tuple(spec.name for spec in MODEL_SPECS if values.get(spec.name) is None)
    if missing:
        return None, missing
    return analyze(ModelParams.from_values(values)), ()
