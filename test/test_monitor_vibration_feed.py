"""What the stability monitor hands the vibration monitor: the signal, its scale, commands."""

from pathlib import Path

from crb_stability.model import analyze, FlexibleJointArm, Stream
from crb_stability.model.lyapunov import with_payload
from crb_stability.monitor import batch_of, Messages, MONITOR_PARAMETERS, StabilityMonitor
from crb_stability.monitor.vibration_feed import command_response
from crb_stability.params import ArmParams, ModelParams, read_params_file, resolve
from crb_stability.vibration import CAUSES
import numpy as np
import pytest

NAMES = tuple(f'joint_{i}' for i in range(1, 7))
MS = 1_000_000
T0 = 1_797_000_000 * 10 ** 9
DT = 10 * MS
ARRIVAL = 3 * MS                          # each message arrives 3 ms after its stamp
STIFF_FILE = Path(__file__).resolve().parent.parent / 'config' / 'stiff_arm.yaml'


def values_with(**changes):
    values = resolve(read_params_file(None), MONITOR_PARAMETERS)
    values.update({name.replace('__', '.'): value for name, value in changes.items()})
    return values


def monitor_with(**changes):
    return StabilityMonitor.from_values(values_with(**changes))


def messages(rows):
    """Messages of ``(stamp_ns, position, velocity, effort)`` rows, arriving ARRIVAL later."""
    batch = batch_of([(stamp, NAMES, p, v, e) for stamp, p, v, e in rows])
    return Messages(batch, np.array([r[0] + ARRIVAL for r in rows], dtype=np.int64))


def stream(monitor, count, position=None, velocity=None, effort=None):
    """Feed ``count`` joint states at 100 Hz in one block; each field a (count, 6) or None."""
    stamps = T0 + np.arange(count, dtype=np.int64) * DT
    rows = [(int(s), [] if position is None else position[k],
             [] if velocity is None else velocity[k], [] if effort is None else effort[k])
            for k, s in enumerate(stamps)]
    monitor.process(joint_states=messages(rows), now_ns=int(stamps[-1]) + ARRIVAL)
    return stamps


def assert_unloaded_response(vibration, values):
    """Assert that the command response is the model's without payload: |beta / V| L."""
    arm, robot = ArmParams.from_values(values), ModelParams.from_values(values)
    f, ratio, joints = np.array([5.0]), np.array([0.03]), np.array([2])
    expected = FlexibleJointArm(with_payload(robot, False)).deflection_per_volt(f, joints)
    np.testing.assert_allclose(vibration.response(f, ratio, joints),
                               expected * arm.link_length[joints], rtol=1e-12)


def test_an_effort_command_goes_through_the_model_of_the_payload_in_force():
    values = values_with()
    robot = ModelParams.from_values(values)
    models = tuple(FlexibleJointArm(with_payload(robot, attached)) for attached in (False, True))
    f, ratio, joints = np.array([3.0, 12.0]), np.array([0.02, 0.05]), np.array([1, 4])
    for attached in (False, True):
        arm = ArmParams.from_values(values_with(payload_attached=attached))
        response = command_response('effort', arm, models)
        expected = models[attached].deflection_per_volt(f, joints) * arm.link_length[joints]
        np.testing.assert_allclose(response(f, ratio, joints), expected, rtol=1e-12)
    assert not np.allclose(models[0].deflection_per_volt(f, joints),
                           models[1].deflection_per_volt(f, joints))
    assert command_response('effort', arm, None) is None


def test_a_position_or_velocity_command_is_bounded_by_the_resonant_gain():
    arm = ArmParams.from_values(values_with())
    f, ratio, joints = np.array([3.0, 12.0]), np.array([0.02, 0.05]), np.array([1, 4])
    q = np.array([25.0, 10.0])                                  # 1 / (2 zeta)
    length = arm.link_length[joints]
    np.testing.assert_allclose(command_response('position', arm, None)(f, ratio, joints),
                               q * length, rtol=1e-12)
    np.testing.assert_allclose(command_response('velocity', arm, None)(f, ratio, joints),
                               q * length / (2 * np.pi * f), rtol=1e-12)


def test_a_measured_deflection_is_monitored_from_the_start_scaled_by_the_link_length():
    values = values_with(deflection_source='torque_sensor')
    monitor = StabilityMonitor.from_values(values)
    vibration = monitor.vibration
    assert vibration.kind == 'deflection'
    np.testing.assert_array_equal(vibration.scale, values['link_length'])
    np.testing.assert_allclose(vibration.model_frequency,
                               analyze(ModelParams.from_values(values)).natural_frequency
                               / (2 * np.pi), rtol=1e-12)
    assert_unloaded_response(vibration, values)


def test_a_new_payload_reaches_the_vibration_monitor():
    monitor = monitor_with(deflection_source='torque_sensor')
    before = monitor.vibration.response(np.array([5.0]), np.array([0.03]), np.array([2]))
    values = values_with(deflection_source='torque_sensor', payload_attached=True)
    robot = ModelParams.from_values(values)
    frequency = analyze(robot).natural_frequency / (2 * np.pi)
    monitor.reconfigure(ArmParams.from_values(values), monitor.classifier,
                        model_frequency=frequency)
    after = monitor.vibration.response(np.array([5.0]), np.array([0.03]), np.array([2]))
    loaded = FlexibleJointArm(with_payload(robot, True))
    expected = loaded.deflection_per_volt(np.array([5.0]), np.array([2]))
    np.testing.assert_allclose(after, expected * values['link_length'][2], rtol=1e-12)
    assert after != pytest.approx(before)
    np.testing.assert_array_equal(monitor.vibration.model_frequency, frequency)
    np.testing.assert_array_equal(monitor.vibration.scale, values['link_length'])


@pytest.mark.parametrize('with_velocity', [True, False])
def test_with_the_model_the_signal_is_the_velocity_or_else_the_position(with_velocity):
    # Kept before the vibration monitor exists (the model's is made at the first sample).
    values = values_with(deflection_source='model')
    monitor = StabilityMonitor.from_values(values)
    assert monitor.vibration is None
    monitor.keep_vibration_signal()
    t = np.arange(200)[:, None] * 0.01
    position = 0.1 * np.sin(2 * np.pi * 0.5 * t + np.arange(6))
    velocity = 0.1 * np.pi * np.cos(2 * np.pi * 0.5 * t + np.arange(6))
    stamps = stream(monitor, 200, position, velocity if with_velocity else None)
    vibration = monitor.vibration
    assert vibration.kind == ('velocity' if with_velocity else 'position')
    arm = ArmParams.from_values(values)
    scale = arm.link_length * arm.arm_inertia / arm.joint_stiffness
    np.testing.assert_allclose(vibration.scale, scale, rtol=1e-12)
    times, shown = vibration.drain_signal()
    assert times.size > 150
    used = np.isin(stamps, times)
    signal = velocity if with_velocity else position
    expected = np.gradient(signal[used], 0.01, axis=0)
    if not with_velocity:
        expected = np.gradient(expected, 0.01, axis=0)
    np.testing.assert_allclose(shown, expected * scale, rtol=1e-9, atol=1e-15)
    np.testing.assert_array_equal(vibration.model_frequency,
                                  analyze(ModelParams.from_values(values)).natural_frequency
                                  / (2 * np.pi))
    assert_unloaded_response(vibration, values)


def test_with_the_model_the_signal_is_kept_only_when_asked():
    monitor = monitor_with(deflection_source='model')
    stream(monitor, 50, np.zeros((50, 6)), np.zeros((50, 6)))
    times, _ = monitor.vibration.drain_signal()
    assert times.size == 0


def test_the_vibration_estimates_are_made_when_the_samples_were_used():
    monitor = monitor_with(deflection_source='torque_sensor', vibration__rate_hz=10.0)
    effort = np.zeros((300, 6))
    stamps = stream(monitor, 300, np.zeros((300, 6)), np.zeros((300, 6)), effort)
    made = monitor.vibration.take()
    assert len(made) > 10
    np.testing.assert_array_equal(made.now_ns - made.stamp_ns, ARRIVAL)
    assert set(made.stamp_ns.tolist()) <= set(stamps.tolist())


def test_without_vibration_commands_are_counted_and_no_signal_is_fed():
    monitor = monitor_with(vibration__enabled=False)
    assert monitor.vibration is None and monitor.vibration_settings is None
    stream(monitor, 50, np.zeros((50, 6)), np.zeros((50, 6)))
    monitor.process(command_states=messages([(T0, np.zeros(6), [], [])]), now_ns=T0 + ARRIVAL)
    assert monitor.received['command_states'] == 1
    assert monitor.accepted['command_states'] == 1     # laid out by position, then dropped
    assert monitor.vibration is None


def test_commands_are_laid_out_by_their_field_and_kept_where_present():
    monitor = monitor_with(deflection_source='torque_sensor', vibration__command_field='effort')
    rows = [(T0 + k * DT, np.zeros(6), [], np.full(6, float(k))) for k in range(5)]
    rows.append((T0 + 5 * DT, np.zeros(6), [], []))          # no effort: not laid out
    monitor.process(command_states=messages(rows), now_ns=T0 + 6 * DT)
    assert monitor.received['command_states'] == 6
    assert monitor.accepted['command_states'] == 5
    monitor.process(command_states=messages([]), now_ns=T0 + 6 * DT)
    monitor.process(command_states=messages(rows[:2]), now_ns=T0 + 6 * DT)
    assert monitor.received['command_states'] == 8
    assert monitor.accepted['command_states'] == 7


def test_a_joints_command_present_is_weighed_and_one_absent_leaves_the_cause_unknown():
    # The simulator's stiff arm (its modes rung by its voltages), the voltages as commands
    # on every joint but the first: there the cause is unknown, elsewhere the command is
    # weighed (and found too small: mechanical).
    full = dict(read_params_file(None), **read_params_file(STIFF_FILE))
    values = resolve(full, MONITOR_PARAMETERS)
    monitor = StabilityMonitor.from_values(values)
    simulated = Stream(full, 250.0, 12.0, seed=4)
    link, motor = simulated.joint_states(), simulated.motor_states()
    for k, stamp in enumerate(simulated.stamps_ns.tolist()):
        def one(fields, joints=NAMES):
            return Messages(batch_of([(stamp, joints, *fields)]), np.array([stamp]))
        monitor.process(now_ns=stamp, motor_states=one(tuple(m[k] for m in motor)),
                        joint_states=one(tuple(m[k] for m in link)),
                        command_states=one(([], [], simulated.voltages[k][1:]), NAMES[1:]))
    made = monitor.vibration.take()
    oscillating = np.isfinite(made.frequency)
    causes = [{CAUSES[c] for c in made.cause[oscillating[:, j], j]} for j in range(6)]
    assert causes[0] == {'unknown'}
    assert all(causes[j] == {'mechanical'} for j in (1, 2, 4, 5))
