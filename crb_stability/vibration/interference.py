"""
The other lines in a band's rows: found in other octaves or above the band, removed first.

The fits read a level of the pyramid before the band's high-pass (:mod:`.estimate`): they
see every line the level passes, in the octaves below the band and above it. A damped sine
and a trend do not fit two sinusoids: a 1 mm line at 12 Hz beside one at 7, 9, 24 or 36 Hz
of the same size was "a spectral peak that no damped oscillation fits", or read 1.21 mm.
So each line another octave found in the same row (or the line above the band) is fitted,
as a damped sine over the row's window, and subtracted before the band's own fits, where it
is one line over all of it (the fit explains :data:`LINE_MIN_R2` of it at least). A line
within :data:`~.decays.CANDIDATE_TOLERANCE` of the band's candidate is the candidate itself
(an octave's edge: both octaves see it) and stays.
"""

import numpy as np

from .decays import CANDIDATE_TOLERANCE, right_aligned, TREND_DEGREE
from .ringdown import fit_damped_sines, least_squares_residual

#: A line is removed where one damped sine explains this share of the record about its trend
#: (with the other lines out): a ringdown that starts inside a 5 s window, fitted so, gave
#: 0.18-0.49 (7 Hz, zeta 0.02-0.05, onsets at 1-3 s); a sustained or decaying line over all of
#: it 1.0 without noise.
LINE_MIN_R2 = 0.8
#: Lines above this share of the level's sample rate are its low-pass's to remove (from 0.3125:
#: the level's cut-off, 2.5 times the top of the band it feeds, 8 samples per cycle).
MAX_LINE_SHARE = 0.4
#: Rounds of fitting each line with the others taken out.
PASSES = 2
#: Lines below this share of the candidate are the fits' trend's (a quadratic over 5 cycles of
#: the candidate follows an eighth of it within 1 %) and the band's high-pass's (half its
#: bottom, 4th order: -36 dB at an eighth of a candidate there): left.
MIN_LINE_RATIO = 0.125
#: Lines whose amplitude over the window (a sine's least-squares projection) is below this
#: share of the candidate's are left: their power in the fits is a hundredth of the
#: candidate's. (Taking every line out cost 5 times the CPU on a moving arm, where the motion
#: and a ringdown seen from the octaves beside it are "lines" in most rows.)
LINE_MIN_SHARE = 0.1
#: A line is fitted where a sine at it explains this share of what the others leave (its
#: fit must explain LINE_MIN_R2: the sine's projection reads a little less, the fit's trend
#: and decay take a little more).
LINE_SHARE_READ = 0.5
#: A line given is looked for within this share of it (its peak there: where it is fitted).
SEARCH_SHARE = 0.05
#: A line's amplitudes over the window's halves lie within this ratio of each other (a slow
#: decay, zeta 0.005 at 7 Hz over 5 s: 1.7).
HALVES_RATIO = 3.0


def without_lines(x, lengths, dt, candidates, lines):
    """
    Return rows ``x`` (B, N) less the lines at ``lines`` (B, M) [Hz].

    Each row is valid on its last ``lengths`` (B,) samples at ``dt`` [s]; ``candidates``
    (B,) [Hz] are the band's own, whose lines stay; NaN in ``lines``: none. A copy: ``x`` is
    not changed.

    Each line is fitted with the others and the band's own taken out first, :data:`PASSES`
    times over: a line fitted beside another of its size read its amplitude 4 % high (7 Hz
    beside 12 Hz over 5 s).
    """
    x = np.asarray(x, dtype=float)
    lengths = np.asarray(lengths)
    lines = np.array(lines, dtype=float).reshape(x.shape[0], -1)
    other = (np.isfinite(lines) & (lines >= MIN_LINE_RATIO * candidates[:, None])
             & (lines < MAX_LINE_SHARE / dt)
             & (np.abs(lines - candidates[:, None]) > CANDIDATE_TOLERANCE * candidates[:, None]))
    rows = np.flatnonzero(other.any(axis=1))
    if not rows.size:
        return x.copy()
    longest = int(lengths[rows].max())
    weight = right_aligned(longest, lengths[rows])
    records = x[rows, x.shape[1] - longest:] * weight
    strong, lines[rows] = _strong(records, weight, dt, candidates[rows], lines[rows])
    other[rows] &= strong
    keep = other[rows].any(axis=1)
    rows, records, weight = rows[keep], records[keep], weight[keep]
    if not rows.size:
        return x.copy()
    # Column 0: the band's own line; 1..M: the others (0 where none or not sustained).
    frequencies = np.concatenate([candidates[rows, None], np.where(other[rows], lines[rows],
                                                                   np.nan)], axis=1)
    parts = np.zeros((frequencies.shape[1],) + records.shape)
    for last in [False] * (PASSES - 1) + [True]:
        # The band's own line last, for the next round only (it stays in the rows).
        for m in list(range(1, frequencies.shape[1])) + ([] if last else [0]):
            wanted = np.flatnonzero(np.isfinite(frequencies[:, m]))
            if not wanted.size:
                continue
            rest = records[wanted] - parts.sum(axis=0)[wanted] + parts[m, wanted]
            parts[m, wanted] = _line(rest, weight[wanted], dt, frequencies[wanted, m], last)
    out = x.copy()
    out[rows, x.shape[1] - longest:] -= parts[1:].sum(axis=0)
    return out


def without_lines_of_both(rows, lengths, dt, candidates, lines):
    """Return :func:`without_lines` of each of ``rows`` (a band's, its fits'), its ``lengths``."""
    return tuple(without_lines(x, valid, dt, candidates, lines) for x, valid in zip(rows, lengths))


def _strong(records, weight, dt, candidates, lines):
    """
    Return which ``lines`` (B, M) [Hz] are worth fitting, and where each peaks [Hz] (B, M).

    Read from the records' spectrum (B, N), about their trend where ``weight`` is 1: each
    line's peak within :data:`SEARCH_SHARE` of it (a line found in another octave's spectrum
    is placed within a fraction of that spectrum's bin, coarser than this window's) must reach
    :data:`LINE_MIN_SHARE` of the candidate's (B,); a sine there must explain
    :data:`LINE_SHARE_READ` of what the other sines leave; and its peaks over the records'
    two halves must lie within :data:`HALVES_RATIO` of each other (a ringdown that starts or
    ends inside the window is no line over it, :data:`LINE_MIN_R2`, and its fit would cost
    as much as a line's).
    """
    frequencies = np.concatenate([candidates[:, None], np.nan_to_num(lines)], axis=1)
    first = np.cumsum(weight, axis=1) <= weight.sum(axis=1, keepdims=True) / 2
    # About the trend the fits take with each line (the motion under it).
    detrended = _detrended(records, weight)
    # (The halves' own means and trends are small beside a line: its projection ignores them.)
    parts = (weight, weight * first, weight * ~first)
    counts = [np.maximum(part.sum(axis=1, keepdims=True), 1.0) for part in parts]
    (whole, at), (early, _), (late, _) = (
        _peaks(detrended * part, count, dt, frequencies) for part, count in zip(parts, counts))
    # A sine's share of what the other sines leave: what its fit would explain (LINE_MIN_R2),
    # read before fitting it (a moving arm's motion and ringdowns are seldom lines).
    variance = np.einsum('bn,bn->b', detrended, detrended)[:, None] / counts[0]
    power = whole ** 2 / 2.0
    rest = variance - power.sum(axis=1, keepdims=True) + power
    steady = (np.maximum(early, late) <= HALVES_RATIO * np.minimum(early, late))[:, 1:]
    with np.errstate(invalid='ignore'):             # a record of zeros: 0 / 0, no line
        explains = (power / rest)[:, 1:] >= LINE_SHARE_READ
    return (whole[:, 1:] >= LINE_MIN_SHARE * whole[:, :1]) & steady & explains, at[:, 1:]


def _peaks(centred, counts, dt, frequencies):
    """
    Return each row's sine amplitude near each frequency, and where it peaks [Hz] (B, M).

    Of rows ``centred`` (B, N) (about their trend), ``counts`` (B, 1) samples each, at their
    highest point within :data:`SEARCH_SHARE` of each of ``frequencies`` (B, M) [Hz]: a
    periodogram zero-padded to four times the record, whose peak reads a sine's amplitude
    within 3 % (the rectangular window's scalloping at an eighth of its bin).
    """
    size = 4 * centred.shape[1]
    amplitude = 2.0 * np.abs(np.fft.rfft(centred, size)) / counts
    grid = np.fft.rfftfreq(size, dt)
    near = np.abs(grid[None, None, :] - frequencies[:, :, None]) <= (
        SEARCH_SHARE * frequencies[:, :, None])
    masked = np.where(near, amplitude[:, None, :], -1.0)
    best = np.argmax(masked, axis=2)
    return np.maximum(np.take_along_axis(masked, best[..., None], 2)[..., 0], 0.0), grid[best]


def _detrended(records, weight):
    """Return records (B, N) less their least-squares polynomial of :data:`TREND_DEGREE`."""
    position = np.cumsum(weight, axis=1) - 1.0
    span = np.maximum(weight.sum(axis=1, keepdims=True) - 1.0, 1.0)
    basis = ((2.0 * position / span - 1.0)[..., None] ** np.arange(TREND_DEGREE + 1)
             * weight[..., None])
    return least_squares_residual(records, basis, weight)


def _line(records, weight, dt, frequency, judged):
    """
    Return the damped sine at ``frequency`` (B,) fitted to each record, 0 where none fits.

    ``judged``: only where it explains :data:`LINE_MIN_R2` of the record (the last pass; before
    it, the lines not yet taken out are in the record too).
    """
    fit, _, line = fit_damped_sines(records, weight, dt, np.zeros(frequency.size),
                                    2 * np.pi * frequency, trend=TREND_DEGREE, parts=True)
    keep = np.abs(fit.frequency - frequency) <= CANDIDATE_TOLERANCE * frequency
    if judged:
        keep &= fit.r2 >= LINE_MIN_R2
    return np.where(keep[:, None], line, 0.0)
