"""
Vibration monitoring against known truth: accuracy, detection, cause, cost, identification.

``python -m bench.bench_vibration [--trials N]``. Measured in one run:

- **ringdown**: free decays of modes 5-30 Hz (uniform), damping ratio 0.01-0.05, 20 samples
  per cycle, noise 20 dB and 40 dB below the initial RMS; the 90th percentile of the relative
  errors of N trials, per method: the matrix pencil alone, the pencil refined by Gauss-Newton
  (what the monitor uses), SSI-COV, the Welch peak;
- **running**: a mode driven by white noise, 100 cycles; frequency error (90th percentile) and
  how often the 90 % interval holds the truth, per method;
- **excited modes through the monitor**: randomly excited stable modes (3-15 Hz, damping ratio
  0.01-0.05), 300 s each: the rows that show a frequency and a damping ratio, how often their
  intervals hold the mode's, the rows labelled ``transient``;
- **close modes through the monitor**: two randomly excited modes 2-10 % apart: how often
  the frequency interval holds either, the damping interval their damping ratio;
- **lines in other octaves through the monitor**: two sines (or randomly excited modes) an
  octave or more apart, or one above the band: how often a row's estimate is one of them,
  and its amplitude;
- **detection**, through VibrationMonitor on a 10 Hz mode at ``vibration.rate_hz`` 10: cycles
  from the start of a growth (damping ratio -0.02) to ERROR, from the start of a sustained
  oscillation above ``amplitude_warn`` to WARN; false alarms (WARN or ERROR) per hour per joint
  on an hour of sensor noise only;
- **cause**, on the simulator with the command it applied: a chirp sweeping through the 10 Hz
  mode (right: command), a sine off the mode (command), a free ringdown (mechanical);
- **moving arm**: point-to-point moves whose inertial deflection is as large as the
  ringdowns, struck at the end of a move or mid-move (:func:`.arm_streams.struck_while_moving`),
  1 kHz and 250 Hz, torque sensor and model source, damping ratio 0.02-0.1, 3 seeds of 60 s:
  each ringdown's estimate at the first tick 5 cycles after its onset (ringdown, frequency
  within 1 %, damping within 10 %), the errors' p90 against the Cramer-Rao p90 of a 5-cycle
  fit at that rate and SNR, WARN/ERROR (none should be), CPU;
- **cost**: CPU per joint per estimate with 1 kHz joint states, the 20 Hz band and the
  automatic one (100 Hz), all joints oscillating;
- **identification**: stiffness and damping identified from a simulated recording's ringdowns,
  against the configured values.
"""

import argparse
import sys
import time

from crb_stability.model import analyze, FlexibleJointArm, Stream
from crb_stability.monitor.vibration_feed import command_response
from crb_stability.params import ModelParams, read_params_file
from crb_stability.serde import ERROR, WARN
from crb_stability.vibration import (CAUSES, dominant_peaks, ESTIMATES, fit_damped_sine, identify,
                                     matrix_pencil, ssi_cov, ssi_cov_interval, VibrationMonitor,
                                     VibrationSettings)
import numpy as np
import scipy.signal

from .arm_streams import feed, Mode, stamps, struck_while_moving
from .common import best_time, percentile, report

SETTINGS = VibrationSettings(rate_hz=10.0, window=10.0, min_frequency=0.5, max_frequency=20.0,
                             amplitude_warn=0.001, min_cycles=5.0)


def _free_decay(rng, f, zeta, cycles, snr_db):
    fs = 20 * f
    t = np.arange(int(round(cycles * 20)) + 1) / fs
    w = 2 * np.pi * f
    x = np.exp(-zeta * w * t) * np.cos(w * np.sqrt(1 - zeta ** 2) * t + rng.uniform(0, 6.3))
    return x + rng.normal(0, 10 ** (-snr_db / 20) / np.sqrt(2), t.size), fs


def _methods(x, fs, f):
    """Return {method: (frequency, damping ratio)} of one record."""
    out = {}
    poles = matrix_pencil(x - x.mean(), 1 / fs)
    pole = poles[np.argmin(np.abs(np.abs(poles.imag) - 2 * np.pi * f))]
    out['matrix pencil'] = (abs(pole) / (2 * np.pi), -pole.real / abs(pole))
    fit = fit_damped_sine(x, 1 / fs, f * 1.02)
    out['pencil + Gauss-Newton'] = (fit.frequency[0], fit.damping_ratio[0])
    frequency, ratio = ssi_cov(x[None, :], fs, np.array([f * 1.02]))
    out['SSI-COV'] = (frequency[0], ratio[0])
    peak = dominant_peaks(x[None, :], fs, 0.2 * f, 4 * f).frequency
    out['Welch peak'] = (peak[0], np.nan)
    return out


def ringdown_accuracy(trials, rng):
    rows = []
    cases = [(0.01, 3), (0.01, 10), (0.03, 3), (0.03, 5), (0.05, 3), (0.05, 5)]
    for snr in (20, 40):
        for zeta, cycles in cases:
            errors = {}
            for _ in range(trials):
                f = rng.uniform(5, 30)
                x, fs = _free_decay(rng, f, zeta, cycles, snr)
                for method, (fe, ze) in _methods(x, fs, f).items():
                    errors.setdefault(method, ([], []))
                    errors[method][0].append(abs(fe - f) / f)
                    errors[method][1].append(abs(ze - zeta) / zeta)
            for method, (ef, ez) in errors.items():
                rows.append([snr, zeta, cycles, method, 100 * percentile(ef, 90),
                             100 * percentile(ez, 90) if np.isfinite(ez).any() else 'n/a'])
    report('vibration_ringdown', 'Ringdown: 90th percentile of the relative error '
           f'({trials} trials, modes 5-30 Hz, 20 samples per cycle)',
           ['SNR [dB]', 'zeta', 'cycles', 'method', 'frequency error [%]',
            'damping error [%]'], rows)
    return rows


def running_accuracy(trials, rng):
    rows = []
    for zeta in (0.01, 0.03, 0.05):
        errors, held, welch = [], 0, []
        for _ in range(trials):
            f = rng.uniform(5, 30)
            fs = 20 * f
            r = np.exp(-zeta * 2 * np.pi * f / fs)
            theta = 2 * np.pi * f * np.sqrt(1 - zeta ** 2) / fs
            y = scipy.signal.lfilter([1.0], [1.0, -2 * r * np.cos(theta), r * r],
                                     rng.normal(size=2000 + 2000))[2000:]
            y = y / y.std() + rng.normal(0, 0.1, y.size)
            peak = dominant_peaks(y[None, :], fs, 0.2 * f, 4 * f).frequency
            frequency, _, half, _ = ssi_cov_interval(y[None, :], fs, peak)
            errors.append(abs(frequency[0] - f) / f)
            held += abs(frequency[0] - f) <= half[0]
            welch.append(abs(peak[0] - f) / f)
        rows.append([zeta, 100 * percentile(errors, 90), 100 * held / trials,
                     100 * percentile(welch, 90)])
    report('vibration_running', f'Running data: a mode driven by white noise, 100 cycles '
           f'({trials} trials, 5-30 Hz, 20 dB)', ['zeta', 'SSI-COV frequency error p90 [%]',
                                                  'SSI-COV 90 % interval holds [%]',
                                                  'Welch peak frequency error p90 [%]'], rows)
    return rows


#: Randomly excited stable modes through the monitor: (frequency [Hz], damping ratio).
EXCITED = ((3.0, 0.01), (8.0, 0.01), (8.0, 0.03), (8.0, 0.05), (15.0, 0.02), (15.0, 0.05))


def excited_running(seeds):
    """
    Randomly excited stable modes through VibrationMonitor: what its rows say of the mode.

    Per case of :data:`EXCITED` and seed, 300 s at 500 Hz (jittered stamps), RMS 0.3 mm,
    sensor noise 1e-5, ``rate_hz`` 2, ``max_frequency`` 25; rows after the first 40 s. Per
    case: rows with a frequency, rows labelled ``transient``, how often the shown frequency's
    and damping ratio's 90 % intervals hold the mode's.
    """
    rows = []
    settings = VibrationSettings(rate_hz=2.0, max_frequency=25.0)
    for f, zeta in EXCITED:
        counts = np.zeros(6)
        for seed in range(seeds):
            rng = np.random.default_rng([seed, int(f * 100), int(zeta * 1000)])
            ns, t = stamps(rng, 300.0, 500.0)
            x = Mode(f, zeta).random(rng, t, 3e-4) + rng.normal(0, 1e-5, t.size)
            out = feed(VibrationMonitor(settings, np.ones(1)), ns, x[:, None], 50)
            late = (out.stamp_ns - ns[0]) * 1e-9 > 40.0
            f_low, f_high, z_low, z_high = (v[late, 0] for v in (
                out.frequency_low, out.frequency_high, out.damping_low, out.damping_high))
            counts += [late.sum(), np.isfinite(f_low).sum(),
                       np.sum(out.estimate[late, 0] == ESTIMATES.index('transient')),
                       np.sum((f_low <= f) & (f <= f_high)), np.isfinite(z_low).sum(),
                       np.sum((z_low <= zeta) & (zeta <= z_high))]
        total, shown, transient, f_held, given, z_held = counts
        rows.append([f, zeta, int(total), 100 * shown / total, 100 * transient / total,
                     100 * f_held / max(shown, 1), 100 * given / total,
                     100 * z_held / max(given, 1)])
    report('vibration_excited', 'Randomly excited stable modes through the monitor '
           f'({seeds} seeds of 300 s, 500 Hz, RMS 0.3 mm)',
           ['f [Hz]', 'zeta', 'rows', 'with a frequency [%]', 'transient [%]',
            'frequency interval holds [%]', 'with a damping ratio [%]',
            'damping interval holds [%]'], rows)
    return rows


#: Two randomly excited modes through the monitor: (first, second [Hz], damping ratio, the
#: second's RMS over the first's).
CLOSE = ((8.0, 8.4, 0.01, 1.0), (8.0, 8.4, 0.005, 1.0), (15.0, 15.75, 0.01, 1.0),
         (8.0, 8.4, 0.01, 0.5), (8.0, 8.8, 0.01, 1.0), (4.0, 4.2, 0.02, 1.0),
         (8.0, 8.16, 0.01, 1.0))


def close_running(seeds):
    """
    Two close modes through VibrationMonitor: how often its intervals hold one of them.

    Per case of :data:`CLOSE` and seed, as :func:`excited_running` (300 s at 500 Hz, RMS
    0.3 mm the first, ``rate_hz`` 2, rows after 40 s): rows with a frequency, how often the
    frequency interval holds either mode, the damping interval their damping ratio, and the
    frequency interval's median half-width over the first mode's frequency.
    """
    rows = []
    settings = VibrationSettings(rate_hz=2.0, max_frequency=25.0)
    for f1, f2, zeta, second in CLOSE:
        counts, widths = np.zeros(5), []
        for seed in range(seeds):
            rng = np.random.default_rng([seed, 7])
            ns, t = stamps(rng, 300.0, 500.0)
            x = (Mode(f1, zeta).random(rng, t, 3e-4) + Mode(f2, zeta).random(rng, t, 3e-4 * second)
                 + rng.normal(0, 1e-5, t.size))
            out = feed(VibrationMonitor(settings, np.ones(1)), ns, x[:, None], 50)
            late = (out.stamp_ns - ns[0]) * 1e-9 > 40.0
            low, high, z_low, z_high = (v[late, 0] for v in (
                out.frequency_low, out.frequency_high, out.damping_low, out.damping_high))
            held = ((low <= f1) & (f1 <= high)) | ((low <= f2) & (f2 <= high))
            counts += [late.sum(), np.isfinite(low).sum(), held.sum(), np.isfinite(z_low).sum(),
                       np.sum((z_low <= zeta) & (zeta <= z_high))]
            widths.append(np.nanmedian((high - low) / 2 / f1))
        total, shown, f_held, given, z_held = counts
        rows.append([f'{f1:g} and {f2:g}', zeta, second, int(total), 100 * shown / total,
                     100 * f_held / max(shown, 1), 100 * z_held / max(given, 1),
                     float(np.mean(widths))])
    report('vibration_close', f'Two close modes through the monitor ({seeds} seeds of 300 s, '
           '500 Hz, RMS 0.3 mm the first)',
           ['modes [Hz]', 'zeta', 'second RMS / first', 'rows', 'with a frequency [%]',
            'frequency interval holds either [%]', 'damping interval holds [%]',
            'median half-width / f'], rows)
    return rows


#: Lines in different octaves (or above the band), through the monitor: (lines [Hz], kind).
#: ``sine``: sustained sines of 0.5 mm; ``random``: randomly excited modes (zeta 0.02) of RMS
#: 0.35 mm, beside a sustained 0.5 mm line where there is a second frequency above the band.
OTHER_LINES = (((12.0,), 'sine'), ((12.0, 7.0), 'sine'), ((12.0, 36.0), 'sine'),
               ((17.0, 9.0), 'sine'), ((12.0, 24.0), 'sine'), ((8.0, 2.3), 'sine'),
               ((3.0, 7.0), 'sine'), ((12.0, 7.0), 'random'), ((12.0, 36.0), 'random'))


def other_lines(seeds=3, seconds=60.0):
    """
    Lines in other octaves through VibrationMonitor: how often a row's estimate is one.

    Per case of :data:`OTHER_LINES` and seed: 500 Hz (jittered stamps), sensor noise 1e-5,
    ``rate_hz`` 2, ``max_frequency`` 25 (the band's top octave reads up to 50 Hz above it),
    rows once the 30 s window is full. Per case: rows with a frequency, rows whose frequency
    lies within 1 % of a line in the band, the median error of a sine's amplitude (of the rows
    that show one: a dash where the data did not support one), WARN/ERROR
    (none should be: every line is below ``amplitude_warn``).
    """
    rows = []
    settings = VibrationSettings(rate_hz=2.0, max_frequency=25.0)
    for lines, kind in OTHER_LINES:
        counts, errors = np.zeros(4), []
        for seed in range(seeds):
            rng = np.random.default_rng([seed, 11])
            ns, t = stamps(rng, seconds, 500.0)
            x = rng.normal(0, 1e-5, t.size)
            for f in lines:
                if kind == 'sine' or f > settings.max_frequency:
                    x = x + Mode(f, 0.0).sine(t, 5e-4, rng.uniform(0, 2 * np.pi))
                else:
                    x = x + Mode(f, 0.02).random(rng, t, 3.5e-4)
            out = feed(VibrationMonitor(settings, np.ones(1)), ns, x[:, None], 50)
            late = (out.stamp_ns - ns[0]) * 1e-9 >= settings.window
            frequency = out.frequency[late, 0]
            inside = [f for f in lines if f <= settings.max_frequency]
            on_line = np.min([np.abs(frequency / f - 1) for f in inside], axis=0) <= 0.01
            counts += [late.sum(), np.isfinite(frequency).sum(), on_line.sum(),
                       np.isin(out.level[late, 0], (WARN, ERROR)).sum()]
            if kind == 'sine':
                errors.append(np.abs(out.amplitude[late, 0][on_line] / 5e-4 - 1))
        total, shown, right, alarms = counts
        error = (100 * np.nanmedian(np.concatenate(errors))
                 if errors and np.isfinite(np.concatenate(errors)).any() else float('nan'))
        rows.append([' + '.join(f'{f:g}' for f in lines), kind, int(total),
                     100 * shown / total, 100 * right / total, error, int(alarms)])
    report('vibration_other_lines', f'Lines in other octaves through the monitor ({seeds} '
           f'seeds of {seconds:g} s, 500 Hz, 25 Hz band)',
           ['lines [Hz]', 'kind', 'rows', 'with a frequency [%]', 'at a line (1 %) [%]',
            'amplitude error median [%]', 'WARN/ERROR'], rows)
    return rows


def _monitor_run(signal, fs, settings=SETTINGS):
    monitor = VibrationMonitor(settings, np.ones(signal.shape[1]), 'deflection', 10 ** 9)
    stamps_ns = (10 ** 18 + np.round(np.arange(signal.shape[0]) / fs * 1e9)).astype(np.int64)
    step = max(1, int(fs / 50))
    for a in range(0, signal.shape[0], step):
        monitor.add(stamps_ns[a:a + step], signal[a:a + step],
                    np.zeros(min(step, signal.shape[0] - a), dtype=bool))
    return monitor.take(), stamps_ns


def detection(rng, trials=20):
    fs, f = 500.0, 10.0
    w = 2 * np.pi * f
    growth, sustain = [], []
    for _ in range(trials):
        t = np.arange(int(20 * fs)) / fs
        start = rng.uniform(11, 13)
        phase = rng.uniform(0, 6.3)
        base = 0.0002 * np.sin(w * t + phase)                       # 0.2 mm steady
        grow = np.where(t > start, np.exp(0.02 * w * (t - start)), 1.0)
        x = (base * grow + 1e-5 * rng.normal(size=t.size))[:, None]
        estimates, stamps_ns = _monitor_run(x, fs)
        times = (estimates.stamp_ns - stamps_ns[0]) * 1e-9
        flagged = times[(estimates.level[:, 0] == ERROR) & (times > start)]
        growth.append((flagged[0] - start) * f if flagged.size else np.inf)
        on = np.where(t > start, 0.003 * np.sin(w * t + phase), 0.0)   # 3 mm from start
        x = (on + 1e-5 * rng.normal(size=t.size))[:, None]
        estimates, stamps_ns = _monitor_run(x, fs)
        times = (estimates.stamp_ns - stamps_ns[0]) * 1e-9
        flagged = times[(estimates.level[:, 0] == WARN) & (times > start)]
        sustain.append((flagged[0] - start) * f if flagged.size else np.inf)
    # An hour of sensor noise (1e-5 rad) on 6 joints at 100 Hz, and a slow motion's
    # deflection (a 0.3 Hz sine below the band).
    hours = 1.0
    fs_noise = 100.0
    t = np.arange(int(hours * 3600 * fs_noise)) / fs_noise
    noise = 1e-5 * rng.normal(size=(t.size, 6)) + 1e-4 * np.sin(2 * np.pi * 0.3 * t)[:, None]
    started = time.perf_counter()
    estimates, _ = _monitor_run(noise, fs_noise)
    seconds = time.perf_counter() - started
    alarms = int(np.isin(estimates.level, (WARN, ERROR)).sum())
    rows = [['growing (zeta -0.02) to ERROR', f'{percentile(growth, 50):.1f}',
             f'{percentile(growth, 90):.1f}', f'{max(growth):.1f}'],
            ['sustained 3 mm to WARN (min_cycles 5)', f'{percentile(sustain, 50):.1f}',
             f'{percentile(sustain, 90):.1f}', f'{max(sustain):.1f}']]
    report('vibration_detection', f'Detection at vibration.rate_hz 10, a 10 Hz mode, {trials} '
           'trials: cycles from the start to the flag', ['case', 'median', 'p90', 'worst'],
           rows, {'false alarms per hour per joint (1 h of noise, 6 joints)':
                  alarms / (6 * hours),
                  'estimates in that hour': len(estimates),
                  'analysed at [x real time]': hours * 3600 / seconds})
    return growth, sustain, alarms


def stiff_values(**overrides):
    values = read_params_file(None)
    inertia = np.array(values['inertia_without_payload'])
    values.update({'joint_stiffness': list(inertia * (2 * np.pi * 10) ** 2),
                   'voltage_profile': 'stop_and_go', 'voltage_frequency': 0.2,
                   'sensor_noise_std': 1e-5, 'voltage_amplitude': [6.0] * 6})
    values.update(overrides)
    return values


def _simulated(values, seconds, seed, rate=500.0):
    stream = Stream(values, rate, seconds, seed=seed)
    settings = VibrationSettings(rate_hz=2.0, window=10.0, min_frequency=0.5,
                                 max_frequency=20.0, amplitude_warn=0.001, min_cycles=5.0,
                                 command_field='effort', command_topic='applied_voltages')
    modes = analyze(stream.robot)
    # The voltage's response through the model, as monitor_node has it: a coherent command is
    # the cause only where it could produce the amplitude.
    response = command_response('effort', stream.robot, (FlexibleJointArm(stream.robot),) * 2)
    monitor = VibrationMonitor(settings, stream.robot.link_length, 'deflection', 10 ** 9,
                               modes.natural_frequency / (2 * np.pi), response)
    beta = stream.joint_states()[0] - stream.motor_states()[0]
    step = 50
    for a in range(0, beta.shape[0], step):
        b = min(a + step, beta.shape[0])
        monitor.add_commands(stream.stamps_ns[a:b], stream.voltages[a:b])
        monitor.add(stream.stamps_ns[a:b], beta[a:b], np.zeros(b - a, dtype=bool))
    return stream, monitor.take(), modes


def cause(trials, rng):
    results = {'chirp through the mode': [], 'sine off the mode': [], 'free ringdown': []}
    false_errors = stable_estimates = 0
    for trial in range(trials):
        seed = int(rng.integers(1 << 30))
        chirp = stiff_values(voltage_profile='chirp', voltage_frequency=2.0,
                             chirp_end_frequency=18.0, chirp_duration=20.0)
        stream, estimates, _ = _simulated(chirp, 20.0, seed)
        # While the sweep passes the mode (0.8 Hz/s, 10 Hz at 10 s): estimates made while it
        # is within 5 % of the 10 Hz mode, 9.4 to 10.6 s.
        times = (estimates.stamp_ns - stream.stamps_ns[0]) * 1e-9
        rows = (times >= 9.4) & (times <= 10.6)
        results['chirp through the mode'] += [CAUSES[c] == 'command'
                                              for c in estimates.cause[rows].ravel()]
        off = stiff_values(voltage_profile='sine', voltage_frequency=rng.uniform(2.0, 5.0))
        stream, estimates, _ = _simulated(off, 16.0, seed)
        times = (estimates.stamp_ns - stream.stamps_ns[0]) * 1e-9
        rows = times >= 12.0
        results['sine off the mode'] += [CAUSES[c] == 'command'
                                         for c in estimates.cause[rows].ravel()]
        stream, estimates, _ = _simulated(stiff_values(), 16.0, seed)
        # A stable arm moving and stopping: each stop's new ringdown is no growth.
        false_errors += int((estimates.level == ERROR).sum())
        stable_estimates += estimates.level.size
        ring = estimates.estimate == ESTIMATES.index('ringdown')
        results['free ringdown'] += [CAUSES[c] == 'mechanical' for c in estimates.cause[ring]]
    rows = [[case, len(right), 100 * np.mean(right)] for case, right in results.items()]
    report('vibration_cause', f'Cause: command or mechanical, right ({trials} simulated runs '
           'each, 6 joints)', ['case', 'estimates', 'right [%]'], rows,
           {'ERROR on the stable stop-and-go arm (false alarms / estimates)':
            f'{false_errors} / {stable_estimates}'})
    return rows


def cost(rounds=3):
    """CPU per joint per estimate, best of ``rounds``, against a same-run reference."""
    fs = 1000.0
    t = np.arange(int(32 * fs)) / fs
    w = 2 * np.pi * 10.0
    x = (0.003 * np.sin(w * t)[:, None] * np.ones(6)
         + 1e-5 * np.random.default_rng(0).normal(size=(t.size, 6)))
    stamps_ns = (10 ** 18 + np.round(t * 1e9)).astype(np.int64)
    # The reference: one scipy.signal.welch of a joint's 30 s window at the input rate, what a
    # single spectrum of the whole band would cost.
    reference = best_time(lambda: scipy.signal.welch(x[:30_000, 0], fs, nperseg=1024))
    rows = []
    for top in (20.0, 0.0):
        settings = VibrationSettings(rate_hz=10.0, max_frequency=top)
        per_estimate = []
        for _ in range(rounds):
            monitor = VibrationMonitor(settings, np.ones(6), 'deflection', 10 ** 9)
            monitor.add(stamps_ns[:30_000], x[:30_000], np.zeros(30_000, dtype=bool))
            monitor.take()

            def one_at_a_time():
                # As a node gets them, one joint state at a time: the grid's work per sample
                # and the estimates at 10 Hz, per estimate.
                for k in range(30_000, 32_000):
                    monitor.add(stamps_ns[k:k + 1], x[k:k + 1], np.zeros(1, dtype=bool))
            cpu = _cpu(one_at_a_time)
            per_estimate.append(cpu / len(monitor.take()))
        best = min(per_estimate)
        band = f'{top:g} Hz' if top else f'automatic ({monitor.top:g} Hz)'
        rows.append([f'band to {band}, {len(monitor.signal.plan.bands)} octaves',
                     1e3 * best, 1e3 * best / 6, best / 6 / reference])
    report('vibration_cost', 'CPU of an estimate (best of 3): 1 kHz joint states one at a '
           'time, estimates at 10 Hz, the default 30 s window, 6 joints at 10 Hz; reference: '
           f'one scipy.signal.welch of a 30 s window, {1e3 * reference:.3f} ms',
           ['band', 'per estimate [ms]', 'per joint per estimate [ms]', 'x reference'], rows)
    return rows


def _cpu(function):
    """Return the process CPU time [s] of one call of ``function()``."""
    started = time.process_time()
    function()
    return time.process_time() - started


def _cramer_rao_p90(rate, f, zeta, cycles=5.0, trials=400, rng=None):
    """Return the damping ratio's p90 relative error of the unbiased 5-cycle fit (Monte Carlo)."""
    rng = rng or np.random.default_rng(0)
    t = np.arange(int(cycles * rate / f)) / rate
    w = 2 * np.pi * f
    errors = []
    for _ in range(trials):
        x = 1e-3 * np.exp(-zeta * w * t) * np.sin(w * t + rng.uniform(0, 6.3))
        fit = fit_damped_sine(x + rng.normal(0, 1e-3 / np.sqrt(2) / 10, t.size), 1 / rate, f)
        errors.append(abs(fit.damping_ratio[0] / zeta - 1))
    return percentile(errors, 90)


def moving_arm(seeds=3, seconds=60.0, f=12.0):
    """Ringdowns on a moving arm: share right at the first tick 5 cycles after each onset."""
    rows = []
    for rate in (1000.0, 250.0):
        for source in ('torque', 'model'):
            for zeta in (0.02, 0.03, 0.1):
                right, f_err, z_err, alarms, cpu, made = [], [], [], 0, 0.0, 0
                for seed in range(seeds):
                    arm = struck_while_moving(np.random.default_rng(seed), rate, source,
                                              Mode(f, zeta), seconds)
                    monitor = VibrationMonitor(VibrationSettings(rate_hz=10.0), arm.scale,
                                               arm.kind)
                    step = max(1, int(rate / 50))
                    started = time.process_time()
                    for a in range(0, arm.stamps_ns.size, step):
                        b = min(a + step, arm.stamps_ns.size)
                        monitor.add(arm.stamps_ns[a:b], arm.signal[a:b],
                                    np.zeros(b - a, dtype=bool))
                    cpu += time.process_time() - started
                    out = monitor.take()
                    made += len(out) * arm.scale.size
                    alarms += int(np.isin(out.level, (WARN, ERROR)).sum())
                    times = (out.stamp_ns - arm.stamps_ns[0]) * 1e-9
                    for j, onsets in enumerate(arm.onsets):
                        for onset in onsets:
                            k = int(np.searchsorted(times, onset + 5 / f - 1e-9))
                            if k >= times.size:
                                continue
                            ringdown = out.estimate[k, j] == ESTIMATES.index('ringdown')
                            fe = abs(out.frequency[k, j] / f - 1)
                            ze = abs(out.damping_ratio[k, j] / zeta - 1)
                            right.append(bool(ringdown and fe <= 0.01 and ze <= 0.1))
                            if ringdown:
                                f_err.append(fe)
                                z_err.append(ze)
                rows.append([f'{rate:.0f} Hz', source, zeta, f'{sum(right)}/{len(right)}',
                             100 * percentile(f_err, 90), 100 * percentile(z_err, 90),
                             100 * _cramer_rao_p90(rate, f, zeta), alarms,
                             1e3 * cpu / max(made, 1)])
    report('vibration_moving_arm', f'Ringdowns of a {f:g} Hz mode on a moving arm, {seeds} '
           f'seeds x {seconds:g} s x 3 joints, the first tick 5 cycles after each onset',
           ['rate', 'source', 'zeta', 'right', 'frequency error p90 [%]',
            'damping error p90 [%]', 'Cramer-Rao damping p90 [%]', 'WARN/ERROR',
            'CPU per joint per estimate [ms]'], rows)
    return rows


def identification():
    values = stiff_values()
    # Joints with a larger share of damping in Ct: the damping is then measurable (below).
    stream, estimates, modes = _simulated(values, 60.0, 11)
    model = ModelParams.from_values(dict(values, **{'joint_stiffness': values['joint_stiffness']}))
    identified = identify(model, estimates, 5.0)
    rows = []
    for j, name in enumerate(model.joint_names):
        true_s, true_c = model.joint_stiffness[j], model.joint_damping[j]
        rows.append([name, identified.ringdowns[j],
                     100 * (identified.joint_stiffness[j] - true_s) / true_s,
                     100 * (identified.joint_damping[j] - true_c) / true_c,
                     100 * true_c / modes.damping[j], identified.reason[j] or 'identified'])
    report('vibration_identification', 'Identification from a 60 s simulated recording (500 '
           'Hz, stop_and_go at 0.2 Hz, 10 Hz modes)', ['joint', 'ringdowns',
                                                       'stiffness error [%]',
                                                       'damping error [%]',
                                                       'Ct share of c [%]', 'result'], rows)
    return rows


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--trials', type=int, default=200)
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    rng = np.random.default_rng(2026)
    ringdown_accuracy(args.trials, rng)
    running_accuracy(args.trials, rng)
    excited_running(max(1, min(3, args.trials // 60)))
    close_running(max(1, min(3, args.trials // 60)))
    other_lines(max(1, min(3, args.trials // 60)))
    detection(rng)
    cause(max(2, args.trials // 50), rng)
    moving_arm(max(1, min(3, args.trials // 60)))
    cost()
    identification()
    return 0


if __name__ == '__main__':
    sys.exit(main())
