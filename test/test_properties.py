"""Property tests of the core: any input gives a sane answer or one clear error."""

from crb_stability.fuzzy import stability_index, StabilityClassifier, TERMS
from crb_stability.model import FlexibleJointArm
from crb_stability.params import (load_robot_params, ParameterError, read_params_file, ROBOT_SPECS,
                                  RobotParams, SIM_SPECS, validate)
from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
import pytest

CLASSIFIER = StabilityClassifier.default()
DEFAULTS = read_params_file(None)
ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True)
FLOAT_ARRAYS = st.lists(ANY_FLOAT, min_size=1, max_size=8)


@settings(max_examples=300, deadline=None)
@given(FLOAT_ARRAYS, FLOAT_ARRAYS, FLOAT_ARRAYS)
def test_score_grade_and_index_are_sane_for_any_floats(acc, mi, deflection):
    size = min(len(acc), len(mi), len(deflection))
    result = CLASSIFIER.evaluate(acc[:size], mi[:size], deflection[:size])
    assert np.all(np.isfinite(result.score))
    assert np.all((result.score >= 0.0) & (result.score <= 1.0))
    assert set(result.grade.tolist()) <= set(TERMS)
    assert np.all(np.isfinite(result.index)) and np.all(result.index >= 0.0)


@settings(max_examples=300, deadline=None)
@given(ANY_FLOAT, ANY_FLOAT, ANY_FLOAT)
def test_index_is_never_nan(acc, mi, deflection):
    assert np.isfinite(stability_index(acc, mi, deflection))


@settings(max_examples=200, deadline=None)
@given(st.floats(0.0, 1500.0), st.floats(0.0, 60.0), st.floats(0.0, 0.05),
       st.floats(0.0, 1500.0))
def test_more_acceleration_never_lowers_the_crisp_index(acc, mi, deflection, more):
    low, high = sorted((acc, more))
    assert stability_index(low, mi, deflection) <= stability_index(high, mi, deflection)


POSITIVE = st.floats(1e-3, 1e3)


@st.composite
def robots(draw):
    """Draw one-joint robots anywhere inside the parameter ranges (moderate magnitudes)."""
    values = dict(DEFAULTS)
    values.update(
        joint_names=['j'], link_length=[draw(POSITIVE)], link_mass=[draw(POSITIVE)],
        link_inner_diameter=[0.01], link_outer_diameter=[0.02],
        joint_stiffness=[draw(POSITIVE)], joint_damping=[draw(st.floats(0.0, 1e3))],
        inertia_without_payload=[draw(POSITIVE)], inertia_at_capacity=[draw(POSITIVE)],
        payload_attached=draw(st.booleans()), motor_side_inertia=[draw(POSITIVE)],
        gear_ratio=[draw(st.floats(1e-2, 1e3))],
        gearbox_efficiency=draw(st.floats(1e-3, 1.0)), motor_efficiency=draw(
            st.floats(1e-3, 1.0)), armature_resistance=draw(POSITIVE),
        torque_constant=draw(st.floats(1e-3, 10.0)), back_emf_constant=draw(
            st.floats(0.0, 10.0)), position_lower_limit=[-1.0], position_upper_limit=[1.0],
        velocity_limit=[1.0])
    return RobotParams.from_values(values)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(robots(), st.floats(1e-5, 10.0),
       st.lists(st.floats(-24.0, 24.0), min_size=1, max_size=50))
def test_simulator_never_produces_nan(robot, dt, voltages):
    states = FlexibleJointArm(robot).simulate(np.array(voltages)[:, None], dt)
    assert np.all(np.isfinite(states))


def _mutations():
    # Integers beyond float's range too: YAML reads any length of digits as an int.
    numbers = st.one_of(ANY_FLOAT, st.integers(-10, 10), st.sampled_from([10 ** 400, -10 ** 400]),
                        st.text(max_size=3), st.booleans(), st.none())
    return st.one_of(numbers, st.lists(numbers, max_size=8))


#: Parameters whose error may name another one: relations between two, and the joint count.
RELATED = {'link_outer_diameter': {'link_inner_diameter'},
           'position_upper_limit': {'position_lower_limit'},
           'joint_names': {s.name for s in ROBOT_SPECS + SIM_SPECS if s.kind == 'joint_array'}}


@settings(max_examples=400, deadline=None)
@given(st.sampled_from([s.name for s in ROBOT_SPECS + SIM_SPECS]), _mutations())
def test_parameter_loading_gives_valid_values_or_one_clear_error(name, value):
    values = dict(DEFAULTS)
    values[name] = value
    try:
        checked = validate(values, ROBOT_SPECS + SIM_SPECS)
        robot = RobotParams.from_values(checked)
    except ParameterError as err:
        # The error names the parameter that was broken (or the one it must agree with) and
        # says what is expected of it.
        assert err.name == name or err.name in RELATED.get(name, ()), (name, str(err))
        assert str(err).startswith(f"invalid parameter '{err.name}': ")
        assert 'expected' in str(err) or 'must' in str(err)
        return
    # Accepted: then it is usable (the model simulates to finite states at full voltage, as
    # sim_node's 100 Hz and 1 kHz steps), and every array has one value per joint.
    assert all(np.all(np.isfinite(getattr(robot, s.name))) for s in ROBOT_SPECS
               if s.kind == 'joint_array')
    arm = FlexibleJointArm(robot)
    assert np.all(np.isfinite(arm.A)) and np.all(np.isfinite(arm.B)), (name, value)
    if np.all(robot.joint_damping >= 0):     # with energy injected (Ct < 0) states may grow
        for dt in (0.01, 0.001):
            voltages = np.full((3, robot.n_joints), robot.armature_voltage_max)
            assert np.all(np.isfinite(arm.simulate(voltages, dt))), (name, value, dt)


def test_default_parameters_load():
    assert load_robot_params().n_joints == 6


@pytest.mark.parametrize('name', ['joint_names', 'link_mass', 'rate_hz', 'voltage_profile'])
def test_missing_parameter_is_one_clear_error(name):
    values = dict(DEFAULTS)
    del values[name]
    with pytest.raises(ParameterError, match=name):
        validate(values, ROBOT_SPECS + SIM_SPECS)
