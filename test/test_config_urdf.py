"""
config/crb15000_urdf.yaml: the CRB 15000 URDF's joints that hold it up, as its comments say.

Each figure of the file's comments is checked here against the packaged URDF (config/
crb15000.urdf) by Pinocchio (the arm description) and the reduced per-joint model.
"""

from pathlib import Path

from crb_stability.model import analyze, ArmDescription, pose_modes
from crb_stability.params import ModelParams, read_params_file, read_params_files
import numpy as np
import pytest

CONFIG = Path(__file__).resolve().parent.parent / 'config'


@pytest.fixture(scope='module')
def arm():
    values = read_params_files([CONFIG / 'crb15000.yaml', CONFIG / 'crb15000_urdf.yaml'])
    urdf = (CONFIG / 'crb15000.urdf').read_text()
    description = ArmDescription.from_urdf(urdf, values['joint_names'], '')
    robot = ModelParams.from_values(dict(values, robot_description=urdf))
    rng = np.random.default_rng(0)
    low, high = (np.array(values[k]) for k in ('position_lower_limit', 'position_upper_limit'))
    poses = low + (high - low) * rng.random((20000, 6))
    return values, description, robot, poses


def test_the_motor_side_is_the_rotor_reflected_through_the_gear(arm):
    values, _, robot, _ = arm
    rotor = np.array([1e-4, 1e-4, 1e-4, 2e-5, 2e-5, 2e-5])
    np.testing.assert_allclose(robot.motor_side_inertia,
                               rotor * np.array(values['gear_ratio']) ** 2, rtol=1e-7)
    # Only these two are replaced: the damping and the motor are the paper's.
    paper = read_params_file(CONFIG / 'crb15000.yaml')
    assert values['joint_damping'] == paper['joint_damping']
    assert values['gear_ratio'] == paper['gear_ratio']


def test_the_mode_is_10_hz_at_the_home_pose_and_moves_with_the_pose(arm):
    _, description, robot, poses = arm
    natural, ratio = pose_modes(robot, description.moment_of_inertia(np.zeros((1, 6)))[0])
    np.testing.assert_allclose(natural / (2 * np.pi), 10.0, rtol=1e-5)
    np.testing.assert_allclose(ratio, [0.040, 0.062, 0.047, 0.088, 0.049, 0.0062], rtol=0.02)
    over, _ = pose_modes(robot, description.moment_of_inertia(poses))
    hz = over / (2 * np.pi)
    np.testing.assert_allclose(hz.min(axis=0), [7.9, 9.8, 10.0, 9.5, 10.0, 10.0], atol=0.06)
    np.testing.assert_allclose(hz.max(axis=0), [26.6, 12.1, 10.5, 10.6, 10.0, 10.0], atol=0.06)


def test_it_holds_the_arm_up_within_the_stated_sag(arm):
    values, description, robot, poses = arm
    sag = np.abs(description.gravity_torque(poses)) / robot.joint_stiffness
    np.testing.assert_allclose(sag.max(axis=0), [0.0, 0.028, 0.015, 0.013, 0.024, 0.0],
                               atol=6e-4)
    tip = (sag * description.link_length).max(axis=0)
    assert tip[1] == pytest.approx(0.0125, abs=3e-4)
    # The paper's stiffnesses do not: hundreds of radians.
    paper = np.array(read_params_file(CONFIG / 'crb15000.yaml')['joint_stiffness'])
    assert (np.abs(description.gravity_torque(poses)) / paper).max() > 100


def test_without_the_urdf_the_simulators_modes_are_not_10_hz(arm):
    # sim_node reads the inertia columns (the link tubes): the file is for the URDF arm.
    values = arm[0]
    hz = analyze(ModelParams.from_values(values)).natural_frequency / (2 * np.pi)
    np.testing.assert_allclose(hz, [60.4, 61.6, 94.8, 11.6, 24.7, 10.0], atol=0.06)


def test_the_monitor_takes_it_with_the_urdf_and_its_mode_is_10_hz_at_home():
    from crb_stability.monitor import batch_of, Messages, MONITOR_PARAMETERS, StabilityMonitor
    from crb_stability.params import resolve
    values = read_params_files([CONFIG / 'crb15000.yaml', CONFIG / 'crb15000_urdf.yaml'])
    values['robot_description'] = (CONFIG / 'crb15000.urdf').read_text()
    monitor = StabilityMonitor.from_values(resolve(values, MONITOR_PARAMETERS))
    names = list(values['joint_names'])
    stamps = 1_700_000_000 * 10 ** 9 + np.arange(50) * 10 ** 7
    messages = [(int(s), names, [0.0] * 6, [0.0] * 6, [0.0] * 6) for s in stamps]
    monitor.process(joint_states=Messages(batch_of(messages), stamps), now_ns=int(stamps[-1]))
    natural, _ = monitor.vibration_feed.pose_modes
    np.testing.assert_allclose(natural / (2 * np.pi), 10.0, rtol=1e-5)


def test_the_urdf_is_one_yaml_string_so_it_can_be_given_on_the_command_line(arm):
    # -p robot_description:="$(cat config/crb15000.urdf)": rcl reads the value as YAML, which a
    # ': ' in a comment once broke (mapping values are not allowed here); folded,
    # it is the same arm (YAML folds its lines)
    import yaml
    _, description, _, poses = arm
    text = (CONFIG / 'crb15000.urdf').read_text()
    folded = yaml.safe_load(text)
    assert isinstance(folded, str) and len(folded.splitlines()) < len(text.splitlines()) / 10
    again = ArmDescription.from_urdf(folded)
    np.testing.assert_array_equal(again.moment_of_inertia(poses[:100]),
                                  description.moment_of_inertia(poses[:100]))
