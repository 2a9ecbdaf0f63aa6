r"""
Flexible-joint arm model of Mustary et al. (2023), section 3, vectorised over n joints.

Each joint is a motor-side inertia I1 (angle :math:`\gamma`, after the gearbox) coupled through a
torsional spring S to the link inertia I_arm (deflection :math:`\beta`, link angle
:math:`\gamma + \beta`). The Lagrangian (eqs. 1-3)

.. math:: L = \tfrac12 I_1 \dot\gamma^2 + \tfrac12 I_{arm} (\dot\gamma + \dot\beta)^2
              - \tfrac12 S \beta^2

with viscous damping Ct on :math:`\dot\gamma` (eq. 9) and the DC motor torque (eq. 11)

.. math:: T = \eta_m \eta_g K_t i_g (V_a - i_g K_m \dot\gamma) / R_a = b V_a - k_e \dot\gamma,
          \quad b = \eta_m \eta_g K_t i_g / R_a, \quad k_e = b\, i_g K_m

gives the Euler-Lagrange equations (eqs. 9, 10, with dL/d\beta = -S\beta)

.. math:: (I_1 + I_{arm}) \ddot\gamma + I_{arm} \ddot\beta = T - C_t \dot\gamma, \qquad
          I_{arm} (\ddot\gamma + \ddot\beta) + S \beta = 0.

Subtracting the second from the first: :math:`I_1 \ddot\gamma = T - C_t\dot\gamma + S\beta`
(eq. 14), and then :math:`\ddot\beta = -S\beta/I_{arm} - \ddot\gamma` (eq. 15). With
:math:`c = k_e + C_t` and the state :math:`x = [\gamma, \beta, \dot\gamma, \dot\beta]`:

.. math::
    A = \begin{bmatrix} 0 & 0 & 1 & 0 \\ 0 & 0 & 0 & 1 \\
                        0 & S/I_1 & -c/I_1 & 0 \\
                        0 & -S (1/I_1 + 1/I_{arm}) & c/I_1 & 0 \end{bmatrix},\qquad
    B = \begin{bmatrix} 0 \\ 0 \\ b/I_1 \\ -b/I_1 \end{bmatrix}.

The printed matrix of the paper has two typos that this derivation corrects: its A carries
:math:`S\beta_1` (a state inside the matrix) where the coefficient is S, and its
:math:`P_1 = -c/I_1` enters as :math:`-P_1`, which would make the motor pole unstable.

Integration is exact for piecewise-constant voltage (zero-order hold): the augmented matrix
exponential :math:`\exp([[A, B], [0, 0]]\,dt)` gives the discrete :math:`A_d, B_d`, so a
constant voltage gives the same states at any step size.
"""

from typing import NamedTuple

import numpy as np
import scipy.linalg


class JointOutputs(NamedTuple):
    """What the sensors of each joint read; every field has the batch shape of the state."""

    link_position: np.ndarray    #: gamma + beta [rad]
    link_velocity: np.ndarray    #: gamma_dot + beta_dot [rad/s]
    spring_torque: np.ndarray    #: S beta [N m], what a joint torque sensor reads
    motor_position: np.ndarray   #: gamma [rad]
    motor_velocity: np.ndarray   #: gamma_dot [rad/s]
    motor_torque: np.ndarray     #: T of eq. 11 [N m]


def state_matrix(motor_side_inertia, arm_inertia, stiffness, damping):
    """
    Return the continuous-time A of ``[gamma, beta, gamma_dot, beta_dot]`` (module docstring).

    Parameters
    ----------
    motor_side_inertia, arm_inertia : array_like
        I1 and I_arm [kg m^2].
    stiffness : array_like
        S [N m/rad].
    damping : array_like
        c = Ct + k_e [N m s/rad].

    All broadcast together to a shape (...,); the result has shape (..., 4, 4).

    """
    i1, i_arm, stiffness, damping = np.broadcast_arrays(motor_side_inertia, arm_inertia,
                                                        stiffness, damping)
    a = np.zeros(i1.shape + (4, 4))
    a[..., 0, 2] = 1.0
    a[..., 1, 3] = 1.0
    a[..., 2, 1] = stiffness / i1
    a[..., 2, 2] = -damping / i1
    a[..., 3, 1] = -stiffness * (1.0 / i1 + 1.0 / i_arm)
    a[..., 3, 2] = damping / i1
    return a


class FlexibleJointArm:
    """
    Linear flexible-joint model of n independent joints.

    Parameters
    ----------
    params : crb_stability.params.RobotParams
        Uses motor_side_inertia (I1), arm_inertia (I_arm, chosen by payload_attached),
        joint_stiffness (S), joint_damping (Ct), gear_ratio (ig) and the motor constants.

    Attributes
    ----------
    A : ndarray, shape (n, 4, 4)
        Continuous-time state matrix per joint, state ``[gamma, beta, gamma_dot, beta_dot]``
        in [rad, rad, rad/s, rad/s].
    B : ndarray, shape (n, 4)
        Continuous-time input vector per joint, input the armature voltage [V].

    """

    def __init__(self, params):
        self.params = params
        i1 = params.motor_side_inertia
        i_arm = params.arm_inertia
        stiffness = params.joint_stiffness
        #: torque per armature volt b [N m/V], shape (n,)
        self.torque_per_volt = (params.motor_efficiency * params.gearbox_efficiency
                                * params.torque_constant * params.gear_ratio
                                / params.armature_resistance)
        #: back-EMF torque per motor-side speed k_e [N m s/rad], shape (n,)
        self.back_emf_damping = self.torque_per_volt * params.gear_ratio * params.back_emf_constant
        damping = self.back_emf_damping + params.joint_damping
        n = params.n_joints
        self.A = state_matrix(i1, i_arm, stiffness, damping)
        self.B = np.zeros((n, 4))
        self.B[:, 2] = self.torque_per_volt / i1
        self.B[:, 3] = -self.torque_per_volt / i1
        self._discrete_cache = {}

    @property
    def n_joints(self):
        """Return the number of joints n."""
        return self.A.shape[0]

    def deflection_per_volt(self, frequency, joints):
        """
        Return |beta / V_a| at ``frequency`` [Hz] for ``joints``, both shape (R,) [rad/V].

        The steady-state response of the deflection to a sine of armature voltage:
        |e_2^T (j omega I - A)^-1 B| of each joint's state-space model.
        """
        s = 2j * np.pi * np.asarray(frequency, dtype=float)
        joints = np.asarray(joints, dtype=int)
        system = s[:, None, None] * np.eye(4) - self.A[joints]
        state = np.linalg.solve(system, self.B[joints][:, :, None].astype(complex))
        return np.abs(state[:, 1, 0])

    def discretize(self, dt):
        """
        Return the zero-order-hold discretisation for step ``dt`` [s].

        Returns
        -------
        Ad : ndarray, shape (n, 4, 4)
        Bd : ndarray, shape (n, 4)
            ``x[k+1] = Ad @ x[k] + Bd * u[k]`` exactly, for u constant over the step.

        """
        dt = float(dt)
        if not (np.isfinite(dt) and dt > 0.0):
            raise ValueError(f'dt must be a positive finite number of seconds, got {dt!r}')
        if dt not in self._discrete_cache:
            n = self.n_joints
            augmented = np.zeros((n, 5, 5))
            augmented[:, :4, :4] = self.A * dt
            augmented[:, :4, 4] = self.B * dt
            phi = scipy.linalg.expm(augmented)
            self._discrete_cache[dt] = (phi[:, :4, :4].copy(), phi[:, :4, 4].copy())
        return self._discrete_cache[dt]

    def step(self, state, voltage, dt):
        """Advance ``state`` (n, 4) by ``dt`` [s] under constant ``voltage`` (n,) [V]."""
        ad, bd = self.discretize(dt)
        return np.einsum('nij,nj->ni', ad, state) + bd * np.asarray(voltage)[:, None]

    def simulate(self, voltages, dt, x0=None):
        """
        Integrate a piecewise-constant voltage sequence exactly.

        Parameters
        ----------
        voltages : array_like, shape (steps, n)
            Armature voltage [V] of each joint, held over each step.
        dt : float
            Step length [s].
        x0 : array_like, shape (n, 4), optional
            Initial state ``[gamma, beta, gamma_dot, beta_dot]``; zeros by default.

        Returns
        -------
        states : ndarray, shape (steps + 1, n, 4)
            ``states[0] = x0``, ``states[k]`` the state at time ``k * dt``.

        """
        voltages = np.asarray(voltages, dtype=float)
        n = self.n_joints
        if voltages.ndim != 2 or voltages.shape[1] != n:
            raise ValueError(f'voltages must have shape (steps, {n}), got {voltages.shape}')
        x0 = np.zeros((n, 4)) if x0 is None else np.asarray(x0, dtype=float)
        if x0.shape != (n, 4):
            raise ValueError(f'x0 must have shape ({n}, 4), got {x0.shape}')
        ad, bd = self.discretize(dt)
        states = np.empty((voltages.shape[0] + 1, n, 4))
        states[0] = x0
        # Input contribution of every step at once; the recursion is then one matmul per step.
        forced = bd[None, :, :] * voltages[:, :, None]
        ad_t = np.ascontiguousarray(np.swapaxes(ad, 1, 2))
        x = states[0][:, None, :]
        for k in range(voltages.shape[0]):
            x = np.matmul(x, ad_t) + forced[k][:, None, :]
            states[k + 1] = x[:, 0, :]
        return states

    def motor_torque(self, state, voltage):
        """Motor torque T of eq. 11 [N m]; ``state`` (..., n, 4), ``voltage`` (..., n) [V]."""
        return self.torque_per_volt * np.asarray(voltage) - self.back_emf_damping * state[..., 2]

    def link_acceleration(self, state):
        """Exact link angular acceleration gamma_ddot + beta_ddot = -S beta / I_arm [rad/s^2]."""
        return -self.params.joint_stiffness * state[..., 1] / self.params.arm_inertia

    def outputs(self, state, voltage):
        """Sensor readings of each joint for ``state`` (..., n, 4) and ``voltage`` (..., n)."""
        return JointOutputs(
            link_position=state[..., 0] + state[..., 1],
            link_velocity=state[..., 2] + state[..., 3],
            spring_torque=self.params.joint_stiffness * state[..., 1],
            motor_position=state[..., 0],
            motor_velocity=state[..., 2],
            motor_torque=self.motor_torque(state, voltage),
        )
