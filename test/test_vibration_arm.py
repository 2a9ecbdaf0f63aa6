"""
The vibration monitor on streams shaped like a real arm's, with known truth (bench.arm_streams).

Moving point to point with the inertial deflection of each move as large as the ringdowns,
struck at the end of a move or mid-move, noisy, jittered, with dropouts, short; excited stable
modes; lines at and beyond the band's edges. Every expected value is the stream's own truth.
"""

from bench.arm_streams import feed, Mode, point_to_point, stamps, struck_while_moving
from crb_stability.serde import ERROR, OK, WARN
from crb_stability.vibration import (CAUSES, ESTIMATES, resonant_gain, VibrationMonitor,
                                     VibrationSettings)
import numpy as np
import pytest
import scipy.signal

RINGDOWN = ESTIMATES.index('ringdown')


def test_a_randomly_excited_mode_rings_at_its_frequency_on_jittered_stamps():
    # The streams' own truth: seed 3's first interval is 5.4 % short of the mean one; a
    # response computed at that interval's rate rang at 9.52 Hz, not 10.
    rng = np.random.default_rng(3)
    _, t = stamps(rng, 200.0, 500.0)
    x = Mode(10.0, 0.01).random(rng, t, 1.0)
    f, power = scipy.signal.welch(x, (t.size - 1) / (t[-1] - t[0]), nperseg=2 ** 14)
    assert f[np.argmax(power)] == pytest.approx(10.0, rel=0.01)


def moving_ringdowns(seed, rate, source, zeta, f=12.0):
    """Return the monitor's estimates, each joint's onsets [s] and the first stamp [ns]."""
    arm = struck_while_moving(np.random.default_rng(seed), rate, source, Mode(f, zeta))
    monitor = VibrationMonitor(VibrationSettings(rate_hz=10.0), arm.scale, arm.kind)
    return (feed(monitor, arm.stamps_ns, arm.signal, max(1, int(rate / 50))), arm.onsets,
            arm.stamps_ns[0])


def first_ticks(estimates, onsets, first_ns, f):
    """Return (estimate, frequency, damping ratio) of the first tick 5 cycles after each onset."""
    times = (estimates.stamp_ns - first_ns) * 1e-9
    rows = []
    for j, starts in enumerate(onsets):
        for onset in starts:
            k = int(np.searchsorted(times, onset + 5 / f - 1e-9))
            if k < times.size:
                rows.append((estimates.estimate[k, j], estimates.frequency[k, j],
                             estimates.damping_ratio[k, j]))
    return rows


def assert_consistent(estimates):
    """
    Assert a row's values agree with its level: no negative damping without growth.

    A frequency is shown only with an interval narrower than itself, a damping ratio only
    with an interval around it.
    """
    growth = (estimates.level == ERROR) | (estimates.estimate == ESTIMATES.index('transient'))
    assert not np.any((estimates.damping_ratio < 0) & ~growth)
    f, f_low, f_high = estimates.frequency, estimates.frequency_low, estimates.frequency_high
    shown = np.isfinite(f)
    assert np.all(f_high[shown] - f_low[shown] <= np.abs(f[shown]))
    z, z_low, z_high = estimates.damping_ratio, estimates.damping_low, estimates.damping_high
    shown = np.isfinite(z)
    assert np.array_equal(shown, np.isfinite(z_low)) and np.array_equal(shown, np.isfinite(z_high))
    assert np.all((z_low[shown] <= z[shown]) & (z[shown] <= z_high[shown]))


@pytest.mark.parametrize('rate, source, zeta, share', [
    (1000.0, 'torque', 0.03, 0.9), (1000.0, 'torque', 0.1, 0.75),
    (1000.0, 'model', 0.02, 0.9), (250.0, 'model', 0.03, 0.9)])
def test_every_ringdown_of_a_moving_arm_is_estimated_five_cycles_after_its_onset(
        rate, source, zeta, share):
    # Before: not one ringdown got an estimate while it rang on a moving arm; the motion
    # filled the one spectrum of the window.
    estimates, onsets, first_ns = moving_ringdowns(0, rate, source, zeta)
    rows = first_ticks(estimates, onsets, first_ns, 12.0)
    assert len(rows) >= 25
    good = [kind == RINGDOWN and abs(f / 12.0 - 1) <= 0.01 and abs(z / zeta - 1) <= 0.10
            for kind, f, z in rows]
    assert np.mean(good) >= share
    assert not np.any((estimates.level == WARN) | (estimates.level == ERROR))
    assert_consistent(estimates)


@pytest.mark.parametrize('rate, source', [(1000.0, 'torque'), (250.0, 'torque'),
                                          (250.0, 'model')])
def test_a_growing_oscillation_during_motion_is_error_within_five_cycles(rate, source):
    f, zeta, noise = 8.0, -0.02, 1e-4
    for seed in range(3):
        rng = np.random.default_rng(seed)
        ns, t = stamps(rng, 30.0, rate)
        q, alpha, _ = point_to_point(rng, t)
        onset, w = 20.0, 2 * np.pi * f
        age = np.maximum(t - onset, 0.0)
        # From 5 times the noise's RMS envelope (sqrt 2 sigma), growing at 2 % of omega.
        growth = np.where(t >= onset, 5 * noise * np.exp(-zeta * w * age) * np.sin(w * age), 0)
        if source == 'model':
            x, kind, scale = q + growth + rng.normal(0, 1e-6, t.size), 'position', 1 / w ** 2
        else:
            x = (-1e-3 / np.abs(alpha).max() * alpha + growth
                 + rng.normal(0, noise / np.sqrt(2), t.size))
            kind, scale = 'deflection', 1.0
        out = feed(VibrationMonitor(VibrationSettings(rate_hz=10.0), np.array([scale]), kind),
                   ns, x[:, None])
        times = (out.stamp_ns - ns[0]) * 1e-9
        alarms = (out.level[:, 0] == ERROR) | (out.level[:, 0] == WARN)
        assert not alarms[times < onset].any()
        first = times[(out.level[:, 0] == ERROR) & (times >= onset)][0]
        assert (first - onset) * f <= 5.0 + f / 10.0          # 5 cycles, and one tick
        assert_consistent(out)


@pytest.mark.parametrize('max_frequency', [0.0, 20.0])
def test_a_sustained_oscillation_that_starts_to_grow_is_error_within_five_cycles(
        max_frequency):
    # Before: ERROR only once the newest cycle stood 3.5 times above the envelope before
    # (about 11 cycles), or never: SSI-COV over a window holding the growth read it stable.
    f, zeta, fs = 10.0, -0.02, 500.0
    w = 2 * np.pi * f
    for seed in range(3):
        rng = np.random.default_rng(seed)
        ns, t = stamps(rng, 20.0, fs)
        onset = rng.uniform(11.0, 13.0)
        growth = np.exp(-zeta * w * np.maximum(t - onset, 0.0))
        x = 2e-4 * growth * np.sin(w * t + rng.uniform(0, 6.3)) + rng.normal(0, 1e-5, t.size)
        settings = VibrationSettings(rate_hz=10.0, max_frequency=max_frequency)
        out = feed(VibrationMonitor(settings, np.ones(1)), ns, x[:, None], 10)
        times = (out.stamp_ns - ns[0]) * 1e-9
        assert not (out.level[times < onset] == ERROR).any()
        first = times[(out.level[:, 0] == ERROR) & (times >= onset)][0]
        assert (first - onset) * f <= 5.0 + f / 10.0          # 5 cycles, and one tick
        assert_consistent(out)


@pytest.mark.parametrize('zeta, within_cycles', [(-0.02, 5.0), (-0.005, 13.0)])
def test_a_growth_stays_error_while_it_grows(zeta, within_cycles):
    # Before 2026-12-24: ERROR from 3.2 cycles after the start of growth, WARN from about 2 s
    # on (0.2 mm growing to 2.8 m): 19 % of the ticks after the first ERROR were ERROR; once
    # the growth filled the window's past, its newest cycle stood out of nothing. A slow
    # growth (3 % a cycle: 1.17 times over min_cycles) was never ERROR; it rises by 1.3
    # times in 8.4 cycles (measured: ERROR after 9.3-10.8).
    f, fs = 10.0, 500.0
    w = 2 * np.pi * f
    rng = np.random.default_rng(0)
    ns, t = stamps(rng, 20.0, fs)
    onset = rng.uniform(11.0, 13.0)
    growth = np.exp(-zeta * w * np.maximum(t - onset, 0.0))
    x = 2e-4 * growth * np.sin(w * t + rng.uniform(0, 6.3)) + rng.normal(0, 1e-5, t.size)
    out = feed(VibrationMonitor(VibrationSettings(rate_hz=10.0), np.ones(1)), ns, x[:, None], 10)
    times = (out.stamp_ns - ns[0]) * 1e-9
    error = out.level[:, 0] == ERROR
    assert not error[times < onset].any()
    first = np.flatnonzero(error)[0]
    assert (times[first] - onset) * f <= within_cycles
    assert error[first:].all()


def test_an_arm_that_only_moves_raises_no_alarm():
    rng = np.random.default_rng(3)
    ns, t = stamps(rng, 120.0, 1000.0)
    x = []
    for _ in range(3):
        _, alpha, _ = point_to_point(rng, t)
        x.append(-1e-3 / np.abs(alpha).max() * alpha + rng.normal(0, 7e-5, t.size))
    out = feed(VibrationMonitor(VibrationSettings(rate_hz=10.0), np.ones(3)), ns,
               np.array(x).T)
    assert set(out.level.ravel().tolist()) == {OK}
    # The moves' rhythm (2-4 s moves, 0.5-1.5 s rests) reaches the band's bottom octave now
    # and then as a regular crossing; measured 3 of 3 597 rows, all at 0.49-0.5 Hz.
    shown = np.isfinite(out.frequency)
    assert shown.mean() < 0.005 and np.all(out.frequency[shown] < 0.6)


def test_a_randomly_excited_stable_mode_is_never_an_error_nor_a_warn_below_amplitude_warn():
    # Before: 3.2-4.5 % of estimates read ERROR "growing oscillation" on such a mode.
    for seed, (f, zeta, rms) in enumerate([(5.0, 0.01, 0.5), (10.0, 0.02, 0.3),
                                           (2.0, 0.005, 0.3), (20.0, 0.05, 0.5)]):
        rng = np.random.default_rng(seed)
        ns, t = stamps(rng, 120.0, 500.0)
        y = Mode(f, zeta).random(rng, t, rms * 1e-3)
        out = feed(VibrationMonitor(VibrationSettings(rate_hz=10.0, max_frequency=25.0),
                                    np.ones(1)), ns, (y + rng.normal(0, 1e-5, t.size))[:, None])
        assert not (out.level == ERROR).any()
        # A WARN only where the tip was above amplitude_warn in the recent cycles.
        index = np.minimum(np.searchsorted(ns, out.stamp_ns), t.size - 1)
        span = int(5 / f * 500)
        peak = np.array([np.abs(y[max(0, i - span):i + 1]).max() for i in index])
        assert not np.any((out.level[:, 0] == WARN) & (peak < 1e-3))
        assert np.isfinite(out.frequency[:, 0]).mean() > 0.5
        assert_consistent(out)


@pytest.mark.parametrize('f, zeta', [(3.0, 0.01), (8.0, 0.01), (8.0, 0.03), (15.0, 0.05)])
def test_a_randomly_excited_stable_mode_is_estimated_as_running_its_intervals_holding_it(
        f, zeta):
    # Before the wandering rule, 41-51 % of the rows were a "transient" (the recent fit of a
    # stretch whose envelope fell or wandered), the frequency interval holding the mode in
    # 50-58 % of the rows (bench_vibration's excited_running, 2026-12-24). Before a damping
    # ratio was shown with any interval, a lightly damped mode's was shown in 16-34 % of the
    # rows, those that read high: at 3 Hz their intervals held it in 49 %.
    rng = np.random.default_rng(3)
    ns, t = stamps(rng, 300.0, 500.0)
    x = Mode(f, zeta).random(rng, t, 3e-4) + rng.normal(0, 1e-5, t.size)
    out = feed(VibrationMonitor(VibrationSettings(rate_hz=2.0, max_frequency=25.0), np.ones(1)),
               ns, x[:, None], 50)
    late = (out.stamp_ns - ns[0]) * 1e-9 > 40.0
    estimate, low, high = (v[late, 0]
                           for v in (out.estimate, out.frequency_low, out.frequency_high))
    assert set(out.level[late, 0].tolist()) == {OK}
    assert np.mean(estimate == ESTIMATES.index('transient')) <= 0.02
    shown = np.isfinite(low)
    assert shown.mean() >= 0.6
    assert np.mean((low[shown] <= f) & (f <= high[shown])) >= 0.85
    z_low, z_high = out.damping_low[late, 0], out.damping_high[late, 0]
    given = np.isfinite(z_low)
    assert given.mean() >= 0.6
    assert np.mean((z_low[given] <= zeta) & (zeta <= z_high[given])) >= 0.8
    assert_consistent(out)


def test_two_close_modes_give_an_interval_that_holds_one_of_them():
    # Two randomly excited modes 5 % apart (8.0 and 8.4 Hz, zeta 0.01, 0.3 mm RMS each): the
    # running estimate's one pole lies between them. Before its interval was widened to the
    # pair the longer Hankel matrix resolves, it held either in 6 % of the rows (bench
    # close_running, 3 seeds); since, 91 %.
    rng = np.random.default_rng(7)
    ns, t = stamps(rng, 300.0, 500.0)
    x = (Mode(8.0, 0.01).random(rng, t, 3e-4) + Mode(8.4, 0.01).random(rng, t, 3e-4)
         + rng.normal(0, 1e-5, t.size))
    out = feed(VibrationMonitor(VibrationSettings(rate_hz=2.0, max_frequency=25.0), np.ones(1)),
               ns, x[:, None], 50)
    late = (out.stamp_ns - ns[0]) * 1e-9 > 40.0
    low, high = out.frequency_low[late, 0], out.frequency_high[late, 0]
    shown = np.isfinite(low)
    assert shown.mean() >= 0.85
    held = ((low <= 8.0) & (8.0 <= high)) | ((low <= 8.4) & (8.4 <= high))
    assert held[shown].mean() >= 0.85
    z_low, z_high = out.damping_low[late, 0], out.damping_high[late, 0]
    given = np.isfinite(z_low)
    assert np.mean((z_low[given] <= 0.01) & (0.01 <= z_high[given])) >= 0.8
    # Their beats reach the tip amplitude that WARNs (1 mm) at times; nothing grows.
    assert ERROR not in out.level[late, 0]
    assert_consistent(out)


def test_a_randomly_excited_modes_decaying_stretch_is_no_ringdown_and_a_strike_on_it_is(
        monkeypatch):
    # bench_false_alarms' seed 0, first recording, joint_4 (8.0 Hz, zeta 0.027), 305 to 330 s:
    # without the rule, a row at 326.3 s is labelled ringdown where the forcing went on through
    # a decay (in the recording as it was before its rate was the stamps' mean, 6 rows from
    # 345 to 370 s, their damping intervals holding the mode's in 1 of 6). The forcing leaves
    # an oscillation in the fit's residual; a free decay does not.
    from bench.bench_false_alarms import recording, seed_modes, SETTINGS
    from crb_stability.vibration import shapes
    modes, rms = seed_modes(0)
    ns, _, inputs = recording(0, 0, 0.5)
    x, t = inputs[:, 3], (ns - ns[0]) * 1e-9
    near = (t >= 305.0) & (t < 330.0)

    def ringdowns(y):
        out = feed(VibrationMonitor(SETTINGS, np.ones(1)), ns[near], y[near, None], 10)
        return (out.stamp_ns[out.estimate[:, 0] == RINGDOWN] - ns[0]) * 1e-9

    assert ringdowns(x).size == 0
    # Struck at 320 s (5 RMS envelopes of the mode's response): a ringdown from 5 cycles on.
    struck = ringdowns(x + modes[3].impulse(t, 320.0, 5 * np.sqrt(2) * rms[3]))
    assert struck.size >= 1 and np.all((struck > 320.0 + 5 / modes[3].frequency)
                                       & (struck < 322.0))
    monkeypatch.setattr(shapes, 'FORCED_SHARE', np.inf)
    assert ringdowns(x).size >= 1


@pytest.mark.parametrize('f', [0.52, 5.0, 19.9, 20.0])
def test_a_sustained_oscillation_anywhere_in_the_band_is_estimated(f):
    # Before: 3 mm at 0.50-0.65 Hz or 19.9-20.0 Hz read OK "no oscillation".
    rng = np.random.default_rng(1)
    ns, t = stamps(rng, 40.0, 500.0)
    x = 0.003 * np.sin(2 * np.pi * f * t) + rng.normal(0, 1e-5, t.size)
    out = feed(VibrationMonitor(VibrationSettings(rate_hz=2.0, max_frequency=20.0), np.ones(1)),
               ns, x[:, None])
    late = (out.stamp_ns - ns[0]) * 1e-9 > 30.0
    close = np.abs(out.frequency[late, 0] / f - 1) <= 0.02
    assert close.mean() >= (0.6 if f == 20.0 else 1.0)       # on the edge: either side of it
    assert set(out.level[late, 0][close].tolist()) == {WARN}


def test_content_below_the_band_neither_hides_an_oscillation_nor_counts_as_one():
    rng = np.random.default_rng(2)
    ns, t = stamps(rng, 40.0, 500.0)
    slow = 0.01 * np.sin(2 * np.pi * 0.3 * t)
    inside = 0.0015 * np.sin(2 * np.pi * 10.0 * t)
    noise = rng.normal(0, 1e-5, (t.size, 2))
    out = feed(VibrationMonitor(VibrationSettings(rate_hz=2.0, max_frequency=20.0), np.ones(2)),
               ns, np.stack([slow + inside, slow], axis=1) + noise)
    late = (out.stamp_ns - ns[0]) * 1e-9 > 30.0
    np.testing.assert_allclose(out.frequency[late, 0], 10.0, rtol=0.001)
    assert set(out.level[late, 0].tolist()) == {WARN}
    assert not np.isfinite(out.frequency[late, 1]).any()


def test_a_wandering_sustained_oscillation_stays_warn():
    # Before: a 3 mm oscillation wandering +-2 % read OK "decaying" in 37 % of updates.
    for wander in (0.0, 0.02, 0.05):
        rng = np.random.default_rng(3)
        ns, t = stamps(rng, 60.0, 500.0)
        x = Mode(6.0, 0.0).sine(t, 0.003, wander=wander) + rng.normal(0, 1e-5, t.size)
        out = feed(VibrationMonitor(VibrationSettings(rate_hz=5.0, max_frequency=20.0),
                                    np.ones(1)), ns, x[:, None])
        late = (out.stamp_ns - ns[0]) * 1e-9 > 35.0
        assert np.mean(out.level[late, 0] == WARN) >= 0.95


def test_four_dropped_messages_in_four_thousand_are_bridged_not_a_restart():
    # Before: the monitor was STALE 100 % of the time and never reached WARN (14 restarts).
    firsts = []
    for drop in (0, 4):
        rng = np.random.default_rng(4)
        ns, t = stamps(rng, 40.0, 1000.0, drop_every=4000, drop=drop)
        x = 0.003 * np.sin(2 * np.pi * 8.0 * t) + rng.normal(0, 1e-5, t.size)
        monitor = VibrationMonitor(VibrationSettings(rate_hz=2.0, max_frequency=20.0),
                                   np.ones(1))
        out = feed(monitor, ns, x[:, None])
        assert monitor.signal.restarts == 0
        assert monitor.signal.bridged == (9 if drop else 0)
        warn = out.level[:, 0] == WARN
        firsts.append(out.stamp_ns[warn][0] - ns[0])
        assert warn[(out.stamp_ns - ns[0]) * 1e-9 > 2.0].all()
    assert abs(firsts[1] - firsts[0]) < 10 ** 8


@pytest.mark.parametrize('f', [30.0, 40.0, 100.0, 150.0])
def test_a_line_above_the_band_gives_no_estimate_in_it(f):
    # Before: 1 mm at 150 Hz in 1 kHz joint states read "decaying oscillation at 16.7 Hz".
    rng = np.random.default_rng(5)
    ns, t = stamps(rng, 30.0, 1000.0)
    x = 0.001 * np.sin(2 * np.pi * f * t) + rng.normal(0, 1e-5, t.size)
    monitor = VibrationMonitor(VibrationSettings(rate_hz=2.0, max_frequency=20.0), np.ones(1))
    out = feed(monitor, ns, x[:, None])
    assert not np.isfinite(out.frequency).any()
    if f < 40.0:                    # below twice the top: seen, and said
        assert monitor.above_band[0] == pytest.approx(f, rel=0.01)
        assert monitor.above_note(('joint_1',)).startswith(
            f'a spectral line at {f:.3g} Hz above the vibration band (up to 20 Hz) on joint_1')


@pytest.mark.parametrize('kind', ['position', 'velocity', 'deflection'])
def test_sensor_noise_alone_is_no_oscillation_for_any_source(kind):
    # Before: with the model source, differentiated noise gave "oscillation at 19.3 Hz" in
    # 64 % of estimates: its spectrum rises with frequency, and a median is no floor for it.
    rng = np.random.default_rng(6)
    ns, t = stamps(rng, 60.0, 1000.0)
    monitor = VibrationMonitor(VibrationSettings(rate_hz=5.0), np.ones(3), kind)
    out = feed(monitor, ns, rng.normal(0, 1e-5, (t.size, 3)))
    assert monitor.top == pytest.approx(100.0)              # the automatic band at 1 kHz
    assert np.isfinite(out.frequency).mean() <= 0.001
    assert set(out.level.ravel().tolist()) <= {OK, 3}       # OK, or STALE while filling


def test_a_short_recording_gets_estimates_from_its_first_seconds():
    # Before: every joint was STALE for the first 5-6 s: a 2.7 s recording had no estimate.
    rng = np.random.default_rng(7)
    ns, t = stamps(rng, 2.7, 1000.0)
    x = Mode(6.0, 0.02).impulse(t, 0.5, 0.002) + rng.normal(0, 1e-5, t.size)
    out = feed(VibrationMonitor(VibrationSettings(), np.ones(1)), ns, x[:, None])
    times = (out.stamp_ns - ns[0]) * 1e-9
    ringdown = out.estimate[:, 0] == RINGDOWN
    assert times[ringdown][0] <= 0.5 + 5 / 6.0 + 0.1         # 5 cycles after the onset, a tick
    np.testing.assert_allclose(out.frequency[ringdown, 0], 6.0, rtol=0.01)
    np.testing.assert_allclose(out.damping_ratio[ringdown, 0], 0.02, rtol=0.1)
    waiting = [m for m in out.message[:, 0] if m.startswith('no oscillation')]
    assert waiting and all(m.endswith('so far (3 cycles of 0.5 Hz need 6 s)') for m in waiting)
    assert all(m.endswith('seen yet (3 cycles of 0.5 Hz need 6 s)')
               for m in out.message[ringdown, 0])


def test_a_coherent_command_is_the_cause_only_if_it_could_produce_the_amplitude():
    # A trapezoid position command stored to 1e-6 rad whispers near a 70 Hz ripple 1 000
    # times larger than it could produce: before, its coherence alone made it the cause.
    rng = np.random.default_rng(0)
    ns, t = stamps(rng, 20.0, 1000.0, jitter=0.0)
    ripple = 2e-4 * np.sin(2 * np.pi * 70.0 * t)
    whisper = np.round(np.clip(t / 5, 0, 1) * 0.5 + 2e-7 * np.sin(2 * np.pi * 70 * t + 0.3), 6)
    real = 1e-3 * np.sin(2 * np.pi * 70.0 * t + 0.5)
    settings = VibrationSettings(rate_hz=2.0, command_topic='commands',
                                 command_field='position', amplitude_warn=1e-4)
    x = (ripple + rng.normal(0, 1e-6, t.size))[:, None]
    for command, expected in ((whisper, 'mechanical'), (real, 'command')):
        monitor = VibrationMonitor(settings, np.ones(1), response=lambda f, ratio, joints:
                                   resonant_gain(ratio) * 1.0)
        out = feed(monitor, ns, x, 50, command[:, None])
        shown = np.isfinite(out.frequency[:, 0])
        causes = [CAUSES[c] for c in out.cause[shown, 0]]
        assert shown.sum() >= 30 and causes.count(expected) >= 0.95 * len(causes)


def _still_ringdowns(seed, quantum=0.0, f=12.0, zeta=0.03, joints=3):
    """Return (estimates, onsets, first stamp): a still arm struck every 3 s, at 1 kHz."""
    rng = np.random.default_rng(seed)
    ns, t = stamps(rng, 40.0, 1000.0)
    mode = Mode(f, zeta)
    signal, onsets = [], []
    for _ in range(joints):
        starts = np.arange(1.0 + rng.uniform(0, 0.5), t[-1] - 6 / f, 3.0)
        ringing = sum(mode.impulse(t, o, 1e-4) for o in starts)
        if quantum:                  # dual encoders: each side rounded, with 0.3 counts of noise
            link = np.round((ringing + 0.123 + rng.normal(0, 0.3 * quantum, t.size)) / quantum)
            motor = np.round((0.123 + rng.normal(0, 0.3 * quantum, t.size)) / quantum)
            signal.append((link - motor) * quantum)
        else:
            signal.append(ringing + rng.normal(0, 1e-5, t.size))
        onsets.append(starts)
    monitor = VibrationMonitor(VibrationSettings(rate_hz=10.0), np.ones(joints), 'deflection')
    return feed(monitor, ns, np.array(signal).T), onsets, ns[0]


@pytest.mark.parametrize('quantum, seeds', [(0.0, range(6)), (1e-5, range(3))])
def test_ringdown_intervals_end_to_end_hold_the_truth_85_to_95_percent_of_the_time(
        quantum, seeds):
    # 1 kHz, 20 dB; or a dual encoder of 1e-5 rad a count, a ringdown of 10 counts. The fits
    # read the octaves' low-passed samples: intervals from white-noise residuals held the
    # frequency 77 % and the damping ratio 80-84 % of the time.
    held = []
    for seed in seeds:
        estimates, onsets, first_ns = _still_ringdowns(seed, quantum)
        times = (estimates.stamp_ns - first_ns) * 1e-9
        for j, starts in enumerate(onsets):
            for onset in starts:
                k = int(np.searchsorted(times, onset + 5 / 12.0 - 1e-9))
                assert estimates.estimate[k, j] == RINGDOWN
                row = {name: getattr(estimates, name)[k, j] for name in (
                    'frequency_low', 'frequency_high', 'damping_low', 'damping_high')}
                held.append((row['frequency_low'] <= 12.0 <= row['frequency_high'],
                             row['damping_low'] <= 0.03 <= row['damping_high']))
    held = np.mean(held, axis=0)
    assert np.all((0.85 <= held) & (held <= 0.95)), held
