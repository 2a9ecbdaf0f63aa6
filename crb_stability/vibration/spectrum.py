"""
The spectral stage: Welch spectra of the window and the dominant peak of each signal.

A peak is an oscillation candidate when it stands
:data:`~crb_stability.vibration.settings.PEAK_PROMINENCE_DB` above the median of the band (the
noise floor); its frequency is refined by a parabola through the log spectrum at the peak bin
and its neighbours. The subspace and ringdown fits refine it further.
"""

import numpy as np
import scipy.signal

from .settings import PEAK_PROMINENCE_DB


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
    power = (np.abs(np.fft.rfft(frames * taper, axis=2)) ** 2).mean(axis=1)
    return np.fft.rfftfreq(segment, 1.0 / fs), power


def _hann(size, cache={}):
    taper = cache.get(size)
    if taper is None:
        taper = cache[size] = scipy.signal.get_window('hann', size)
        if len(cache) > 16:
            cache.clear()
    return taper


def dominant_peaks(x, fs, f_low, f_high):
    """
    Find the strongest spectral peak of each signal inside a band.

    Parameters
    ----------
    x : ndarray, shape (n, N)
        Uniformly sampled signals (any offset: each segment's mean is removed).
    fs : float
        Sample rate [Hz].
    f_low, f_high : float
        The band [Hz].

    Returns
    -------
    frequency : ndarray, shape (n,)
        The peak's frequency [Hz], NaN where no peak stands out.
    prominence_db : ndarray, shape (n,)
        The peak over the band's median [dB] (NaN for a constant signal).

    """
    n, samples = x.shape
    nan = np.full(n, np.nan)
    # Three half-window Hann segments: resolution 2 / T, a noise floor that is stable enough
    # for a 10 dB threshold (chi-squared with about 6 degrees of freedom per bin).
    segment = samples // 2
    if segment < 8:
        return nan, nan.copy()
    freqs, power = welch(x, fs, segment)
    band = np.flatnonzero((freqs >= f_low) & (freqs <= f_high))
    if band.size < 3:
        return nan, nan.copy()
    inside = power[:, band]
    floor = np.median(inside, axis=1)
    k = np.argmax(inside, axis=1)
    peak = inside[np.arange(n), k]
    with np.errstate(divide='ignore', invalid='ignore'):
        prominence = 10.0 * np.log10(peak / floor)
    found = np.isfinite(prominence) & (prominence >= PEAK_PROMINENCE_DB)
    found &= (k > 0) & (k < band.size - 1)             # a maximum, not the band's edge
    index = band[np.clip(k, 1, band.size - 2)]
    rows = np.arange(n)
    with np.errstate(divide='ignore', invalid='ignore'):
        a, b, c = (np.log(power[rows, index + d]) for d in (-1, 0, 1))
        shift = np.where(found, 0.5 * (a - c) / (a - 2.0 * b + c), 0.0)
    step = freqs[1] - freqs[0]
    frequency = np.where(found, freqs[index] + np.clip(shift, -0.5, 0.5) * step, np.nan)
    return frequency, np.where(np.isfinite(prominence), prominence, np.nan)
