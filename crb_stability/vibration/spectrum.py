"""
The spectral stage: a band's spectrum and its oscillation candidate, against the local floor.

A band's window gives a Welch spectrum (three half-overlapping Hann segments; a single Hann
periodogram while the window is still filling). The spectrum is whitened by the band's own
filters (so their roll-off is not taken for a quieter floor) and each bin compared with the
**local noise floor**: the running median of the spectrum over :data:`~.settings.FLOOR_BINS`
bins either side. A broad bump (the arm's motion, coloured noise, a differentiated signal's
rising floor) is floor; a line stands above it. A candidate is a local maximum that pure noise
would exceed with probability :data:`~.settings.PEAK_FALSE_ALARM` (the chi-squared quantile of
the spectrum's degrees of freedom over its median) and the highest of its neighbours, as
computed or as whitened (:func:`_lines`); its frequency is refined by a parabola through the
log spectrum and must lie in the band. A maximum at the band's edge counts, as long as it is
a maximum (a line just outside has its skirt there, not a maximum), and an edge that another
octave shares reaches :data:`EDGE_OVERLAP` beyond it. Of the candidates, the strongest is
the band's.
"""

import functools
from typing import NamedTuple

import numpy as np
import scipy.ndimage
import scipy.signal
import scipy.special

from .settings import FLOOR_BINS, PEAK_FALSE_ALARM

#: An octave's edge that its neighbour shares reaches this share beyond it (a line on it is
#: in both; the band's own bottom and top do not).
EDGE_OVERLAP = 0.02
#: Degrees of freedom of a bin of three half-overlapping Hann segments (Welch's formula, the
#: overlap's correlation 0.167) and of one periodogram.
WELCH_DOF, PERIODOGRAM_DOF = 2 * 9 / (3 + 4 * 0.167 ** 2), 2.0


def welch(x, fs, segment):
    """
    Return Welch's estimate (frequencies (F,), power (n, F)) of rows ``x`` (n, N).

    Hann segments of ``segment`` samples overlapping by half, each with its mean removed; as
    ``scipy.signal.welch`` with those settings, up to its density scaling, which the peak
    search does not need (tested against it).
    """
    hop = segment // 2
    count = (x.shape[1] - segment) // hop + 1
    start = x.shape[1] - (count - 1) * hop - segment          # the newest samples all count
    frames = np.lib.stride_tricks.sliding_window_view(x[:, start:], segment, axis=1)[:, ::hop]
    frames = frames - frames.mean(axis=2, keepdims=True)
    taper = _hann(segment)
    power = (np.abs(np.fft.rfft(frames * taper)) ** 2).mean(axis=1)
    return np.fft.rfftfreq(segment, 1.0 / fs), power


def periodogram(x, fs):
    """Return one Hann periodogram of rows ``x`` (n, N), zero-padded to 2N: (F,), (n, F)."""
    samples = x.shape[1]
    frames = (x - x.mean(axis=1, keepdims=True)) * _hann(samples)
    return (np.fft.rfftfreq(2 * samples, 1.0 / fs),
            np.abs(np.fft.rfft(frames, 2 * samples)) ** 2)


@functools.lru_cache(maxsize=16)
def _hann(size):
    return scipy.signal.get_window('hann', size)


@functools.lru_cache(maxsize=8)
def threshold(dof, probability=PEAK_FALSE_ALARM):
    """Return the ratio to the median floor that noise exceeds with ``probability`` (chi2)."""
    half = dof / 2.0
    return float(scipy.special.gammainccinv(half, probability)
                 / scipy.special.gammainccinv(half, 0.5))


def local_floor(power, half_width=FLOOR_BINS):
    """
    Return the running median of each row of ``power`` (n, F) over 2 half_width + 1 bins.

    Bins past an end are mirrored about it (``d c b | a b c d``). scipy.ndimage's filter gives
    numpy's median of the padded windows bit for bit, 1.2-2.5 times faster (60-600 bins).
    """
    return scipy.ndimage.median_filter(power, size=(1, 2 * half_width + 1), mode='mirror')


class Peaks:
    """A band's candidates, per row (n,): frequency [Hz] and prominence [dB], NaN: none."""

    def __init__(self, frequency, prominence_db, above):
        self.frequency, self.prominence_db = frequency, prominence_db
        #: the strongest line seen above the band [Hz] (NaN: none)
        self.above = above


def dominant_peaks(x, fs, f_low, f_high, whitening=None, search_low=None, single=False,
                   above_limit=None, recent=0, overlap=(0.0, 0.0)):
    """
    Find the strongest spectral line of each signal inside a band.

    Parameters
    ----------
    x : ndarray, shape (n, N)
        Uniformly sampled signals (each segment's mean is removed).
    fs : float
        Sample rate [Hz].
    f_low, f_high : float
        The band [Hz].
    whitening : callable, optional
        ``gain(frequencies (F,))``, shape (F,) or (n, F): the filters' gain the signal went
        through (its square divides the spectrum before the floor is taken).
    search_low : float, optional
        Look no lower than this [Hz] (a window still filling: 3 of its cycles).
    single : bool
        One periodogram of the whole window instead of Welch's three segments.
    above_limit : float, optional
        Also look above the band, up to this [Hz], for :attr:`Peaks.above`.
    recent : int
        With Welch's segments, where they find no line, also the periodograms of the
        window's last half, quarter, ... (``recent`` of them, each 3 cycles of ``f_high`` at
        least), against the same floor scaled to their length: a ringdown a few cycles old is
        a small part of the window, and the Hann taper weighs its newest samples least.
    overlap : (float, float)
        How far the band reaches below its bottom and above its top, as a share of each: an
        octave's edge that its neighbour shares (:data:`EDGE_OVERLAP`), where a line refined
        by the noise just outside each octave would be in neither.

    Returns
    -------
    Peaks

    """
    n, samples = x.shape
    nan = np.full(n, np.nan)
    if samples < 16:
        return Peaks(nan, nan.copy(), nan.copy())
    segment = samples if single else samples // 2
    freqs, power = periodogram(x, fs) if single else welch(x, fs, segment)
    dof = PERIODOGRAM_DOF if single else WELCH_DOF
    step = freqs[1] - freqs[0]
    lowest = f_low if search_low is None else max(f_low, search_low)
    # Below the band's bottom by its overlap, a line is still the band's; below 3 cycles of a
    # filling window, not observable.
    observable = search_low if search_low is not None and search_low > f_low else 0.0
    top = f_high if above_limit is None else max(f_high, above_limit)
    # The floor's width in the spectrum's own resolution: the periodogram's bins are half as
    # wide (zero-padded to 2N), and a narrower median sat on a short window's main lobe (a
    # 6 Hz ringdown in a 2 s window stood 7.5 times above such a floor, 20 needed).
    width = FLOOR_BINS * (2 if single else 1)
    band = _context(freqs.size, step, lowest, top, width)
    if band is None:
        return Peaks(nan, nan.copy(), nan.copy())
    band_freqs = freqs[band]
    gain2 = np.broadcast_to(1.0 if whitening is None else
                            np.maximum(whitening(band_freqs), 1e-2) ** 2, (n, band_freqs.size))
    floor = local_floor(power[:, band] / gain2, width)
    searched = _Searched(band_freqs, step, (f_low, observable), f_high, overlap)
    frequency, prominence, above = _lines(power[:, band], gain2, floor, searched.freqs,
                                          searched.step, threshold(dof), searched.low,
                                          searched.f_high, top, width, searched.overlap)
    missing = np.flatnonzero(~np.isfinite(frequency))
    if not single and recent and missing.size:
        frequency[missing], prominence[missing] = _recent_spans(
            x[missing], fs, segment, recent, dof, band, gain2[missing], floor[missing],
            searched)
    return Peaks(frequency, prominence, above)


def _context(bins, step, lowest, top, width):
    """
    Return the bins the floor is taken over (a slice of ``bins`` from DC), or None: too few.

    The spectrum around the band (its floor needs bins either side): from a quarter of the
    lowest frequency searched to twice the top [Hz] (and one bin), never DC nor past Nyquist,
    at least ``2 width + 3`` bins (widened downwards); six at the very least.
    """
    first = max(1, int(np.floor(0.25 * lowest / step)))
    last = min(bins - 1, int(np.ceil(2.0 * top / step)) + 1)
    if last - first < 2 * width + 3:
        first = max(1, min(first, last - 2 * width - 3))
    return None if last - first < 5 else slice(first, last + 1)


class _Searched(NamedTuple):
    """Where a band's lines are looked for: its bins [Hz], their step, and its limits."""

    freqs: np.ndarray
    step: float
    low: tuple                    #: (the band's bottom, the lowest observable) [Hz]
    f_high: float
    overlap: tuple


def _recent_spans(x, fs, segment, recent, dof, band, gain2, floor, searched):
    """
    Return each row's strongest line (frequency [Hz], prominence [dB]) in its recent spans.

    The periodograms of the window's last half, quarter, ... (``recent`` of them, each 3
    cycles of the band's top at least), on the Welch grid (zero-padded to a ``segment``),
    against its ``floor``: a Hann periodogram of L samples holds L / segment times a segment's
    noise power.
    """
    rows, samples = x.shape
    spans = [segment >> j for j in range(recent) if (segment >> j) * searched.f_high >= 3 * fs]
    f_span, p_span = (np.full((max(len(spans), 1), rows), np.nan) for _ in range(2))
    ratio_threshold = threshold(PERIODOGRAM_DOF) * _median_ratio(PERIODOGRAM_DOF) / \
        _median_ratio(dof)
    for i, size in enumerate(spans):
        span = x[:, samples - size:]
        frames = (span - span.mean(axis=1, keepdims=True)) * _hann(size)
        span_power = (np.abs(np.fft.rfft(frames, segment)) ** 2)[:, band]
        # Zero-padded to a segment: the span's own bins are segment / size of these wide (a
        # strong line's main lobe and sidelobes reach as far in them).
        f_span[i], p_span[i], _ = _lines(span_power, gain2, floor * (size / segment),
                                         searched.freqs, searched.step, ratio_threshold,
                                         searched.low, searched.f_high, searched.f_high,
                                         FLOOR_BINS * segment // size, searched.overlap)
    best = np.argmax(np.where(np.isfinite(p_span), p_span, -np.inf), axis=0)
    columns = np.arange(rows)
    return f_span[best, columns], p_span[best, columns]


@functools.lru_cache(maxsize=8)
def _median_ratio(dof):
    """Return the median of chi2(dof) / dof: a floor's value over the mean noise power."""
    return float(2.0 * scipy.special.gammainccinv(dof / 2.0, 0.5) / dof)


def _lines(power, gain2, floor, freqs, step, limit, low, f_high, top, width=FLOOR_BINS,
           overlap=(0.0, 0.0)):
    """
    Return per row the strongest line in the band and one above it, up to ``top``.

    ``low``: the band's bottom, and the lowest frequency observable (3 cycles of the window;
    or one number for both). A line is in the band when its frequency lies in [bottom,
    ``f_high``] widened by ``overlap`` (shares below and above) and is observable; above it
    when it lies above that, up to ``top``.

    ``power`` is the spectrum as computed, ``gain2`` the filters' squared gain (whitened:
    ``power / gain2``, the scale of ``floor``). A line is a local maximum that is the highest
    bin within ``width`` bins either side: a strong line's taper sidelobes are local maxima
    too, each above a median of its neighbours (a 3 mm line at 10 Hz gave "lines" at 4.6 and
    41 Hz in the octaves beside it), but none is the highest of its neighbourhood, which rises
    toward the line. The highest either as computed or as whitened:

    - leakage is the computed spectrum's, after the filters. Whitened, a clean line's
      sidelobes in the high-pass's stop band rose by up to 40 dB, above the line itself (a
      1 mm sine at 2.2, 3 or 10 Hz with 1 um of noise read "no oscillation" once the window
      was full);
    - a line the filters attenuate more than its neighbours stands out only whitened.
    """
    white = power / gain2
    with np.errstate(divide='ignore', invalid='ignore'):
        ratio = white / floor
    inner = np.zeros_like(ratio, dtype=bool)
    for spectrum in (power, white):
        highest = scipy.ndimage.maximum_filter1d(spectrum, 2 * width + 1, axis=1,
                                                 mode='constant', cval=-np.inf)
        inner[:, 1:-1] |= ((spectrum[:, 1:-1] >= spectrum[:, :-2])
                           & (spectrum[:, 1:-1] > spectrum[:, 2:])
                           & (spectrum[:, 1:-1] >= highest[:, 1:-1]))
    rows, bins = np.nonzero(inner & (ratio >= limit) & np.isfinite(ratio))
    # The peak between bins: a parabola through the log power of the bin and its neighbours
    # (whitened: the filters' slope across a line is small); its vertex lies within half a
    # bin where the bin is a maximum (b >= a, b > c), and is kept within it.
    with np.errstate(divide='ignore', invalid='ignore'):
        a, b, c = (np.log(white[rows, bins + d]) for d in (-1, 0, 1))
        shift = np.clip(0.5 * (a - c) / (a - 2.0 * b + c), -0.5, 0.5)
    refined = freqs[bins] + np.where(np.isfinite(shift), shift, 0.0) * step
    strength, prominence = white[rows, bins], 10.0 * np.log10(ratio[rows, bins])
    count = white.shape[0]
    # An edge two octaves share reaches EDGE_OVERLAP beyond (``overlap``): a line on it,
    # refined by the noise just outside each, was in neither (10.0 Hz between 5-10 and 10-20
    # read "no oscillation" in 2 of 5 estimates); it is in both now. (Half a bin was too much:
    # 12 Hz then was the 12.5-25 Hz octave's line, and 24 Hz in it none.)
    bottom, observable = np.broadcast_to(low, 2)
    below, over = overlap
    inside = ((refined >= bottom * (1 - below)) & (refined <= f_high * (1 + over))
              & (refined >= observable))
    above = (refined > f_high * (1 + over)) & (refined <= top)
    frequency, prominence_db = _strongest(count, rows, inside, strength, refined, prominence)
    return (frequency, prominence_db,
            _strongest(count, rows, above, strength, refined, prominence)[0])


def _strongest(count, rows, chosen, power, refined, prominence):
    """Return, per row (count,), the frequency and prominence [dB] of its strongest line."""
    frequency, strength = np.full(count, np.nan), np.full(count, np.nan)
    rows, power, refined, prominence = (v[chosen] for v in (rows, power, refined, prominence))
    order = np.lexsort((power, rows))              # by row, then power: its last is strongest
    ends = np.append(rows[order][1:] != rows[order][:-1], True) if rows.size else []
    last = order[ends]
    frequency[rows[last]], strength[rows[last]] = refined[last], prominence[last]
    return frequency, strength
