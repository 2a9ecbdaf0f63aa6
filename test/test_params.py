"""Parameters: the shipped file against the paper's tables, and validation of bad values."""

import math
from pathlib import Path
import sys

from crb_stability.params import (ARM_SPECS, defaults_for, load_robot_params, MONITOR_SPECS,
                                  ParameterError, ParamSpec, read_params_file, read_params_files,
                                  resolve, ROBOT_SPECS, RobotParams, select_joints, SIM_SPECS,
                                  validate)
import numpy as np
import pytest
import yaml

# Transcribed from Mustary et al. 2023, independently of config/crb15000.yaml.
TABLE1_LENGTH = [0.265, 0.444, 0.110, 0.470, 0.101, 0.08]
TABLE1_MASS = [4.21, 6.76, 1.67, 7.2, 1.2, 0.96]
TABLE1_INNER = [0.103, 0.0985, 0.0985, 0.0985, 0.074, 0.074]
TABLE1_OUTER = [0.135, 0.130, 0.130, 0.130, 0.105, 0.105]
TABLE2_STIFFNESS = [0.0533933, 0.0624217, 0.0310255, 0.0644157357, 0.0163124297, 0.0145902]
TABLE2_DAMPING = [0.043, 0.019, 0.220, 0.0176, 0.7696, 0.6499]
TABLE5_AT_CAPACITY = [2.6608, 21.322, 0.5051, 57.2572, 0.5998, 0.0061]
TABLE5_WITHOUT = [0.0151738, 0.0224789, 0.0055532, 0.02394, 0.002475, 0.00198012]
DATASHEET_SPEED_DEG_S = [125, 125, 140, 200, 200, 200]


def default_values():
    return read_params_file(None)


def test_default_file_carries_the_paper_values():
    robot = load_robot_params()
    assert robot.joint_names == tuple(f'joint_{i}' for i in range(1, 7))
    np.testing.assert_array_equal(robot.link_length, TABLE1_LENGTH)
    np.testing.assert_array_equal(robot.link_mass, TABLE1_MASS)
    np.testing.assert_array_equal(robot.link_inner_diameter, TABLE1_INNER)
    np.testing.assert_array_equal(robot.link_outer_diameter, TABLE1_OUTER)
    np.testing.assert_array_equal(robot.joint_stiffness, TABLE2_STIFFNESS)
    np.testing.assert_array_equal(robot.joint_damping, TABLE2_DAMPING)
    np.testing.assert_array_equal(robot.inertia_at_capacity, TABLE5_AT_CAPACITY)
    np.testing.assert_array_equal(robot.inertia_without_payload, TABLE5_WITHOUT)
    assert (robot.armature_voltage_max, robot.gearbox_efficiency, robot.motor_efficiency,
            robot.armature_resistance, robot.torque_constant,
            robot.back_emf_constant) == (24.0, 0.94, 0.988, 12.0, 0.11, 0.11)


def test_hollow_cylinder_inertia_reproduces_table5_without_capacity():
    robot = load_robot_params()
    inertia = robot.hollow_cylinder_inertia()
    for computed, printed in zip(inertia, TABLE5_WITHOUT):
        digits = 4 - 1 - math.floor(math.log10(abs(printed)))
        assert round(computed, digits) == round(printed, digits)


def test_gear_ratio_assumption_gives_datasheet_no_load_speed():
    robot = load_robot_params()
    no_load_speed = robot.armature_voltage_max / (robot.gear_ratio * robot.back_emf_constant)
    np.testing.assert_allclose(no_load_speed, np.radians(DATASHEET_SPEED_DEG_S), rtol=1e-6)
    np.testing.assert_allclose(robot.velocity_limit, np.radians(DATASHEET_SPEED_DEG_S),
                               rtol=1e-8)
    np.testing.assert_allclose(robot.position_lower_limit,
                               np.radians([-180, -180, -225, -180, -180, -180]), rtol=1e-8)
    np.testing.assert_allclose(robot.position_upper_limit,
                               np.radians([180, 180, 85, 180, 180, 180]), rtol=1e-8)


def test_payload_selects_the_table5_column():
    values = default_values()
    assert not RobotParams.from_values(values).payload_attached
    np.testing.assert_array_equal(RobotParams.from_values(values).arm_inertia, TABLE5_WITHOUT)
    values['payload_attached'] = True
    np.testing.assert_array_equal(RobotParams.from_values(values).arm_inertia,
                                  TABLE5_AT_CAPACITY)


@pytest.mark.parametrize('name, value', [
    ('link_mass', [4.21, 6.76, 1.67]),                        # wrong length
    ('link_mass', [4.21, 6.76, 1.67, 7.2, 1.2, 0.0]),         # non-positive
    ('joint_stiffness', [0.05, -0.06, 0.03, 0.06, 0.016, 0.014]),
    ('inertia_at_capacity', [2.6, 21.3, 0.5, 57.2, 0.5, float('nan')]),
    ('motor_side_inertia', [0.01, 0.02, 0.005, 0.02, float('inf'), 0.002]),
    ('armature_resistance', 0.0),
    ('gearbox_efficiency', 0.0),
    ('motor_efficiency', 98.8),                                # the paper's percentage
    ('motor_efficiency', float('nan')),
    ('armature_voltage_max', 'twenty-four'),
    ('joint_names', ['a', 'a', 'b', 'c', 'd', 'e']),          # duplicate
    ('joint_names', []),
    ('payload_attached', 'yes'),
    ('link_inner_diameter', [0.2, 0.0985, 0.0985, 0.0985, 0.074, 0.074]),   # inner > outer
])
def test_invalid_robot_values_name_the_parameter(name, value):
    values = default_values()
    values[name] = value
    with pytest.raises(ParameterError) as caught:
        RobotParams.from_values(values)
    assert caught.value.name == name
    assert name in str(caught.value)


@pytest.mark.parametrize('name, value', [
    ('rate_hz', 0.0), ('rate_hz', -5), ('sensor_noise_std', -1e-3),
    ('voltage_profile', 'square'), ('voltage_amplitude', [1.0, 2.0]),
    ('noise_seed', 1.5), ('command_timeout', float('inf')),
])
def test_invalid_sim_values_name_the_parameter(name, value):
    values = default_values()
    values[name] = value
    with pytest.raises(ParameterError, match=name):
        validate(values, ROBOT_SPECS + SIM_SPECS)


@pytest.mark.parametrize('spec, expected', [
    (ParamSpec('p', 'string', '', '', choices=('sine', 'chirp')), 'one of sine, chirp'),
    (ParamSpec('p', 'string', '', ''), 'a string'),
    (ParamSpec('p', 'string_array', '', ''), 'a non-empty list of distinct, non-empty strings'),
    (ParamSpec('p', 'bool', '', ''), 'true or false'),
    (ParamSpec('p', 'float', 's', ''), 'a finite number [s]'),
    (ParamSpec('p', 'float', '', '', low=-1.5), 'a finite number, >= -1.5'),
    (ParamSpec('p', 'float', 'Hz', '', low=0.0, low_open=True, high=1e4),
     'a finite number [Hz], > 0 and <= 10000'),
    (ParamSpec('p', 'float', 'Hz', '', low=0.0, high=1e4, nonzero_low=1e-3),
     'a finite number [Hz], 0 or >= 0.001 and <= 10000'),
    (ParamSpec('p', 'int', '', '', high=10), 'an integer, <= 10'),
    (ParamSpec('p', 'joint_array', 'm', '', low=0.0, low_open=True),
     'a list of finite numbers, one per joint (as joint_names) [m], each > 0'),
    (ParamSpec('p', 'joint_array', '', ''), 'a list of finite numbers, one per joint (as '
     'joint_names)'),
    (ParamSpec('p', 'float_array', '', '', high=2.0), 'a non-empty list of finite numbers, '
     'each <= 2'),
])
def test_every_kind_of_parameter_says_what_it_expects(spec, expected):
    assert spec.expected() == expected


@pytest.mark.parametrize('name, unit', [
    ('link_length', 'm'), ('joint_stiffness', 'N m/rad'), ('inertia_without_payload', 'kg m^2'),
    ('inertia_at_capacity', 'kg m^2'), ('motor_side_inertia', 'kg m^2'), ('gear_ratio', ''),
    ('link_mass', 'kg'), ('link_inner_diameter', 'm'), ('link_outer_diameter', 'm'),
    ('velocity_limit', 'rad/s')])
def test_positive_joint_arrays_refuse_zero_and_name_their_unit(name, unit):
    spec = next(s for s in ROBOT_SPECS if s.name == name)
    assert spec.expected() == ('a list of finite numbers, one per joint (as joint_names)'
                               + (f' [{unit}]' if unit else '') + ', each >= 1e-12 and <= 1e+12')
    values = default_values()
    values[name] = [0.0] + list(values[name][1:])
    with pytest.raises(ParameterError) as caught:
        RobotParams.from_values(values)
    assert caught.value.name == name


#: Every magnitude the model divides or multiplies by, with its bounds [SI] (README).
MAGNITUDES = [(name, 1e-12, 1e12, {}) for name in (
    'link_length', 'joint_stiffness', 'inertia_without_payload', 'inertia_at_capacity',
    'motor_side_inertia', 'gear_ratio', 'link_mass', 'velocity_limit')] + [
    # The inner diameter must stay below the outer one: each is tested at one end only.
    ('link_outer_diameter', None, 1e12, {}), ('link_inner_diameter', 1e-12, None, {}),
    ('joint_damping', -1e12, 1e12, {}), ('armature_resistance', 1e-12, 1e6, {}),
    ('torque_constant', 1e-12, 1e3, {})]


@pytest.mark.parametrize('name, low, high, others', MAGNITUDES)
def test_magnitudes_the_model_cannot_hold_are_refused_at_the_bounds(name, low, high, others):
    # Outside them the model's matrices overflowed (joint_stiffness 1e200 simulated to NaN);
    # at them it simulates to finite states at full voltage, at 100 Hz and 1 kHz.
    from crb_stability.model import FlexibleJointArm
    values = dict(default_values(), **others)
    joint = name not in ('armature_resistance', 'torque_constant')
    bounds = [bound for bound in (low, high) if bound is not None]
    outside = ([low - abs(low) * 0.5] if low is not None else []) + (
        [high * 1.5] if high is not None else [])
    for value in bounds + outside:
        values[name] = [value] * 6 if joint else value
        if value in outside:
            with pytest.raises(ParameterError) as caught:
                RobotParams.from_values(values)
            assert caught.value.name == name
            continue
        robot = RobotParams.from_values(values)
        arm = FlexibleJointArm(robot)
        if value >= 0:                       # negative damping injects energy: states grow
            for dt in (0.01, 0.001):
                states = arm.simulate(np.full((3, 6), robot.armature_voltage_max), dt)
                assert np.all(np.isfinite(states)), (name, value, dt)
        assert np.all(np.isfinite(arm.A)) and np.all(np.isfinite(arm.B)), (name, value)


def test_the_largest_integer_a_float_holds_is_a_number_and_a_larger_one_is_not():
    # YAML reads any length of digits as an int; an unbounded float parameter takes any that
    # converts to a finite float.
    spec = ParamSpec('p', 'float', '', '')
    largest = int(sys.float_info.max)
    assert validate({'p': largest}, (spec,)) == {'p': sys.float_info.max}
    with pytest.raises(ParameterError, match='got an integer beyond the range of a float'):
        validate({'p': largest * 2}, (spec,))


LENGTH = ('a list of finite numbers, one per joint (as joint_names) [m], '
          'each >= 1e-12 and <= 1e+12')


@pytest.mark.parametrize('name, value, message', [
    ('payload_attached', 'yes', "got 'yes'; expected true or false"),
    ('voltage_profile', 'square', "got 'square'; expected one of constant, step, sine, chirp, "
                                  'stop_and_go'),
    ('robot_model', 5, 'got 5; expected a string'),
    ('joint_names', [1, 2, 3, 4, 5, 6], 'got [1, 2, 3, 4, 5, 6]; expected a non-empty list of '
     'distinct, non-empty strings'),
    ('rate_hz', True, 'got True; expected a finite number [Hz], >= 0.001 and <= 10000'),
    ('noise_seed', 1.5, 'got 1.5; expected an integer, >= -1 and <= 2.14748e+09'),
    ('noise_seed', '7', "got '7'; expected an integer, >= -1 and <= 2.14748e+09"),
    ('noise_seed', float('inf'), 'got inf; expected an integer, >= -1 and <= 2.14748e+09'),
    ('noise_seed', float('nan'), 'got nan; expected an integer, >= -1 and <= 2.14748e+09'),
    ('rate_hz', 10 ** 400, 'got an integer beyond the range of a float; expected a finite '
     'number [Hz], >= 0.001 and <= 10000'),
    ('link_length', 'abc', f"got 'abc'; expected {LENGTH}"),
    ('link_length', 0.5, f'got 0.5; expected {LENGTH}'),
    ('link_length', [], f'got []; expected {LENGTH}'),
    ('link_length', [[0.1] * 6], f'got [[0.1, 0.1, 0.1, 0.1, 0.1, 0.1]]; expected {LENGTH}'),
    ('link_length', [True] * 6, f'got [True, True, True, True, True, True]; expected {LENGTH}'),
    ('link_length', ['a'] * 6, f"got ['a', 'a', 'a', 'a', 'a', 'a']; expected {LENGTH}"),
    ('link_length', [0.1] * 3, f'got 3 values for 6 joints; expected {LENGTH}'),
    ('link_length', [0.1] * 5 + [float('nan')],
     f'got non-finite value [0.1, 0.1, 0.1, 0.1, 0.1, nan]; expected {LENGTH}'),
    ('link_length', [0.1] * 5 + [0.0], f'got [0.1, 0.1, 0.1, 0.1, 0.1, 0.0]; expected {LENGTH}'),
])
def test_each_kind_of_bad_value_is_named_with_what_was_got(name, value, message):
    values = default_values()
    values[name] = value
    with pytest.raises(ParameterError) as caught:
        validate(values, ROBOT_SPECS + SIM_SPECS)
    assert str(caught.value) == f"invalid parameter '{name}': {message}"


def test_a_count_mismatch_is_said_in_good_english():
    spec = next(s for s in ROBOT_SPECS if s.name == 'link_length')
    with pytest.raises(ParameterError, match=r'got 7 values for 1 joint; expected'):
        validate({'joint_names': ['a'], 'link_length': [0.5] * 7}, [spec])
    with pytest.raises(ParameterError, match=r'got 1 value for 2 joints; expected'):
        validate({'joint_names': ['a', 'b'], 'link_length': [0.5]}, [spec])


def test_a_two_joint_array_out_of_range_is_shown_whole():
    spec = next(s for s in ROBOT_SPECS if s.name == 'link_length')
    with pytest.raises(ParameterError) as caught:
        validate({'joint_names': ['a', 'b'], 'link_length': [0.0, 1.0]}, [spec])
    assert str(caught.value) == ("invalid parameter 'link_length': got [0.0, 1.0]; "
                                 f'expected {LENGTH}')
    with pytest.raises(ParameterError) as caught:
        validate({'joint_names': ['a'], 'link_length': [0.0]}, [spec])
    assert str(caught.value) == f"invalid parameter 'link_length': got 0.0; expected {LENGTH}"


def test_validated_values_have_their_types_and_arrays_are_read_only():
    checked = validate(dict(default_values(), noise_seed=7, rate_hz=100), ROBOT_SPECS + SIM_SPECS)
    assert type(checked['noise_seed']) is int and type(checked['rate_hz']) is float
    assert checked['joint_names'] == tuple(default_values()['joint_names'])
    with pytest.raises(ValueError, match='read-only'):
        checked['link_length'][0] = 1.0


def test_the_packaged_file_is_found_in_the_ament_index_first(tmp_path, monkeypatch):
    import ament_index_python.packages as packages
    from crb_stability.params import default_params_path
    (tmp_path / 'config').mkdir()
    (tmp_path / 'config' / 'crb15000.yaml').write_text('/**: {ros__parameters: {}}\n')
    monkeypatch.setattr(packages, 'get_package_share_directory', lambda name: str(tmp_path))
    assert default_params_path() == tmp_path / 'config' / 'crb15000.yaml'

    def not_installed(name):
        raise packages.PackageNotFoundError(name)
    monkeypatch.setattr(packages, 'get_package_share_directory', not_installed)
    source = Path(__file__).resolve().parent.parent / 'config' / 'crb15000.yaml'
    assert default_params_path() == source
    monkeypatch.setattr('crb_stability.params.files.DEFAULT_PARAMS_FILE', 'missing.yaml')
    with pytest.raises(FileNotFoundError, match='^missing.yaml not found in the ament index nor '
                                                'at .*config/missing.yaml$'):
        default_params_path()


@pytest.mark.parametrize('name, value', [
    ('link_length', [10 ** 400] * 6), ('joint_names', ['j'] * 10 ** 6 + [1]),
    ('robot_model', 7.5), ('voltage_profile', 'x' * 10 ** 7), ('link_length', [1e-300] * 10 ** 6)])
def test_a_bad_value_is_quoted_in_a_bounded_excerpt_never_whole(name, value):
    # A million joint names were echoed whole: one 10.9 MB line on stderr.
    values = default_values()
    values[name] = value
    with pytest.raises(ParameterError) as caught:
        validate(values, ROBOT_SPECS + SIM_SPECS)
    got = caught.value.reason.split('; expected')[0]
    assert got.startswith('got ') and len(got) <= 4 + 80


@pytest.mark.parametrize('name, value, accepted', [
    ('stability_rate_hz', 0.0, True), ('stability_rate_hz', 1e-3, True),
    ('stability_rate_hz', 1e-300, False), ('stability_rate_hz', 9.9e-4, False),
    ('frozen_timeout', 0.0, True), ('frozen_timeout', 1e-300, False),
    ('stale_timeout', 1e-300, False), ('stale_timeout', 0.01, True),
    ('diagnostics_period', 1e-300, False), ('max_sample_gap', 1e-300, False),
    ('fuzzy.deflection.joint_scale', [1e-300] * 6, False),
    ('fuzzy.deflection.joint_scale', [1e300] * 6, False)])
def test_a_value_that_would_stop_a_timer_or_overflow_is_rejected(name, value, accepted):
    # stability_rate_hz 1e-300 exited monitor_node with an OverflowError; stale_timeout
    # 1e-300 made a watchdog of period 0 (1 500 arrays/s, 93 % CPU).
    from crb_stability.monitor import MONITOR_PARAMETERS
    values = resolve({name: value}, MONITOR_PARAMETERS) if accepted else None
    if not accepted:
        with pytest.raises(ParameterError, match=name):
            resolve({name: value}, MONITOR_PARAMETERS)
    else:
        assert values[name] == pytest.approx(value)


def test_an_invalid_value_error_says_what_was_got_and_what_is_expected():
    values = default_values()
    values['rate_hz'] = 0.0
    with pytest.raises(ParameterError) as caught:
        validate(values, ROBOT_SPECS + SIM_SPECS)
    assert str(caught.value) == ("invalid parameter 'rate_hz': got 0.0; expected a finite "
                                 'number [Hz], >= 0.001 and <= 10000')


def test_overrides_are_name_value_pairs_read_as_yaml(tmp_path):
    path = tmp_path / 'base.yaml'
    path.write_text('/**:\n  ros__parameters:\n    rate_hz: 100.0\n    robot_model: x\n')
    flat = read_params_files([path], overrides=['rate_hz:=250', 'robot_model:=a:=b',
                                                'joint_names:=[a, b]', 'voltage_profile:='])
    assert flat == {'rate_hz': 250, 'robot_model': 'a:=b', 'joint_names': ['a', 'b'],
                    'voltage_profile': ''}
    for bad in ('rate_hz', ':=250', 'rate_hz=250'):
        with pytest.raises(ParameterError) as caught:
            read_params_files([path], overrides=[bad])
        assert str(caught.value) == (f"invalid parameter '{bad}': expected NAME:=VALUE, as "
                                     'ros2 run -p takes it')
    with pytest.raises(ParameterError, match="invalid parameter 'rate_hz': value '\\[1' is "
                                             'not YAML'):
        read_params_files([path], overrides=['rate_hz:=[1'])


@pytest.mark.parametrize('name, other, message', [
    ('link_inner_diameter', 'link_outer_diameter',
     'must be smaller than link_outer_diameter for every joint'),
    ('position_lower_limit', 'position_upper_limit',
     'must be below position_upper_limit for every joint'),
])
def test_a_relation_between_two_arrays_is_checked_with_equality_refused(name, other, message):
    values = default_values()
    values[name] = [v - 1e-3 for v in values[other]]     # below on every joint: accepted
    RobotParams.from_values(values)
    values[name][3] = values[other][3]                  # equal on one joint: refused
    with pytest.raises(ParameterError) as caught:
        RobotParams.from_values(values)
    assert str(caught.value) == f"invalid parameter '{name}': {message}"


def test_defaults_follow_the_joint_names():
    packaged = default_values()
    same = defaults_for(ARM_SPECS + MONITOR_SPECS, packaged['joint_names'])
    assert same['joint_names'] == packaged['joint_names']
    assert same['link_length'] == packaged['link_length']
    other = defaults_for(ARM_SPECS + MONITOR_SPECS, ['a', 'b'])
    assert other['joint_names'] == ['a', 'b']
    assert other['link_length'] is None                 # the user's file must give it
    assert other['fuzzy.deflection.joint_scale'] == [1.0, 1.0]      # per_joint_default
    assert other['stale_timeout'] == packaged['stale_timeout']
    with pytest.raises(ParameterError) as caught:
        resolve({'joint_names': 'a b'}, ARM_SPECS + MONITOR_SPECS)
    assert str(caught.value) == ("invalid parameter 'joint_names': got 'a b'; expected a "
                                 'non-empty list of distinct, non-empty strings')


def test_efficiency_of_exactly_one_and_integer_rates_are_accepted():
    values = default_values()
    values.update(motor_efficiency=1, gearbox_efficiency=1.0, rate_hz=1000)
    checked = validate(values, ROBOT_SPECS + SIM_SPECS)
    assert checked['motor_efficiency'] == 1.0 and checked['rate_hz'] == 1000.0


def test_params_file_for_two_joints_and_node_section_override(tmp_path):
    two = select_joints(default_values(), [0, 1], ['shoulder', 'elbow'])
    document = {'/**': {'ros__parameters': two},
                'sim_node': {'ros__parameters': {'rate_hz': 250.0}}}
    path = tmp_path / 'two.yaml'
    path.write_text(yaml.safe_dump(document))
    robot = load_robot_params(path)
    assert robot.joint_names == ('shoulder', 'elbow') and robot.n_joints == 2
    assert read_params_file(path)['rate_hz'] == 100.0
    assert read_params_file(path, 'sim_node')['rate_hz'] == 250.0


def test_nested_mappings_flatten_like_ros(tmp_path):
    path = tmp_path / 'nested.yaml'
    path.write_text('/**:\n  ros__parameters:\n    fuzzy:\n      acceleration:\n'
                    '        low: [0.0, 1.0]\n')
    assert read_params_file(path) == {'fuzzy.acceleration.low': [0.0, 1.0]}


def test_select_joints_reindexes_every_per_joint_array():
    values = default_values()
    three = select_joints(values, [5, 5, 0], ['a', 'b', 'c'])     # repeats allowed
    robot = RobotParams.from_values(three)
    assert robot.joint_names == ('a', 'b', 'c')
    assert select_joints(values, [2])['joint_names'] == ['joint_3']
    for spec in ROBOT_SPECS + SIM_SPECS:
        if spec.kind == 'joint_array':
            assert three[spec.name] == [values[spec.name][i] for i in (5, 5, 0)], spec.name
    assert three['rate_hz'] == values['rate_hz']


TRICKY_SCALARS = """/**:
  ros__parameters:
    exponent: 4.4e4
    octal: 017
    hex: 0x1A
    negative: -5
    underscored: 1_000
    yes_bool: yes
    quoted_yes: "yes"
    off_bool: Off
    infinite: .inf
    minus_infinite: -.inf
    overflow: 1e999
    plain: 1.5
    word: abc
    doubles: [1.0, 2.5e3]
    strings: [a, "0x1"]
    nested:
      inner: 3
"""


def test_params_files_are_read_as_rcl_reads_them(rclpy_context, tmp_path):
    """Our reader against rcl's own parser (a node given the file), scalar by scalar."""
    from rclpy.node import Node
    path = tmp_path / 'tricky.yaml'
    path.write_text(TRICKY_SCALARS)
    node = Node('rcl_reader', cli_args=['--ros-args', '--params-file', str(path)],
                automatically_declare_parameters_from_overrides=True)
    try:
        by_rcl = {name: parameter.value for name, parameter in node.get_parameters_by_prefix(
            '').items() if name not in ('use_sim_time', 'start_type_description_service')}
    finally:
        node.destroy_node()
    ours = read_params_file(path)
    assert set(ours) == set(by_rcl)
    for name, value in by_rcl.items():
        value = list(value) if isinstance(value, (list, tuple)) or hasattr(value, 'tolist') \
            else value
        assert type(ours[name]) is type(value) or isinstance(value, list), name
        assert ours[name] == value, name
    assert ours['exponent'] == 44000.0 and ours['octal'] == 15 and ours['hex'] == 26
    assert ours['quoted_yes'] == 'yes' and ours['overflow'] == '1e999'


def test_mixed_sequences_and_empty_values_are_errors(tmp_path):
    path = tmp_path / 'mixed.yaml'
    path.write_text('/**:\n  ros__parameters:\n    link_length: [1, 2.5]\n')
    with pytest.raises(ParameterError, match='mixes types') as caught:
        read_params_file(path)
    # Named as the file and line it is, not as if the file were a parameter.
    assert str(caught.value).startswith(f'{path}:3: a sequence mixes types')
    assert 'invalid parameter' not in str(caught.value)
    path.write_text('/**:\n  ros__parameters:\n    link_length:\n')
    with pytest.raises(ParameterError, match='no value'):
        read_params_file(path)
    path.write_text('just text')
    with pytest.raises(ParameterError, match='parameters file'):
        read_params_file(path)


@pytest.mark.parametrize('text, line, section', [
    ('monitor_node:\n  deflection_source: model\n', 1, 'monitor_node'),
    ('/**:\n  ros__parameters:\n    rate_hz: 5.0\nsim_node:\n  ros__parameters: 3\n', 4,
     'sim_node'),
    ('deflection_source: model\n', 1, 'deflection_source'),
])
def test_a_section_without_ros_parameters_names_the_file_and_line(tmp_path, text, line,
                                                                  section):
    from crb_stability.params import ParameterFileError
    path = tmp_path / 'mine.yaml'
    path.write_text(text)
    with pytest.raises(ParameterFileError) as caught:
        read_params_file(path, 'monitor_node')
    assert str(caught.value) == (f"{path}:{line}: section '{section}' has no ros__parameters "
                                 f'mapping (expected {section}: {{ros__parameters: {{name: '
                                 'value, ...}})')
    assert caught.value.line == line and caught.value.name == str(path)


def test_names_no_node_declares_are_found_with_the_nearest_known_one():
    from crb_stability.monitor import DECLARED_PARAMETERS
    from crb_stability.params import unknown_parameter_text, unknown_parameters
    found = unknown_parameters(['deflection_sorce', 'rate_hz', 'period', 'use_sim_time',
                                'qos_overrides./stability.publisher.depth', 'zzz_qq',
                                'vibration.rate_hz', 'fuzzy.acceleration.lo'],
                               DECLARED_PARAMETERS)
    assert found == [('deflection_sorce', 'deflection_source'), ('zzz_qq', None),
                     ('fuzzy.acceleration.lo', 'fuzzy.acceleration.low')]
    assert unknown_parameter_text(*found[0]) == ("unknown parameter 'deflection_sorce' (did you "
                                                 "mean 'deflection_source'?)")
    assert unknown_parameter_text('zzz_qq', None) == "unknown parameter 'zzz_qq'"


def test_doc_parameters_gives_every_numeric_range_as_the_specs_do():
    from pathlib import Path
    from crb_stability.monitor import MONITOR_PARAMETERS
    from crb_stability.params import NODE_SPECS
    text = (Path(__file__).resolve().parent.parent / 'doc' / 'parameters.md').read_text()
    ranges = text.split('\n## Ranges\n', 1)[1]
    for spec in MONITOR_PARAMETERS + ROBOT_SPECS + SIM_SPECS + NODE_SPECS:
        if spec.kind in ('float', 'int', 'joint_array'):
            assert f'| `{spec.name}` | {spec.expected()} |' in ranges, spec.name


@pytest.mark.parametrize('section', ['/arm3/monitor_node', '/**/monitor_node', 'monitor_node',
                                     '/monitor_node', '/arm3/*', '/**'])
def test_a_typo_is_found_in_every_section_form_rcl_gives_the_node(tmp_path, section):
    # A fully qualified section ("/arm3/monitor_node:") with stale_timeoutt gave no warning.
    from crb_stability.monitor import check_declared
    from crb_stability.params import ParameterFileError
    path = tmp_path / 'p.yaml'
    path.write_text(f"'{section}':\n  ros__parameters:\n    stale_timeoutt: 1.0\n"
                    'robot_state_publisher:\n  ros__parameters:\n    robot_description: x\n')
    with pytest.raises(ParameterFileError, match="unknown parameter 'stale_timeoutt' "
                                                 r"\(did you mean 'stale_timeout'\?\)"):
        check_declared([path])


def test_another_nodes_section_is_not_checked(tmp_path):
    from crb_stability.monitor import check_declared
    path = tmp_path / 'p.yaml'
    path.write_text('/arm3/robot_state_publisher:\n  ros__parameters:\n    publish_frequency: 5\n'
                    '/arm3/monitor_node:\n  ros__parameters:\n    stale_timeout: 1.0\n')
    check_declared([path])


@pytest.mark.parametrize('text, error', [
    # A 510-byte "billion laughs" file had run stability_analyze 68 s to 2.7 GB and a
    # MemoryError, monitor_node 63 s before rcl saw it.
    ('a: &a ["x", "x", "x", "x", "x", "x", "x", "x", "x", "x"]\n'
     + ''.join(f'{chr(98 + k)}: &{chr(98 + k)} [*{chr(97 + k)}, *{chr(97 + k)}, *{chr(97 + k)}, '
               f'*{chr(97 + k)}, *{chr(97 + k)}, *{chr(97 + k)}, *{chr(97 + k)}, '
               f'*{chr(97 + k)}, *{chr(97 + k)}, *{chr(97 + k)}]\n' for k in range(8))
     + '/**:\n  ros__parameters:\n    x: *i\n', 'more than 100000 values'),
    ('/**:\n  ros__parameters:\n    x: ' + '[' * 20_000 + ']' * 20_000 + '\n',
     'nested too deep|nested deeper than 32'),
    ('/**:\n  ros__parameters:\n    x: [1\n  y: 2\n', 'not a YAML file: '),
])
def test_a_yaml_bomb_or_a_broken_file_is_one_line(tmp_path, text, error):
    from crb_stability.params import ParameterFileError
    path = tmp_path / 'bomb.yaml'
    path.write_text(text)
    with pytest.raises(ParameterFileError, match=error) as raised:
        read_params_file(path)
    assert '\n' not in str(raised.value) and len(str(raised.value)) < 300


def test_a_params_file_that_is_no_regular_file_is_refused_unread(tmp_path):
    import os
    from crb_stability.params import ParameterFileError
    fifo = tmp_path / 'fifo.yaml'
    os.mkfifo(fifo)
    for path in ('/dev/zero', fifo, tmp_path):
        with pytest.raises(ParameterFileError, match='not a regular file of at most'):
            read_params_file(path)
