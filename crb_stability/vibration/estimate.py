"""
Estimates of the dominant oscillation of many signal windows at once (joints x instants).

Per window (a row): the spectral stage finds a candidate (:mod:`.spectrum`); a fit of one damped
oscillation to the last ``min_cycles`` cycles tells growing, decaying and sustained apart
(:mod:`.ringdown`); a decaying oscillation, or one below ``amplitude_warn``, is fitted again
from its onset (the envelope's last rise) for an accurate damping (``ringdown``); a sustained
one is identified over the whole window by SSI-COV (:mod:`.subspace`, ``running``); a growing
one, or a decay whose onset is too recent for its own fit, keeps the recent fit
(``transient``). Then the cause (:mod:`.cause`) and the level:

- OK: no oscillation, one that decays, or one below ``amplitude_warn``;
- WARN: a sustained oscillation whose tip amplitude stayed above ``amplitude_warn`` for the
  ``min_cycles`` cycles of the recent fit;
- ERROR: a growing one (damping ratio below 0, its whole 90 % interval too, rising steadily);
- STALE: too little data (the window must hold 3 cycles of the lowest frequency looked for) or
  no valid sample for ``stale_timeout``.

A rate that cannot give 4 samples per cycle of the band asked for (``max_frequency``, or the
model's mode above it) is never an OK: it is flagged, and makes the level WARN. Every row is
computed with the same operations, so a window gives the same estimate alone or in a batch.
"""

from typing import NamedTuple

import numpy as np

from .cause import cause_of, CAUSES, coherence_at
from .ringdown import DampedSine, fit_damped_sines
from .settings import GROWTH_MIN_R2, MIN_SAMPLES_PER_CYCLE, MIN_WINDOW_CYCLES
from .spectrum import dominant_peaks
from .subspace import ssi_cov_interval
from ..serde import ERROR, OK, STALE, WARN

#: The fits read at most this many samples per cycle (more are averaged in blocks).
FIT_SAMPLES_PER_CYCLE = 10
#: A ringdown fit reads at most this many cycles (more add little to its damping).
RINGDOWN_MAX_CYCLES = 30
#: A ringdown found after the recent fit saw none must explain this share of its record.
RINGDOWN_MIN_R2 = 0.8
#: Going back from the end, a half-cycle envelope off the recent fit's by more than this
#: factor (two in a row) is before the onset of the decay.
ONSET_TOLERANCE = 1.5
#: A growing oscillation rises in this share of its cycles, by this factor in all, no one cycle
#: by more than this share of the whole rise (a sudden onset, the step response of a move or a
#: stop, rises once and decays).
GROWTH_STEADY, GROWTH_FACTOR, GROWTH_MAX_STEP = 0.6, 1.3, 0.5
#: A fit or an SSI-COV mode is of the spectral peak it started from if its frequency lies within
#: this share of the peak's; farther, it found something else (after an oscillation ended, the
#: noise of the recent cycles fitted at another frequency): no estimate of that peak.
CANDIDATE_TOLERANCE = 0.2
#: What an estimate rests on.
ESTIMATES = ('', 'ringdown', 'running', 'transient')
#: Why there is no oscillation, or what else is to be said (the status message).
NOTES = ('', 'no oscillation', 'no fit', 'collecting', 'stale')


class Estimates(NamedTuple):
    """Estimates of R windows, arrays of shape (R,); frequencies [Hz], amplitudes [m] (tip)."""

    level: np.ndarray            #: OK, WARN, ERROR, STALE
    frequency: np.ndarray        #: natural frequency [Hz], NaN: none
    frequency_low: np.ndarray    #: its 90 % interval
    frequency_high: np.ndarray
    damping_ratio: np.ndarray
    damping_low: np.ndarray
    damping_high: np.ndarray
    amplitude: np.ndarray        #: tip displacement |beta| L at the window's end [m]
    amplitude_low: np.ndarray
    amplitude_high: np.ndarray
    cycles: np.ndarray           #: cycles the estimate rests on
    cause: np.ndarray            #: index into CAUSES
    estimate: np.ndarray         #: index into ESTIMATES
    note: np.ndarray             #: index into NOTES
    duration: np.ndarray         #: seconds of data in the window
    rate_too_low: np.ndarray     #: the rate gives fewer than 4 samples per cycle of the band
    above_warn: np.ndarray       #: sustained above amplitude_warn for min_cycles cycles


def _near(frequency, candidates):
    """Return where ``frequency`` [Hz] is within :data:`CANDIDATE_TOLERANCE` of ``candidates``."""
    return np.abs(frequency - candidates) <= CANDIDATE_TOLERANCE * candidates


def _right_aligned(length, lengths):
    """Return weights (B, length): 1 on each record's last ``lengths`` samples."""
    return (np.arange(length)[None, :] >= length - np.asarray(lengths)[:, None]).astype(float)


def _envelope(x, fs, frequency):
    """Return the peak |x - mean| of each half cycle of ``x`` (oldest first) and its length."""
    half = max(1, int(round(fs / (2.0 * frequency))))
    blocks = x.size // half
    tail = x[x.size - blocks * half:]
    return np.abs(tail - tail.mean()).reshape(blocks, half).max(axis=1), half


def _ringdown_onset(x, fs, frequency, sigma, amplitude_end, follows):
    """
    Return where the decay that ends the record began (an index of ``x``).

    Where the recent fit ``follows`` the record (it explains it: the ringdown still rings),
    going back from the end a ringdown's half-cycle envelope rises as the fit's envelope,
    ``amplitude_end`` exp(sigma (T - t)); the onset is where it leaves that curve (outside a
    factor :data:`ONSET_TOLERANCE` for two half cycles in a row: before a stop the arm moved,
    or an earlier ringdown rang with another phase). Where it does not (the ringdown has died
    into the noise), the onset is the envelope's largest half cycle within the last
    :data:`RINGDOWN_MAX_CYCLES` cycles. The block found may begin before the onset (a fit
    that includes what came before is biased), so the decay is taken from the block after it.
    """
    envelope, half = _envelope(x, fs, frequency)
    blocks = envelope.size
    if not follows:
        first = max(0, blocks - 2 * RINGDOWN_MAX_CYCLES)
        k = first + int(np.argmax(envelope[first:]))
        return x.size - (blocks - k - 1) * half
    # Half-cycle peaks of a decaying sine sit between the envelope and a cos(pi / 2) below
    # it: compare with the curve at each block's middle.
    age = (blocks - np.arange(blocks) - 0.5) * half / fs
    predicted = amplitude_end * np.exp(np.clip(sigma * age, -40.0, 40.0))
    ratio = envelope / np.maximum(predicted, 1e-300)
    off = (ratio < 1.0 / ONSET_TOLERANCE) | (ratio > ONSET_TOLERANCE)
    k = blocks - 1
    while k > 0 and not (off[k - 1] and (k < 2 or off[k - 2])):
        k -= 1
    # Block k is the first that follows the curve; it may straddle the onset: start after it.
    return x.size - (blocks - k - 1) * half


def _grows(x, fs, frequency):
    """
    Return whether the oscillation in ``x`` grows steadily (not a sudden onset).

    Per full cycle its peak-to-peak swing (an offset or a half-cycle asymmetry cancels):
    growing when the swing rises in :data:`GROWTH_STEADY` of the cycles, by
    :data:`GROWTH_FACTOR` in all, and no one cycle's rise carries more than
    :data:`GROWTH_MAX_STEP` of it (a stop's new ringdown jumps once, then decays).
    """
    period = max(2, int(round(fs / frequency)))
    blocks = x.size // period
    if blocks < 3:
        return False
    cycles = x[x.size - blocks * period:].reshape(blocks, period)
    swing = np.log(np.maximum(cycles.max(axis=1) - cycles.min(axis=1), 1e-300))
    steps = np.diff(swing)
    rise = swing[-1] - swing[0]
    return bool(np.mean(steps > 0) >= GROWTH_STEADY and rise >= np.log(GROWTH_FACTOR)
                and steps.max() <= GROWTH_MAX_STEP * rise)


def _pole(fit):
    """Return (sigma, omega) of fits (DampedSine), to start other fits from."""
    natural = 2 * np.pi * fit.frequency
    ratio = fit.damping_ratio
    return ratio * natural, natural * np.sqrt(np.maximum(1.0 - ratio ** 2, 1e-12))


def _fit_records(x, dt, lengths, sigma, omega, candidates):
    """
    Fit the last ``lengths`` samples of each row of ``x`` (B, N), from poles (sigma, omega).

    Rows are grouped by how many samples they may skip: a row with more than
    :data:`FIT_SAMPLES_PER_CYCLE` samples per cycle of its candidate is averaged over blocks
    of ``stride`` samples first (a moving average: it keeps the frequency and the damping, and
    scales the amplitude by sinc(f dt'), by less than 2 % there; the same for a row alone or
    in a batch). Returns a DampedSine (B,).
    """
    rows, length = x.shape
    out = DampedSine(*(np.full(rows, np.nan) for _ in DampedSine._fields))
    strides = np.maximum(1, (1.0 / (dt * FIT_SAMPLES_PER_CYCLE * candidates)).astype(int))
    strides = 2 ** np.floor(np.log2(strides)).astype(int)        # a few groups, powers of 2
    for stride in np.unique(strides):
        group = np.flatnonzero(strides == stride)
        counts = np.asarray(lengths)[group] // stride
        longest = int(counts.max())
        if longest < 8:
            continue
        tail = x[group, length - longest * stride:]
        records = tail.reshape(group.size, longest, stride).mean(axis=2)
        fitted = fit_damped_sines(records, _right_aligned(longest, counts), dt * stride,
                                  sigma[group], omega[group])
        for field, value in zip(out, fitted):
            field[group] = value
    return out


def _classify(x, dt, scale, trend, recent):
    """Return per row: growing, decaying (bools) and the trend's tip amplitudes (end, lowest)."""
    growing = (trend.damping_ratio + trend.damping_half < 0) & (trend.r2 >= GROWTH_MIN_R2)
    for k in np.flatnonzero(growing):
        growing[k] = _grows(x[k, x.shape[1] - recent[k]:], 1.0 / dt, trend.frequency[k])
    decaying = trend.damping_ratio - trend.damping_half > 0
    tip_end = trend.amplitude_end * scale
    tip_low = np.minimum(trend.amplitude_start, trend.amplitude_end) * scale
    return growing, decaying, tip_end, tip_low


def _oscillations(x, dt, settings, scale, candidates, model_frequency, command):
    """Estimate rows ``x`` (B, N) that have a spectral peak at ``candidates`` (B,)."""
    rows, length = x.shape
    fs = 1.0 / dt
    recent = np.minimum(length, np.round(settings.min_cycles * fs / candidates)).astype(int)
    trend = _fit_records(x, dt, recent, np.zeros(rows), 2 * np.pi * candidates, candidates)
    fitted = _near(trend.frequency, candidates)
    trend = DampedSine(*(np.where(fitted, v, np.nan) for v in trend))
    growing, decaying, tip_end, tip_low = _classify(x, dt, scale, trend, recent)
    # Ringdowns, from their onsets: where the recent fit decays, or the oscillation is small.
    wanted = np.flatnonzero(fitted & ~growing & (decaying | (tip_low < settings.amplitude_warn)))
    ringdown = DampedSine(*(np.full(rows, np.nan) for _ in DampedSine._fields))
    spans = np.zeros(rows, dtype=int)
    for k in wanted:
        onset = _ringdown_onset(x[k], fs, trend.frequency[k],
                                trend.damping_ratio[k] * 2 * np.pi * trend.frequency[k],
                                trend.amplitude_end[k], trend.r2[k] >= RINGDOWN_MIN_R2)
        spans[k] = min(length - onset, int(RINGDOWN_MAX_CYCLES * fs / trend.frequency[k]))
    # An onset inside the recent record (a move or a stop less than min_cycles ago) leaves the
    # recent fit straddling two responses, biased (1.2 % in frequency at 4 cycles of 5): the
    # decay is fitted from its onset then too, however short.
    straddles = np.zeros(rows, dtype=bool)
    straddles[wanted] = spans[wanted] < recent[wanted]
    wanted = wanted[(spans[wanted] != recent[wanted])
                    & (spans[wanted] * dt * trend.frequency[wanted] >= MIN_WINDOW_CYCLES)]
    if wanted.size:
        sigma, omega = _pole(DampedSine(*(v[wanted] for v in trend)))
        refit = _fit_records(x[wanted], dt, spans[wanted], sigma, omega, trend.frequency[wanted])
        for field, value in zip(ringdown, refit):
            field[wanted] = value
    good_ringdown = (_near(ringdown.frequency, candidates)
                     & (ringdown.damping_ratio - ringdown.damping_half > 0)
                     & (ringdown.r2 >= RINGDOWN_MIN_R2)
                     & (decaying | (tip_low < settings.amplitude_warn)))
    # Without a good ringdown fit, a decaying recent fit is the ringdown only if it is of one
    # decay: it explains its record and no onset lies inside it (else a transient, on it).
    clean_decay = decaying & ~straddles & (trend.r2 >= RINGDOWN_MIN_R2)
    estimate = np.where(~fitted, 0, np.where(growing, 3, np.where(
        good_ringdown | clean_decay, 1, 3))).astype(np.int8)
    use_ringdown = good_ringdown & ~growing
    pick = (lambda field: np.where(use_ringdown, getattr(ringdown, field),
                                   getattr(trend, field)))
    frequency, f_half = pick('frequency'), pick('frequency_half')
    ratio, z_half = pick('damping_ratio'), pick('damping_half')
    record = np.where(use_ringdown, spans, recent)
    # Sustained: the mode over the whole window (running data), by SSI-COV.
    steady = fitted & ~growing & ~decaying & ~use_ringdown
    sustained = np.flatnonzero(steady)
    if sustained.size:
        f_ssi, z_ssi, f_ssi_half, z_ssi_half = ssi_cov_interval(x[sustained], fs,
                                                                candidates[sustained])
        ok = _near(f_ssi, candidates[sustained]) & np.isfinite(f_ssi_half)
        chosen = sustained[ok]
        frequency[chosen], f_half[chosen] = f_ssi[ok], f_ssi_half[ok]
        ratio[chosen], z_half[chosen] = z_ssi[ok], z_ssi_half[ok]
        record[chosen], estimate[chosen] = length, 2
    cause = np.zeros(rows, dtype=np.int8)
    # The cause from the recent cycles (a ringdown: from its onset): what carries the
    # oscillation now (a sweep passing the mode carries it while it passes).
    judged = np.where(use_ringdown, spans, recent)
    for k in np.flatnonzero(fitted):
        coherence = None
        if command is not None and np.all(np.isfinite(command[k])):
            coherence = coherence_at(x[k, length - judged[k]:], command[k, length - judged[k]:],
                                     fs, frequency[k])
        cause[k] = CAUSES.index(cause_of(frequency[k], coherence, model_frequency[k]))
    above_warn = steady & (tip_low >= settings.amplitude_warn)
    level = np.where(growing & fitted, ERROR, np.where(above_warn, WARN, OK))
    amplitude_half = trend.amplitude_half * scale
    return Estimates(
        level=level.astype(np.int8), frequency=frequency, frequency_low=frequency - f_half,
        frequency_high=frequency + f_half, damping_ratio=ratio, damping_low=ratio - z_half,
        damping_high=ratio + z_half, amplitude=tip_end, amplitude_low=tip_end - amplitude_half,
        amplitude_high=tip_end + amplitude_half, cycles=record * dt * frequency, cause=cause,
        estimate=estimate, note=np.where(fitted, 0, NOTES.index('no fit')).astype(np.int8),
        duration=np.full(rows, length * dt), rate_too_low=np.zeros(rows, dtype=bool),
        above_warn=above_warn)


def empty_estimates(rows, note, duration=np.nan):
    """Return R estimates without an oscillation: level OK (STALE for 'collecting')."""
    nan = np.full(rows, np.nan)
    level = STALE if note in ('collecting', 'stale') else OK
    return Estimates(np.full(rows, level, dtype=np.int8), *(nan.copy() for _ in range(10)),
                     np.zeros(rows, dtype=np.int8), np.zeros(rows, dtype=np.int8),
                     np.full(rows, NOTES.index(note), dtype=np.int8), np.full(rows, duration),
                     np.zeros(rows, dtype=bool), np.zeros(rows, dtype=bool))


def _put(out, rows, part):
    for field, value in zip(out, part):
        field[rows] = value


def estimate_windows(windows, lengths, dt, settings, scale, model_frequency=None, command=None):
    """
    Estimate the dominant oscillation of R signal windows.

    Parameters
    ----------
    windows : ndarray, shape (R, N)
        Uniform samples, oldest first, of a deflection angle beta [rad] (or of any signal
        proportional to it); each row valid on its last ``lengths`` samples.
    lengths : ndarray, shape (R,)
        Valid samples per row.
    dt : float
        Sample spacing [s].
    settings : crb_stability.vibration.settings.VibrationSettings
        The band, ``amplitude_warn`` and ``min_cycles``.
    scale : ndarray, shape (R,)
        Tip displacement per unit of signal [m] (the link length L for beta).
    model_frequency : ndarray, shape (R,), optional
        The model's flexible mode [Hz] (NaN: none): its band must be observable too, and a
        mechanical oscillation is near it.
    command : ndarray, shape (R, N), optional
        The command on the same grid; a row with a NaN has none.

    Returns
    -------
    Estimates

    """
    rows, samples = windows.shape
    fs = 1.0 / dt
    model = (np.full(rows, np.nan) if model_frequency is None
             else np.asarray(model_frequency, dtype=float))
    out = empty_estimates(rows, 'no oscillation')
    f_high = min(settings.max_frequency, fs / MIN_SAMPLES_PER_CYCLE)
    for length in np.unique(lengths):
        group = np.flatnonzero(lengths == length)
        duration = length * dt
        f_low = settings.min_frequency
        # Until the window holds 3 cycles of the lowest frequency, the band is not observed.
        if duration * f_low < MIN_WINDOW_CYCLES or f_low >= f_high:
            _put(out, group, empty_estimates(group.size, 'collecting', duration))
            continue
        x = windows[group, samples - length:]
        peaks, _ = dominant_peaks(x, fs, f_low, f_high)
        out.duration[group] = duration
        found = np.flatnonzero(np.isfinite(peaks))
        if found.size:
            rows_found = group[found]
            _put(out, rows_found, _oscillations(
                x[found], dt, settings, np.asarray(scale)[rows_found], peaks[found],
                model[rows_found], None if command is None else
                command[rows_found, samples - length:]))
    wanted = np.fmax(settings.max_frequency, model)
    out.rate_too_low[:] = fs < MIN_SAMPLES_PER_CYCLE * wanted
    slow = out.rate_too_low & (out.level != ERROR) & (out.level != STALE)
    out.level[slow] = WARN
    return out
