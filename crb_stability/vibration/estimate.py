"""
Estimates of the dominant oscillation in one band of many signal windows at once.

Per window (a row), in one octave of the band (:mod:`.bands`), on its high-passed signal:

1. the spectral stage finds the band's candidate against the local noise floor
   (:mod:`.spectrum`); while the window fills, only frequencies it holds 3 cycles of;
2. a fit of one damped oscillation to the last ``min_cycles`` cycles (:mod:`.ringdown`)
   tells growing, decaying and sustained apart: **decaying** when its envelope falls
   significantly and by :data:`~.settings.DECAY_MIN_FALL` at least; **growing** when the
   damping ratio's whole 90 % interval is below 0, the amplitude rises steadily cycle by cycle
   (not a sudden onset) over the recent cycles or since the growth began, and its newest
   cycle stands out of the window's past (out of a random past by 4 RMS envelopes, 6 where
   SSI-COV shows the mode itself stable before the growth: a randomly excited stable mode's
   envelope rises now and then; out of a steady one by 1.3 times: :func:`_growing`);
3. a decaying oscillation, or one below ``amplitude_warn``, is fitted again from its onset
   (the envelope's last rise: :mod:`.decays`); it is a ``ringdown`` only when the
   oscillation **rose** there (:func:`~.shapes.rose_at`: a free decay starts on a quieter
   joint; a randomly excited mode's envelope has no such start) and nothing drives it on
   (:func:`~.shapes.free_decay`: its fit leaves no oscillation at its frequency behind);
4. a sustained oscillation is identified over the band's running window by SSI-COV
   (:mod:`.subspace`, ``running``); so is a stretch of a randomly excited mode, a recent fit
   that decays or that an onset seems to cut where nothing rose at the onset (its own fit is
   the stretch's, not the mode's), where SSI-COV finds the mode stable;
5. otherwise it is a ``transient`` (a growth, a start, a forced response, a decay too young).

The fits read the level's signal before the band's high-pass (differentiated to beta's shape
for a velocity or a position), the motion a trend under the oscillation, the lines the other
octaves found taken out first (:mod:`.interference`; as from the band's signal). Then the cause
(:mod:`.cause`), the amplitude (the fitted one divided by the filters' and the derivatives'
gain at the frequency) and the level:

- OK: no oscillation, one that decays, or one below ``amplitude_warn``;
- WARN: a sustained oscillation whose tip amplitude stayed above ``amplitude_warn`` for the
  ``min_cycles`` cycles of the recent fit;
- ERROR: a growing one.

A row's values agree with its level: a damping ratio below 0 only with ERROR or a transient,
always with its interval; a frequency or amplitude whose 90 % interval is wider than itself is
left out (NaN). Every row is computed with the same operations, so a window gives the same
estimate alone or in a batch.
"""

from typing import NamedTuple

import numpy as np

from .cause import BLOCK_CYCLES, row_causes
from .decays import (fit_newest, fit_ringdowns, forced_levels, free_decays, masked, near,
                     RINGDOWN_MIN_R2, with_forcing)
from .derivatives import differentiated, fit_gains
from .detect import candidates_of
from .interference import without_lines_of_both
from .settings import DECAY_MIN_FALL, GROWTH_MIN_R2
from .shapes import (crosses_regularly, grows_steadily, GROWTH_NOVELTY, GROWTH_NOVELTY_SEEN,
                     growth_onset, stands_out, steady_amplitude)
from .subspace import ssi_cov, ssi_cov_interval
from ..serde import ERROR, OK, STALE, WARN

#: An oscillation is what a damped sine explains this share of over the recent cycles at
#: least (about the trend): the arm's own motion in the band's low end, a train of pulses,
#: gave 0.13 (median; 90 % below 0.66), a spectral line of noise less.
OSCILLATION_MIN_R2 = 0.5
#: A growth's damping ratio is above minus this: a faster "growth" (x 1.87 a cycle at 0.1) is
#: an onset inside the recent record (a stop, a bump: a fit over the quiet before and the
#: ringing after reads -0.13 to -0.18), not an instability, which grows a few % a cycle.
GROWTH_MAX_RATE = 0.1
#: A mode SSI-COV finds over the past before a growth with a damping ratio between these is
#: the mode itself, randomly excited and stable (:func:`_seen_stable`): a rise of its envelope
#: must stand out further to be growth. A growth's past is read before the growth began: over a
#: window that holds it SSI-COV reads the growth as stable (its autocorrelation decays at its
#: rate of growth: zeta +0.018 for -0.02).
STABLE_DAMPING, SEEN_MODE_DAMPING = 0.0, 0.1
#: A derivative of the signal given (the model source's acceleration from a position) has a
#: step or an impulse where a ringdown starts (the link's speed jumps at a bump), which the
#: pyramid's low-passes spread over a fraction of a cycle: per derivative, the decay is fitted
#: from this many cycles after its onset (measured, 12 Hz, zeta 0.02, a still arm: the damping
#: ratio's spread 2.2 % without, 0.3 % with).
ONSET_SKIP_CYCLES = 0.25
#: What an estimate rests on.
ESTIMATES = ('', 'ringdown', 'running', 'transient')
NO_ESTIMATE, RINGDOWN, RUNNING, TRANSIENT = range(len(ESTIMATES))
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
    duration: np.ndarray         #: seconds the window's samples span (first to last)
    rate_too_low: np.ndarray     #: the rate gives fewer than 4 samples per cycle of the band
    above_warn: np.ndarray       #: sustained above amplitude_warn for min_cycles cycles
    observed_low: np.ndarray     #: the lowest frequency the data could show yet [Hz] (inf)
    above_band: np.ndarray       #: a spectral line seen above the band [Hz] (NaN: none)


def empty_estimates(rows, note, duration=np.nan):
    """Return R estimates without an oscillation: level OK (STALE for 'collecting')."""
    nan = np.full(rows, np.nan)
    level = STALE if note in ('collecting', 'stale') else OK
    return Estimates(np.full(rows, level, dtype=np.int8), *(nan.copy() for _ in range(10)),
                     np.zeros(rows, dtype=np.int8), np.zeros(rows, dtype=np.int8),
                     np.full(rows, NOTES.index(note), dtype=np.int8), np.full(rows, duration),
                     np.zeros(rows, dtype=bool), np.zeros(rows, dtype=bool),
                     np.full(rows, np.inf), nan.copy())


def put(out, rows, part):
    """Write Estimates ``part`` into rows ``rows`` of ``out``."""
    for field, value in zip(out, part):
        field[rows] = value


def _growing(band_x, lengths, fs, recent, trend, band_gain):
    """
    Return which rows grow (B,): the recent fit grows, steadily, out of what came before.

    The growth's record runs from where it began (going back from the end, where its envelope
    leaves the growth's curve: :func:`~.shapes.growth_onset`), ``recent`` at least. Steadily:
    over the recent cycles or over that record (a slow growth, zeta -0.005, rises by
    GROWTH_FACTOR in 9 cycles, not in min_cycles). Out of what came before: the newest cycle
    stands out of the window before the recent record (:func:`~.shapes.stands_out`) by
    :data:`~.shapes.GROWTH_NOVELTY`, or by :data:`~.shapes.GROWTH_NOVELTY_SEEN` where the
    past before the growth shows the mode itself, randomly excited and stable (SSI-COV finds
    it lightly damped: :func:`_seen_stable`).
    """
    length = band_x.shape[1]
    growing = ((trend.damping_ratio + trend.damping_half < 0) & (trend.r2 >= GROWTH_MIN_R2)
               & (trend.damping_ratio >= -GROWTH_MAX_RATE))
    for k in np.flatnonzero(growing):
        valid = band_x[k, length - lengths[k]:]
        f = trend.frequency[k]
        onset = growth_onset(valid, fs, f, trend.damping_ratio[k] * 2 * np.pi * f,
                             trend.amplitude_end[k] * band_gain[k])
        grown = max(int(recent[k]), valid.size - onset)
        growing[k] = (grows_steadily(valid[valid.size - recent[k]:], fs, f)
                      or grows_steadily(valid[valid.size - grown:], fs, f))
        if growing[k]:
            seen = _seen_stable(valid[:valid.size - grown], fs, trend.frequency[k:k + 1])
            growing[k] = stands_out(valid, recent[k], fs, f,
                                    GROWTH_NOVELTY_SEEN if seen else GROWTH_NOVELTY)
    return growing


def _seen_stable(past, fs, frequency):
    """
    Return whether the ``past`` before a growth shows its mode stable (randomly excited).

    SSI-COV finds a pole near ``frequency`` (1,) [Hz] whose damping ratio is in
    (:data:`STABLE_DAMPING`, :data:`SEEN_MODE_DAMPING`): the mode itself, lightly damped
    (noise gives a pole away from it, or a heavily damped one: the band's filters). A steady
    past is a sustained oscillation, no random one (its damping ratio, 0, SSI-COV reads above
    0 half the time): no.
    """
    if np.isfinite(steady_amplitude(past, fs, frequency[0])):
        return False
    f_ssi, z_ssi = ssi_cov(past[None, :], fs, frequency)
    return bool(near(f_ssi, frequency)[0] and STABLE_DAMPING < z_ssi[0] < SEEN_MODE_DAMPING)


class _Recent(NamedTuple):
    """The recent fit of B rows, on the last ``recent`` samples, and its tip amplitudes."""

    trend: object                 #: DampedSine, NaN where no oscillation fits
    residuals: np.ndarray         #: (B, N) the fit's residuals
    recent: np.ndarray            #: (B,) samples fitted: min_cycles cycles of the candidate
    fitted: np.ndarray            #: (B,) an oscillation in the band fits them
    colour: np.ndarray            #: (B,) the noise's colour at the candidate
    tip_per_unit: np.ndarray      #: (B,) tip displacement [m] per unit of the fitted signal
    tip_low: np.ndarray           #: (B,) the fit's lowest envelope at the tip [m]
    band_gain: np.ndarray         #: (B,) the band's signal per unit of the fitted one


def _recent_fit(x, lengths, dt, settings, limits, candidates, scale, gains):
    """
    Fit one damped oscillation to each row's last ``min_cycles`` cycles (:class:`_Recent`).

    ``gains``: the band's :class:`~.derivatives.FitGains`.
    """
    tip_gain, band_per_fit, noise_colour = gains
    fs = 1.0 / dt
    recent = np.minimum(lengths, np.round(settings.min_cycles * fs / candidates)).astype(int)
    colour = noise_colour(candidates)
    trend, residuals = fit_newest(x, dt, recent, np.zeros(x.shape[0]), 2 * np.pi * candidates,
                                  colour)
    # In the band: a line on its edge itself is fitted either side of it, within its interval.
    fitted = (near(trend.frequency, candidates)
              & (trend.frequency + trend.frequency_half >= limits[0])
              & (trend.frequency - trend.frequency_half <= limits[1])
              & (trend.r2 >= OSCILLATION_MIN_R2))
    trend = masked(trend, fitted)
    # The tip amplitude per unit of the fitted amplitude: the filters' (and derivatives') gain
    # at the frequency divided out.
    at = np.where(fitted, trend.frequency, candidates)
    tip_per_unit = scale / tip_gain(at)
    tip_low = np.minimum(trend.amplitude_start, trend.amplitude_end) * tip_per_unit
    return _Recent(trend, residuals, recent, fitted, colour, tip_per_unit, tip_low,
                   band_per_fit(at))


class _Kinds(NamedTuple):
    """What each row's recent oscillation is, (B,) each."""

    fitted: np.ndarray            #: an oscillation (that crosses its mean regularly)
    growing: np.ndarray
    ringdown: object              #: DampedSine: the fit from the onset
    trend: object                 #: DampedSine: the recent fit (a clean decay's with forcing)
    spans: np.ndarray             #: its samples
    use_ringdown: np.ndarray      #: a free decay, fitted from its onset
    clean_decay: np.ndarray       #: a free decay, the recent fit its own
    steady: np.ndarray            #: sustained over the recent record
    wandering: np.ndarray         #: a stretch of a randomly excited mode (no event in it)


def _kinds(band_x, x, lengths, dt, settings, candidates, fit, skip):
    """Tell growing, decaying, free decays and sustained oscillations apart (:class:`_Kinds`)."""
    fs = 1.0 / dt
    trend, recent, fitted = fit.trend, fit.recent, fit.fitted.copy()
    growing = _growing(band_x, lengths, fs, recent, trend, fit.band_gain)
    fall = 1.0 - trend.amplitude_end / np.where(trend.amplitude_start > 0,
                                                trend.amplitude_start, np.inf)
    decaying = (trend.damping_ratio - trend.damping_half > 0) & (fall >= DECAY_MIN_FALL)
    ringdown, spans, straddles, rose, free, onsets = fit_ringdowns(
        band_x, x, lengths, dt, settings, recent, trend, fitted, growing, decaying, fit.tip_low,
        skip, fit.band_gain, fit.colour)
    good_ringdown = (near(ringdown.frequency, candidates) & rose & free
                     & (ringdown.damping_ratio - ringdown.damping_half > 0)
                     & (ringdown.r2 >= RINGDOWN_MIN_R2)
                     & (decaying | (fit.tip_low < settings.amplitude_warn)))
    # Without a good ringdown fit, a decaying recent fit is the ringdown only if it is of one
    # free decay: it explains its record, started with a rise, no onset lies inside it, and
    # nothing drives it on.
    clean_decay = decaying & ~straddles & (trend.r2 >= RINGDOWN_MIN_R2) & rose
    clean_decay &= free_decays(clean_decay, trend, fit.residuals, recent, fs, fit.colour)
    # What is no free decay must be an oscillation in its newest cycles: the motion's pulses in
    # the band's low end, or noise, are not.
    length = x.shape[1]
    for k in np.flatnonzero(fitted & ~((good_ringdown | clean_decay) & ~growing)):
        if not crosses_regularly(band_x[k, length - lengths[k]:], fs, trend.frequency[k]):
            fitted[k] = growing[k] = False
    use_ringdown = good_ringdown & fitted & ~growing
    clean_decay &= fitted
    # Told by the fits' own intervals; shown with the forcing's part too (what went on before
    # the onset goes on through it: strikes on excited modes held the mode's damping in
    # 22-37 % of their ringdown rows without it).
    ringdown = with_forcing(ringdown, forced_levels(x, lengths, onsets, use_ringdown, ringdown,
                                                    fs, fit.colour))
    trend = with_forcing(trend, forced_levels(x, lengths, onsets, clean_decay & ~use_ringdown,
                                              trend, fs, fit.colour))
    # A randomly excited mode's envelope falls, or seems to start, in the recent record
    # without rising from a quieter joint: a stretch of it, whose own fit is the stretch's
    # frequency and damping, not the mode's (such rows held its frequency in 18-24 %).
    unexplained = fitted & ~growing & ~use_ringdown
    return _Kinds(fitted, growing, ringdown, trend, spans, use_ringdown, clean_decay,
                  unexplained & ~decaying & ~straddles,
                  unexplained & (decaying | straddles) & ~rose)


def _oscillations(band_x, x, lengths, dt, settings, limits, candidates, context):
    """
    Estimate rows that have a spectral candidate at ``candidates`` (B,).

    ``band_x`` (B, N): the band's high-passed signal (SSI-COV reads it); ``x`` (B, N) beta's
    shape on the level's samples, before the high-pass (the fits read it), valid on its last
    ``lengths``.
    """
    scale, gains, model_frequency, command, response, skip = context
    rows, length = x.shape
    fs = 1.0 / dt
    # The band's signal on the fits' samples: each central difference drops one at either end.
    shift = (band_x.shape[1] - length) // 2
    band_x = band_x[:, shift:shift + length]
    fit = _recent_fit(x, lengths, dt, settings, limits, candidates, scale, gains)
    kinds = _kinds(band_x, x, lengths, dt, settings, candidates, fit, skip)
    trend, fitted, use_ringdown = masked(kinds.trend, kinds.fitted), kinds.fitted, \
        kinds.use_ringdown
    estimate = np.where(~fitted, NO_ESTIMATE, np.where(kinds.growing, TRANSIENT, np.where(
        use_ringdown | kinds.clean_decay, RINGDOWN, TRANSIENT))).astype(np.int8)
    values = [np.where(use_ringdown, getattr(kinds.ringdown, field), getattr(trend, field))
              for field in ('frequency', 'frequency_half', 'damping_ratio', 'damping_half')]
    record = np.where(use_ringdown, kinds.spans, fit.recent)
    _running(band_x, lengths, fs, candidates, kinds, values, record, estimate)
    frequency, f_half, ratio, z_half = values
    # The cause is judged on the record the estimate rests on: a ringdown's span alone (before
    # it is the stop that excited it: a step in the command, not a command at f); a trend's
    # recent record, or three coherence blocks of BLOCK_CYCLES where it is shorter, within the
    # window (the oscillation was there before).
    blocks = np.ceil(3 * BLOCK_CYCLES * fs / np.where(fitted, frequency, np.inf)).astype(int)
    judged = np.minimum(np.where(use_ringdown, kinds.spans, np.maximum(fit.recent, blocks)),
                        lengths)
    cause = row_causes(x, fs, fitted, frequency, ratio, judged, fit.tip_per_unit,
                       model_frequency, command, response)
    # Above amplitude_warn with 90 % confidence: the fit's lowest envelope, less its interval.
    above_warn = kinds.steady & (fit.tip_low - trend.amplitude_half * fit.tip_per_unit
                                 >= settings.amplitude_warn)
    level = np.where(kinds.growing & fitted, ERROR, np.where(above_warn, WARN, OK))
    tip_end = trend.amplitude_end * fit.tip_per_unit
    amplitude_half = trend.amplitude_half * fit.tip_per_unit
    # The window's duration, observed_low and above_band are estimate_band's (put over these).
    out = Estimates(
        level=level.astype(np.int8), frequency=frequency, frequency_low=frequency - f_half,
        frequency_high=frequency + f_half, damping_ratio=ratio, damping_low=ratio - z_half,
        damping_high=ratio + z_half, amplitude=tip_end, amplitude_low=tip_end - amplitude_half,
        amplitude_high=tip_end + amplitude_half, cycles=record * dt * frequency, cause=cause,
        estimate=estimate, note=np.where(fitted, 0, NOTES.index('no fit')).astype(np.int8),
        duration=np.full(rows, np.nan), rate_too_low=np.zeros(rows, dtype=bool),
        above_warn=above_warn, observed_low=np.full(rows, np.inf),
        above_band=np.full(rows, np.nan))
    return _consistent(out)


def _running(band_x, lengths, fs, candidates, kinds, values, record, estimate):
    """
    Put SSI-COV's mode over the running window in the sustained and wandering rows.

    ``values``: frequency, its half-width, damping ratio, its half-width (B,) each, with
    ``record`` and ``estimate`` (B,) changed in place where SSI-COV finds the mode near the
    candidate with an interval (and, for a wandering row, stable).
    """
    rows = np.flatnonzero(kinds.steady | kinds.wandering)
    if not rows.size:
        return
    f_ssi, z_ssi, f_ssi_half, z_ssi_half = _ssi(band_x[rows], lengths[rows], fs,
                                                candidates[rows])
    ok = (near(f_ssi, candidates[rows]) & np.isfinite(f_ssi_half)
          & (kinds.steady[rows] | (z_ssi > 0)))
    chosen = rows[ok]
    for value, identified in zip(values, (f_ssi, f_ssi_half, z_ssi, z_ssi_half)):
        value[chosen] = identified[ok]
    record[chosen], estimate[chosen] = lengths[chosen], RUNNING


def _ssi(x, lengths, fs, candidates):
    """SSI-COV with intervals on each row's valid samples (rows grouped by length)."""
    out = [np.full(x.shape[0], np.nan) for _ in range(4)]
    for length in np.unique(lengths):
        group = np.flatnonzero(lengths == length)
        for field, value in zip(out, ssi_cov_interval(x[group, x.shape[1] - length:], fs,
                                                      candidates[group])):
            field[group] = value
    return out


def supported(value, low, high):
    """Return where an estimate's 90 % interval is no wider than itself (False: any NaN)."""
    return np.asarray(high - low <= np.abs(value))


def _consistent(out):
    """
    Leave out what the data cannot support, and a negative damping of no growth.

    A frequency or an amplitude whose 90 % interval is wider than itself says nothing; a
    damping ratio is shown with any finite interval: leaving out the wide ones kept the rows
    that read high (a lightly damped random mode's, median 0.0126 for 0.01 at 3 Hz, their
    intervals holding it in 49 %; 86 % shown with every interval, bench_vibration).
    """
    for value, low, high in ((out.frequency, out.frequency_low, out.frequency_high),
                             (out.amplitude, out.amplitude_low, out.amplitude_high)):
        vague = ~supported(value, low, high)
        for field in (value, low, high):
            field[vague] = np.nan
    growth = (out.level == ERROR) | (out.estimate == TRANSIENT)
    unsupported = ~np.isfinite(out.damping_high - out.damping_low) | (
        (out.damping_ratio < 0) & ~growth)
    for field in (out.damping_ratio, out.damping_low, out.damping_high):
        field[unsupported] = np.nan
    return out


def estimate_band(x, level, lengths, dt, band, settings, scale, limits, power=0, gains=None,
                  model_frequency=None, command=None, response=None, above_limit=None,
                  found=None, others=None):
    """
    Estimate the dominant oscillation in one band of R signal windows.

    Parameters
    ----------
    x : ndarray, shape (R, N)
        Uniform samples, oldest first, of the band's signal, high-passed (beta's shape, or
        ``power`` integrals of it); each row valid on its last ``lengths`` samples.
    level : ndarray, shape (R, N)
        The same before the high-pass (what the fits read).
    lengths : ndarray, shape (R,)
        Valid samples per row.
    dt : float
        Sample spacing [s].
    band : crb_stability.vibration.bands.Band
        Its ``low``, ``high`` [Hz] and ``detect_s``, the spectral window [s], are read.
    settings : crb_stability.vibration.settings.VibrationSettings
        ``amplitude_warn``, ``min_cycles``.
    scale : ndarray, shape (R,)
        Tip displacement per unit of beta's shape [m] (the link length L for beta).
    limits : (float, float)
        The whole band [Hz]: no estimate lies outside it (on its edge: within its interval).
    power : int
        0: the signal is beta's shape; 1, 2: its first or second integral (a velocity, a
        position whose acceleration is beta's shape): the fits read ``level`` differentiated
        as often (central differences, their gain at the frequency divided out).
    gains : (callable, callable), optional
        ``gain(frequency)`` of the filters from the input to ``x`` and to ``level`` (1: none).
    model_frequency : ndarray, shape (R,), optional
        The model's flexible mode [Hz] (NaN: none).
    command : ndarray, shape (R, N), optional
        The command on the same samples; a row with a NaN has none.
    response : callable, optional
        ``response(frequency (R,), damping_ratio (R,))``: the largest tip amplitude [m] a
        unit of command at that frequency can produce (NaN: no bound known).
    above_limit : float, optional
        Also look for a line above the band, up to this [Hz] (:attr:`Estimates.above_band`).
    found : tuple of ndarray, optional
        :func:`~.detect.candidates_of` of these rows, where already searched (all octaves).
    others : ndarray, shape (R, M), optional
        Lines found elsewhere in each row [Hz] (NaN: none), taken out first (:mod:`.interference`).

    Returns
    -------
    Estimates

    """
    rows, samples = x.shape
    fs = 1.0 / dt
    lengths = np.asarray(lengths)
    unit = (lambda f: np.ones_like(np.asarray(f, dtype=float)))
    gain, level_gain = gains if gains is not None else (unit, unit)
    model = np.full(rows, np.nan) if model_frequency is None else np.asarray(model_frequency)
    out = empty_estimates(rows, 'no oscillation')
    out.duration[:] = np.maximum(lengths - 1, 0) * dt
    with np.errstate(all='ignore'):
        candidates, observed_low, above = found if found is not None else candidates_of(
            x, lengths, fs, band, gain, above_limit)
        out.observed_low[:], out.above_band[:] = observed_low, above
        chosen = np.flatnonzero(np.isfinite(candidates))
        if chosen.size:
            fit_x, fit_lengths = differentiated(level[chosen], lengths[chosen], dt, power)
            band_x, fit_x = (x[chosen], fit_x) if others is None else without_lines_of_both(
                (x[chosen], fit_x), (lengths[chosen], fit_lengths), dt, candidates[chosen],
                np.asarray(others)[chosen])
            context = (np.asarray(scale)[chosen], fit_gains(gain, level_gain, dt, power),
                       model[chosen],
                       None if command is None else command[chosen],
                       None if response is None else _rows(response, chosen),
                       ONSET_SKIP_CYCLES * power)
            part = _oscillations(band_x, fit_x, fit_lengths, dt, settings, limits,
                                 candidates[chosen], context)
            put(out, chosen, part._replace(observed_low=observed_low[chosen],
                                           above_band=above[chosen],
                                           duration=out.duration[chosen]))
    return out


def _rows(response, rows):
    """Return ``response`` restricted to ``rows`` of the batch it was made for."""
    return lambda frequency, ratio: response(frequency, ratio, rows)
