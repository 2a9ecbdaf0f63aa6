"""
The damped-sine fits of a batch's rows over their newest samples, and their ringdowns.

Each row of a batch (one joint's band, oldest sample first) is fitted over its last samples
(:func:`fit_newest`: the recent cycles, or a ringdown's span); :func:`fit_ringdowns` finds
each decay's onset on the band's signal and fits it again from there, and says whether it
rose at its onset and is free (:func:`~.shapes.rose_at`, :func:`~.shapes.free_decay`).
What the fits mean for an estimate is :mod:`.estimate`'s.
"""

import numpy as np

from .ringdown import DampedSine, fit_damped_sines
from .settings import MIN_WINDOW_CYCLES
from .shapes import free_decay, RINGDOWN_MAX_CYCLES, ringdown_onset, rose_at

#: A ringdown found after the recent fit saw none must explain this share of its record.
RINGDOWN_MIN_R2 = 0.8
#: A fit or an SSI-COV mode is of the spectral peak it started from if its frequency lies within
#: this share of the peak's; farther, it found something else (after an oscillation ended, the
#: noise of the recent cycles fitted at another frequency): no estimate of that peak.
CANDIDATE_TOLERANCE = 0.2
#: The fits' trend under the oscillation: a quadratic in the record's time. Over a few cycles
#: the arm's motion is smooth (a minimum-jerk move's inertial deflection is a cubic in time: a
#: quadratic leaves 2 % of a 1 mm ringdown over 5 cycles at 12 Hz); fitted on the level's
#: signal, not the band's high-passed one, whose response to a ringdown's own low-frequency
#: content at its onset biased the damping ratio by +6 to +8 % (5 cycles, noise-free).
TREND_DEGREE = 2
#: A forcing that went on before a ringdown's onset goes on through it: its level is read over
#: at most this many cycles before the onset (less the cycle before it, :func:`~.shapes.rose_at`).
#: The level's spread falls as the square root of the cycles (a few of the envelope's
#: correlation times, 1 / (2 pi zeta) cycles: 6 at zeta 0.027); earlier events in them are no
#: forcing (:func:`forced_rms`).
FORCING_CYCLES = 30
#: How many of its own standard deviations the innovations' median must exceed the noise's
#: share by before it is read as a forcing (:func:`forced_rms`).
FORCING_SIGNIFICANCE = 2.0
#: :func:`forcing_spread` times this in the intervals: the form is first order and the level
#: is read from a few of the envelope's correlation times. Measured (modes struck to 5-20 RMS
#: envelopes of their random response, 5-15 Hz, zeta 0.005-0.04, fitted from the onset over
#: 5-20 cycles, 150 trials each, 2 seeds): the damping interval held the mode's in 84-93 %
#: with 1, 86-95 % with 1.1 (the frequency's 84-94 %, 87-95 %; the fit's own, 2-13 %).
FORCING_MARGIN = 1.1
#: Points of the time grid on which :func:`forcing_spread`'s integrals are summed.
FORCING_POINTS = 48
#: The standard normal's 95th percentile: a two-sided 90 % interval is this many standard
#: deviations.
Z90 = 1.6448536269514722


def near(frequency, candidates):
    """Return where ``frequency`` [Hz] is within :data:`CANDIDATE_TOLERANCE` of ``candidates``."""
    return np.abs(frequency - candidates) <= CANDIDATE_TOLERANCE * candidates


def right_aligned(length, lengths):
    """Return weights (B, length): 1 on each record's last ``lengths`` samples."""
    return (np.arange(length)[None, :] >= length - np.asarray(lengths)[:, None]).astype(float)


def pole_of(fit):
    """Return (sigma, omega) of fits (DampedSine), to start other fits from."""
    natural = 2 * np.pi * fit.frequency
    ratio = fit.damping_ratio
    return ratio * natural, natural * np.sqrt(np.maximum(1.0 - ratio ** 2, 1e-12))


def fit_newest(x, dt, lengths, sigma, omega, colour):
    """Fit the last ``lengths`` samples of rows ``x`` (B, N): a DampedSine, its residuals."""
    longest = int(np.max(lengths))
    records = x[:, x.shape[1] - longest:]
    return fit_damped_sines(records, right_aligned(longest, lengths), dt, sigma, omega,
                            residuals=True, trend=TREND_DEGREE, noise_colour=colour)


def free_decays(asked, fit, residuals, lengths, fs, colour):
    """Return which ``asked`` fits (B,) are of free decays (:func:`~.shapes.free_decay`)."""
    free = np.zeros(lengths.size, dtype=bool)
    for k in np.flatnonzero(asked & np.isfinite(fit.frequency)):
        free[k] = free_decay(residuals[k, residuals.shape[1] - lengths[k]:], fs,
                             fit.frequency[k], fit.damping_ratio[k], fit.amplitude_start[k],
                             colour[k])
    return free


def forcing_spread(fit, forced_rms):
    """
    Return the standard deviation of a ringdown fit's decay rate from a forcing that goes on.

    A random forcing of a mode whose response before the onset had RMS ``forced_rms`` (B,)
    goes on through the fit's record: from the onset it adds a response that starts at 0 and
    whose in-phase (and quadrature) part is an Ornstein-Uhlenbeck process of the mode's decay
    rate sigma, covariance ``forced_rms**2 (exp(-sigma |t - s|) - exp(-sigma (t + s)))``. The
    fit reads it against its envelope E(t) as a log-envelope slope weighted by E**2 (a least-
    squares fit of the signal), whose variance is the form below (the second term, along the
    envelope, drops out); the same holds for the damped angular frequency from the quadrature
    part. The white noise is the fit's own interval already.

    Parameters
    ----------
    fit : DampedSine
        ``frequency`` [Hz], ``damping_ratio``, ``amplitude_start`` and ``duration`` [s] (B,).
    forced_rms : ndarray, shape (B,)
        The forcing's response before the onset [signal unit].

    Returns
    -------
    ndarray, shape (B,)
        The standard deviation of sigma and of the damped angular frequency [rad/s].

    """
    sigma = np.maximum(fit.damping_ratio, 0.0) * 2 * np.pi * fit.frequency
    t = (np.arange(FORCING_POINTS) + 0.5) / FORCING_POINTS * fit.duration[:, None]
    envelope = fit.amplitude_start[:, None] * np.exp(-sigma[:, None] * t)
    weight = envelope ** 2
    mean_t = np.sum(weight * t, axis=1, keepdims=True) / np.sum(weight, axis=1, keepdims=True)
    centred = t - mean_t
    lever = envelope * centred
    # The covariance's second term, exp(-sigma t) exp(-sigma s), is along the envelope, to
    # which the lever is orthogonal (the weighted mean time): the fitted amplitude takes it.
    covariance = np.exp(-sigma[:, None, None] * np.abs(t[:, :, None] - t[:, None, :]))
    spread = np.einsum('bi,bij,bj->b', lever, covariance, lever)
    # (0 less rounding where sigma = 0: the covariance is then along the envelope too)
    return forced_rms * np.sqrt(np.maximum(spread, 0.0)) / np.sum(weight * centred ** 2, axis=1)


def with_forcing(fit, forced_rms):
    """
    Return the fits (DampedSine) with the forcing's part in their 90 % intervals.

    :func:`forcing_spread` of ``forced_rms`` (B,) times :data:`FORCING_MARGIN`, added to the
    fit's own half-widths of frequency and damping ratio in quadrature where ``forced_rms`` > 0
    (the other rows as they are).
    """
    rows = np.flatnonzero(np.asarray(forced_rms) > 0)
    if not rows.size:
        return fit
    part = DampedSine(*(v[rows] for v in fit))
    spread = FORCING_MARGIN * forcing_spread(part, np.asarray(forced_rms)[rows])
    natural = 2 * np.pi * part.frequency
    damped = natural * np.sqrt(np.maximum(1.0 - part.damping_ratio ** 2, 0.0))
    # zeta = sigma / omega_n: d zeta = omega_d (omega_d d sigma - sigma d omega_d) / omega_n**3,
    # with d sigma and d omega_d of equal variance; d omega_n has the variance of either.
    frequency_half, damping_half = fit.frequency_half.copy(), fit.damping_half.copy()
    frequency_half[rows] = np.hypot(part.frequency_half, Z90 * spread / (2 * np.pi))
    damping_half[rows] = np.hypot(part.damping_half, Z90 * spread * damped / natural ** 2)
    return fit._replace(frequency_half=frequency_half, damping_half=damping_half)


def masked(fit, keep):
    """Return the fits (DampedSine) NaN where not ``keep`` (B,)."""
    return DampedSine(*(np.where(keep, v, np.nan) for v in fit))


def fit_ringdowns(band_x, x, lengths, dt, settings, recent, trend, fitted, growing,
                  decaying, tip_low, skip, band_per_fit, colour):
    """
    Fit the ringdowns from their onsets; return (fit, spans, straddles, rose, free, onsets).

    Onsets are found on the band's signal ``band_x`` (its amplitude ``band_per_fit`` times the
    fits'), the fits on ``x``; ``onsets``: each row's onset, in its valid samples (0 where
    none was looked for).
    """
    rows, length = x.shape
    fs = 1.0 / dt
    ringdown = DampedSine(*(np.full(rows, np.nan) for _ in DampedSine._fields))
    rose, free = np.zeros(rows, dtype=bool), np.zeros(rows, dtype=bool)
    spans = np.zeros(rows, dtype=int)
    onsets = np.zeros(rows, dtype=int)
    for k in np.flatnonzero(fitted & ~growing):
        # On the band's signal: the motion under the fits' signal is no envelope.
        valid = band_x[k, length - lengths[k]:]
        onset = ringdown_onset(valid, fs, trend.frequency[k],
                               trend.damping_ratio[k] * 2 * np.pi * trend.frequency[k],
                               trend.amplitude_end[k] * band_per_fit[k],
                               trend.r2[k] >= RINGDOWN_MIN_R2)
        rose[k] = rose_at(valid, onset, fs, trend.frequency[k])
        onsets[k] = onset
        onset += int(round(skip * fs / trend.frequency[k]))
        spans[k] = max(0, min(valid.size - onset,
                              int(RINGDOWN_MAX_CYCLES * fs / trend.frequency[k])))
    # An onset inside the recent record (a move, a stop or a bump less than min_cycles ago)
    # leaves the recent fit straddling two responses, biased (1.2 % in frequency at 4 cycles of
    # 5): the decay is fitted from its onset then too, however short; and what started there
    # is no sustained oscillation (yet).
    straddles = fitted & ~growing & (spans < recent)
    wanted = np.flatnonzero(fitted & ~growing & (decaying | (tip_low < settings.amplitude_warn)))
    wanted = wanted[(spans[wanted] != recent[wanted])
                    & (spans[wanted] * dt * trend.frequency[wanted] >= MIN_WINDOW_CYCLES)]
    if wanted.size:
        sigma, omega = pole_of(DampedSine(*(v[wanted] for v in trend)))
        refit, residuals = fit_newest(x[wanted], dt, spans[wanted], sigma, omega, colour[wanted])
        for field, value in zip(ringdown, refit):
            field[wanted] = value
        free[wanted] = free_decays(rose[wanted], refit, residuals, spans[wanted], fs,
                                   colour[wanted])
    return ringdown, spans, straddles, rose, free, onsets


def forced_levels(x, lengths, onsets, asked, fit, fs, colour):
    """Return :func:`forced_rms` (B,) of the ``asked`` rows at ``fit``'s pole (0 elsewhere)."""
    forced = np.zeros(lengths.size)
    length = x.shape[1]
    for k in np.flatnonzero(asked):
        forced[k] = forced_rms(x[k, length - lengths[k]:], onsets[k], fs, fit.frequency[k],
                               fit.damping_ratio[k], colour[k])
    return forced


def forced_rms(x, onset, fs, frequency, damping_ratio, colour):
    """
    Return the RMS response to a forcing of the mode before ``onset`` in ``x`` (N,).

    Over :data:`FORCING_CYCLES` cycles up to a cycle before the onset, per cycle an offset, a
    slope and a sine at the mode's damped frequency (its phase on one clock) give the complex
    amplitude c_k. A free decay of the mode (an earlier ringdown's tail) carries it on exactly,
    c_(k+1) = rho c_k with rho = exp(-sigma T) over a cycle of T; a forcing's response (in-phase
    and quadrature parts of stationary variance rms**2, correlated as exp(-sigma |t - s|))
    adds innovations of mean squared size 2 rms**2 (1 - rho**2), the noise (its per-cycle
    variance through the fit, times its ``colour``) 2 v (1 + rho**2); their mean is read as
    their median over ln 2 and must exceed the noise's by :data:`FORCING_SIGNIFICANCE` times
    the median's spread, and is taken for per-cycle means (3/2). 0 with fewer than 3 cycles
    there, or no decay.
    """
    sigma = damping_ratio * 2 * np.pi * frequency
    if not sigma > 0:
        return 0.0
    period = max(5, int(round(fs / frequency)))
    end = onset - period
    cycles = min(max(end, 0) // period, int(round(FORCING_CYCLES * fs / frequency)) // period)
    if cycles < 3:
        return 0.0
    blocks = x[end - cycles * period:end].reshape(cycles, period)
    t = np.arange(cycles * period).reshape(cycles, period) / fs
    damped = 2 * np.pi * frequency * np.sqrt(max(1.0 - damping_ratio ** 2, 0.0))
    local = t - t[:, :1]
    design = np.stack([np.ones_like(t), local, np.cos(damped * t), np.sin(damped * t)], axis=2)
    normal = np.einsum('bpi,bpj->bij', design, design)
    coefficients = np.linalg.solve(normal, np.einsum('bpi,bp->bi', design, blocks)[:, :, None])
    coefficients = coefficients[:, :, 0]
    left = blocks - np.einsum('bpi,bi->bp', design, coefficients)
    variance = np.sum(left ** 2) / (cycles * (period - 4))
    unscaled = np.linalg.inv(normal)
    noise = colour * variance * np.mean(unscaled[:, 2, 2] + unscaled[:, 3, 3])
    amplitude = coefficients[:, 2] - 1j * coefficients[:, 3]
    rho = np.exp(-sigma * period / fs)
    # The median over ln 2 (|e|**2 of a complex normal is exponential): a cycle where
    # something began (an earlier stop or strike, a move's start) is no forcing.
    innovations = np.median(np.abs(amplitude[1:] - rho * amplitude[:-1]) ** 2) / np.log(2.0)
    # Less the noise's share and twice the median's own spread on it (mean / (ln 2 sqrt(n))):
    # on noise alone, half of the estimates would read a forcing of the median's scatter.
    noise_share = noise * (1.0 + rho ** 2)
    excess = innovations - noise_share * (1.0 + FORCING_SIGNIFICANCE / (
        np.log(2.0) * np.sqrt(cycles - 1)))
    # The coefficients are the cycles' means: the difference of two neighbouring means of a
    # random walk has 2/3 of its variance over a cycle (sigma T <= 0.3 for zeta <= 0.05).
    return float(np.sqrt(1.5 * max(excess, 0.0) / (2.0 * (1.0 - rho ** 2))))
