"""The candidate frequency of each window in one band: from its spectra, or an event in time."""

from typing import Callable, NamedTuple, Optional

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


class BandWindows(NamedTuple):
    """One band's rows to search: what :func:`candidates_of` takes, as one item."""

    x: np.ndarray                   #: (R, N) the band's signal, valid on each row's last
    lengths: np.ndarray             #: (R,) samples
    fs: float                       #: its sample rate [Hz]
    band: object                    #: :class:`~.bands.Band` (``low``, ``high``, ``detect_s``)
    gain: Callable                  #: ``gain(frequency [Hz])`` of its filters
    above_limit: Optional[float]    #: look above the band up to this [Hz] (None: not)
    overlap: tuple = (0.0, 0.0)     #: the band's reach below and above it (shares)


def candidates_of(x, lengths, fs, band, gain, above_limit, overlap=(0.0, 0.0)):
    """
    Return each row's candidate frequency [Hz], the lowest it could observe, a line above.

    First the band's spectral window (Welch once it is full, one periodogram while it fills);
    where that finds none, the periodograms of its last half, quarter and eighth
    (:func:`~.spectrum.dominant_peaks`' ``recent``). Where still none, an
    **event** in time (:func:`_events`): a well damped ringdown (zeta 0.1 loses 96 % of its
    amplitude in 5 cycles) has little left for any spectrum by the time it is 5 cycles old.
    """
    return candidates_of_bands([BandWindows(x, np.asarray(lengths), fs, band, gain,
                                            above_limit, tuple(overlap))])[0]


def candidates_of_bands(items):
    """
    Return :func:`candidates_of` of each :class:`BandWindows` in ``items``, in one pass.

    The octaves of a plan read the same number of samples per cycle: in cycles per sample
    their windows and bands are the same, so their rows are searched as one batch (the
    spectra and the event search per octave cost numpy's overhead, not its arithmetic).
    """
    out = []
    spectral, events = {}, {}
    for i, item in enumerate(items):
        rows, samples = item.x.shape
        lengths = item.lengths
        candidates, above = np.full(rows, np.nan), np.full(rows, np.nan)
        with np.errstate(divide='ignore', invalid='ignore'):
            search_low = np.maximum(item.band.low, MIN_WINDOW_CYCLES * item.fs / lengths)
        observable = (search_low < item.band.high) & (lengths >= 16)
        out.append((candidates, np.where(observable, search_low, np.inf), above))
        detect = int(round(item.band.detect_s * item.fs))
        # Rows whose window is full share a spectrum's shape; one that is filling has its own.
        keys = np.where(lengths >= detect, -1, lengths)
        for key in np.unique(keys[observable]):
            group = np.flatnonzero(observable & (keys == key))
            size = detect if key < 0 else int(key)
            top = item.above_limit
            shape = (size, key >= 0, item.band.low / item.fs, item.band.high / item.fs,
                     float(search_low[group[0]]) / item.fs,
                     None if top is None else top / item.fs, tuple(item.overlap))
            spectral.setdefault(shape, []).append((i, group))
    for shape, parts in spectral.items():
        _spectral(items, parts, shape, out)
    for i, item in enumerate(items):
        candidates, observed_low, _ = out[i]
        wanted = np.isfinite(observed_low) & ~np.isfinite(candidates)
        for length in np.unique(item.lengths[wanted]):
            group = np.flatnonzero(wanted & (item.lengths == length))
            events.setdefault((int(length), item.band.low / item.fs, item.band.high / item.fs),
                              []).append((i, group))
    for (length, low, high), parts in events.items():
        x = np.concatenate([items[i].x[group, items[i].x.shape[1] - length:]
                            for i, group in parts])
        search_low = np.concatenate([out[i][1][group] / items[i].fs for i, group in parts])
        found = _events(x, low, high, search_low)
        _scatter(found, parts, items, out, 0)
    return out


def _spectral(items, parts, shape, out):
    """Search the rows ``parts`` [(item, rows)] of one spectral ``shape`` for their lines."""
    size, single, low, high, search_low, top, overlap = shape
    x = np.concatenate([items[i].x[group, items[i].x.shape[1] - size:] for i, group in parts])

    def whitening(frequency):
        # Frequencies in cycles per sample; each item's filters at its own.
        return np.concatenate([np.broadcast_to(items[i].gain(frequency * items[i].fs),
                                               (group.size, frequency.size))
                               for i, group in parts])

    peaks = dominant_peaks(x, 1.0, low, high, whitening=whitening, search_low=search_low,
                           single=single, above_limit=top,
                           recent=0 if single else RECENT_SPANS, overlap=overlap)
    _scatter(peaks.frequency, parts, items, out, 0)
    _scatter(peaks.above, parts, items, out, 2)


def _scatter(values, parts, items, out, field):
    """Put ``values`` [cycles per sample] of the stacked ``parts`` in ``out``, in Hz."""
    start = 0
    for i, group in parts:
        out[i][field][group] = values[start:start + group.size] * items[i].fs
        start += group.size


def _events(x, low, high, search_low):
    """
    Return the frequency [cycles per sample] of an oscillation that started in each row, or NaN.

    ``x`` (R, N); the band [``low``, ``high``] and ``search_low`` (R,) in cycles per sample.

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
    half = max(2, int(round(1.0 / (2.0 * high))))
    blocks = samples // half
    if blocks < 8:
        return out
    tail = x[:, samples - blocks * half:]
    envelope = np.abs(tail - tail.mean(axis=1, keepdims=True)).reshape(
        rows, blocks, half).max(axis=2)
    floor = np.median(envelope, axis=1)
    high_blocks = envelope > EVENT_FACTOR * floor[:, None]
    pairs = high_blocks[:, 1:] & high_blocks[:, :-1]
    # (Cycles per sample are octaves' ratios, exact; the tolerances keep whole counts whole.)
    recent = int(np.ceil(EVENT_CYCLES / low / half - 1e-9))
    candidates = np.flatnonzero((floor > 0) & pairs[:, max(0, pairs.shape[1] - recent):].any(1))
    longest = int(EVENT_CYCLES / high + 1e-9)
    for r in candidates:
        start = blocks - 2 - int(np.argmax(pairs[r, ::-1]))     # the newest pair's first
        while start > 0 and (high_blocks[r, start - 1]
                             or (start > 1 and high_blocks[r, start - 2])):
            start -= 1
        record = tail[r, start * half:start * half + longest]
        if record.size < 8:
            continue
        poles = matrix_pencil(record - record.mean(), 1.0, order=4)
        frequency = np.abs(poles) / (2 * np.pi)
        # In the band, and 3 cycles of it in the record.
        inside = (np.isfinite(poles) & (poles.imag > 0) & (frequency >= search_low[r])
                  & (frequency <= high) & (record.size * frequency >= MIN_WINDOW_CYCLES))
        if inside.any():
            out[r] = float(frequency[inside][0])
    return out
