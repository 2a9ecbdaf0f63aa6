"""Flexible-joint model against hand derivation and analytic results."""

from crb_stability.model import FlexibleJointArm
from crb_stability.params import load_robot_params, read_params_file, RobotParams, select_joints
import numpy as np
import pytest
from scipy.integrate import solve_ivp


def one_joint(**overrides):
    """Parameters of a single joint with round numbers, overridable."""
    values = read_params_file(None)
    values.update(
        joint_names=['j'], link_length=[1.0], link_mass=[1.0], link_inner_diameter=[0.1],
        link_outer_diameter=[0.2], joint_stiffness=[8.0], joint_damping=[0.5],
        inertia_without_payload=[4.0], inertia_at_capacity=[40.0], payload_attached=False,
        motor_side_inertia=[2.0], armature_voltage_max=24.0, gearbox_efficiency=1.0,
        motor_efficiency=1.0, armature_resistance=2.0, torque_constant=0.5,
        back_emf_constant=0.5, gear_ratio=[2.0], position_lower_limit=[-1.0],
        position_upper_limit=[1.0], velocity_limit=[1.0])
    values.update(overrides)
    return RobotParams.from_values(values)


def test_state_matrices_match_hand_derivation():
    # I1 = 2, I_arm = 4, S = 8, Ct = 0.5, eta_m = 0.9, eta_g = 0.8, Kt = 0.5, Km = 0.25,
    # Ra = 2, ig = 2: b = 0.9 * 0.8 * 0.5 * 2 / 2 = 0.36 N m/V; k_e = b ig Km = 0.18;
    # c = k_e + Ct = 0.68. Distinct efficiencies and Kt != Km: swapping any two shows.
    arm = FlexibleJointArm(one_joint(motor_efficiency=0.9, gearbox_efficiency=0.8,
                                     back_emf_constant=0.25))
    expected_a = [[0, 0, 1, 0],
                  [0, 0, 0, 1],
                  [0, 8 / 2, -0.68 / 2, 0],
                  [0, -8 * (1 / 2 + 1 / 4), 0.68 / 2, 0]]
    np.testing.assert_allclose(arm.A[0], expected_a, rtol=0, atol=1e-15)
    np.testing.assert_allclose(arm.B[0], [0, 0, 0.36 / 2, -0.36 / 2], rtol=0, atol=1e-15)
    assert arm.A.shape == (1, 4, 4) and arm.B.shape == (1, 4)
    assert arm.torque_per_volt[0] == pytest.approx(0.36)
    assert arm.back_emf_damping[0] == pytest.approx(0.18)
    # With the payload, the arm inertia is the at-capacity column: 40.
    loaded = FlexibleJointArm(one_joint(payload_attached=True))
    assert loaded.A[0, 3, 1] == pytest.approx(-8 * (1 / 2 + 1 / 40))
    assert loaded.A[0, 2, 1] == pytest.approx(8 / 2)
    state = np.array([[0.0, 0.1, 0.0, 0.0]])
    assert loaded.link_acceleration(state)[0] == pytest.approx(-8 * 0.1 / 40)


def test_default_arm_shapes_and_stable_poles():
    arm = FlexibleJointArm(load_robot_params())
    assert arm.A.shape == (6, 4, 4) and arm.B.shape == (6, 4)
    states = arm.simulate(np.zeros((10, 6)), 0.01)
    assert states.shape == (11, 6, 4)
    # One integrator pole (motor angle) at 0, the others strictly in the left half plane:
    # the paper's printed sign of P1 would put a pole in the right half plane.
    real_parts = np.sort(np.linalg.eigvals(arm.A).real, axis=1)
    assert np.all(real_parts[:, :3] < 0)
    np.testing.assert_allclose(real_parts[:, 3], 0.0, atol=1e-9)


@pytest.mark.parametrize('payload, i_arm', [(False, 4.0), (True, 40.0)])
def test_energy_is_conserved_and_beta_oscillates_at_the_modal_frequency(payload, i_arm):
    robot = one_joint(joint_damping=[0.0], back_emf_constant=0.0, payload_attached=payload)
    arm = FlexibleJointArm(robot)
    i1, stiffness = 2.0, 8.0
    omega = np.sqrt(stiffness * (1 / i1 + 1 / i_arm))
    period = 2 * np.pi / omega
    dt = period / 64
    steps = 64 * 200                                   # 200 periods
    x0 = np.array([[0.3, 0.1, 0.2, -0.05]])
    states = arm.simulate(np.zeros((steps, 1)), dt, x0)[:, 0, :]
    gamma_dot, beta, beta_dot = states[:, 2], states[:, 1], states[:, 3]
    energy = (0.5 * i1 * gamma_dot ** 2 + 0.5 * i_arm * (gamma_dot + beta_dot) ** 2
              + 0.5 * stiffness * beta ** 2)
    np.testing.assert_allclose(energy, energy[0], rtol=1e-9)
    # Upward zero crossings of beta, located by linear interpolation, are one period apart.
    t = np.arange(steps + 1) * dt
    up = np.nonzero((beta[:-1] < 0) & (beta[1:] >= 0))[0]
    crossings = t[up] - beta[up] * dt / (beta[up + 1] - beta[up])
    measured_period = (crossings[-1] - crossings[0]) / (len(crossings) - 1)
    assert len(crossings) >= 199
    assert measured_period == pytest.approx(period, rel=1e-5)


def test_constant_voltage_motor_speed_reaches_analytic_steady_state():
    robot = load_robot_params()
    arm = FlexibleJointArm(robot)
    va = 10.0
    eta_kt = robot.motor_efficiency * robot.gearbox_efficiency * robot.torque_constant
    ig = robot.gear_ratio
    expected = eta_kt * ig * va / (eta_kt * ig ** 2 * robot.back_emf_constant
                                   + robot.joint_damping * robot.armature_resistance)
    # The slowest pole sets the time to settle; integrate 40 of its time constants.
    slowest = np.max(np.sort(np.linalg.eigvals(arm.A).real, axis=1)[:, :3], axis=1)
    horizon = 40.0 / np.min(-slowest)
    steps = 400
    states = arm.simulate(np.full((steps, 6), va), horizon / steps)
    np.testing.assert_allclose(states[-1, :, 2], expected, rtol=1e-9)
    np.testing.assert_allclose(states[-1, :, 1], 0.0, atol=1e-9)


def _piecewise_solve_ivp(arm, voltages, dt, x0):
    states = [x0]
    x = x0.ravel()
    n = arm.n_joints
    for u in voltages:
        def rhs(_, y, u=u):
            return (np.einsum('nij,nj->ni', arm.A, y.reshape(n, 4)) + arm.B * u[:, None]).ravel()
        sol = solve_ivp(rhs, (0.0, dt), x, method='DOP853', rtol=1e-13, atol=1e-15)
        x = sol.y[:, -1]
        states.append(x.reshape(n, 4))
    return np.array(states)


def test_simulate_agrees_with_solve_ivp():
    arm = FlexibleJointArm(load_robot_params())
    dt = 0.01
    t = np.arange(150) * dt
    voltages = 8.0 * np.sin(2 * np.pi * 0.7 * t)[:, None] * np.linspace(0.5, 1.0, 6)
    x0 = np.tile([0.1, 0.01, 0.0, 0.0], (6, 1))
    exact = arm.simulate(voltages, dt, x0)
    reference = _piecewise_solve_ivp(arm, voltages, dt, x0)
    scale = np.max(np.abs(reference), axis=0)
    np.testing.assert_allclose(exact / scale, reference / scale, rtol=0, atol=1e-10)


def test_constant_voltage_result_does_not_depend_on_step_size():
    arm = FlexibleJointArm(load_robot_params())
    x0 = np.tile([0.0, 0.02, 0.1, 0.0], (6, 1))
    finals = [arm.simulate(np.full((steps, 6), 5.0), 2.0 / steps, x0)[-1]
              for steps in (1, 7, 200, 2000)]
    for final in finals[1:]:
        np.testing.assert_allclose(final, finals[0], rtol=1e-9, atol=1e-12)


def test_one_step_at_a_time_is_the_simulation():
    # sim_node advances with step(); it must be the same exact integration as simulate().
    arm = FlexibleJointArm(load_robot_params())
    rng = np.random.default_rng(4)
    voltages = rng.uniform(-24, 24, size=(40, 6))
    x0 = rng.normal(size=(6, 4))
    state = x0
    expected = arm.simulate(voltages, 0.005, x0)
    for k in range(40):
        state = arm.step(state, voltages[k], 0.005)
        np.testing.assert_allclose(state, expected[k + 1], rtol=1e-12, atol=1e-14)
    with pytest.raises(ValueError, match='dt'):
        arm.step(state, voltages[0], -1.0)


def test_joints_are_independent_and_vectorised():
    robot = load_robot_params()
    arm = FlexibleJointArm(robot)
    rng = np.random.default_rng(3)
    voltages = rng.uniform(-24, 24, size=(50, 6))
    together = arm.simulate(voltages, 0.002)
    values = read_params_file(None)
    for j in range(6):
        single = select_joints(values, [j])
        alone = FlexibleJointArm(RobotParams.from_values(single)).simulate(
            voltages[:, j:j + 1], 0.002)
        np.testing.assert_allclose(together[:, j], alone[:, 0], rtol=1e-12, atol=1e-15)


def test_outputs_are_link_and_motor_readings():
    robot = one_joint()
    arm = FlexibleJointArm(robot)
    state = np.array([[0.3, 0.1, 0.2, -0.05]])
    out = arm.outputs(state, np.array([4.0]))
    assert out.link_position[0] == pytest.approx(0.4)
    assert out.link_velocity[0] == pytest.approx(0.15)
    assert out.spring_torque[0] == pytest.approx(8.0 * 0.1)
    assert out.motor_position[0] == pytest.approx(0.3)
    assert out.motor_velocity[0] == pytest.approx(0.2)
    # T = b Va - k_e gamma_dot = 0.5 * 4 - 0.5 * 0.2
    assert out.motor_torque[0] == pytest.approx(1.9)
    assert arm.link_acceleration(state)[0] == pytest.approx(-8.0 * 0.1 / 4.0)


def test_bad_shapes_and_steps_raise():
    arm = FlexibleJointArm(load_robot_params())
    with pytest.raises(ValueError, match=r'voltages must have shape \(steps, 6\), got \(5, 3\)'):
        arm.simulate(np.zeros((5, 3)), 0.01)
    with pytest.raises(ValueError, match=r'voltages must have shape \(steps, 6\), got \(6,\)'):
        arm.simulate(np.zeros(6), 0.01)
    with pytest.raises(ValueError, match='dt'):
        arm.simulate(np.zeros((5, 6)), 0.0)
    with pytest.raises(ValueError, match='x0'):
        arm.simulate(np.zeros((5, 6)), 0.01, x0=np.zeros((6, 3)))
