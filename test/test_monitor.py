"""StabilityMonitor, the core of monitor_node and stability_analyze, fed in-process."""

import dataclasses
from pathlib import Path

from crb_stability.fuzzy import StabilityClassifier
from crb_stability.model import Stream
from crb_stability.monitor import (batch_of, Messages, MONITOR_PARAMETERS, MonitorSettings,
                                   REJECTION_REASONS, StabilityMonitor, watchdog_period_ns)
from crb_stability.monitor.assessments import round_up
from crb_stability.monitor.settings import MOTOR_HISTORY
from crb_stability.params import ArmParams, ParameterError, read_params_file, resolve, RobotParams
from crb_stability.recording import serializer
from crb_stability.serde import JointStateDecoder
from hypothesis import example, given, HealthCheck, settings, strategies as st
import numpy as np
import pytest

NAMES = tuple(f'joint_{i}' for i in range(1, 7))
MS = 1_000_000
T0 = 1_797_000_000 * 10 ** 9
DT = 10 * MS
DEFAULTS = read_params_file(None)
LENGTH = np.array(DEFAULTS['link_length'])
CONFIG = Path(__file__).resolve().parent.parent / 'config'


@pytest.fixture(scope='module')
def classifier():
    return StabilityClassifier.default()


def make_monitor(classifier, arm=None, **settings):
    base = MonitorSettings.from_values(DEFAULTS)
    return StabilityMonitor(arm or ArmParams.from_values(DEFAULTS), classifier,
                            dataclasses.replace(base, **settings))


def one(message, arrival):
    return Messages(batch_of([message]), np.array([arrival], dtype=np.int64))


def feed(monitor, steps, start=T0, beta=0.01, accel=2.0, names=NAMES, per_state=False):
    """Consistent joint and motor states every 10 ms: beta [rad], link accel [rad/s^2]."""
    results = []
    for k in range(steps):
        stamp = start + k * DT
        t = (stamp - T0) * 1e-9
        motor = np.full(len(names), 0.1 * t)
        monitor.process(motor_states=one((stamp, names, motor, [], []), stamp + MS),
                        now_ns=stamp + MS)
        results.append(monitor.process(
            joint_states=one((stamp, names, motor + beta, np.full(len(names), accel * t), []),
                             stamp + MS), now_ns=stamp + MS, assess_each=per_state))
    return start + steps * DT, results


def test_valid_stream_is_graded_from_estimates(classifier):
    monitor = make_monitor(classifier)
    end, results = feed(monitor, 50)
    assert not any(len(r) for r in results)          # graded only when asked
    a = monitor.assess(end)
    assert a.valid.all()
    np.testing.assert_allclose(a.acceleration[0], 2.0 * LENGTH, rtol=1e-6)
    np.testing.assert_allclose(a.deflection[0], 0.01 * LENGTH, rtol=1e-9)
    np.testing.assert_array_equal(a.moment_of_inertia[0], DEFAULTS['inertia_without_payload'])
    # Low acceleration, low moment of inertia, deflection between Table 6's low and medium:
    # the rules "low low low" and "low low medium" both conclude medium.
    assert a.grade[0].tolist() == ['medium'] * 6
    assert a.stamp_ns[0] == end - DT
    assert a.requested.dtype == bool and a.requested.tolist() == [True]
    assert monitor.received == monitor.accepted == {'joint_states': 50, 'motor_states': 50,
                                                    'command_states': 0}
    assert sum(monitor.rejected.values()) == 0
    assert monitor.pairings == {'paired_exact': 50, 'paired_approximate': 0,
                                'unpaired_before_motor_states': 0}


def test_before_data_and_after_the_timeout_joints_are_not_valid(classifier):
    monitor = make_monitor(classifier)
    first = monitor.assess(T0)
    assert not first.valid.any() and np.all(first.age == np.inf)
    assert first.stamp_ns.tolist() == [-1] and monitor.newest_stamp_ns == -1
    assert monitor.window_advice is None
    end, _ = feed(monitor, 30)
    last_arrival = end - DT + MS
    assert monitor.assess(last_arrival + 1000 * MS).valid.all()    # exactly stale_timeout
    stale = monitor.assess(last_arrival + 1000 * MS + 1)
    assert not stale.valid.any()
    np.testing.assert_allclose(stale.age, 1.0 + 1e-9)


@pytest.mark.parametrize('fields, reason, count', [
    # A motor state needs its positions only: a wrong velocity length does not matter there.
    ((NAMES, [0.0] * 5, [0.0] * 6, []), 'length_mismatch', 2),
    ((NAMES, [0.0] * 6, [0.0] * 7, []), 'length_mismatch', 1),
    ((NAMES[:5] + ('joint_1',), [0.0] * 6, [0.0] * 6, []), 'duplicate_names', 2),
    ((NAMES[:5] + ('joint_1',), [0.0] * 5, [0.0] * 6, []), 'length_mismatch', 2),   # first
    ((NAMES[:5] + ('',), [0.0] * 6, [0.0] * 6, []), 'empty_name', 2),
    (((), [], [], []), 'empty_name', 2),
    ((('gripper',), [0.0], [0.0], []), 'no_known_joints', 2),
])
def test_malformed_messages_are_rejected_and_counted(classifier, fields, reason, count):
    monitor = make_monitor(classifier)
    monitor.process(joint_states=one((T0, *fields), T0), now_ns=T0)
    monitor.process(motor_states=one((T0, *fields), T0), now_ns=T0)
    assert monitor.rejected == dict(dict.fromkeys(REJECTION_REASONS, 0), **{reason: count})
    assert monitor.accepted['joint_states'] == 0
    assert monitor.received == {'joint_states': 1, 'motor_states': 1, 'command_states': 0}


def test_bytes_that_are_no_joint_state_count_as_malformed(classifier):
    monitor = make_monitor(classifier)
    _, serialize = serializer('mcap')
    good = bytes(serialize(T0, NAMES, np.zeros(6), np.zeros(6), []))
    batch = JointStateDecoder().decode([good[:-20], b'\x00\x01\x00\x00garbage', good])
    monitor.process(joint_states=Messages(batch, np.full(3, T0)), now_ns=T0)
    assert monitor.rejected['malformed'] == 2
    assert monitor.accepted['joint_states'] == 1


def test_batch_of_builds_what_the_decoder_gives_for_the_same_messages():
    _, serialize = serializer('mcap')
    messages = [(T0, NAMES, np.arange(6.0), np.ones(6), []),
                (T0 + DT, NAMES[:3], [0, 1, 2], [], [3, 4, 5]),     # integers in
                (T0 + 2 * DT, NAMES, np.arange(6.0) + 1, np.zeros(6), [])]
    built = batch_of(messages)
    decoded = JointStateDecoder().decode([bytes(serialize(*m)) for m in messages])
    for field in ('stamp_ns', 'malformed'):
        x, y = getattr(built, field), getattr(decoded, field)
        assert x.dtype == y.dtype and x.tolist() == y.tolist()
    assert built.errors == decoded.errors == {}
    assert len(built.groups) == len(decoded.groups) == 2
    for x, y in zip(built.groups, decoded.groups):
        assert x.names == y.names
        for a, b in zip(x[1:], y[1:]):
            assert a.dtype == b.dtype and a.shape == b.shape
            np.testing.assert_array_equal(a, b)


def test_no_assessment_has_the_fields_of_an_assessment_with_none_of_its_instants(classifier):
    monitor = make_monitor(classifier)
    empty, one_instant = monitor.process(now_ns=T0), monitor.assess(T0)
    assert len(empty) == 0 and len(one_instant) == 1
    for field in one_instant._fields:
        x, y = getattr(empty, field), getattr(one_instant, field)
        if field in ('gravity_torque', 'static_deflection'):      # without a URDF: none
            assert x is None and y is None
            continue
        assert (x.shape, x.dtype) == ((0,) + y.shape[1:], y.dtype), field


def test_a_bad_deflection_source_or_new_joint_names_are_refused_by_name(classifier):
    arm = ArmParams.from_values(DEFAULTS)
    with pytest.raises(ValueError, match=r"^deflection_source must be one of \('dual_encoder', "):
        StabilityMonitor(arm, classifier, MonitorSettings(deflection_source='strain_gauge'))
    other = dataclasses.replace(arm, joint_names=tuple(f'j{i}' for i in range(6)))
    with pytest.raises(ValueError, match='^joint_names cannot change at runtime$'):
        make_monitor(classifier).reconfigure(other, classifier)


def test_positions_only_messages_are_accepted(classifier):
    monitor = make_monitor(classifier, deflection_source='model')
    assert not len(monitor.process(joint_states=one((T0, NAMES, np.zeros(6), [], []), T0),
                                   now_ns=T0))                 # graded only when asked
    assert sum(monitor.rejected.values()) == 0 and monitor.accepted['joint_states'] == 1


REVERSED = NAMES[::-1]


def test_joints_in_another_order_are_taken_by_name(classifier):
    stiffness = np.array(DEFAULTS['joint_stiffness'])
    beta = np.linspace(0.001, 0.006, 6)
    slopes = np.linspace(1.0, 6.0, 6)                          # link accelerations [rad/s^2]
    torque = make_monitor(classifier, deflection_source='torque_sensor')
    positions_only = make_monitor(classifier, deflection_source='model')
    for k in range(30):
        stamp = T0 + k * DT
        t = k * 0.01
        torque.process(joint_states=one((stamp, REVERSED, np.zeros(6), (slopes * t)[::-1],
                                         (stiffness * beta)[::-1]), stamp), now_ns=stamp)
        positions_only.process(joint_states=one((stamp, REVERSED, (0.5 * slopes * t ** 2)[::-1],
                                                 [], []), stamp), now_ns=stamp)
    a, b = torque.assess(T0 + 29 * DT), positions_only.assess(T0 + 29 * DT)
    assert a.valid.all() and b.valid.all()
    np.testing.assert_allclose(a.deflection[0], beta * LENGTH, rtol=1e-12)
    np.testing.assert_allclose(a.acceleration[0], slopes * LENGTH, rtol=1e-9)
    np.testing.assert_allclose(b.acceleration[0], slopes * LENGTH, rtol=1e-6)
    assert sum(torque.rejected.values()) == sum(positions_only.rejected.values()) == 0


def test_a_motor_state_in_another_order_needs_its_positions_only(classifier):
    monitor = _pair_monitor(classifier)
    stamp = _prime(monitor)
    monitor.process(motor_states=one((stamp, REVERSED, np.full(6, 0.2), [0.0] * 5, []), stamp),
                    now_ns=stamp)
    a = monitor.process(joint_states=one(_joint(stamp, 0.5), stamp), now_ns=stamp,
                        assess_each=True)
    assert sum(monitor.rejected.values()) == 0 and monitor.pairings['paired_exact'] == 11
    np.testing.assert_allclose(a.deflection[0], 0.3 * LENGTH, rtol=1e-12)


@pytest.mark.parametrize('names', [('j',), ('tool', 'j')])   # the fast and the general path
def test_a_single_joint_arm_is_estimated_from_its_velocity(classifier, names):
    values = resolve({'joint_names': ['j'], 'link_length': [0.5], 'joint_stiffness': [1000.0],
                      'inertia_without_payload': [0.1], 'inertia_at_capacity': [0.2],
                      'deflection_source': 'model'}, MONITOR_PARAMETERS)
    monitor = StabilityMonitor.from_values(values)
    for k in range(30):
        stamp = T0 + k * DT
        # Velocity rising at 2 rad/s^2; positions constant (their fit would say 0).
        monitor.process(joint_states=one((stamp, names, np.zeros(len(names)),
                                          np.full(len(names), 0.02 * k), []), stamp),
                        now_ns=stamp)
    a = monitor.assess(T0 + 29 * DT)
    assert a.valid.all() and a.grade.shape == (1, 1)
    np.testing.assert_allclose(a.acceleration[0], [2.0 * 0.5], rtol=1e-9)
    # Its velocity is checked like any other.
    stamp = T0 + 30 * DT
    monitor.process(joint_states=one((stamp, names, np.zeros(len(names)),
                                      np.full(len(names), np.nan), []), stamp), now_ns=stamp)
    assert monitor.rejected['non_finite'] == 1


def test_a_message_naming_one_joint_has_its_velocity_checked(classifier):
    # Once the joint's velocity has been finite: a NaN before that is a velocity the driver
    # does not have (joint_state_broadcaster's fill), no bad data.
    monitor = make_monitor(classifier, deflection_source='model')
    monitor.process(joint_states=one((T0, ('joint_3',), [0.0], [np.nan], []), T0), now_ns=T0)
    assert monitor.rejected['non_finite'] == 0
    monitor.process(joint_states=one((T0 + DT, ('joint_3',), [0.0], [0.1], []), T0 + DT),
                    now_ns=T0 + DT)
    monitor.process(joint_states=one((T0 + 2 * DT, ('joint_3',), [0.0], [np.nan], []),
                                     T0 + 2 * DT), now_ns=T0 + 2 * DT)
    assert monitor.rejected['non_finite'] == 1 and monitor.accepted['joint_states'] == 3


@pytest.mark.parametrize('bad', ['velocity', 'effort'])
def test_with_the_torque_sensor_a_non_finite_velocity_or_effort_skips_the_joint(classifier, bad):
    monitor = make_monitor(classifier, deflection_source='torque_sensor')
    stiffness = np.array(DEFAULTS['joint_stiffness'])
    for k in range(30):
        stamp = T0 + k * DT
        velocity, effort = np.full(6, 0.01 * k), stiffness * 0.01
        (velocity if bad == 'velocity' else effort)[3] = np.nan
        monitor.process(joint_states=one((stamp, NAMES, np.zeros(6), velocity, effort), stamp),
                        now_ns=stamp)
    if bad == 'velocity':
        # NaN in every message: joint_4 has no velocity interface (JSB's fill), no bad data;
        # its acceleration comes from its positions.
        assert monitor.rejected['non_finite'] == 0
        assert monitor.assess(T0 + 29 * DT).valid[0].all()
    else:
        # The torque sensor's effort is the deflection: joint_4 has none (NaN in every
        # message, JSB's fill), so it is not graded; a missing field, no rejection.
        assert monitor.rejected['non_finite'] == 0
        assert monitor.assess(T0 + 29 * DT).valid[0].tolist() == [True] * 3 + [False] + [True] * 2
        assert monitor.unpublished_fields == ['effort: not published (NaN) on joint_4']


def test_motor_states_are_counted_but_not_used_without_dual_encoders(classifier):
    monitor = make_monitor(classifier, deflection_source='torque_sensor')
    monitor.process(motor_states=one(_motor(T0, 0.1), T0), now_ns=T0)
    monitor.process(motor_states=one(_motor(T0 + DT, 0.1), T0 + DT), now_ns=T0 + DT)
    assert monitor.received['motor_states'] == 2 and monitor.accepted['motor_states'] == 0


def test_repeated_and_backward_stamps_are_rejected(classifier):
    monitor = make_monitor(classifier)
    end, _ = feed(monitor, 20)
    last = end - DT
    zero = np.zeros(6)
    for stamp in (last, last - 50 * MS, last - 500 * MS):      # repeat, reorder, at max_gap
        monitor.process(joint_states=one((stamp, NAMES, zero, zero, []), end), now_ns=end)
    assert monitor.rejected['stamp_not_increasing'] == 3
    assert monitor.estimator_restarts == 0


def test_one_bogus_future_stamp_does_not_poison_the_stream(classifier):
    monitor = make_monitor(classifier, deflection_source='torque_sensor')
    stiffness = np.array(DEFAULTS['joint_stiffness'])

    def state(stamp, t):
        return (stamp, NAMES, np.zeros(6), np.full(6, 2.0 * t), stiffness * 0.01)

    for k in range(30):
        monitor.process(joint_states=one(state(T0 + k * DT, k * 0.01), T0 + k * DT),
                        now_ns=T0 + k * DT)
    monitor.process(joint_states=one(state(T0 + 3 * 3600 * 10 ** 9, 0.0), T0 + 30 * DT),
                    now_ns=T0 + 30 * DT)
    for k in range(30, 60):         # the real stamps go on: a restart, then estimates again
        monitor.process(joint_states=one(state(T0 + k * DT, k * 0.01), T0 + k * DT),
                        now_ns=T0 + k * DT)
    a = monitor.assess(T0 + 60 * DT)
    assert a.valid.all()
    np.testing.assert_allclose(a.acceleration[0], 2.0 * LENGTH, rtol=1e-6)
    assert monitor.estimator_restarts == 2


def test_non_finite_joint_is_skipped_others_used(classifier):
    monitor = make_monitor(classifier)
    end, _ = feed(monitor, 30)
    for k in range(150):                     # joint_3 sends a NaN velocity for 1.5 s
        stamp = end + k * DT
        motor = np.full(6, 0.1 * (stamp - T0) * 1e-9)
        velocity = np.full(6, 2.0 * (stamp - T0) * 1e-9)
        velocity[2] = np.nan
        monitor.process(motor_states=one((stamp, NAMES, motor, [], []), stamp), now_ns=stamp)
        monitor.process(joint_states=one((stamp, NAMES, motor + 0.01, velocity, []), stamp),
                        now_ns=stamp)
    a = monitor.assess(end + 149 * DT)
    assert monitor.rejected['non_finite'] == 150
    assert a.valid[0].tolist() == [True, True, False, True, True, True]
    # Its last valid sample is the one before the NaNs: arrived 1 ms after its stamp, 1.5 s
    # before the stamp (and arrival) of the assessed one.
    assert a.age[0, 2] == pytest.approx(1.499) and a.age[0, [0, 1, 3, 4, 5]].max() < 1e-9


def test_a_non_finite_velocity_is_no_valid_sample_for_the_model_source(classifier):
    monitor = make_monitor(classifier, deflection_source='model')
    for k in range(60):
        stamp = T0 + k * DT
        velocity = np.full(6, 0.02 * k)
        if k >= 30:
            velocity[2] = np.nan
        monitor.process(joint_states=one((stamp, NAMES, np.zeros(6), velocity, []), stamp),
                        now_ns=stamp)
    a = monitor.assess(T0 + 59 * DT)
    assert a.age[0, 2] == pytest.approx(0.3) and a.age[0, [0, 1, 3, 4, 5]].max() == 0.0


@pytest.mark.parametrize('source', ['dual_encoder', 'torque_sensor'])
def test_frozen_samples_are_no_valid_samples(classifier, source):
    monitor = make_monitor(classifier, frozen_timeout=0.2, deflection_source=source)
    effort = np.array(DEFAULTS['joint_stiffness']) * 0.01
    for k in range(70):
        stamp = T0 + k * DT
        value = 0.01 * min(k, 20)                 # frozen from the 21st message (0.2 s)
        monitor.process(motor_states=one(_motor(stamp, value), stamp), now_ns=stamp)
        monitor.process(joint_states=one((stamp, NAMES, np.full(6, value + 0.01),
                                          np.full(6, value), effort), stamp), now_ns=stamp)
    a = monitor.assess(T0 + 69 * DT)
    # Valid samples up to 0.2 s after the values stopped changing (the 20th message), then
    # frozen ones: the age counts from the last valid one.
    assert not a.valid.any() and np.all(a.frozen_for[0] > 0.2)
    np.testing.assert_allclose(a.age[0], 0.3, rtol=1e-9)


def test_unknown_joints_are_ignored_missing_ones_go_stale(classifier):
    monitor = make_monitor(classifier)
    names = NAMES[:5] + ('gripper',)          # joint_6 missing, gripper unknown
    end, _ = feed(monitor, 150, names=names)
    assert monitor.assess(end).valid[0].tolist() == [True] * 5 + [False]
    assert monitor.rejected['unknown_joint'] == 300   # joint and motor states


def test_a_joint_that_vanishes_mid_stream_goes_stale(classifier):
    monitor = make_monitor(classifier)
    end, _ = feed(monitor, 50)
    later, _ = feed(monitor, 150, start=end, names=NAMES[:5])
    arrival = later - DT + MS
    a = monitor.assess(arrival)
    # Its last valid sample arrived 150 samples (1.5 s) ago: more than stale_timeout.
    assert a.valid[0].tolist() == [True] * 5 + [False]
    assert a.age[0, 5] == pytest.approx(1.5)


def test_torque_sensor_deflection_is_effort_over_stiffness(classifier):
    monitor = make_monitor(classifier, deflection_source='torque_sensor')
    stiffness = np.array(DEFAULTS['joint_stiffness'])
    beta = np.linspace(0.001, 0.006, 6)
    for k in range(30):
        stamp = T0 + k * DT
        monitor.process(joint_states=one((stamp, NAMES, np.zeros(6), np.full(6, k * 0.01),
                                          stiffness * beta), stamp), now_ns=stamp)
    a = monitor.assess(T0 + 29 * DT)
    assert a.valid.all()
    np.testing.assert_allclose(a.deflection[0], beta * LENGTH, rtol=1e-12)
    # Without effort the message cannot be used.
    monitor.process(joint_states=one((T0 + 30 * DT, NAMES, np.zeros(6), np.zeros(6), []),
                                     T0 + 30 * DT), now_ns=T0 + 30 * DT)
    assert monitor.rejected['length_mismatch'] == 1


def test_model_deflection_follows_eq_10(classifier):
    # beta = -I_arm alpha / S: for a constant 2 rad/s^2 link acceleration, exactly that.
    monitor = make_monitor(classifier, deflection_source='model')
    for k in range(30):
        stamp = T0 + k * DT
        monitor.process(joint_states=one((stamp, NAMES, np.zeros(6), np.full(6, 2.0 * k * 0.01),
                                          []), stamp), now_ns=stamp)
    a = monitor.assess(T0 + 29 * DT)
    inertia = np.array(DEFAULTS['inertia_without_payload'])
    stiffness = np.array(DEFAULTS['joint_stiffness'])
    np.testing.assert_allclose(a.deflection[0], inertia * 2.0 / stiffness * LENGTH, rtol=1e-9)
    assert a.valid.all()


@pytest.mark.parametrize('noise, bound', [(0.0, 0.012), (1e-5, 0.012)])
def test_model_deflection_against_the_simulators_true_beta(classifier, noise, bound):
    """
    The model source on the simulator's own stream (100 Hz, velocities): RMS error of |beta| L.

    The simulator obeys eq. 10 exactly, so the error is the acceleration estimate's: measured
    0.83 % with sensor noise off and on (documented in the README).
    """
    stream = Stream(DEFAULTS, 100.0, 30.0, noise_std=noise, seed=4)
    position, velocity, _ = stream.joint_states()
    messages = [(int(t), NAMES, position[k], velocity[k], []) for k, t in
                enumerate(stream.stamps_ns)]
    monitor = make_monitor(classifier, deflection_source='model')
    arrival = stream.stamps_ns + MS
    a = monitor.process(joint_states=Messages(batch_of(messages), arrival),
                        now_ns=int(arrival[-1]), assess_each=True)
    exact = np.abs(stream.states[:, :, 1]) * LENGTH
    settled = stream.stamps_ns - stream.stamps_ns[0] > 3e9
    error = a.deflection[settled] - exact[settled]
    rms = np.sqrt(np.mean(error ** 2, axis=0)) / np.sqrt(np.mean(exact[settled] ** 2, axis=0))
    assert np.all(rms <= bound), rms
    assert a.valid[settled].all()


# Positions only (velocities stripped): documented accuracy (RMS error of the tip acceleration
# relative to its RMS, worst joint, 4 seeds) at the window the monitor suggests, with sensor
# noise off and at the default 1e-5 rad.
POSITION_ONLY = [
    (5.0, 0.9, 0.0, 0.55),       # measured 0.504 (either noise): the window spans 0.8 s
    (5.0, 0.9, 1e-5, 0.55),      # of a motion whose components have periods of 2-4 s
    (30.0, 0.15, 0.0, 0.02),     # measured 0.016
    (30.0, 0.15, 1e-5, 0.06),    # measured 0.046-0.048
    (250.0, 0.1, 0.0, 0.012),    # measured 0.009
    (250.0, 0.1, 1e-5, 0.06),    # measured 0.044-0.046
]


@pytest.mark.parametrize('rate, window, noise, bound', POSITION_ONLY)
def test_positions_only_acceleration_at_5_30_250_hz(classifier, rate, window, noise, bound):
    stream = Stream(DEFAULTS, rate, 60.0, noise_std=noise, seed=2)
    position, _, _ = stream.joint_states()
    messages = [(int(t), NAMES, position[k], [], []) for k, t in enumerate(stream.stamps_ns)]
    arrival = stream.stamps_ns + MS
    default = make_monitor(classifier, deflection_source='model')
    default.process(joint_states=Messages(batch_of(messages), arrival), now_ns=int(arrival[-1]))
    advice = default.window_advice
    if rate < 250.0:
        # The default 0.1 s window is too short at this rate: said, with the window to use.
        assert advice is not None and advice.suggested_window_s == window
        assert advice.observed_rate_hz == pytest.approx(rate)
        assert advice.samples_needed == 5                 # degree 3 fit + 2
        assert not default.assess(int(arrival[-1])).valid.any()
    else:
        assert advice is None
    monitor = make_monitor(classifier, deflection_source='model', estimation_window=window)
    a = monitor.process(joint_states=Messages(batch_of(messages), arrival),
                        now_ns=int(arrival[-1]), assess_each=True)
    assert monitor.window_advice is None
    settled = stream.stamps_ns - stream.stamps_ns[0] > 3e9
    exact = np.abs(stream.link_acceleration[settled]) * LENGTH
    error = a.acceleration[settled] - exact
    rms = np.sqrt(np.mean(error ** 2, axis=0)) / np.sqrt(np.mean(exact ** 2, axis=0))
    assert np.all(rms <= bound), rms
    assert a.valid[settled].all()


def test_window_advice_for_a_slow_velocity_stream(classifier):
    monitor = make_monitor(classifier, deflection_source='model')
    for k in range(10):                                  # 5 Hz, velocities
        stamp = T0 + k * 200 * MS
        monitor.process(joint_states=one((stamp, NAMES, np.zeros(6), np.full(6, 0.1 * k), []),
                                         stamp), now_ns=stamp)
    advice = monitor.window_advice
    assert advice.samples_in_window == 1 and advice.samples_needed == 4
    assert advice.suggested_window_s == 0.7             # 3.5 intervals of 0.2 s
    assert 'set estimation_window to at least 0.7 s' in advice.message(0.1)


@pytest.mark.parametrize('samples, advised', [(3, False), (4, True)])
def test_window_advice_needs_four_samples_to_tell_the_rate(classifier, samples, advised):
    monitor = make_monitor(classifier, deflection_source='model')
    for k in range(samples):
        stamp = T0 + k * 200 * MS
        monitor.process(joint_states=one((stamp, NAMES, np.zeros(6), np.zeros(6), []), stamp),
                        now_ns=stamp)
    assert (monitor.window_advice is not None) == advised


def test_window_advice_takes_the_median_of_the_last_15_intervals(classifier):
    monitor = make_monitor(classifier, deflection_source='model')
    intervals = [300] * 8 + [100] * 8 + [300] * 7            # ms; the last 15: 8 x 100 ms
    stamp = T0
    for k, interval in enumerate([0] + intervals):
        stamp += interval * MS
        monitor.process(joint_states=one((stamp, NAMES, np.zeros(6), np.full(6, 0.1 * k), []),
                                         stamp), now_ns=stamp)
    assert monitor.window_advice.observed_rate_hz == pytest.approx(10.0)
    assert monitor.window_advice.suggested_window_s == 0.35   # 3.5 intervals of 0.1 s


@pytest.mark.parametrize('value, rounded', [
    (0.7, 0.7), (0.4305, 0.44), (0.0123, 0.013), (12.3, 13.0), (0.099, 0.099),
    (0.07 * (1 + 1e-12), 0.07),     # float noise is not rounded up to the next digit
])
def test_the_suggested_window_is_rounded_up_to_two_significant_digits(value, rounded):
    assert round_up(value) == rounded


# ---- dual encoders: pairing by stamp -------------------------------------------------------

def _pair_monitor(classifier):
    return make_monitor(classifier)


def _motor(stamp, value):
    return (stamp, NAMES, np.full(6, value), [], [])


def _joint(stamp, link, velocity=0.0):
    return (stamp, NAMES, np.full(6, link), np.full(6, velocity), [])


def _prime(monitor, start=T0, count=10):
    """Give the estimator enough samples; return the next stamp."""
    for k in range(count):
        stamp = start + k * DT
        monitor.process(motor_states=one(_motor(stamp, 0.0), stamp), now_ns=stamp)
        monitor.process(joint_states=one(_joint(stamp, 0.0), stamp), now_ns=stamp)
    return start + count * DT


def test_motor_state_first_pairs_exactly_at_once(classifier):
    monitor = _pair_monitor(classifier)
    stamp = _prime(monitor)
    monitor.process(motor_states=one(_motor(stamp, 0.25), stamp), now_ns=stamp)
    a = monitor.process(joint_states=one(_joint(stamp, 0.5), stamp + MS), now_ns=stamp + MS,
                        assess_each=True)
    assert len(a) == 1 and a.now_ns[0] == stamp + MS
    np.testing.assert_allclose(a.deflection[0], 0.25 * LENGTH, rtol=1e-12)
    assert monitor.pairings['paired_exact'] == 11


def test_joint_state_first_waits_for_its_own_motor_state(classifier):
    monitor = _pair_monitor(classifier)
    stamp = _prime(monitor)
    # An older motor state of another stamp is there: the joint state does not take it.
    monitor.process(motor_states=one(_motor(stamp - 1, 9.0), stamp), now_ns=stamp)
    waiting = monitor.process(joint_states=one(_joint(stamp, 0.5), stamp + MS),
                              now_ns=stamp + MS, assess_each=True)
    assert len(waiting) == 0 and monitor.pending == 1
    arrived = stamp + 30 * MS                              # within motor_state_max_age
    a = monitor.process(motor_states=one(_motor(stamp, 0.2), arrived), now_ns=arrived,
                        assess_each=True)
    assert len(a) == 1 and a.now_ns[0] == arrived and monitor.pending == 0
    np.testing.assert_allclose(a.deflection[0], 0.3 * LENGTH, rtol=1e-12)
    assert monitor.pairings == {'paired_exact': 11, 'paired_approximate': 0,
                                'unpaired_before_motor_states': 0}


def test_without_its_own_motor_state_the_nearest_one_after_the_maximum_age(classifier):
    monitor = _pair_monitor(classifier)
    stamp = _prime(monitor)
    monitor.process(motor_states=one(_motor(stamp - 3 * MS, 0.1), stamp), now_ns=stamp)
    monitor.process(motor_states=one(_motor(stamp + 4 * MS, 0.3), stamp + 4 * MS),
                    now_ns=stamp + 4 * MS)
    arrival = stamp + 5 * MS
    assert len(monitor.process(joint_states=one(_joint(stamp, 0.5), arrival), now_ns=arrival,
                               assess_each=True)) == 0
    # 49.999 ms later it still waits; at 50 ms (motor_state_max_age) it takes the nearest.
    assert len(monitor.process(now_ns=arrival + 50 * MS - 1, assess_each=True)) == 0
    a = monitor.process(now_ns=arrival + 50 * MS + 7, assess_each=True)
    assert len(a) == 1 and a.now_ns[0] == arrival + 50 * MS
    np.testing.assert_allclose(a.deflection[0], 0.4 * LENGTH, rtol=1e-12)   # |0.5 - 0.1|
    assert monitor.pairings == {'paired_exact': 10, 'paired_approximate': 1,
                                'unpaired_before_motor_states': 0}


@pytest.mark.parametrize('arrived', [-500 * MS, 50 * MS])    # max_sample_gap before, max age after
def test_its_own_motor_state_pairs_exactly_at_the_ends_of_the_arrival_window(classifier, arrived):
    monitor = _pair_monitor(classifier)
    stamp = _prime(monitor) + 590 * MS                        # the primed ones are 600 ms older
    arrival = stamp + MS
    events = [(arrival + arrived, 'motor_states', _motor(stamp, 0.2)),
              (arrival, 'joint_states', _joint(stamp, 0.5))]
    for at, topic, message in sorted(events, key=lambda e: e[0]):
        a = monitor.process(now_ns=at, assess_each=True, **{topic: one(message, at)})
    assert monitor.pairings['paired_exact'] == 11 and len(a) == 1
    np.testing.assert_allclose(a.deflection[0], 0.3 * LENGTH, rtol=1e-12)


def test_a_stamp_that_came_twice_pairs_with_the_copy_that_arrived_in_its_window(classifier):
    monitor = _pair_monitor(classifier)
    stamp = _prime(monitor)
    monitor.process(motor_states=one(_motor(stamp, 9.0), stamp), now_ns=stamp)
    again = stamp + 500 * MS + 1                              # after max_sample_gap: kept
    monitor.process(motor_states=one(_motor(stamp, 0.2), again), now_ns=again)
    # An older stamp, reordered, arrives after it: not a copy.
    monitor.process(motor_states=one(_motor(stamp - 5 * MS, 7.0), again + MS),
                    now_ns=again + MS)
    arrival = again + 500 * MS                                # the first copy is too old now
    a = monitor.process(joint_states=one(_joint(stamp, 0.5), arrival), now_ns=arrival,
                        assess_each=True)
    assert monitor.rejected['stamp_not_increasing'] == 0 and len(a) == 1
    assert monitor.pairings['paired_exact'] == 11
    np.testing.assert_allclose(a.deflection[0], 0.3 * LENGTH, rtol=1e-12)


@pytest.mark.parametrize('first, joint, second, exact, motor', [
    # arrivals [ms] of two copies of the joint state's stamp (0.1, then 0.2) and of the joint
    # state, all taken in one block: the copy that arrived in the joint state's window
    (0, 400, 501, True, 0.1),        # the second arrived after the window
    (0, 500, 551, True, 0.1),        # the first exactly max_sample_gap before
    (0, 510, 560, True, 0.2),        # the second exactly motor_state_max_age after
    (0, 500, 540, True, 0.2),        # both in the window: the one that arrived last
])
def test_copies_of_a_stamp_taken_in_one_block_pair_in_the_arrival_window(
        classifier, first, joint, second, exact, motor):
    monitor = _pair_monitor(classifier)
    stamp = _prime(monitor, count=3)
    t = stamp + 100 * MS
    copies = batch_of([_motor(stamp, 0.1), _motor(stamp, 0.2)])
    a = monitor.process(motor_states=Messages(copies, np.array([t + first * MS, t + second * MS])),
                        joint_states=one(_joint(stamp, 0.5), t + joint * MS),
                        now_ns=t + second * MS, assess_each=True)
    assert monitor.rejected['stamp_not_increasing'] == 0 and len(a) == 1
    assert monitor.pairings['paired_exact'] == 3 + exact
    np.testing.assert_allclose(a.deflection[0], (0.5 - motor) * LENGTH, rtol=1e-12)


def test_joint_states_ready_are_used_before_one_still_waiting(classifier):
    monitor = _pair_monitor(classifier)
    stamp = _prime(monitor)
    joints = batch_of([_joint(stamp, 0.5), _joint(stamp + DT, 0.5), _joint(stamp + 2 * DT, 0.5)])
    arrival = stamp + 2 * DT
    a = monitor.process(motor_states=one(_motor(stamp, 0.2), arrival),
                        joint_states=Messages(joints, np.full(3, arrival)), now_ns=arrival,
                        assess_each=True)
    assert len(a) == 1 and a.stamp_ns[0] == stamp and monitor.pending == 2


def test_a_flood_of_layouts_keeps_at_most_64(classifier):
    monitor = make_monitor(classifier)
    for i in range(130):
        names = NAMES[:5] + (f'garbage_{i}',)
        monitor.process(joint_states=one((T0 + i * DT, names, np.zeros(6), np.zeros(6), []),
                                         T0 + i * DT), now_ns=T0 + i * DT)
        assert len(monitor.layouts) <= 64
    assert len(monitor.layouts) == 130 - 128             # cleared when 64 were held, twice


def test_trimming_keeps_the_motor_states_a_joint_state_can_still_pair_with(classifier):
    monitor = _pair_monitor(classifier)
    for k in range(64):                    # the 64th triggers a trim at T0 + 630 ms
        monitor.process(motor_states=one(_motor(T0 + k * DT, 0.01 * k), T0 + k * DT),
                        now_ns=T0 + k * DT)
    now = T0 + 63 * DT
    # The motor state of T0 + 130 ms arrived exactly max_sample_gap before: still a partner.
    a = monitor.process(joint_states=one(_joint(T0 + 13 * DT, 0.5), now), now_ns=now,
                        assess_each=True)
    assert monitor.pairings['paired_exact'] == 1 and len(a) == 1
    np.testing.assert_allclose(a.deflection[0], (0.5 - 0.13) * LENGTH, rtol=1e-12)


def test_more_recent_motor_states_than_the_history_holds_drop_the_oldest(classifier):
    monitor = _pair_monitor(classifier)
    count = MOTOR_HISTORY + 616
    stamps = T0 + 20_000 * np.arange(count)                   # 20 us apart, in one block
    block = batch_of([_motor(int(stamp), 0.0) for stamp in stamps])
    monitor.process(motor_states=Messages(block, np.full(count, T0)), now_ns=T0)
    # The oldest 616 are gone; the newest MOTOR_HISTORY remain.
    joints = batch_of([_joint(int(stamps[i]), 0.5) for i in (615, 616, count - 1)])
    monitor.process(joint_states=Messages(joints, np.full(3, T0)), now_ns=T0 + 50 * MS)
    assert monitor.pairings == {'paired_exact': 2, 'paired_approximate': 1,
                                'unpaired_before_motor_states': 0}


def test_the_nearest_of_two_copies_of_a_stamp_is_the_one_that_arrived_last(classifier):
    monitor = _pair_monitor(classifier)
    stamp = _prime(monitor, count=3) + 100 * MS
    # The stamp came twice (more than max_sample_gap apart), reordered behind a newer one.
    monitor.process(motor_states=one(_motor(stamp + 20 * MS, 9.0), stamp), now_ns=stamp)
    monitor.process(motor_states=one(_motor(stamp, 0.1), stamp + MS), now_ns=stamp + MS)
    arrival = stamp + 501 * MS                    # the first copy max_sample_gap before
    monitor.process(joint_states=one(_joint(stamp + 3 * MS, 0.5), arrival), now_ns=arrival)
    monitor.process(motor_states=one(_motor(stamp, 0.2), arrival + MS), now_ns=arrival + MS)
    a = monitor.process(now_ns=arrival + 50 * MS, assess_each=True)
    assert monitor.pairings['paired_approximate'] == 1 and len(a) == 1
    np.testing.assert_allclose(a.deflection[0], 0.3 * LENGTH, rtol=1e-12)


def _large_history(classifier):
    """Return a monitor with 3000 motor states 0.1 ms apart, a stamp among them, their arrival."""
    monitor = _pair_monitor(classifier)
    base = T0 + 20 * 10 ** 9
    stamps = base + 100_000 * np.arange(3000)
    block = batch_of([_motor(int(t), 0.0) for t in stamps])
    monitor.process(motor_states=Messages(block, np.full(3000, base)), now_ns=base)
    return monitor, int(stamps[1500]) + 50_000, base


def test_the_nearest_of_many_copies_does_not_depend_on_the_history_size(classifier):
    # Two copies of one stamp, max_sample_gap apart, both in the window of a joint state near it.
    monitor, copy, base = _large_history(classifier)
    monitor.process(motor_states=one(_motor(copy, 0.1), base + MS), now_ns=base + MS)
    arrival = base + 501 * MS
    monitor.process(joint_states=one(_joint(copy + 10_000, 0.5), arrival), now_ns=arrival)
    monitor.process(motor_states=one(_motor(copy, 0.2), arrival + MS), now_ns=arrival + MS)
    a = monitor.process(now_ns=arrival + 50 * MS, assess_each=True)
    np.testing.assert_allclose(a.deflection[0], 0.3 * LENGTH, rtol=1e-12)


def test_a_repeat_is_found_whatever_the_order_of_the_copies_in_a_large_history(classifier):
    # The stamp comes twice (max_sample_gap apart), then a third time at once.
    monitor, copy, base = _large_history(classifier)
    for arrival in (base + MS, base + 502 * MS, base + 503 * MS):
        monitor.process(motor_states=one(_motor(copy, 0.1), arrival), now_ns=arrival)
    assert monitor.rejected['stamp_not_increasing'] == 1


def test_without_any_motor_state_joint_states_are_used_without_deflection(classifier):
    monitor = _pair_monitor(classifier)
    monitor.process(joint_states=one(_joint(T0, 0.5), T0), now_ns=T0)
    a = monitor.process(now_ns=T0 + 50 * MS, assess_each=True)
    assert len(a) == 1 and monitor.pending == 0 and not a.valid.any()
    # No motor state has come at all (at start DDS may match motor_states after joint_states):
    # counted, not a rejection, and the monitor says it is waiting for them.
    assert monitor.rejected['no_motor_state'] == 0
    assert monitor.pairings == {'paired_exact': 0, 'paired_approximate': 0,
                                'unpaired_before_motor_states': 1}
    assert monitor.awaiting_motor_states
    monitor.process(motor_states=one(_motor(T0 + 60 * MS, 0.2), T0 + 60 * MS),
                    now_ns=T0 + 60 * MS)
    assert not monitor.awaiting_motor_states


@pytest.mark.parametrize('joint_after_motor, rejected', [(-1, 0), (0, 0), (1, 1)])
def test_an_unpaired_joint_state_is_rejected_only_if_it_came_after_the_first_motor_state(
        classifier, joint_after_motor, rejected):
    monitor = _pair_monitor(classifier)
    first = T0 + 10 * MS                       # the first motor state's arrival
    arrival = first + joint_after_motor
    # Its stamp is 60 ms after the joint state's (more than motor_state_max_age): no pair.
    motor, joint = _motor(T0 + 60 * MS, 0.2), _joint(T0, 0.5)
    if joint_after_motor == 0:                 # one block, as the node takes a wake-up's
        monitor.process(motor_states=one(motor, first), joint_states=one(joint, arrival),
                        now_ns=first)
    else:
        for at, kind, message in sorted([(first, 'motor_states', motor),
                                         (arrival, 'joint_states', joint)]):
            monitor.process(now_ns=at, **{kind: one(message, at)})
    a = monitor.process(now_ns=arrival + 50 * MS, assess_each=True)
    assert len(a) == 1 and monitor.pending == 0
    assert monitor.rejected['no_motor_state'] == rejected
    assert monitor.pairings == {'paired_exact': 0, 'paired_approximate': 0,
                                'unpaired_before_motor_states': 1 - rejected}
    assert not monitor.awaiting_motor_states


def test_its_own_motor_state_after_the_maximum_age_is_too_late(classifier):
    monitor = _pair_monitor(classifier)
    stamp = _prime(monitor)
    arrival = stamp + MS
    monitor.process(joint_states=one(_joint(stamp, 0.5), arrival), now_ns=arrival)
    # Its partner arrives 50 ms + 1 ns after it: the joint state has been settled without it.
    late = arrival + 50 * MS + 1
    a = monitor.process(motor_states=one(_motor(stamp, 0.2), late), now_ns=late,
                        assess_each=True)
    # It took the nearest arrived in time: the primed one 10 ms before it (motor 0.0), not
    # its own (motor 0.2), which came too late.
    assert monitor.pairings == {'paired_exact': 10, 'paired_approximate': 1,
                                'unpaired_before_motor_states': 0}
    assert len(a) == 1 and a.now_ns[0] == arrival + 50 * MS
    np.testing.assert_allclose(a.deflection[0], 0.5 * LENGTH, rtol=1e-12)


def test_nothing_near_in_stamp_means_no_motor_state(classifier):
    monitor = _pair_monitor(classifier)
    stamp = _prime(monitor)
    arrival = stamp + MS
    monitor.process(joint_states=one(_joint(stamp + 60 * MS, 0.5), arrival), now_ns=arrival)
    monitor.process(now_ns=arrival + 50 * MS)
    assert monitor.rejected['no_motor_state'] == 1


def _late_partner(classifier, motor_stamp, motor_arrival):
    """Settle a joint state (link 0.5) 100 ms after the primed ones with one motor state (0.2)."""
    monitor = _pair_monitor(classifier)
    stamp = _prime(monitor) + 90 * MS            # the primed motor states are 100 ms older
    arrival = stamp + MS
    events = [(arrival + motor_arrival, 'motor_states', _motor(stamp + motor_stamp, 0.2)),
              (arrival, 'joint_states', _joint(stamp, 0.5))]
    for at, topic, message in sorted(events, key=lambda e: e[0]):
        monitor.process(now_ns=at, **{topic: one(message, at)})
    a = monitor.process(now_ns=arrival + 50 * MS, assess_each=True)
    assert len(a) == 1 and monitor.pending == 0
    return monitor, a


@pytest.mark.parametrize('motor_stamp', [-50 * MS, 50 * MS])
def test_the_nearest_motor_state_may_be_exactly_the_maximum_age_away_in_stamp(
        classifier, motor_stamp):
    monitor, a = _late_partner(classifier, motor_stamp, motor_arrival=0)
    assert monitor.pairings['paired_approximate'] == 1
    np.testing.assert_allclose(a.deflection[0], 0.3 * LENGTH, rtol=1e-12)


@pytest.mark.parametrize('motor_stamp', [-50 * MS - 1, 50 * MS + 1])
def test_a_motor_state_farther_than_the_maximum_age_in_stamp_does_not_pair(
        classifier, motor_stamp):
    monitor, _ = _late_partner(classifier, motor_stamp, motor_arrival=0)
    assert monitor.rejected['no_motor_state'] == 1
    assert monitor.pairings['paired_approximate'] == 0


@pytest.mark.parametrize('arrived, pairs', [
    (-500 * MS, True), (-500 * MS - 1, False),     # max_sample_gap before the joint state
])
def test_candidates_arrived_at_most_max_sample_gap_before_the_joint_state(
        classifier, arrived, pairs):
    monitor, _ = _late_partner(classifier, 3 * MS, motor_arrival=arrived)
    assert monitor.pairings['paired_approximate'] == int(pairs)
    assert monitor.rejected['no_motor_state'] == int(not pairs)


def test_a_candidate_arriving_exactly_at_the_deadline_pairs(classifier):
    monitor = _pair_monitor(classifier)
    stamp = _prime(monitor) + 90 * MS
    arrival = stamp + MS
    monitor.process(joint_states=one(_joint(stamp, 0.5), arrival), now_ns=arrival)
    deadline = arrival + 50 * MS
    a = monitor.process(motor_states=one(_motor(stamp + 3 * MS, 0.2), deadline),
                        now_ns=deadline, assess_each=True)
    assert monitor.pairings['paired_approximate'] == 1 and len(a) == 1
    np.testing.assert_allclose(a.deflection[0], 0.3 * LENGTH, rtol=1e-12)


def test_assess_settles_joint_states_that_waited_the_maximum_age(classifier):
    monitor = _pair_monitor(classifier)
    stamp = _prime(monitor)
    arrival = stamp + MS
    monitor.process(joint_states=one(_joint(stamp, 0.5), arrival), now_ns=arrival)
    assert monitor.pending == 1
    a = monitor.assess(arrival + 50 * MS)
    assert monitor.pending == 0 and monitor.pairings['paired_approximate'] == 1
    assert a.stamp_ns[0] == stamp


GAP = 500 * MS          # max_sample_gap


@pytest.mark.parametrize('blocks, dropped', [
    # (stamps after T0 in ms, arrival after T0 in ns) per block of motor states
    ([([0], 0), ([0], MS)], 1),                              # the newest stamp again
    ([([0, 0], 0)], 1),                                      # twice in one block
    ([([0], 0), ([10, 20, 20], MS)], 1),                     # twice in a newer block
    ([([0, 10, 20], 0), ([10], MS)], 1),                     # an older stamp again, reordered
    ([([0, 10, 20], 0), ([20, 15], MS)], 1),                 # the newest again, with an older
    ([([0, 10], 0), ([5, 10], GAP)], 1),                     # exactly max_sample_gap later
    ([([0, 10], 0), ([5, 10], GAP + 1)], 0),                 # later: a restarted publisher
    ([([0, 10], 0), ([10], GAP + 1), ([10], GAP + 2)], 1),   # came twice, then again
    ([([0], 0), ([0, 0], MS)], 2),                           # again, twice in one block
    ([([0, 0], [0, GAP])], 1),                               # in one block, max_sample_gap apart
    ([([0, 0], [0, GAP + 1])], 0),                           # ... and later: came twice
    ([([0, 10, 0], [0, 2 * GAP, 2 * GAP])], 0),              # the one before it is not its copy
])
def test_a_motor_state_repeating_a_recent_stamp_is_dropped(classifier, blocks, dropped):
    monitor = _pair_monitor(classifier)
    count = 0
    for stamps, arrival in blocks:
        block = batch_of([_motor(T0 + stamp * MS, 0.0) for stamp in stamps])
        arrivals = T0 + np.broadcast_to(np.asarray(arrival, dtype=np.int64), (len(stamps),))
        monitor.process(motor_states=Messages(block, arrivals), now_ns=int(arrivals[-1]))
        count += len(stamps)
    assert monitor.rejected['stamp_not_increasing'] == dropped
    assert monitor.accepted['motor_states'] == count - dropped
    assert monitor.received['motor_states'] == count


def test_motor_states_with_bad_values_are_counted_per_message(classifier):
    monitor = _pair_monitor(classifier)
    stamp = _prime(monitor)
    nan_two, nan_one, good = np.zeros(6), np.zeros(6), np.full(6, 0.1)
    nan_two[[2, 3]] = np.nan, np.inf
    nan_one[0] = np.nan
    extra = NAMES + ('gripper',)
    block = batch_of([(stamp, NAMES, nan_two, [], []), (stamp + DT, NAMES, nan_one, [], []),
                      (stamp + 2 * DT, NAMES[:5], good[:5], [], []),     # joint_6 absent
                      (stamp + 3 * DT, extra, np.zeros(7), [], []),
                      (stamp + 4 * DT, extra, np.zeros(7), [], [])])
    monitor.process(motor_states=Messages(block, np.full(5, stamp)), now_ns=stamp)
    assert monitor.rejected['non_finite'] == 2          # messages, not values; absent is fine
    assert monitor.rejected['unknown_joint'] == 2
    assert monitor.accepted['motor_states'] == 15
    # The NaN joints of a motor state do not update their deflection (0 from the primed
    # states); its other joints do.
    a = monitor.process(joint_states=one(_joint(stamp, 0.5), stamp), now_ns=stamp,
                        assess_each=True)
    np.testing.assert_allclose(a.deflection[0], np.where(np.isfinite(nan_two), 0.5, 0.0) * LENGTH,
                               rtol=1e-12)
    # A reordered one (older than the newest) is checked the same way.
    monitor.process(motor_states=one((stamp + DT // 2, NAMES, nan_one, [], []), stamp),
                    now_ns=stamp)
    assert monitor.rejected['non_finite'] == 3


def test_from_values_applies_the_joint_scales(classifier):
    scales = {'acceleration': 0.1, 'moment_of_inertia': 0.02, 'deflection': 0.2}
    values = resolve(dict(DEFAULTS, **{f'fuzzy.{name}.joint_scale': [scale] * 6
                                       for name, scale in scales.items()}), MONITOR_PARAMETERS)
    monitor = StabilityMonitor.from_values(values)
    end, _ = feed(monitor, 40, beta=0.02, accel=4.0)
    a = monitor.assess(end)
    # The fuzzy system saw each input divided by its scale; the reported values are unscaled.
    expected = classifier.evaluate(a.acceleration / 0.1, a.moment_of_inertia / 0.02,
                                   a.deflection / 0.2)
    np.testing.assert_allclose(a.score, expected.score, rtol=1e-12)
    np.testing.assert_allclose(a.acceleration[0], 4.0 * LENGTH, rtol=1e-6)
    unscaled = classifier.evaluate(a.acceleration, a.moment_of_inertia, a.deflection)
    assert np.abs(unscaled.score - a.score).max() > 0.1


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.integers(0, 40), st.integers(0, 45)), min_size=20, max_size=60))
def test_any_arrival_order_gives_the_deflection_of_the_same_stamp(delays):
    """
    Interleaved topics, motor states reordered: each message arrives up to 45 ms late.

    Joint states keep their order (as DDS delivers one writer's samples; a reordered joint
    state is dropped, tested above); motor states may come in any order.
    """
    classifier = StabilityClassifier.default()
    monitor = make_monitor(classifier)
    rng = np.random.default_rng(len(delays))
    link = rng.normal(size=(len(delays), 6))
    motor = rng.normal(size=(len(delays), 6))
    events = []
    joint_arrival = 0
    for k, (joint_delay, motor_delay) in enumerate(delays):
        stamp = T0 + k * DT
        joint_arrival = max(stamp + joint_delay * MS, joint_arrival + 1)
        events.append((joint_arrival, 1, k))
        events.append((stamp + motor_delay * MS, 0, k))
    events.sort()
    results = []
    for arrival, is_joint, k in events:
        stamp = T0 + k * DT
        if is_joint:
            block = {'joint_states': one((stamp, NAMES, link[k], np.zeros(6), []), arrival)}
        else:
            block = {'motor_states': one((stamp, NAMES, motor[k], [], []), arrival)}
        results.append(monitor.process(now_ns=arrival, assess_each=True, **block))
    a = [r for r in results if len(r)]
    deflection = np.concatenate([r.deflection for r in a])
    stamps = np.concatenate([r.stamp_ns for r in a])
    order = (stamps - T0) // DT
    np.testing.assert_allclose(deflection, np.abs(link[order] - motor[order]) * LENGTH,
                               rtol=1e-12)
    assert monitor.pairings['paired_exact'] == len(delays)
    # Joint states are used in order, each at most motor_state_max_age after it arrived.
    arrivals = {k: arrival for arrival, is_joint, k in events if is_joint}
    used_at = np.concatenate([r.now_ns for r in a])
    assert list(order) == sorted(order)
    assert all(0 <= used_at[i] - arrivals[k] <= 50 * MS for i, k in enumerate(order))


# ---- the same result however the stream is cut into blocks ------------------------------

def _faulty_stream(rng, steps=400):
    """Joint and motor states with faults of every kind, and their arrival times."""
    stream = Stream(DEFAULTS, 100.0, steps / 100.0, seed=int(rng.integers(0, 1000)))
    position, velocity, effort = stream.joint_states()
    motor = stream.motor_states()[0]
    joint_messages, motor_messages = [], []
    for k, base in enumerate(stream.stamps_ns.tolist()):
        pause = 2 * 10 ** 9 if k >= 250 else 0               # 2 s without data: STALE, restart
        stamp = base + pause
        names = NAMES
        p, v = position[k].copy(), velocity[k].copy()
        kind = rng.random()
        if 150 <= k < 200:
            p, v = position[149], velocity[149]              # frozen source for 0.5 s
        elif kind < 0.03:
            p = p[:5]                                        # length mismatch
        elif kind < 0.06:
            v[rng.integers(0, 6)] = np.nan                   # non-finite
        elif kind < 0.08:
            names = NAMES[:4] + ('tool',) + NAMES[5:]        # unknown, one joint missing
        elif kind < 0.10 and 10 < k < 250:
            stamp = stream.stamps_ns[k - 3]                  # reordered
        delay = 0 if 150 <= k < 200 else int(rng.integers(0, 30)) * MS
        joint_arrival = stamp + delay
        joint_messages.append(((int(stamp), names, p, v, effort[k]), joint_arrival))
        if rng.random() > 0.05 and not 300 <= k < 320:       # motor states lost
            motor_messages.append(((base + pause, NAMES, motor[k], [], []),
                                   base + pause + int(rng.integers(0, 70)) * MS))
    return joint_messages, motor_messages


def _run_blocks(classifier, joint_messages, motor_messages, cuts, **settings):
    """Feed the stream cut at ``cuts``: an assessment per joint state used and every 25 ms."""
    monitor = make_monitor(classifier, frozen_timeout=0.2, **settings)
    events = sorted([(a, 0, m) for m, a in motor_messages]
                    + [(a, 1, m) for m, a in joint_messages], key=lambda e: (e[0], e[1]))
    bounds = [0] + sorted(set(cuts)) + [len(events)]
    ticks = np.arange(events[0][0] - 30 * MS, events[-1][0] + 100 * MS, 25 * MS)
    previous = -np.inf
    results = []
    for start, stop in zip(bounds, bounds[1:]):
        part = events[start:stop]
        if not part:
            continue
        blocks = {}
        for kind, name in ((0, 'motor_states'), (1, 'joint_states')):
            chosen = [(m, a) for a, k, m in part if k == kind]
            if chosen:
                blocks[name] = Messages(batch_of([m for m, _ in chosen]),
                                        np.array([a for _, a in chosen], dtype=np.int64))
        # Up to just before the last arrival: the next block may hold one of the same time.
        now = part[-1][0] - 1 if stop < len(events) else part[-1][0] + 100 * MS
        assess_at = ticks[(ticks > previous) & (ticks <= now)]
        previous = now
        results.append(monitor.process(now_ns=now, assess_each=True, assess_at=assess_at,
                                       **blocks))
    return monitor, results


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10_000), st.lists(st.integers(1, 799), max_size=30))
# Found by this test: a requested instant before the first row of a block that adds no sample
# (frozen values) was graded from an older fit window.
@example(seed=2174, cuts=[721, 30, 63, 427, 451, 174, 228, 232, 182, 76, 522, 798, 77, 366,
                          370, 353, 84, 135])
def test_any_cut_into_blocks_gives_the_same_result(seed, cuts):
    classifier = StabilityClassifier.default()
    rng = np.random.default_rng(seed)
    joint_messages, motor_messages = _faulty_stream(rng)
    total = len(joint_messages) + len(motor_messages)
    one_by_one, single = _run_blocks(classifier, joint_messages, motor_messages,
                                     list(range(1, total)))
    blocks, cut = _run_blocks(classifier, joint_messages, motor_messages,
                              [c for c in cuts if c < total])
    assert one_by_one.rejected == blocks.rejected and one_by_one.pairings == blocks.pairings
    assert one_by_one.accepted == blocks.accepted
    assert one_by_one.rejected['frozen'] > 0 and one_by_one.rejected['no_motor_state'] > 0
    fields = ('valid', 'grade', 'acceleration', 'deflection', 'moment_of_inertia', 'index',
              'age', 'frozen_for', 'stamp_ns', 'now_ns', 'requested')
    a, b = ({f: np.concatenate([getattr(r, f) for r in run if len(r)])
             for f in fields + ('score',)} for run in (single, cut))
    for f in fields:
        np.testing.assert_array_equal(a[f], b[f], err_msg=f)
    np.testing.assert_allclose(a['score'], b['score'], rtol=0, atol=1e-12)   # summation order
    # One assessment at each requested instant (every 25 ms), before, between and after the
    # states used.
    assert a['requested'].dtype == b['requested'].dtype == bool
    ticks = a['now_ns'][a['requested']]
    assert ticks.size > 200 and np.all(np.diff(ticks) == 25 * MS)


# ---- frozen sources -------------------------------------------------------------------------

def test_republished_values_with_fresh_stamps_go_stale_as_frozen(classifier):
    monitor = make_monitor(classifier, deflection_source='torque_sensor')
    stiffness = np.array(DEFAULTS['joint_stiffness'])

    def send(k, t):
        stamp = T0 + k * 33 * MS                              # 30 Hz, as Franka's default
        monitor.process(joint_states=one((stamp, NAMES, np.full(6, t), np.full(6, 0.5 * t),
                                          stiffness * 0.01 * (1 + t)), stamp), now_ns=stamp)
        return stamp

    for k in range(30):
        send(k, 0.01 * k)
    assert monitor.assess(T0 + 29 * 33 * MS).valid.all()
    # The source dies; a joint_state_publisher republishes its last values, stamps advance.
    frozen_from = 29
    for k in range(30, 30 + 61):                                # 2.0 s of the same values
        stamp = send(k, 0.01 * frozen_from)
    a = monitor.assess(stamp)
    assert not a.valid.any()
    assert np.all(a.frozen_for >= 2.0)
    assert monitor.rejected['frozen'] == 1                     # the first past 2 s
    # Values move again: graded again at once (the data is recent).
    send(91, 0.5)
    assert monitor.assess(T0 + 91 * 33 * MS).valid.all()
    assert monitor.window_advice is None


def test_joints_a_moving_message_does_not_name_stay_frozen(classifier):
    monitor = make_monitor(classifier, deflection_source='model', frozen_timeout=0.2)
    for k in range(40):                                        # frozen after 0.2 s
        stamp = T0 + k * DT
        monitor.process(joint_states=one((stamp, NAMES, np.ones(6), np.ones(6), []), stamp),
                        now_ns=stamp)
    stamp += DT                                                # joint_1 alone moves
    a = monitor.process(joint_states=one((stamp, NAMES[:1], [2.0], [2.0], []), stamp),
                        now_ns=stamp, assess_each=True)
    assert np.isnan(a.frozen_for[0, 0]) and np.all(a.frozen_for[0, 1:] >= 0.2)


def test_any_positive_frozen_timeout_detects(classifier):
    monitor = make_monitor(classifier, deflection_source='model', frozen_timeout=1e-9)
    for k in range(3):
        stamp = T0 + k * DT
        monitor.process(joint_states=one((stamp, NAMES, np.ones(6), np.ones(6), []), stamp),
                        now_ns=stamp)
    assert monitor.rejected['frozen'] == 2


def _frozen_stream(count, start=T0):
    """Identical joint states every 10 ms (model source)."""
    return [((start + k * DT, NAMES, np.ones(6), np.ones(6), []), start + k * DT)
            for k in range(count)]


def test_values_frozen_for_exactly_frozen_timeout_are_frozen(classifier):
    monitor = make_monitor(classifier, deflection_source='model', frozen_timeout=0.2)
    for message, arrival in _frozen_stream(21):               # the last 0.2 s after the first
        monitor.process(joint_states=one(message, arrival), now_ns=arrival)
    assert monitor.rejected['frozen'] == 1 and monitor.accepted['joint_states'] == 20
    assert monitor.assess(arrival).frozen_for[0].tolist() == [0.2] * 6


def test_frozen_values_fed_in_blocks_of_two_are_found_as_one_by_one(classifier):
    moving = [((T0 + k * DT, NAMES, np.full(6, k), np.ones(6), []), T0 + k * DT)
              for k in range(6)]
    stream = moving + _frozen_stream(40, T0 + 6 * DT)       # a block starts where it freezes
    frozen_for = {}
    for size in (1, 2):
        monitor = make_monitor(classifier, deflection_source='model', frozen_timeout=0.2)
        for i in range(0, len(stream), size):
            part = stream[i:i + size]
            monitor.process(joint_states=Messages(batch_of([m for m, _ in part]),
                                                  np.array([a for _, a in part])),
                            now_ns=part[-1][1])
            frozen_for[size, i + size - 1] = monitor.assess(part[-1][1]).frozen_for[0, 0]
        assert monitor.rejected['frozen'] == 20                 # from 0.2 s after the change
    assert frozen_for[2, 45] == pytest.approx(0.39)
    for i in range(1, len(stream), 2):
        assert frozen_for[1, i] == frozen_for[2, i] or np.isnan([frozen_for[1, i],
                                                                 frozen_for[2, i]]).all()


def test_frozen_timeout_zero_disables_the_detection(classifier):
    monitor = make_monitor(classifier, deflection_source='model', frozen_timeout=0.0)
    for k in range(100):
        stamp = T0 + k * DT
        monitor.process(joint_states=one((stamp, NAMES, np.ones(6), np.ones(6), []), stamp),
                        now_ns=stamp)
    assert monitor.rejected['frozen'] == 0
    assert monitor.assess(T0 + 99 * DT).valid.all()


# ---- parameters of other robots ------------------------------------------------------------

def test_payload_switches_the_moment_of_inertia(classifier):
    monitor = make_monitor(classifier)
    end, _ = feed(monitor, 30)
    values = dict(DEFAULTS, payload_attached=True)
    monitor.reconfigure(ArmParams.from_values(values), classifier)
    np.testing.assert_array_equal(monitor.assess(end).moment_of_inertia[0],
                                  DEFAULTS['inertia_at_capacity'])


def test_a_seven_joint_robot_from_the_template_is_graded(classifier):
    values = resolve(read_params_file(CONFIG / 'my_robot.yaml'), MONITOR_PARAMETERS)
    monitor = StabilityMonitor.from_values(values)
    names = tuple(values['joint_names'])
    assert len(names) == 7 and values['deflection_source'] == 'torque_sensor'
    for k in range(30):
        stamp = T0 + k * DT
        monitor.process(joint_states=one((stamp, names, np.zeros(7), np.full(7, 0.01 * k),
                                          np.full(7, 100.0)), stamp), now_ns=stamp)
    a = monitor.assess(T0 + 29 * DT)
    assert a.valid.all() and a.grade.shape == (1, 7)
    np.testing.assert_allclose(a.deflection[0], 100.0 / values['joint_stiffness']
                               * values['link_length'], rtol=1e-12)


def test_stiffness_is_required_by_the_sources_that_use_it(classifier):
    values = read_params_file(CONFIG / 'my_robot.yaml')
    del values['joint_stiffness']
    for source in ('torque_sensor', 'model'):
        values['deflection_source'] = source
        with pytest.raises(ParameterError) as caught:
            StabilityMonitor.from_values(resolve(values, MONITOR_PARAMETERS))
        assert caught.value.name == 'joint_stiffness'
        assert str(caught.value) == (
            f"invalid parameter 'joint_stiffness': missing; deflection_source {source} needs "
            'it (one positive value per joint [N m/rad])')
    values['deflection_source'] = 'dual_encoder'
    assert StabilityMonitor.from_values(resolve(values, MONITOR_PARAMETERS)).arm.n_joints == 7


def test_joint_scale_divides_the_inputs_of_the_fuzzy_system(classifier):
    # A monitor that halves every input grades like one fed half the motion.
    robot = RobotParams.from_values(DEFAULTS)
    halved = make_monitor(classifier)
    halved.reconfigure(robot, classifier, (np.full(6, 2.0), np.full(6, 2.0), np.full(6, 2.0)))
    plain = make_monitor(classifier)
    plain.reconfigure(robot, classifier, (np.ones(6), np.full(6, 2.0), np.ones(6)))
    end, _ = feed(halved, 40, beta=0.02, accel=4.0)
    feed(plain, 40, beta=0.01, accel=2.0)
    a, b = halved.assess(end), plain.assess(end)
    np.testing.assert_allclose(a.acceleration, 2.0 * b.acceleration, rtol=1e-9)
    np.testing.assert_allclose(a.score, b.score, rtol=1e-12)


def test_an_estimate_held_through_a_restart_ages_like_data(classifier):
    monitor = make_monitor(classifier, deflection_source='model')
    for k in range(30):                                    # 100 Hz: estimates
        stamp = T0 + k * DT
        monitor.process(joint_states=one((stamp, NAMES, np.zeros(6), np.full(6, 0.02 * k), []),
                                         stamp), now_ns=stamp)
    last_estimate = T0 + 29 * DT
    assert monitor.assess(last_estimate).valid.all()
    # A gap (restart), then 5 Hz: fresh samples, but the window never holds enough for a fit.
    for k in range(12):
        stamp = last_estimate + 10 ** 9 + k * 200 * MS
        monitor.process(joint_states=one((stamp, NAMES, np.zeros(6), np.full(6, 0.1), []),
                                         stamp), now_ns=stamp)
        a = monitor.assess(stamp)
        # The held estimate serves while it is at most stale_timeout old, then the joint is
        # STALE although samples keep arriving.
        assert a.valid.all() == (stamp - last_estimate <= 10 ** 9)
    assert monitor.estimator_restarts == 1 and monitor.window_advice is not None


@pytest.mark.parametrize('stale_timeout, period_ns', [
    (1.0, 500_000_000), (0.4, 200_000_000), (3.0, 500_000_000), (0.001, 500_000),
    (0.3333333333, 166_666_667)])
def test_the_watchdog_runs_every_half_stale_timeout_and_at_least_at_2_hz(stale_timeout,
                                                                         period_ns):
    assert watchdog_period_ns(stale_timeout) == period_ns
    assert type(watchdog_period_ns(stale_timeout)) is int
