"""
The twin of a URDF arm (crb_stability.model.twin): Spong's flexible-joint model, its controller.

Checked against what does not come from the code: a planar 2-link arm integrated from its
closed-form M, C, g by scipy (DOP853, tolerance 1e-12); the energy, which nothing in the
integrator computes; rest, where theta - q = S^-1 g(q); the ringdown frequencies measured from
the sampled link positions by a subspace fit (ESPRIT, below) against the eigenvalues of the
linearisation. On the packaged CRB 15000 URDF (config/crb15000_urdf.yaml's joints) and on a
7-joint Panda with its fingers locked (test_model_description's URDF).
"""

from pathlib import Path

from bench.urdf_arms import crb15000_twin_values, PANDA_POSE, panda_twin_values
from crb_stability.errors import ParameterError
from crb_stability.model import ArmDescription, FlexibleJointTwin, Payload, twin_of
from crb_stability.model.twin import automatic_gains
from crb_stability.params import read_params_file, RobotParams, select_joints
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from test_model_description import closed_form, planar

CONFIG = Path(__file__).resolve().parent.parent / 'config'
DT = 1e-3
#: The packaged CRB 15000 poses whose joint_1 inertia M_11 spans 0.098-6.6 kg m^2.
CRB_POSES = np.array([[0.0, 0.0, -1.25, 0.0, 0.0, 0.0], np.zeros(6),
                      [0.0, 1.5, -1.25, 0.0, 0.0, 0.0]])


def crb_values(**changes):
    return dict(crb15000_twin_values(), **changes)


def panda_values(**changes):
    return dict(panda_twin_values(), **changes)


def build(values, controller=True):
    description = ArmDescription.from_urdf(values['robot_description'], values['joint_names'])
    robot = RobotParams.from_values(values)
    n = robot.n_joints
    gains = automatic_gains(robot, np.zeros(n), np.zeros(n)) if controller else None
    return FlexibleJointTwin(description, robot, gains)


ARMS = {'crb15000': (crb_values, CRB_POSES[1]), 'panda': (panda_values, np.array(PANDA_POSE))}


def run(twin, x, steps, profile, substeps):
    """Return the states (steps, 4, n) after each sample; ``profile(k)`` the voltage of k."""
    out = np.empty((steps,) + x.shape)
    for k in range(steps):
        x = twin.step(x, profile(k), DT, substeps)
        out[k] = x
    return out


def esprit(y, order, dt=DT, window=150):
    """Return the continuous poles [1/s] with positive imaginary part of y (T, c) every dt."""
    hankel = np.hstack([np.lib.stride_tricks.sliding_window_view(y[:, c], window)
                        for c in range(y.shape[1])])
    basis = np.linalg.svd(hankel, full_matrices=False)[0][:, :order]
    shift = np.linalg.lstsq(basis[:-1], basis[1:], rcond=None)[0]
    poles = np.log(np.linalg.eigvals(shift)) / dt
    return poles[poles.imag > 0]


# -- a 2-link arm against its closed form ---------------------------------------------------

TWO = {'S': np.array([400.0, 200.0]), 'Ct': np.array([0.1, 0.05]), 'I1': np.array([0.05, 0.02])}


def two_link_values():
    values = select_joints(read_params_file(None), [1, 2], ['j1', 'j2'])
    values.update(robot_description=planar(), armature_voltage_max=300.0,
                  joint_stiffness=TWO['S'].tolist(), joint_damping=TWO['Ct'].tolist(),
                  motor_side_inertia=TWO['I1'].tolist())
    return values


def closed_form_rates(t, y, robot, gains, target, profile):
    """Spong's equations with the planar arm's closed forms and the controller, by hand."""
    q, theta, dq, dtheta = y.reshape(4, 2)
    inertia_of = [closed_form(q, 0 * dq, np.eye(2)[i])[2] - closed_form(q, 0 * dq, 0 * dq)[2]
                  for i in range(2)]
    mass = np.column_stack(inertia_of)
    bias = closed_form(q, dq, 0 * dq)[2]                   # C(q, dq) dq + g(q)
    b = (robot.motor_efficiency * robot.gearbox_efficiency * robot.torque_constant
         * robot.gear_ratio / robot.armature_resistance)
    k_e = b * robot.gear_ratio * robot.back_emf_constant
    g_target = closed_form(target, 0 * dq, 0 * dq)[1]
    theta_target = target + g_target / TWO['S']
    torque = gains.position * (theta_target - theta) - gains.velocity * dtheta + g_target
    volts = np.clip((torque + k_e * dtheta) / b + profile, -robot.armature_voltage_max,
                    robot.armature_voltage_max)
    spring = TWO['S'] * (theta - q) + TWO['Ct'] * (dtheta - dq)
    ddq = np.linalg.solve(mass, spring - bias)
    ddtheta = (b * volts - k_e * dtheta - spring) / TWO['I1']
    return np.concatenate([dq, dtheta, ddq, ddtheta])


def test_a_two_link_twin_integrates_spongs_equations_as_their_closed_form_does():
    values = two_link_values()
    twin = build(values)
    robot = twin.robot
    target = np.array([0.3, 0.5])
    twin.hold(target)
    start = np.array([0.2, 0.4])
    x0 = np.stack([start, start, np.zeros(2), np.zeros(2)])     # springs slack: it sags, rings
    profile = [np.array([2.0, -1.0]), np.zeros(2)]                # a voltage step, released
    substeps = twin.substeps(target, DT)
    first = run(twin, x0, 300, lambda k: profile[0], substeps)
    ours = np.concatenate([first, run(twin, first[-1], 700, lambda k: profile[1], substeps)])
    reference, y = [], x0.reshape(-1)
    for segment, steps in ((0, 300), (1, 700)):
        times = np.arange(1, steps + 1) * DT
        solution = solve_ivp(closed_form_rates, (0, times[-1]), y, 'DOP853', times, rtol=1e-12,
                             atol=1e-12, args=(robot, twin.gains, target, profile[segment]))
        reference.append(solution.y.T.reshape(steps, 4, 2))
        y = solution.y[:, -1]
    reference = np.concatenate(reference)
    assert np.ptp(reference[:, 1] - reference[:, 0]) > 1e-3        # it moved and rang
    np.testing.assert_allclose(ours[:, :2], reference[:, :2], rtol=0, atol=1e-9)     # [rad]
    np.testing.assert_allclose(ours[:, 2:], reference[:, 2:], rtol=0, atol=1e-7)     # [rad/s]


# -- the physics targets, on the CRB 15000 URDF and the Panda --------------------------------

@pytest.mark.parametrize('arm', ARMS)
def test_without_controller_or_damping_the_energy_is_kept_for_ten_seconds(arm):
    make, pose = ARMS[arm]
    twin = build(make(joint_damping=[0.0] * len(pose), back_emf_constant=0.0), controller=False)
    x = twin.rest_state(pose)
    x[1] = x[0]                  # springs slack and no motor torque: the arm falls and swings
    states = run(twin, x, 10000, lambda k: np.zeros(len(pose)), twin.substeps(pose, DT))
    energy = np.array([twin.energy(s) for s in states[::20]])
    kinetic = max(0.5 * s[2] @ twin.description.mass_matrix(s[0]) @ s[2] for s in states[::20])
    assert kinetic > 1.0                                                     # [J]: it moved
    assert np.abs(energy - twin.energy(x)).max() / kinetic < 1e-6


@pytest.mark.parametrize('arm', ARMS)
def test_at_rest_the_deflection_is_the_static_one_under_gravity(arm):
    make, pose = ARMS[arm]
    twin = build(make())
    twin.hold(pose)
    x = twin.rest_state(pose)
    x[1] = x[0]                                     # released with slack springs: it settles
    final = run(twin, x, 10000, lambda k: np.zeros(len(pose)), twin.substeps(pose, DT))[-1]
    q, theta = final[0], final[1]
    gravity = twin.description.gravity_torque(q)
    assert np.abs(gravity).max() > 1.0
    np.testing.assert_allclose(theta - q, gravity / twin.robot.joint_stiffness, rtol=1e-6,
                               atol=1e-9 * np.abs(gravity / twin.robot.joint_stiffness).max())
    np.testing.assert_allclose(q, pose, atol=1e-8)               # and held where it was told


def ringdown_check(twin, pose, steps=2000):
    """Return (predicted, measured) natural frequencies [Hz] of the lightly damped modes."""
    twin.hold(pose)
    kick = np.full(twin.n_joints, 5.0)
    states = run(twin, twin.rest_state(pose), steps + 100,
                 lambda k: kick if k < 100 else 0 * kick, twin.substeps(pose, DT))
    links = states[100:, 0]
    poles = esprit((links - links.mean(0)) * 1e3, 4 * twin.n_joints - 2)
    frequencies, ratios = twin.modes(pose)
    light = frequencies[ratios < 0.2]
    measured = np.abs(poles) / (2 * np.pi)
    return light, np.array([measured[np.argmin(np.abs(measured - f))] for f in light])


def test_a_ringdown_rings_at_the_poses_linearised_modes_on_the_crb15000():
    twin = build(crb_values())
    inertia = twin.description.moment_of_inertia(CRB_POSES)[:, 0]
    assert inertia.max() / inertia.min() >= 3.0
    for pose in CRB_POSES:
        predicted, measured = ringdown_check(twin, pose)
        assert predicted.size >= 2
        np.testing.assert_allclose(measured, predicted, rtol=0.01)


def test_a_ringdown_rings_at_the_linearised_modes_on_a_seven_joint_arm():
    twin = build(panda_values())
    predicted, measured = ringdown_check(twin, np.array(PANDA_POSE))
    assert predicted.size >= 2
    np.testing.assert_allclose(measured, predicted, rtol=0.01)


# -- the controller -------------------------------------------------------------------------

@pytest.mark.parametrize('arm', ARMS)
def test_the_controller_holds_a_pose_and_goes_to_a_new_one(arm):
    make, pose = ARMS[arm]
    twin = twin_of(make(), ArmDescription.from_urdf(make()['robot_description'],
                                                    make()['joint_names']))
    n = len(pose)
    np.testing.assert_array_equal(twin.target, make()['initial_position'])
    held = run(twin, twin.rest_state(pose), 500, lambda k: np.zeros(n), 2)
    np.testing.assert_allclose(held[:, 0], np.broadcast_to(pose, (500, n)), atol=1e-12)
    moved = pose + np.linspace(0.2, -0.2, n)
    twin.hold(moved)
    states = run(twin, held[-1], 8000, lambda k: np.zeros(n), twin.substeps(pose, DT))
    assert np.abs(states[100, 0] - pose).max() > 1e-3                     # it moves
    np.testing.assert_allclose(states[-1, 0], moved, atol=1e-6)           # and gets there
    np.testing.assert_allclose(states[-1, 1] - states[-1, 0],
                               twin.static_deflection(moved), atol=1e-6)


def test_the_controller_tracks_a_moving_target():
    twin = build(crb_values())
    pose = CRB_POSES[1]
    x = twin.rest_state(pose)
    lag = []
    for k in range(3000):
        target = pose + 0.3 * np.sin(2 * np.pi * 0.2 * k * DT) * np.ones(6)
        twin.hold(target)
        x = twin.step(x, np.zeros(6), DT, 3)
        lag.append(np.abs(x[0] - target).max())
    # a 0.2 Hz sine of 0.3 rad followed within a fifth of it (PD: a lag, no feed-forward)
    assert max(lag) < 0.2 * 0.3 and max(lag[-1000:]) <= max(lag[:2000])


def test_the_voltage_saturates_at_the_armature_limit_and_is_reported():
    twin = build(crb_values(armature_voltage_max=60.0))
    pose = CRB_POSES[1]
    twin.hold(pose)
    x = twin.rest_state(pose)
    volts, saturated = twin.applied_voltage(x, np.zeros(6))
    assert not saturated.any()
    np.testing.assert_allclose(volts * twin.torque_per_volt,
                               twin.description.gravity_torque(pose), atol=1e-9)
    twin.hold(pose + 0.5)                      # far away: the PD asks more than 60 V
    volts, saturated = twin.applied_voltage(x, np.zeros(6))
    assert saturated[:3].all() and np.abs(volts).max() == 60.0
    twin.hold(pose - 0.5)                      # and the other way
    below, saturated = twin.applied_voltage(x, np.zeros(6))
    assert saturated[:3].all() and below.min() == -60.0
    twin.hold(pose + 0.5)
    rates = twin.rates(x, np.zeros(6))
    np.testing.assert_allclose(rates[3, :3] * twin.robot.motor_side_inertia[:3],
                               twin.torque_per_volt[:3] * volts[:3]
                               - twin.robot.joint_stiffness[:3] * (x[1, :3] - x[0, :3]))


# -- what cannot hold itself ------------------------------------------------------------------

def test_the_papers_stiffnesses_cannot_hold_the_urdf_arm_and_say_so():
    paper = read_params_file(CONFIG / 'crb15000.yaml')
    values = crb_values(joint_stiffness=paper['joint_stiffness'],
                        motor_side_inertia=paper['motor_side_inertia'])
    description = ArmDescription.from_urdf(values['robot_description'])
    with pytest.raises(ParameterError) as error:
        twin_of(values, description)
    assert error.value.name == 'joint_stiffness'
    # g_3(0) = -27.73 N m (test_config_urdf's figure) over the paper's S_3 = 0.0310 N m/rad
    assert 'joint_3 would sag -893.7 rad' in str(error.value)
    assert str(error.value).endswith('(S^-1 g(q); at most 0.25); config/crb15000_urdf.yaml has '
                                     'stiffnesses that hold the CRB 15000 URDF')


def test_the_papers_24_volts_cannot_hold_it_and_a_payload_too_heavy_is_named():
    values = crb_values(armature_voltage_max=24.0)
    description = ArmDescription.from_urdf(values['robot_description'])
    # -27.73 N m over b_3 = 0.988 * 0.94 * 0.11 N m/A * 89.29 / 12 ohm = 0.760 N m/V
    with pytest.raises(ParameterError, match=r'joint_3 needs -36.4\d V .* beyond 24 V') as error:
        twin_of(values, description)
    assert error.value.name == 'armature_voltage_max'
    heavy = description.with_payload(Payload(200.0, (0.0, 0.0, 0.1)))
    with pytest.raises(ParameterError, match='200 kg on tool0 cannot be held') as error:
        twin_of(crb_values(payload_attached=True, payload_mass=200.0), heavy)
    assert error.value.name == 'payload_mass'
    assert twin_of(crb_values(), description.with_payload(Payload(5.0))).target is not None


def test_gains_too_weak_for_gravity_are_refused():
    values = panda_values(position_gain=[1.0] * 7, velocity_gain=[1.0] * 7)
    description = ArmDescription.from_urdf(values['robot_description'], values['joint_names'])
    with pytest.raises(ParameterError, match='not stable .* gravity stiffness') as error:
        twin_of(values, description)
    assert error.value.name == 'position_gain'
    assert str(error.value).endswith('raise the position gains above the gravity stiffness dg/dq')


def test_a_urdf_without_inertials_is_no_twin():
    text = planar().replace('<mass value="2.0"/>', '<mass value="0"/>').replace(
        '<mass value="1.5"/>', '<mass value="0"/>')
    with pytest.raises(Exception, match='move no mass'):
        ArmDescription.from_urdf(text)


def test_a_continuous_joint_moves_as_the_revolute_one_does():
    # Pinocchio holds a continuous joint as (cos q, sin q): the twin's q is still the angle
    twins = []
    for second in ('revolute', 'continuous'):
        values = two_link_values()
        values['robot_description'] = planar(second)
        twins.append(build(values))
    pose = np.array([0.3, 0.5])
    revolute, continuous = twins
    for twin in twins:
        twin.hold(pose)
    x = revolute.rest_state(pose)
    x[1] = x[0]
    for name in ('mass_matrix', 'gravity_stiffness', 'potential_energy'):
        np.testing.assert_allclose(getattr(continuous.description, name)(pose),
                                   getattr(revolute.description, name)(pose), rtol=1e-12)
    np.testing.assert_allclose(continuous.energy(x), revolute.energy(x), rtol=1e-12)
    np.testing.assert_allclose(continuous.linearization(pose), revolute.linearization(pose),
                               rtol=1e-12, atol=1e-12)
    ours = run(continuous, x, 200, lambda k: np.array([1.0, -1.0]), 2)
    theirs = run(revolute, x, 200, lambda k: np.array([1.0, -1.0]), 2)
    assert np.ptp(theirs[:, 0]) > 1e-3
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-12)


def test_the_sensors_read_the_links_the_motors_and_the_springs_torque():
    twin = build(crb_values())
    pose = CRB_POSES[1]
    x = twin.rest_state(pose) + np.array([[0.01], [0.02], [0.3], [0.4]]) * np.arange(1, 7)
    volts = np.linspace(-5.0, 5.0, 6)
    out = twin.outputs(x, volts)
    np.testing.assert_array_equal(out.link_position, x[0])
    np.testing.assert_array_equal(out.link_velocity, x[2])
    np.testing.assert_array_equal(out.motor_position, x[1])
    np.testing.assert_array_equal(out.motor_velocity, x[3])
    stiffness = np.array(crb_values()['joint_stiffness'])
    np.testing.assert_allclose(out.spring_torque, stiffness * (x[1] - x[0]), rtol=1e-15)
    # the motor model of dynamics.py: b V - k_e theta_dot, b = eta_m eta_g Kt ig / Ra
    values = crb_values()
    b = (values['motor_efficiency'] * values['gearbox_efficiency'] * values['torque_constant']
         * np.array(values['gear_ratio']) / values['armature_resistance'])
    k_e = b * np.array(values['gear_ratio']) * values['back_emf_constant']
    np.testing.assert_allclose(out.motor_torque, b * volts - k_e * x[3], rtol=1e-12)
    # at rest the spring holds the link up: ros2_control's effort, g(q)
    rest = twin.outputs(twin.rest_state(pose), np.zeros(6))
    np.testing.assert_allclose(rest.spring_torque, twin.description.gravity_torque(pose),
                               rtol=1e-12, atol=1e-12)


def test_without_the_controller_the_profile_alone_drives_and_nothing_is_held():
    values = crb_values(joint_controller=False)
    twin = twin_of(values, ArmDescription.from_urdf(values['robot_description']))
    assert twin.gains is None and twin.target is None
    x = twin.rest_state(CRB_POSES[1])
    volts, saturated = twin.applied_voltage(x, np.full(6, 300.0))
    np.testing.assert_array_equal(volts, 300.0)          # at the limit is not past it
    assert not saturated.any()
    volts, saturated = twin.applied_voltage(x, np.full(6, -301.0))
    np.testing.assert_array_equal(volts, -300.0)
    assert saturated.all()
    before = twin.rates(x, np.full(6, 3.0))
    twin.hold(CRB_POSES[0])                        # a target without a controller: no effect
    np.testing.assert_array_equal(twin.rates(x, np.full(6, 3.0)), before)
    # with gains and no target given, the controller holds q = 0
    held = build(crb_values())
    np.testing.assert_array_equal(held.target, np.zeros(6))
    np.testing.assert_allclose(held.rates(held.rest_state(np.zeros(6)), np.zeros(6)), 0.0,
                               atol=1e-9)


def test_the_limits_are_refused_past_them_not_at_them():
    values = crb_values()
    description = ArmDescription.from_urdf(values['robot_description'])
    pose = np.array(values['initial_position'])
    gravity = description.gravity_torque(pose)
    # S = 4 |g|: a sag of exactly 0.25 rad (a power of two: no rounding) on the loaded joints
    stiffness = np.where(np.abs(gravity) > 1e-9, 4.0 * np.abs(gravity), values['joint_stiffness'])
    try:
        twin_of(dict(values, joint_stiffness=stiffness.tolist()), description)
    except ParameterError as error:
        assert error.name != 'joint_stiffness', error
    twin = build(values)
    limit = np.abs(gravity / twin.torque_per_volt).max()           # exactly what holds it
    twin_of(dict(values, armature_voltage_max=float(limit)), description)
    with pytest.raises(ParameterError, match='armature_voltage_max'):
        twin_of(dict(values, armature_voltage_max=float(limit) * (1 - 1e-12)), description)


def horizontal_values(**changes):
    """Return a 2-link arm turning about z (gravity moves nothing), its springs very soft."""
    from bench.urdf_arms import joint, link, robot
    text = robot(link('base'), link('l1', 2.0, (0.5, 0, 0)), link('l2', 1.5, (0.4, 0, 0)),
                 joint('j1', 'base', 'l1'), joint('j2', 'l1', 'l2', xyz=(1.0, 0, 0)))
    values = dict(two_link_values(), robot_description=text, joint_stiffness=[5e-5, 5e-5],
                  joint_damping=[0.0, 0.0], back_emf_constant=0.0)
    return dict(values, **changes)


def test_modes_are_the_oscillating_pairs_however_slow():
    twin = build(horizontal_values(), controller=False)
    pose = np.array([0.2, 0.4])
    frequencies, ratios = twin.modes(pose)
    poles = np.linalg.eigvals(twin.linearization(pose))
    # the springs' two pairs: not the rigid double 0 that rounding splits (+/-2e-10 i)
    assert len(frequencies) == (poles.imag > 1e-12).sum() - 1 == 2
    assert frequencies.max() * 2 * np.pi < 1.0                       # below 1 rad/s
    np.testing.assert_allclose(ratios, 0.0, atol=1e-9)              # undamped
    assert np.all(frequencies > 0) and frequencies.min() > 1e-3
    # stiff springs: the rigid double 0 splits by 1.2e-6 i against 188 1/s, still no mode
    stiff = build(horizontal_values(joint_stiffness=[1000.0, 500.0]), controller=False)
    assert len(stiff.modes(pose)[0]) == 2
    stiff.check_holds(pose)                 # nor a growth: nothing sags, nothing grows
    # overdamped: no mode at all
    damped = build(horizontal_values(joint_stiffness=[1000.0, 500.0],
                                     joint_damping=[1e4, 1e4]), controller=False)
    assert len(damped.modes(pose)[0]) == 0


def test_substeps_follow_the_fastest_pole_oscillating_or_real():
    slow = build(horizontal_values(), controller=False)
    pose = np.array([0.2, 0.4])
    poles = np.abs(np.linalg.eigvals(slow.linearization(pose)))
    assert slow.substeps(pose, DT) == 1
    # |lambda| 1.5 dt / 0.05 for the slow pair over 10 s samples
    assert slow.substeps(pose, 10.0) == int(np.ceil(poles.max() * 1.5 * 10.0 / 0.05))
    # a damper that overwhelms joint_6's link (0.002 kg m^2): a fast real pole sets the step
    stiff = build(crb_values(joint_damping=[0.043, 0.019, 0.22, 0.0176, 0.7696, 100.0]))
    poles = np.linalg.eigvals(stiff.linearization(CRB_POSES[1]))
    real = np.abs(poles[poles.imag == 0]).max()
    oscillating = np.abs(poles[poles.imag != 0]).max()
    assert real / 0.5 > oscillating / 0.05
    assert stiff.substeps(CRB_POSES[1], DT) == int(np.ceil(real * 1.5 * DT / 0.5))
    # every pole real (but the rigid 0's rounding): no oscillating one to take the maximum of
    damped = build(horizontal_values(joint_stiffness=[1000.0, 500.0],
                                     joint_damping=[1e4, 1e4]), controller=False)
    poles = np.abs(np.linalg.eigvals(damped.linearization(pose)))
    assert damped.substeps(pose, DT) == int(np.ceil(poles.max() * 1.5 * DT / 0.5))


def test_given_gains_are_used_as_given_and_zeros_replaced():
    robot = RobotParams.from_values(crb_values())
    given = automatic_gains(robot, np.full(6, 5.0), np.full(6, 0.5))
    np.testing.assert_array_equal(given.position, 5.0)
    np.testing.assert_array_equal(given.velocity, 0.5)
    automatic = automatic_gains(robot, np.zeros(6), np.zeros(6))
    stiffness = np.array(crb_values()['joint_stiffness'])
    inertia = np.array(crb_values()['motor_side_inertia'])
    np.testing.assert_array_equal(automatic.position, stiffness)
    np.testing.assert_allclose(automatic.velocity, 1.4 * np.sqrt(stiffness * inertia),
                               rtol=1e-15)
    twin = build(crb_values())
    twin.hold([0, 0, 0, 0, 0, 0])                    # whole numbers: the target is of floats
    assert twin.target.dtype == float


def test_the_results_follow_joint_names_order():
    values = two_link_values()
    forward = ArmDescription.from_urdf(values['robot_description'], ['j1', 'j2'])
    backward = ArmDescription.from_urdf(values['robot_description'], ['j2', 'j1'])
    pose = np.array([0.3, 0.5])
    swap = np.array([1, 0])
    np.testing.assert_allclose(backward.mass_matrix(pose[swap]),
                               forward.mass_matrix(pose)[np.ix_(swap, swap)], rtol=1e-14)
    np.testing.assert_allclose(backward.gravity_stiffness(pose[swap]),
                               forward.gravity_stiffness(pose)[np.ix_(swap, swap)], rtol=1e-14)
    torque = np.array([1.0, -2.0])
    np.testing.assert_allclose(backward.forward_dynamics(pose[swap], 0 * pose, torque[swap]),
                               forward.forward_dynamics(pose, 0 * pose, torque)[swap],
                               rtol=1e-12)
