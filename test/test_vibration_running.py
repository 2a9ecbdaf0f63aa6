"""
Which rows SSI-COV estimates over the running window (vibration.estimate._running).

A sustained row takes SSI-COV's mode whatever its damping's sign (a sustained oscillation
reads about 0 either side); a wandering row (a stretch of a randomly excited mode) only where
SSI-COV finds it stable. Either only where SSI-COV's mode is near the candidate and has an
interval. A free decay, however large, is none of them: a ringdown. The rows are built with
known modes (bench.arm_streams.Mode).
"""

from types import SimpleNamespace

from bench.arm_streams import feed, Mode, stamps
from crb_stability.serde import OK
from crb_stability.vibration import ESTIMATES, VibrationMonitor, VibrationSettings
from crb_stability.vibration.estimate import _running
from crb_stability.vibration.subspace import ssi_cov_interval
import numpy as np

FS, F, N = 100.0, 10.0, 3000
T = np.arange(N) / FS
RUNNING, TRANSIENT = ESTIMATES.index('running'), ESTIMATES.index('transient')


def _rows():
    rng = np.random.default_rng(4)
    noise = 1e-3 * rng.normal(size=(5, N))
    return np.stack([
        np.sin(2 * np.pi * F * T),                                   # 0 steady
        Mode(F, 0.02).random(rng, T, 1.0),                           # 1 wandering, stable
        np.sin(2 * np.pi * F * T) + 1e-2 * np.random.default_rng(1).normal(size=N),  # 2
        Mode(F, 0.02).random(rng, T, 1.0),                           # 3 neither kind
        np.sin(2 * np.pi * 1.6 * F * T),                             # 4 steady, elsewhere
    ]) + noise


def _run(steady, wandering):
    x = _rows()
    lengths, candidates = np.full(5, N), np.full(5, F)
    values = [np.full(5, -1.0) for _ in range(4)]
    record, estimate = np.zeros(5, dtype=int), np.full(5, TRANSIENT, dtype=np.int8)
    kinds = SimpleNamespace(steady=np.array(steady), wandering=np.array(wandering))
    _running(x, lengths, FS, candidates, kinds, values, record, estimate)
    return x, values, record, estimate


def test_a_stable_wandering_row_and_a_steady_one_take_ssi_covs_mode():
    x, values, record, estimate = _run([True, False, False, False, False],
                                       [False, True, False, False, False])
    f, z, f_half, z_half = ssi_cov_interval(x[:2], FS, np.full(2, F))
    for value, expected in zip(values, (f, f_half, z, z_half)):
        np.testing.assert_array_equal(value[:2], expected)
    assert np.all(np.abs(f / F - 1) < 0.01) and 0.01 < z[1] < 0.04
    np.testing.assert_array_equal(record[:2], N)
    np.testing.assert_array_equal(estimate[:2], RUNNING)


def test_an_unstable_wandering_row_a_row_of_neither_kind_and_a_mode_elsewhere_are_left():
    # Row 2, a sustained sine, SSI-COV reads below 0 (-4.6e-6): as a wandering row, no.
    x, values, record, estimate = _run([False, False, False, False, True],
                                       [False, False, True, False, False])
    assert ssi_cov_interval(x[2:3], FS, np.array([F]))[1][0] < 0
    for value in values:
        np.testing.assert_array_equal(value, -1.0)
    np.testing.assert_array_equal(record, 0)
    np.testing.assert_array_equal(estimate, TRANSIENT)


def test_a_steady_row_keeps_a_negative_damping_a_wandering_one_does_not():
    # Row 2 as steady: SSI-COV's mode, its negative damping and all.
    x, values, record, estimate = _run([False, False, True, False, False],
                                       [False, False, False, False, False])
    z = ssi_cov_interval(x[2:3], FS, np.array([F]))[1][0]
    assert values[2][2] == z < 0 and estimate[2] == RUNNING and record[2] == N


def test_no_row_of_either_kind_changes_nothing():
    _, values, record, estimate = _run([False] * 5, [False] * 5)
    assert all(np.all(v == -1.0) for v in values)
    assert np.all(record == 0) and np.all(estimate == TRANSIENT)


def test_a_free_decay_above_amplitude_warn_is_a_ringdown_at_ok_not_a_sustained_warn():
    # Its fit decays (by DECAY_MIN_FALL at least, significantly): no sustained oscillation to
    # estimate over the running window, whatever its size.
    settings = VibrationSettings(rate_hz=10.0, max_frequency=25.0)
    rng = np.random.default_rng(5)
    ns, t = stamps(rng, 20.0, 500.0)
    onset, mode = 12.0, Mode(F, 0.02)
    x = mode.impulse(t, onset, 10 * settings.amplitude_warn) + rng.normal(0, 1e-5, t.size)
    out = feed(VibrationMonitor(settings, np.ones(1)), ns, x[:, None], 10)
    times = (out.stamp_ns - ns[0]) * 1e-9
    ringing = (times > onset + 6 / F) & (times < onset + 15 / F)
    assert ringing.sum() >= 5
    assert np.all(out.estimate[ringing, 0] == ESTIMATES.index('ringdown'))
    assert np.all(out.level[ringing, 0] == OK)
    assert np.all(out.amplitude[ringing, 0] > settings.amplitude_warn)
