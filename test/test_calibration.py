"""calibrate: term peaks and scales computed by hand from small recordings."""

import re

from crb_stability.fuzzy import calibrate
from crb_stability.params import ArmParams, ParameterError
import numpy as np
import pytest

NAN = float('nan')


def _arm(without, at_capacity):
    n = len(without)
    return ArmParams.from_values({
        'robot_model': 'test arm', 'joint_names': [f'j{i}' for i in range(1, n + 1)],
        'link_length': [0.5] * n, 'joint_stiffness': [1e4] * n,
        'inertia_without_payload': list(without), 'inertia_at_capacity': list(at_capacity),
        'payload_attached': False})


# Joint 1 accelerates 0, 1, ..., 10 m/s^2 (median 5), joint 2 three times as much (median 15):
# scaled by their medians both are 0, 0.2, ..., 2.0, so the 22 pooled values have the 10th,
# 50th, 90th and 99.9th percentiles (linear interpolation) 0.2, 1.0, 1.8 and 2.0. A row of NaN
# (no valid assessment) counts for nothing.
ACCELERATION = np.vstack([np.column_stack([np.arange(11.0), 3.0 * np.arange(11.0)]),
                          [[NAN, NAN]]])
# Every deflection equal to its joint's median: all scaled values are 1, so the peaks are held
# apart (low 0.9 x medium, high 1.1 x medium) and the universe ends at 1.5 x high.
DEFLECTION = np.column_stack([np.full(12, 0.002), np.full(12, 0.004)])


def test_calibrated_terms_are_the_recording_percentiles():
    out = calibrate(_arm([1.0, 3.0], [4.0, 4.0]), ACCELERATION, DEFLECTION)
    expected = {
        'fuzzy.acceleration.joint_scale': [5.0, 15.0],
        'fuzzy.acceleration.universe': [0.0, 3.0],         # 1.5 x the 99.9th percentile
        'fuzzy.acceleration.low': [0.0, 0.0, 0.2, 1.0],
        'fuzzy.acceleration.medium': [0.2, 1.0, 1.8],
        'fuzzy.acceleration.high': [1.0, 1.8, 3.0, 3.0],
        'fuzzy.deflection.joint_scale': [0.002, 0.004],
        'fuzzy.deflection.universe': [0.0, 1.65],
        'fuzzy.deflection.low': [0.0, 0.0, 0.9, 1.0],
        'fuzzy.deflection.medium': [0.9, 1.0, 1.1],
        'fuzzy.deflection.high': [1.0, 1.1, 1.65, 1.65],
        # Unloaded ratios 0.25 and 0.75: low at the largest, high at 1, medium half way,
        # the universe to 1.2.
        'fuzzy.moment_of_inertia.joint_scale': [4.0, 4.0],
        'fuzzy.moment_of_inertia.universe': [0.0, 1.2],
        'fuzzy.moment_of_inertia.low': [0.0, 0.0, 0.75, 0.875],
        'fuzzy.moment_of_inertia.medium': [0.75, 0.875, 1.0],
        'fuzzy.moment_of_inertia.high': [0.875, 1.0, 1.2, 1.2],
    }
    assert set(out) == set(expected)
    for name, value in expected.items():
        assert out[name] == pytest.approx(value, rel=1e-12, abs=1e-15), name
        assert all(type(v) is float for v in out[name]), name      # plain YAML floats


def test_an_outlier_sets_the_universe_beyond_one_and_a_half_high():
    # One joint: 0..10 and one value of 100 (scaled by the median 5.5: 20): the 99.9th
    # percentile 18.18... + 0.989 x (20 - 18.18...) sets the universe, not 1.5 x high.
    values = np.append(np.arange(11.0), 100.0)[:, None]
    out = calibrate(_arm([1.0], [2.0]), values, values)
    scaled = np.sort(values[:, 0] / 5.5)
    p999 = scaled[10] + 0.989 * (scaled[11] - scaled[10])        # index 0.999 x 11 = 10.989
    assert out['fuzzy.acceleration.universe'] == pytest.approx([0.0, 1.5 * p999], rel=1e-12)
    assert out['fuzzy.acceleration.medium'] == pytest.approx([1.1 / 5.5, 1.0, 9.9 / 5.5],
                                                             rel=1e-12)


@pytest.mark.parametrize('without, low, high', [
    ([4.0], 1.0, 1.5),        # unloaded ratio exactly 1: high moves above it
    ([6.0], 1.0, 1.5),        # a "payload" that lowers the inertia: low capped at 1
    ([3.0], 0.75, 1.0),
])
def test_inertia_terms_stay_ordered_for_any_inertia_columns(without, low, high):
    out = calibrate(_arm(without, [4.0]), ACCELERATION[:, :1], DEFLECTION[:, :1])
    medium = 0.5 * (low + high)
    assert out['fuzzy.moment_of_inertia.medium'] == pytest.approx([low, medium, high])
    assert out['fuzzy.moment_of_inertia.universe'] == pytest.approx([0.0, 1.2 * high])


def test_a_joint_without_valid_data_is_named():
    acceleration = ACCELERATION.copy()
    acceleration[:, 1] = NAN
    with pytest.raises(ParameterError, match=re.escape(
            "invalid parameter 'fuzzy.acceleration': no valid acceleration for joint(s) "
            "['j2'] in the recording: cannot calibrate them")):
        calibrate(_arm([1.0, 3.0], [4.0, 4.0]), acceleration, DEFLECTION)


def test_a_joint_that_never_moves_is_named():
    deflection = DEFLECTION.copy()
    deflection[:7, 0] = 0.0                 # zero most of the recording: median 0
    with pytest.raises(ParameterError, match=re.escape(
            "invalid parameter 'fuzzy.deflection': deflection of joint(s) ['j1'] is zero most "
            'of the recording: record normal operation, with the joints moving')):
        calibrate(_arm([1.0, 3.0], [4.0, 4.0]), ACCELERATION, deflection)
    deflection[:6, 0] = 0.0
    deflection[6:, 0] = 0.002               # zero in half of the samples: median 0.001 > 0
    assert calibrate(_arm([1.0, 3.0], [4.0, 4.0]), ACCELERATION, deflection)[
        'fuzzy.deflection.joint_scale'] == pytest.approx([0.001, 0.004])
