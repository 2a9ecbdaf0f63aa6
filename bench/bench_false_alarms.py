"""
False alarms on a working arm's stable modes, and growth against them: the vibration monitor.

``python -m bench.bench_false_alarms [--hours H] [--seeds S] [--workers W]`` (the defaults,
an hour per joint and 3 seeds, take about 15 minutes on 2 cores; the progress is printed).

- **excited stable modes**: per seed, 6 joints, each a stable mode driven by white forcing (as
  a working arm's joint is): natural frequency 2-20 Hz (each joint in its own sixth of the
  band) and damping ratio 0.005-0.05 (both log-uniform), RMS 0.1-0.5 of ``amplitude_warn``
  (1 mm), sensor noise 1e-5, 500 Hz, ``vibration.rate_hz`` 10 and ``max_frequency`` 25 Hz.
  Counted per hour per joint: ERROR
  rows, and WARN rows where the tip stayed below ``amplitude_warn`` over the recent 5 cycles
  (a WARN above it is right); and the rows labelled ``ringdown`` (a random forcing leaves a
  free decay now and then), with how many damping intervals hold the mode's;
- **growth**, on the same monitor settings, 20 runs each, 20 s: a sustained 0.2 mm, 10 Hz
  oscillation (SNR 26 dB) that starts to grow at damping ratio -0.02 (and, slowly, -0.005) at
  11-13 s; and a randomly excited stable 10 Hz mode (zeta 0.02, RMS 0.3 mm) that turns
  unstable there (zeta -0.02). Cycles from the start to ERROR, and the share of the ticks from
  the first ERROR on that are ERROR (the growth goes on to the end: all should be);
- **strikes on excited modes**: a randomly excited stable mode (RMS 0.3 mm) struck every 7-8 s
  (40 strikes, 300 s), each a ringdown of k RMS envelopes; five cases of frequency, damping
  ratio and k. Per case: the strikes whose first tick 5 cycles on reads ``ringdown``, and of
  those (and of all ``ringdown`` rows) how many damping intervals hold the mode's.
"""

import argparse
from multiprocessing import Pool
import sys
import time

from crb_stability.serde import ERROR, WARN
from crb_stability.vibration import ESTIMATES, VibrationMonitor, VibrationSettings
import numpy as np

from .arm_streams import feed, Mode, stamps
from .common import percentile, report

SETTINGS = VibrationSettings(rate_hz=10.0, max_frequency=25.0)
RATE_HZ, JOINTS, NOISE_RAD = 500.0, 6, 1e-5
#: A stream is fed in parts of this many seconds (the progress is printed per part).
PART_S = 600.0
#: Each seed's hours are this many recordings of the same modes (the forcing and the noise of
#: each its own), so that 2 workers share 3 seeds evenly.
PIECES = 2
#: The growths: out of what, at which damping ratio (13 % a cycle; a slow one, 3 %).
GROWTHS = (('sustained', -0.02), ('sustained', -0.005), ('random', -0.02))
#: How each is named in the report.
GROWTH_NAMES = ('from a sustained 0.2 mm at zeta -0.02', 'from a sustained 0.2 mm at zeta '
                '-0.005', 'of a randomly excited stable mode (zeta 0.02) turning to -0.02')
#: The strikes: (frequency [Hz], damping ratio, strike in RMS envelopes of the response).
STRIKES = ((8.0, 0.027, 5.0), (5.0, 0.01, 5.0), (12.0, 0.04, 5.0), (8.0, 0.027, 10.0),
           (15.0, 0.005, 8.0))


def seed_modes(seed):
    """
    Return one seed's modes and their RMS tip amplitudes [m].

    Joint j's frequency is log-uniform in the j-th of ``JOINTS`` equal parts of [2, 20] Hz in
    log (so that every seed spans the band), its damping ratio log-uniform in [0.005, 0.05].
    """
    rng = np.random.default_rng(seed)
    edges = np.linspace(np.log(2.0), np.log(20.0), JOINTS + 1)
    modes = [Mode(float(np.exp(rng.uniform(edges[j], edges[j + 1]))),
                  float(np.exp(rng.uniform(np.log(0.005), np.log(0.05))))) for j in range(JOINTS)]
    return modes, rng.uniform(0.1, 0.5, JOINTS) * SETTINGS.amplitude_warn


RINGDOWN = ESTIMATES.index('ringdown')


def recording(seed, piece, hours):
    """
    Return one of a seed's recordings: stamps [ns] (N,), the tips [m] and the input (N, 6).

    Each joint's mode (:func:`seed_modes`) driven by its own white forcing, and sensor noise.
    """
    modes, rms = seed_modes(seed)
    rng = np.random.default_rng([seed, piece])
    ns, t = stamps(rng, hours * 3600.0, RATE_HZ)
    tip = np.stack([m.random(rng, t, r) for m, r in zip(modes, rms)], axis=1)
    return ns, tip, tip + rng.normal(0.0, NOISE_RAD, tip.shape)


def excited_modes(job):
    """
    Return one seed's recording's counts.

    (ERROR rows, WARN rows below amplitude_warn, rows, ``ringdown`` rows, of which the
    damping ratio's 90 % interval holds the mode's).
    """
    seed, piece, hours = job
    modes = seed_modes(seed)[0]
    ns, tip, x = recording(seed, piece, hours)
    monitor = VibrationMonitor(SETTINGS, np.ones(JOINTS))
    errors = warns = rows = ringdowns = held = 0
    part = int(PART_S * RATE_HZ)
    for a in range(0, ns.size, part):
        out = feed(monitor, ns[a:a + part], x[a:a + part], 10)
        index = np.minimum(np.searchsorted(ns, out.stamp_ns), ns.size - 1)
        for j, mode in enumerate(modes):
            span = int(5 * RATE_HZ / mode.frequency)
            peak = np.array([np.abs(tip[max(0, i - span):i + 1, j]).max() for i in index])
            warns += int(np.sum((out.level[:, j] == WARN) & (peak < SETTINGS.amplitude_warn)))
            rung = out.estimate[:, j] == RINGDOWN
            ringdowns += int(rung.sum())
            held += int(np.sum(rung & (out.damping_low[:, j] <= mode.damping_ratio)
                               & (mode.damping_ratio <= out.damping_high[:, j])))
        errors += int(np.sum(out.level == ERROR))
        rows += out.level.size
        print(f'  seed {seed}, recording {piece + 1}: {min(ns.size, a + part) / RATE_HZ / 60:.0f}'
              f' of {hours * 60:.0f} min, {errors} ERROR, {warns} WARN below', flush=True)
    return errors, warns, rows, ringdowns, held


def growth_cycles(job):
    """
    Return ``(cycles, early, held)`` of an oscillation that starts to grow.

    ``job``: (seed, case), a case of :data:`GROWTHS`. Cycles from the start of growth to
    ERROR (inf: none); ERROR rows before it; the share of the rows from the first ERROR on
    that are ERROR.
    """
    seed, (start, zeta) = job
    rng = np.random.default_rng(seed)
    f = 10.0
    w = 2 * np.pi * f
    ns, t = stamps(rng, 20.0, RATE_HZ)
    onset = rng.uniform(11.0, 13.0)
    if start == 'sustained':
        envelope = 2e-4 * np.exp(-zeta * w * np.maximum(t - onset, 0.0))
        tip = envelope * np.sin(w * t + rng.uniform(0, 6.3))
    else:
        tip = Mode(f, 0.02).turning(rng, t, 3e-4, onset, zeta)
    x = tip + rng.normal(0, NOISE_RAD, t.size)
    out = feed(VibrationMonitor(SETTINGS, np.ones(1)), ns, x[:, None], 10)
    times = (out.stamp_ns - ns[0]) * 1e-9
    error = out.level[:, 0] == ERROR
    flagged = np.flatnonzero(error & (times >= onset))
    early = int(np.sum(error[times < onset]))
    if not flagged.size:
        return np.inf, early, 0.0
    return (times[flagged[0]] - onset) * f, early, float(error[flagged[0]:].mean())


def struck_modes(case):
    """
    Return one case of :data:`STRIKES`' counts.

    (strikes, of which ``ringdown`` at their first tick 5 cycles on, of which the damping
    ratio's 90 % interval holds the mode's; ``ringdown`` rows, of which it holds).
    """
    f, zeta, strength = STRIKES[case]
    rng = np.random.default_rng(case)
    ns, t = stamps(rng, 300.0, RATE_HZ)
    mode, rms = Mode(f, zeta), 3e-4
    onsets = np.arange(15.0, 295.0, 7.0) + rng.uniform(0.0, 1.0, 40)
    y = mode.random(rng, t, rms) + sum(mode.impulse(t, o, strength * np.sqrt(2) * rms)
                                       for o in onsets)
    out = feed(VibrationMonitor(SETTINGS, np.ones(1)), ns,
               (y + rng.normal(0.0, NOISE_RAD, t.size))[:, None], 10)
    times = (out.stamp_ns - ns[0]) * 1e-9
    rung = out.estimate[:, 0] == RINGDOWN
    holds = rung & (out.damping_low[:, 0] <= zeta) & (zeta <= out.damping_high[:, 0])
    firsts = np.searchsorted(times, onsets + 5.0 / f)
    firsts = firsts[firsts < times.size]
    return (firsts.size, int(rung[firsts].sum()), int(holds[firsts].sum()), int(rung.sum()),
            int(holds.sum()))


def _growth_summary(growth):
    """Return cycles median / p90 / worst, ERROR before, held mean / least of (c, e, h) runs."""
    cycles = [float(c) for c, _, _ in growth]
    held = [h for _, _, h in growth]
    return ([round(float(percentile(cycles, q)), 2) for q in (50, 90)] + [round(max(cycles), 2)],
            sum(e for _, e, _ in growth), [round(float(np.mean(held)), 4), round(min(held), 4)])


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--hours', type=float, default=1.0, help='per joint and seed')
    parser.add_argument('--seeds', type=int, default=3)
    parser.add_argument('--workers', type=int, default=2)
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    started = time.perf_counter()
    jobs = [(seed, piece, args.hours / PIECES) for seed in range(args.seeds)
            for piece in range(PIECES)]
    with Pool(args.workers) as pool:
        pieces = pool.map(excited_modes, jobs)
        growth = [pool.map(growth_cycles, [(seed, case) for seed in range(20)])
                  for case in GROWTHS]
        struck = pool.map(struck_modes, range(len(STRIKES)))
    seconds = time.perf_counter() - started
    joint_hours = args.hours * JOINTS * args.seeds
    rows, excited = [], []
    for seed in range(args.seeds):
        errors, warns, count, rung, held = np.sum(pieces[seed * PIECES:(seed + 1) * PIECES],
                                                  axis=0)
        excited.append((errors, warns, rung, held))
        span = ', '.join(f'{m.frequency:.1f} Hz/{m.damping_ratio:.3f}'
                         for m in seed_modes(seed)[0])
        rows.append([seed, span, errors / (args.hours * JOINTS), warns / (args.hours * JOINTS),
                     count, rung, held])
    grown = [_growth_summary(runs) for runs in growth]
    report('false_alarms', f'Excited stable modes: false alarms per hour per joint '
           f'({args.hours:g} h x {JOINTS} joints x {args.seeds} seeds)',
           ['seed', 'modes (frequency/damping ratio)', 'ERROR an hour', 'WARN below an hour',
            'estimates', 'ringdown rows', 'their damping interval holds the mode'], rows,
           {'joint-hours': joint_hours,
            'ERROR in all': int(sum(e[0] for e in excited)),
            'WARN below amplitude_warn in all': int(sum(e[1] for e in excited)),
            'ringdown rows in all, their damping interval holding the mode':
                [int(sum(e[2] for e in excited)), int(sum(e[3] for e in excited))],
            **{f'growth {name} (20 runs): ' + key: value
               for name, summary in zip(GROWTH_NAMES, grown) for key, value in zip(
                   ('to ERROR [cycles] median / p90 / worst', 'ERROR before it',
                    'share of ticks ERROR from the first on, mean / least'), summary)},
            **{f'strikes on a {f:g} Hz mode at zeta {z:g}, {k:g} RMS envelopes: strikes, '
               'ringdown 5 cycles on, its interval holding; ringdown rows, holding': list(c)
               for (f, z, k), c in zip(STRIKES, struck)},
            'wall [s]': seconds})
    return 0


if __name__ == '__main__':
    sys.exit(main())
