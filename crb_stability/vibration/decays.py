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


def masked(fit, keep):
    """Return the fits (DampedSine) NaN where not ``keep`` (B,)."""
    return DampedSine(*(np.where(keep, v, np.nan) for v in fit))


def fit_ringdowns(band_x, x, lengths, dt, settings, recent, trend, fitted, growing,
                  decaying, tip_low, skip, band_per_fit, colour):
    """
    Fit the ringdowns from their onsets; return (fit, spans, straddles, rose, free).

    Onsets are found on the band's signal ``band_x`` (its amplitude ``band_per_fit`` times the
    fits'), the fits on ``x``.
    """
    rows, length = x.shape
    fs = 1.0 / dt
    ringdown = DampedSine(*(np.full(rows, np.nan) for _ in DampedSine._fields))
    rose, free = np.zeros(rows, dtype=bool), np.zeros(rows, dtype=bool)
    spans = np.zeros(rows, dtype=int)
    for k in np.flatnonzero(fitted & ~growing):
        # On the band's signal: the motion under the fits' signal is no envelope.
        valid = band_x[k, length - lengths[k]:]
        onset = ringdown_onset(valid, fs, trend.frequency[k],
                               trend.damping_ratio[k] * 2 * np.pi * trend.frequency[k],
                               trend.amplitude_end[k] * band_per_fit[k],
                               trend.r2[k] >= RINGDOWN_MIN_R2)
        rose[k] = rose_at(valid, onset, fs, trend.frequency[k])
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
    return ringdown, spans, straddles, rose, free
