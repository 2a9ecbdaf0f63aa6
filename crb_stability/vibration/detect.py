"""The candidate frequency of each window in one band: from its spectra, or an event in time."""

import numpy as np

from .ringdown import matrix_pencil
from .settings import MIN_WINDOW_CYCLES
from .spectrum import dominant_peaks

#: Where a band's full window finds no candidate, the periodograms of its last half, quarter,
#: ..., this many of them, are looked at too.
RECENT_SPANS = 3

#: An event: the band's signal at this many times its median half-cycle peak; looked for
#: this many cycles of the band's bottom back, its frequency over as many of its top.
EVENT_FACTOR, EVENT_CYCLES = 4.0, 12


def candidates_of(x, lengths, fs, band, gain, above_limit):
    """
    Return each row's candidate frequency [Hz], the lowest it could observe, a line above.

    First the band's spectral window (Welch once it is full, one periodogram while it fills);
    where that finds none, the periodograms of its last half, quarter and eighth
    (:func:`~.spectrum.dominant_peaks`' ``recent``). Where still none, an
    **event** in time (:func:`_events`): a well damped ringdown (zeta 0.1 loses 96 % of its
    amplitude in 5 cycles) has little left for any spectrum by the time it is 5 cycles old.
    """
    rows, samples = x.shape
    candidates, above = np.full(rows, np.nan), np.full(rows, np.nan)
    with np.errstate(divide='ignore', invalid='ignore'):
        search_low = np.maximum(band.low, MIN_WINDOW_CYCLES * fs / lengths)
    observable = (search_low < band.high) & (lengths >= 16)
    _spectral(x, lengths, fs, band, gain, above_limit, search_low, observable, candidates, above)
    wanted = observable & ~np.isfinite(candidates)
    for length in np.unique(lengths[wanted]):
        group = np.flatnonzero(wanted & (lengths == length))
        candidates[group] = _events(x[group, samples - length:], fs, band, search_low[group])
    return candidates, np.where(observable, search_low, np.inf), above


def _spectral(x, lengths, fs, band, gain, above_limit, search_low, observable, candidates,
              above):
    """Fill ``candidates`` and ``above`` from the band's spectra (see :func:`candidates_of`)."""
    samples = x.shape[1]
    detect = int(round(band.detect_s * fs))
    # Rows whose window is full share a spectrum's shape; one that is filling has its own.
    keys = np.where(lengths >= detect, -1, lengths)
    for key in np.unique(keys[observable]):
        group = np.flatnonzero(observable & (keys == key))
        size = detect if key < 0 else int(key)
        peaks = dominant_peaks(x[group, samples - size:], fs, band.low, band.high,
                               whitening=gain, search_low=float(search_low[group[0]]),
                               single=key >= 0, above_limit=above_limit,
                               recent=RECENT_SPANS if key < 0 else 0)
        candidates[group] = peaks.frequency
        above[group] = peaks.above


def _events(x, fs, band, search_low):
    """
    Return the frequency [Hz] of an oscillation that started in each row of ``x``, or NaN.

    An onset is where the band's signal, in half cycles of the band's top, rises to
    :data:`EVENT_FACTOR` times the window's median half-cycle peak (the noise: pure noise
    reaches it with a probability far below 1e-9 a half cycle), two half cycles in a row at
    least, within the last :data:`EVENT_CYCLES` cycles of the band's bottom (an estimate 5
    cycles after the onset needs it; the spectra see an older one). Over the run's first
    :data:`EVENT_CYCLES` cycles of the band's top, a pole of the matrix pencil
    (:func:`.ringdown.matrix_pencil`, two modes: the high-pass's own response to a kink in the
    motion rings at half the band's bottom, not in it) must lie in the band.
    """
    rows, samples = x.shape
    out = np.full(rows, np.nan)
    half = max(2, int(round(fs / (2.0 * band.high))))
    blocks = samples // half
    if blocks < 8:
        return out
    tail = x[:, samples - blocks * half:]
    envelope = np.abs(tail - tail.mean(axis=1, keepdims=True)).reshape(
        rows, blocks, half).max(axis=2)
    floor = np.median(envelope, axis=1)
    high = envelope > EVENT_FACTOR * floor[:, None]
    pairs = high[:, 1:] & high[:, :-1]
    recent = int(np.ceil(EVENT_CYCLES * fs / band.low / half))
    candidates = np.flatnonzero((floor > 0) & pairs[:, max(0, pairs.shape[1] - recent):].any(1))
    longest = int(EVENT_CYCLES * fs / band.high)
    for r in candidates:
        start = blocks - 2 - int(np.argmax(pairs[r, ::-1]))     # the newest pair's first
        while start > 0 and (high[r, start - 1] or (start > 1 and high[r, start - 2])):
            start -= 1
        record = tail[r, start * half:start * half + longest]
        if record.size < 8:
            continue
        poles = matrix_pencil(record - record.mean(), 1.0 / fs, order=4)
        frequency = np.abs(poles) / (2 * np.pi)
        # In the band, and 3 cycles of it in the record.
        inside = (np.isfinite(poles) & (poles.imag > 0) & (frequency >= search_low[r])
                  & (frequency <= band.high) & (record.size * frequency >= MIN_WINDOW_CYCLES * fs))
        if inside.any():
            out[r] = float(frequency[inside][0])
    return out
