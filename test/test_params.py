"""Parameters: the shipped file against the paper's tables, and validation of bad values."""

import math

from crb_stability.params import (load_robot_params, ParameterError, read_params_file,
                                  ROBOT_SPECS, RobotParams, select_joints, SIM_SPECS,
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
    with pytest.raises(ParameterError, match='mixes types'):
        read_params_file(path)
    path.write_text('/**:\n  ros__parameters:\n    link_length:\n')
    with pytest.raises(ParameterError, match='no value'):
        read_params_file(path)
    path.write_text('just text')
    with pytest.raises(ParameterError, match='parameters file'):
        read_params_file(path)
