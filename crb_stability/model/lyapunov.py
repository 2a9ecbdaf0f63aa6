r"""
Lyapunov and modal analysis of the flexible-joint model (the paper's future work, section 5).

Per joint the model (:mod:`crb_stability.model.dynamics`) has the state
:math:`x = [\gamma, \beta, \dot\gamma, \dot\beta]`. The motor angle :math:`\gamma` appears in no
equation but its own derivative, so nothing restores it: A has the eigenvalue 0 (the rigid-body
mode: the arm stays wherever it was driven), and stability is a property of the subsystem that
is restored, :math:`x_r = [\beta, \dot\gamma, \dot\beta]`, with :math:`A_r` = A without its
first row and column. Its characteristic polynomial, with :math:`c = C_t + k_e`, is

.. math:: \lambda^3 + \frac{c}{I_1}\lambda^2 + S\Big(\frac{1}{I_1} + \frac{1}{I_{arm}}\Big)\lambda
          + \frac{c S}{I_1 I_{arm}},

Hurwitz (Routh) exactly when c > 0 for positive S, I1, I_arm. Its roots are one real pole (the
decay of the rigid-body speed, near :math:`-c/(I_1 + I_{arm})` for small c) and the flexible
mode, a complex pair :math:`-\zeta\omega_n \pm j\omega_n\sqrt{1-\zeta^2}`. If all three roots
are real (overdamped: :math:`I_1 \ll I_{arm}` and a large c), the slowest is the rigid-speed
pole (near :math:`-c/(I_1+I_{arm})`, always the slowest then) and the other two the flexible
mode, with :math:`\zeta \ge 1`.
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
import warnings

import numpy as np
import scipy.linalg

from .dynamics import FlexibleJointArm, state_matrix
from ..params import MODEL_SPECS, ModelParams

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


def energy_matrix(robot):
    """
    Return the stored-energy matrix E, shape (n, 3, 3).

    V = 1/2 x_r^T E x_r is the stored energy [J] for x_r = [beta, gamma_dot, beta_dot] in
    [rad, rad/s, rad/s].
    """
    i1, i_arm = robot.motor_side_inertia, robot.arm_inertia
    energy = np.zeros((robot.n_joints, 3, 3))
    energy[:, 0, 0] = robot.joint_stiffness
    energy[:, 1, 1] = i1 + i_arm
    energy[:, 1, 2] = energy[:, 2, 1] = i_arm
    energy[:, 2, 2] = i_arm
    return energy


def stored_energy(robot, state):
    """Return V [J], shape (..., n), of states [gamma, beta, gamma_dot, beta_dot] (..., n, 4)."""
    state = np.asarray(state)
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
    speed = np.asarray(state)[..., 2]
    damping = arm.back_emf_damping + robot.joint_damping
    return -damping * speed ** 2 + arm.torque_per_volt * np.asarray(voltage) * speed


def reduced_matrix(robot):
    """Return A_r, shape (n, 3, 3): the state matrix of x_r = [beta, gamma_dot, beta_dot]."""
    return FlexibleJointArm(robot).A[:, 1:, 1:].copy()


def flexible_poles(poles):
    """
    Order each joint's three poles, shape (..., 3): the real (rigid-speed) pole, then the pair.

    A complex pair (positive imaginary part first) is the flexible mode; of three real poles,
    the slowest is the rigid-speed pole (module docstring).
    """
    poles = np.asarray(poles, dtype=complex)
    real = np.all(poles.imag == 0, axis=-1, keepdims=True)
    rigid = np.argmin(np.where(real, np.abs(poles), np.abs(poles.imag)), axis=-1)[..., None]
    index = np.broadcast_to(np.arange(3), poles.shape)
    pair = np.take_along_axis(poles, index[index != rigid].reshape(rigid.shape[:-1] + (2,)))
    pair = np.where(pair.imag[..., :1] < pair.imag[..., 1:], pair[..., ::-1], pair)
    return np.concatenate([np.take_along_axis(poles, rigid), pair], axis=-1)


def modes_of(poles):
    """
    Return the flexible mode (natural frequency [rad/s], damping ratio) of ordered poles.

    omega_n^2 = lambda_1 lambda_2 of the pair (|lambda|^2 for a complex pair), and
    2 zeta omega_n = -(lambda_1 + lambda_2): zeta >= 1 for a real pair. ``poles`` (..., 3) as
    :func:`flexible_poles` orders them; both results have shape (...,).
    """
    natural = np.sqrt(np.abs((poles[..., 1] * poles[..., 2]).real))
    return natural, -0.5 * (poles[..., 1] + poles[..., 2]).real / natural


def pose_modes(robot, arm_inertia):
    """
    Return each joint's flexible mode against an arm inertia that changes with the pose.

    The reduced per-joint model of :mod:`~crb_stability.model.dynamics` with I_arm =
    ``arm_inertia`` (the diagonal M_ii(q) of a URDF arm's mass matrix: the joint with the
    others held), the robot's I1, S, Ct and k_e.

    Parameters
    ----------
    robot : crb_stability.params.ModelParams or RobotParams
        Its motor_side_inertia, joint_stiffness, joint_damping and motor constants.
    arm_inertia : array_like, shape (..., n)
        I_arm [kg m^2] at each pose.

    Returns
    -------
    natural_frequency : ndarray, shape (..., n)
        [rad/s]
    damping_ratio : ndarray, shape (..., n)

    """
    damping = FlexibleJointArm(robot).back_emf_damping + robot.joint_damping
    a = state_matrix(robot.motor_side_inertia, arm_inertia, robot.joint_stiffness, damping)
    return modes_of(flexible_poles(np.linalg.eigvals(a[..., 1:, 1:])))


def at_pose(analysis, modes):
    """
    Return ``analysis`` (ModalAnalysis or None) with the flexible mode of a pose.

    ``modes``: :func:`pose_modes`' (natural frequency [rad/s], damping ratio) (n,) each, or
    None (``analysis`` as it is). The rest (poles, the Lyapunov certificate) stays the
    constant inertia's.
    """
    if analysis is None or modes is None:
        return analysis
    return analysis._replace(natural_frequency=modes[0], damping_ratio=modes[1])


def analyze(robot, payload_attached=None):
    """
    Modal analysis and Lyapunov certificate of every joint.

    Parameters
    ----------
    robot : crb_stability.params.ModelParams or RobotParams
        Uses joint_stiffness (S), motor_side_inertia (I1), the two inertia columns,
        joint_damping (Ct) and the motor constants (k_e, see
        :class:`~crb_stability.model.dynamics.FlexibleJointArm`).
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
    p = np.empty((n, 3, 3))
    residual, p_min, certified_rate = np.empty(n), np.empty(n), np.zeros(n)
    certified = np.zeros(n, dtype=bool)
    reasons = []
    poles = flexible_poles(np.linalg.eigvals(a_r))
    for j in range(n):
        with warnings.catch_warnings():
            # c = 0 puts eigenvalues 0 and +/-j omega on the axis: scipy perturbs and warns;
            # the certificate below then fails, and the reason says so.
            warnings.simplefilter('ignore', RuntimeWarning)
            candidate = scipy.linalg.solve_continuous_lyapunov(a_r[j].T, -q[j])
        p[j] = candidate = 0.5 * (candidate + candidate.T)
        residual[j] = (np.linalg.norm(a_r[j].T @ candidate + candidate @ a_r[j] + q[j])
                       / np.linalg.norm(q[j]))
        p_min[j] = np.linalg.eigvalsh(candidate)[0]
        certified[j] = p_min[j] > 0 and residual[j] <= RESIDUAL_TOLERANCE
        if certified[j]:
            # The rate of W = x^T P x is at least min eig(P^-1 Q); ||x|| decays at half that.
            certified_rate[j] = 0.5 * scipy.linalg.eigh(q[j], candidate, eigvals_only=True)[0]
            reasons.append('')
        else:
            # Routh: with S, I1, I_arm > 0, A_r is Hurwitz exactly when c > 0.
            worst = poles[j][np.argmax(poles[j].real)]
            what = ('not asymptotically stable: damping Ct + k_e = '
                    f'{damping[j]:.4g} N m s/rad (must be > 0), pole {worst:.4g} 1/s'
                    if damping[j] <= 0 else 'Lyapunov certificate not verified')
            reasons.append(f'{what}; P smallest eigenvalue {p_min[j]:.3g}, residual '
                           f'{residual[j]:.3g} (needs > 0 and <= {RESIDUAL_TOLERANCE:g})')
    natural, ratio = modes_of(poles)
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
