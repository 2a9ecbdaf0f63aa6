"""
What a growth must stand out of (vibration.estimate): the past before it, and what it shows.

A growth's newest cycle stands 4 RMS envelopes above the past, or 6 where SSI-COV finds the
mode itself in the past before the growth, lightly damped: a randomly excited stable mode.
The pasts are built with a known mode (bench.arm_streams.Mode), noise, or a steady sine.
"""

from bench.arm_streams import feed, Mode, stamps
from crb_stability.serde import ERROR
from crb_stability.vibration import ESTIMATES, VibrationMonitor, VibrationSettings
from crb_stability.vibration.estimate import _seen_stable, SEEN_MODE_DAMPING, STABLE_DAMPING
import numpy as np
import pytest

FS, F = 100.0, 10.0
T = np.arange(int(30 * FS)) / FS


@pytest.mark.parametrize('zeta', [0.005, 0.02, 0.05])
def test_a_randomly_excited_stable_mode_is_seen_stable(zeta):
    past = Mode(F, zeta).random(np.random.default_rng(1), T, 1.0)
    assert _seen_stable(past, FS, np.array([F]))


def test_noise_a_steady_sine_and_a_mode_elsewhere_are_not_seen():
    rng = np.random.default_rng(2)
    assert not _seen_stable(rng.normal(size=T.size), FS, np.array([F]))
    steady = np.sin(2 * np.pi * F * T) + 0.01 * rng.normal(size=T.size)
    assert not _seen_stable(steady, FS, np.array([F]))
    elsewhere = Mode(1.5 * F, 0.01).random(rng, T, 1.0)      # 50 % away: not this mode
    assert not _seen_stable(elsewhere, FS, np.array([F]))


def test_a_heavily_damped_pole_is_no_mode():
    assert (STABLE_DAMPING, SEEN_MODE_DAMPING) == (0.0, 0.1)
    rng = np.random.default_rng(3)
    assert not _seen_stable(Mode(F, 0.3).random(rng, T, 1.0), FS, np.array([F]))
    assert not _seen_stable(Mode(F, 0.2).random(rng, T, 1.0), FS, np.array([F]))


def test_over_a_record_that_holds_a_growth_the_growth_reads_stable():
    # Why the past is cut where the growth began: a growth's autocorrelation decays at its
    # rate of growth (zeta -0.02 reads +0.019 here).
    rng = np.random.default_rng(3)
    growth = np.exp(0.02 * 2 * np.pi * F * (T - T[-1])) * np.sin(2 * np.pi * F * T)
    assert _seen_stable(growth + 1e-3 * rng.normal(size=T.size), FS, np.array([F]))


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_a_randomly_excited_stable_mode_that_turns_unstable_is_error_and_stays_so(seed):
    # Measured 2026-12-24: ERROR after 7.8-16.3 cycles (6 seeds), held to the end; before,
    # never in 3 of 6 and 25-33 cycles in the others, held in 16-51 % of the ticks after.
    rng = np.random.default_rng(seed)
    ns, t = stamps(rng, 20.0, 500.0)
    onset = rng.uniform(11.0, 13.0)
    x = Mode(F, 0.02).turning(rng, t, 3e-4, onset, -0.02) + rng.normal(0, 1e-5, t.size)
    out = feed(VibrationMonitor(VibrationSettings(rate_hz=10.0, max_frequency=25.0), np.ones(1)),
               ns, x[:, None], 10)
    times = (out.stamp_ns - ns[0]) * 1e-9
    error = out.level[:, 0] == ERROR
    assert not error[times < onset].any()
    first = np.flatnonzero(error)[0]
    assert (times[first] - onset) * F <= 30.0
    assert error[first:].all()
    # A growth is a transient with its own growing fit, never SSI-COV's running mode.
    assert np.all(out.estimate[error, 0] == ESTIMATES.index('transient'))
    assert np.all(out.damping_ratio[error, 0] < 0)


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_a_stable_modes_rise_to_five_rms_envelopes_is_no_growth(monkeypatch, seed):
    # bench_false_alarms once found a random rise of an 18.6 Hz, zeta 0.005 mode to 4.05 RMS
    # envelopes of its past, steady over 20 cycles: ERROR with 4 envelopes asked. Built here:
    # the mode randomly excited, then pushed at resonance for 20 cycles, its newest cycle 5
    # RMS envelopes of the past. Measured 2026-12-24: no ERROR with the 6 envelopes asked
    # where the past shows the mode (seeds 0-2; 4 and 6 envelopes neither), 3-6 with 4.
    mode, onset = Mode(18.6, 0.005), 30.0
    rng = np.random.default_rng(seed)
    ns, t = stamps(rng, 40.0, 500.0)
    x = mode.random(rng, t, 3e-4) + rng.normal(0, 1e-5, t.size)
    push = np.where((t >= onset) & (t < onset + 20 / mode.frequency),
                    np.sin(2 * np.pi * mode.frequency * (t - onset)), 0.0)
    rise = mode.response(t, push)
    x += 5.0 * np.sqrt(2) * x[t < onset].std() * rise / np.abs(rise).max()
    from crb_stability.vibration import estimate

    def errors():
        out = feed(VibrationMonitor(VibrationSettings(rate_hz=10.0, max_frequency=25.0),
                                    np.ones(1)), ns, x[:, None], 10)
        return int(np.sum(out.level == ERROR))

    assert errors() == 0
    monkeypatch.setattr(estimate, 'GROWTH_NOVELTY_SEEN', estimate.GROWTH_NOVELTY)
    assert errors() >= 1
