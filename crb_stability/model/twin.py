r"""
A twin of a URDF arm: Spong's flexible-joint model on its rigid-body dynamics, with a controller.

What sim_node integrates when it has a ``robot_description``. The state ``x`` has shape (4, n):
link positions q, motor positions :math:`\theta` (after the gear) [rad], then their rates
[rad/s]. The equations (Spong 1987, with the package's motor model of
:mod:`~crb_stability.model.dynamics`):

.. math::
    M(q)\ddot q + C(q,\dot q)\dot q + g(q) = \tau_s, \qquad
    I_1 \ddot\theta = T - \tau_s, \\
    \tau_s = S(\theta - q) + C_t(\dot\theta - \dot q), \qquad T = b V_a - k_e \dot\theta,

M, C and g of the URDF (Pinocchio's ABA gives :math:`\ddot q`); I1 ``motor_side_inertia``, S
``joint_stiffness``, Ct ``joint_damping`` (here on the spring's rate, as Spong's; the paper's
model puts it on the motor's speed), b and :math:`k_e` the motor's torque per volt and back-EMF
damping. [ASSUMED] Spong's: the rotor's kinetic energy is its own rotation's,
:math:`\tfrac12 I_1\dot\theta^2` (its gyroscopic coupling with the links is left out, as for a
high gear ratio).

**The controller** (:class:`ControllerGains`): PD on the motor side with gravity feed-forward
(Tomei 1991), turned into armature voltage through the motor model, the voltage profile added,
clamped to :math:`\pm V_a`:

.. math::
    T_c = K_p(\theta_d - \theta) - K_d\dot\theta + g(q_d), \quad
    \theta_d = q_d + S^{-1} g(q_d), \quad V_a = (T_c + k_e\dot\theta)/b + V_{profile}.

At rest with :math:`q = q_d`, :math:`\theta = \theta_d` and :math:`T = g(q_d) = S(\theta - q)`:
the pose is held exactly, with the static deflection :math:`S^{-1}g(q_d)`.

**Integration**: the classic fourth-order Runge-Kutta method with ``substeps`` per published
sample, the voltage (the controller, continuous as a drive's current loop) recomputed at every
stage and the profile's held over the sample. :meth:`FlexibleJointTwin.substeps` chooses them
from the fastest pole of the linearisation at the initial pose (:data:`STEP_RADIANS`).
Derivations and measured errors: ``doc/model.md``. No rclpy import here.
"""

from typing import NamedTuple

import numpy as np

from .dynamics import FlexibleJointArm, JointOutputs
from ..errors import ParameterError
from ..params import RobotParams

__all__ = ['automatic_gains', 'ControllerGains', 'FlexibleJointTwin', 'MAX_STATIC_DEFLECTION',
           'REAL_STEP', 'ROUNDING', 'STEP_RADIANS', 'twin_of']

#: Substeps are chosen so that the fastest pole's |lambda| h is at most this. RK4 loses
#: (omega h)^6 / 72 of a mode's energy per step: 10 s of a 20 Hz mode lose 6e-7 at 0.05
#: (measured: doc/model.md).
STEP_RADIANS = 0.05
#: h |lambda| of the fastest real pole: RK4 is stable to 2.78 and loses (h lambda)^5 / 120 of
#: a decay per step, 2.6e-4 here.
REAL_STEP = 0.5
#: The fastest pole changes with the pose (a lighter M_ii rings faster): substeps are chosen
#: for this many times the initial pose's.
POLE_MARGIN = 1.5
#: A static deflection S^-1 g(q) beyond this [rad] is no arm holding itself up [ASSUMED]: a
#: joint's spring is linear over milliradians, not radians, but config/crb15000_urdf.yaml's soft
#: wrist sags 0.105 rad on joint_5 with the rated 5 kg at tool0, and the paper's stiffnesses
#: hundreds of radians.
MAX_STATIC_DEFLECTION = 0.25
#: A pole within this fraction of the largest |lambda| is a rigid mode's 0 (an arm without
#: controller, or one of its joints free), which rounding splits by up to sqrt(eps) (a double 0
#: read as +/-2e-10 i and +/-8e-11 against 0.08 1/s, measured): neither a mode nor a growth.
ROUNDING = float(np.sqrt(np.finfo(float).eps))
#: The automatic velocity gain's damping ratio of the motor against its own inertia [ASSUMED].
MOTOR_DAMPING_RATIO = 0.7


class ControllerGains(NamedTuple):
    """The motor-side PD gains (n,): ``position`` K_p [N m/rad], ``velocity`` K_d [N m s/rad]."""

    position: np.ndarray
    velocity: np.ndarray


def automatic_gains(robot, position_gain, velocity_gain):
    """
    Return :class:`ControllerGains`, a gain of 0 replaced by its automatic value.

    K_p = S (the motor held as stiff as its joint: the pair's stiffness S/2) and
    K_d = 2 * 0.7 sqrt(K_p I1) (the motor damped at 0.7 against its own inertia) [ASSUMED].
    ``position_gain``, ``velocity_gain``: (n,) [N m/rad], [N m s/rad], 0 where automatic.
    """
    position = np.where(np.asarray(position_gain) > 0, position_gain, robot.joint_stiffness)
    velocity = np.where(np.asarray(velocity_gain) > 0, velocity_gain,
                        2.0 * MOTOR_DAMPING_RATIO * np.sqrt(position * robot.motor_side_inertia))
    return ControllerGains(position.astype(float), velocity.astype(float))


class FlexibleJointTwin:
    """
    Spong's flexible-joint model of an :class:`~crb_stability.model.ArmDescription`.

    Parameters
    ----------
    description : crb_stability.model.ArmDescription
        The rigid-body dynamics (the payload in force).
    robot : crb_stability.params.RobotParams
        The joints' S, Ct, I1, the motor constants and ``armature_voltage_max``.
    gains : ControllerGains, optional
        The controller, holding q = 0 until :meth:`hold` gives another pose; None: open loop
        (the voltage profile alone).

    """

    def __init__(self, description, robot, gains=None):
        self.description, self.robot, self.gains = description, robot, gains
        motor = FlexibleJointArm(robot)
        #: b [N m/V] and k_e [N m s/rad], shape (n,): the motor model's (dynamics.py)
        self.torque_per_volt, self.back_emf_damping = motor.torque_per_volt, motor.back_emf_damping
        self._stiffness, self._damping = robot.joint_stiffness, robot.joint_damping
        self._motor_inertia = robot.motor_side_inertia
        self._voltage_max = robot.armature_voltage_max
        self._linear = self._linear_maps()
        self._acceleration_per_volt = self.torque_per_volt / self._motor_inertia
        #: the controller's target pose q_d [rad] (n,); q = 0 until :meth:`hold` (None: none)
        self.target = self._target_motor = self._target_gravity = None
        if gains is not None:
            self.hold(np.zeros(description.n_joints))

    @property
    def n_joints(self):
        """Return the number of joints n."""
        return self.description.n_joints

    def static_deflection(self, q):
        """Return S^-1 g(q) [rad], (n,): theta - q at rest in pose ``q`` (n,) [rad]."""
        return self.description.gravity_torque(q) / self._stiffness

    def rest_state(self, q):
        """Return the state (4, n) at rest in pose ``q`` (n,): theta = q + S^-1 g(q)."""
        q = np.asarray(q, dtype=float)
        return np.stack([q, q + self.static_deflection(q), np.zeros_like(q), np.zeros_like(q)])

    def hold(self, q):
        """Set the controller's target: pose ``q`` (n,) [rad], its theta_d and g(q_d)."""
        self.target = np.array(q, dtype=float)
        self._target_gravity = self.description.gravity_torque(self.target)
        self._target_motor = self.target + self._target_gravity / self._stiffness

    def applied_voltage(self, x, profile_voltage):
        """
        Return the armature voltage [V] (n,) at state ``x`` (4, n), and where it saturates.

        The controller's (when there are gains) plus ``profile_voltage`` (n,) [V],
        clamped to +/-armature_voltage_max; ``saturated`` (n,) bool: clamped.
        """
        n = self.n_joints
        voltage = self._offset(profile_voltage) + self._linear[n:2 * n] @ x.reshape(-1)
        limit = self._voltage_max
        return np.clip(voltage, -limit, limit), np.abs(voltage) > limit

    def rates(self, x, profile_voltage):
        """Return dx/dt (4, n) at state ``x`` (4, n) under ``profile_voltage`` (n,) [V]."""
        return self._rates(x, self._offset(profile_voltage))

    def step(self, x, profile_voltage, dt, substeps):
        """Advance ``x`` (4, n) by ``dt`` [s] in ``substeps`` RK4 steps, the profile held."""
        h = dt / substeps
        offset = self._offset(profile_voltage)
        rates = self._rates
        for _ in range(substeps):
            k1 = rates(x, offset)
            k2 = rates(x + 0.5 * h * k1, offset)
            k3 = rates(x + 0.5 * h * k2, offset)
            k4 = rates(x + h * k3, offset)
            x = x + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
        return x

    def _offset(self, profile_voltage):
        """Return the voltage [V] (n,) that does not depend on the state: profile, target."""
        offset = np.asarray(profile_voltage, dtype=float)
        if self.gains is not None:
            offset = offset + ((self.gains.position * self._target_motor + self._target_gravity)
                               / self.torque_per_volt)
        return offset

    def _rates(self, x, offset):
        """Return dx/dt (4, n); ``offset`` the voltage of :meth:`_offset`."""
        n = self.n_joints
        flat = x.reshape(-1)
        linear = self._linear @ flat          # spring torque, voltage, motor acceleration
        spring = linear[:n]
        voltage = np.minimum(np.maximum(linear[n:2 * n] + offset, -self._voltage_max),
                             self._voltage_max)
        out = np.empty_like(x)
        out[:2] = x[2:]
        out[2] = self.description.forward_dynamics(x[0], x[2], spring)
        out[3] = linear[2 * n:] + self._acceleration_per_volt * voltage
        return out

    def _linear_maps(self):
        """
        Return the rows (3n, 4n) that give the state's linear terms, n of each below.

        Of the flat state [q, theta, dq, dtheta]: the spring's torque S(theta - q) +
        Ct(dtheta - dq); the controller's voltage -(K_p theta + (K_d - k_e) dtheta) / b (0
        without one: the profile's alone); the motor's acceleration without the voltage,
        -(k_e dtheta + spring) / I1.
        """
        n = self.n_joints
        eye = np.eye(n)
        spring = np.hstack([-eye * self._stiffness, eye * self._stiffness,
                            -eye * self._damping, eye * self._damping])
        voltage = np.zeros((n, 4 * n))
        if self.gains is not None:
            voltage[:, n:2 * n] = -eye * (self.gains.position / self.torque_per_volt)
            voltage[:, 3 * n:] = -eye * ((self.gains.velocity - self.back_emf_damping)
                                         / self.torque_per_volt)
        motor = -spring / self._motor_inertia[:, None]
        motor[:, 3 * n:] -= eye * (self.back_emf_damping / self._motor_inertia)
        return np.vstack([spring, voltage, motor])

    def outputs(self, x, voltage):
        """
        Return the sensors' :class:`~crb_stability.model.JointOutputs` at ``x`` (4, n).

        The link side q, dq; the spring's torque on the link S(theta - q) (ros2_control's
        effort: g(q) at rest); the motor side theta, dtheta and T = b V - k_e dtheta of the
        applied ``voltage`` (n,) [V].
        """
        return JointOutputs(
            link_position=x[0], link_velocity=x[2],
            spring_torque=self._stiffness * (x[1] - x[0]),
            motor_position=x[1], motor_velocity=x[3],
            motor_torque=self.torque_per_volt * np.asarray(voltage) - self.back_emf_damping * x[3])

    def energy(self, x):
        """
        Return the stored energy [J] of state ``x`` (4, n).

        1/2 dq^T M(q) dq + 1/2 I1 dtheta^2 + U(q) + 1/2 S (theta - q)^2, U gravity's potential.
        """
        q, theta, dq, dtheta = x
        kinetic = 0.5 * dq @ self.description.mass_matrix(q) @ dq
        kinetic += 0.5 * np.sum(self._motor_inertia * dtheta ** 2)
        spring = 0.5 * np.sum(self._stiffness * (theta - q) ** 2)
        return kinetic + spring + self.description.potential_energy(q)

    def linearization(self, q):
        """
        Return the state matrix A (4n, 4n) of small motions about rest in pose ``q`` (n,).

        States [dq, dtheta, dq_dot, dtheta_dot]; the controller's gains where there are (its
        target at ``q``), else the back-EMF alone on the motor; M(q), dg/dq, S, Ct, I1.
        """
        n = self.n_joints
        # the rates' own linear terms, unclamped: the spring's on the links against dg/dq; the
        # motor's with the controller's voltage (without one, the back-EMF alone)
        spring, voltage, motor = np.split(self._linear, 3)
        gravity = np.zeros((n, 4 * n))
        gravity[:, :n] = self.description.gravity_stiffness(q)
        a = np.zeros((4 * n, 4 * n))
        a[:2 * n, 2 * n:] = np.eye(2 * n)
        a[2 * n:3 * n] = np.linalg.solve(self.description.mass_matrix(q), spring - gravity)
        a[3 * n:] = motor + self._acceleration_per_volt[:, None] * voltage
        return a

    def modes(self, q):
        """
        Return the oscillating modes about rest in pose ``q``: natural frequency [Hz], ζ.

        The complex pairs of :meth:`linearization`'s eigenvalues lambda, slowest first:
        |lambda| / 2 pi (what the vibration estimates report) and -Re lambda / |lambda|; each
        an array of shape (m,).
        """
        poles = np.linalg.eigvals(self.linearization(q))
        pairs = poles[poles.imag > ROUNDING * np.abs(poles).max()]
        pairs = pairs[np.argsort(np.abs(pairs))]
        return np.abs(pairs) / (2.0 * np.pi), -pairs.real / np.abs(pairs)

    def substeps(self, q, dt):
        """
        Return the RK4 substeps per sample of ``dt`` [s] about rest in pose ``q`` (n,).

        h |lambda| <= :data:`STEP_RADIANS` for the oscillating poles, :data:`REAL_STEP` for
        the real ones (a decay needs RK4 stable and close, not a phase kept over 10 s), each
        pole taken :data:`POLE_MARGIN` times faster than at ``q``.
        """
        poles = np.linalg.eigvals(self.linearization(q)) * POLE_MARGIN
        real = np.abs(poles.imag) <= ROUNDING * np.abs(poles).max()
        rate = max(np.abs(poles[~real]).max(initial=0.0) / STEP_RADIANS,
                   np.abs(poles[real]).max(initial=0.0) / REAL_STEP)
        return max(1, int(np.ceil(rate * dt)))

    def check_holds(self, q):
        """
        Raise ParameterError unless this arm can rest in pose ``q`` (n,) [rad].

        Refused: a static deflection beyond :data:`MAX_STATIC_DEFLECTION` (naming
        joint_stiffness), a voltage beyond armature_voltage_max to hold it, a linearisation
        that is not stable (naming position_gain), each with the joint and its figure.
        """
        names = self.description.joint_names
        deflection = self.static_deflection(q)
        worst = int(np.argmax(np.abs(deflection)))
        if abs(deflection[worst]) > MAX_STATIC_DEFLECTION:
            raise ParameterError('joint_stiffness', f'too soft to hold the URDF arm up: at '
                                 f'initial_position {names[worst]} would sag '
                                 f'{deflection[worst]:.4g} rad under gravity (S^-1 g(q); at most '
                                 f'{MAX_STATIC_DEFLECTION:g}); config/crb15000_urdf.yaml has '
                                 'stiffnesses that hold the CRB 15000 URDF')
        holding = self.description.gravity_torque(q) / self.torque_per_volt
        worst = int(np.argmax(np.abs(holding)))
        if abs(holding[worst]) > self._voltage_max:
            raise ParameterError('armature_voltage_max', f'{names[worst]} needs '
                                 f'{holding[worst]:.4g} V to hold initial_position against '
                                 f'gravity, beyond {self._voltage_max:g} V')
        poles = np.linalg.eigvals(self.linearization(q))
        growth = poles.real.max()
        if growth > ROUNDING * np.abs(poles).max():
            raise ParameterError('position_gain', f'the arm held at initial_position is not '
                                 f'stable (a mode grows at {growth:.3g} 1/s): raise the '
                                 'position gains above the gravity stiffness dg/dq')


def twin_of(values, description):
    """
    Return the :class:`FlexibleJointTwin` of validated parameter ``values`` and its arm.

    ``description``: the ArmDescription of ``robot_description`` (the payload in force). With
    ``joint_controller`` the gains are ``position_gain`` and ``velocity_gain``
    (:func:`automatic_gains` where 0), the target ``initial_position``, and the arm must hold
    it (:meth:`FlexibleJointTwin.check_holds`; what only the payload makes fail names
    ``payload_mass``).

    Raises
    ------
    crb_stability.errors.ParameterError

    """
    robot = RobotParams.from_values(values)
    gains = (automatic_gains(robot, values['position_gain'], values['velocity_gain'])
             if values['joint_controller'] else None)
    twin = FlexibleJointTwin(description, robot, gains)
    position = np.asarray(values['initial_position'], dtype=float)
    if gains is not None:
        try:
            twin.check_holds(position)
        except ParameterError as error:
            if description.payload is not None:
                alone = FlexibleJointTwin(description.with_payload(None), robot, gains)
                try:
                    alone.check_holds(position)
                except ParameterError:
                    raise error from None
                raise ParameterError('payload_mass', f'{description.payload.mass:g} kg on '
                                     f'{description.tool_frame} cannot be held: '
                                     f'{error.reason}') from None
            raise
        twin.hold(position)
    return twin
