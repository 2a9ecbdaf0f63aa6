"""
Output-only subspace identification (SSI-COV) of the dominant mode on running data.

For a stationary response y = sum of modes + white noise, the output correlations R_k (k >= 1)
are free of the noise and obey R_k = C A^(k-1) G: the Hankel matrix of correlations has the
rank of the modes, and its column space the shift invariance of the observability matrix.
Single-channel, per signal: correlations at lags d, 2d, ... with d chosen so that
:data:`LAGS_PER_CYCLE` lags span a cycle of the candidate frequency (so a 0.5 Hz and a 20 Hz
mode are equally well conditioned on the same grid), a :data:`BLOCK_ROWS` x :data:`BLOCK_ROWS`
Hankel matrix, :data:`ORDER` states (two modes) where a second mode carries energy, else two,
and the pole nearest the candidate. The 90 %
interval comes from batch means: the same fit on :data:`BATCHES` consecutive parts of the
window. A free decay or a growth is identified as well (its correlations decay or grow with
the same pole), but the ringdown fit (:mod:`~crb_stability.vibration.ringdown`) is more accurate
there.
"""

import numpy as np
import scipy.special

#: Lags per cycle of the candidate frequency (the lag spacing d follows it).
LAGS_PER_CYCLE = 8
#: Block rows (and columns) of the Hankel matrix of correlations.
BLOCK_ROWS = 8
#: States identified (two modes): the candidate's and room for another mode or noise.
ORDER = 4
#: Parts of the window for the batch-means interval.
BATCHES = 4
#: A second mode is identified where its singular values reach this share of the first's.
SECOND_MODE = 0.05


def _autocorrelation(x, max_lag):
    """
    Return the unbiased autocorrelation (rows of x, lags 0 .. max_lag) via the FFT.

    Each lag k divided by the N - k products it sums: the biased estimate (divided by N)
    tapers the correlations by (1 - k / N), which SSI-COV reads as extra damping, about
    1 / (2 pi f T) (2 Hz, zeta 0.01, over 10 s: 0.0207 instead of 0.01).
    """
    samples = x.shape[1]
    size = 1 << int(np.ceil(np.log2(2 * samples)))
    spectrum = np.fft.rfft(x - x.mean(axis=1, keepdims=True), size)
    return (np.fft.irfft(spectrum * spectrum.conj())[:, :max_lag + 1]
            / (samples - np.arange(max_lag + 1)))


def ssi_cov(x, fs, candidate):
    """
    Identify the mode nearest ``candidate`` in each signal.

    Parameters
    ----------
    x : ndarray, shape (B, N)
        Uniformly sampled signals.
    fs : float
        Sample rate [Hz].
    candidate : ndarray, shape (B,)
        Candidate frequencies [Hz] (the spectral peaks).

    Returns
    -------
    frequency, damping_ratio : ndarray, shape (B,)
        Natural frequency |lambda| / 2 pi [Hz] and damping ratio -Re(lambda) / |lambda| of
        the identified pole; NaN where none has a positive imaginary part, or where the
        candidate is no frequency (NaN, not positive: no spectral peak).

    """
    rows = x.shape[0]
    candidate = np.asarray(candidate)
    usable = candidate > 0                     # False for NaN too
    if not usable.all():
        frequency, ratio = np.full(rows, np.nan), np.full(rows, np.nan)
        if usable.any():
            frequency[usable], ratio[usable] = ssi_cov(x[usable], fs, candidate[usable])
        return frequency, ratio
    spacing = np.maximum(1, np.round(fs / (candidate * LAGS_PER_CYCLE))).astype(np.int64)
    if x.shape[1] <= 2 * BLOCK_ROWS * int(spacing.max()):
        return np.full(rows, np.nan), np.full(rows, np.nan)
    correlation = _autocorrelation(x, 2 * BLOCK_ROWS * int(spacing.max()))
    lags = (np.arange(BLOCK_ROWS)[:, None] + np.arange(BLOCK_ROWS)[None, :] + 1).ravel()
    hankel = correlation[np.arange(rows)[:, None], lags[None, :] * spacing[:, None]]
    hankel = hankel.reshape(rows, BLOCK_ROWS, BLOCK_ROWS)
    u, s, _ = np.linalg.svd(hankel)
    # Two modes where the second carries energy, else one (the rest is noise: its poles are
    # spurious, and may even look unstable).
    second = s[:, 2] >= SECOND_MODE * s[:, 0]
    poles = np.full((rows, ORDER), np.nan, dtype=complex)
    for order, these in ((ORDER, second), (2, ~second)):
        if these.any():
            observability = u[these, :, :order] * np.sqrt(s[these, None, :order])
            state = np.linalg.pinv(observability[:, :-1, :]) @ observability[:, 1:, :]
            with np.errstate(divide='ignore', invalid='ignore'):
                poles[these, :order] = (np.log(np.linalg.eigvals(state).astype(complex))
                                        * (fs / spacing[these, None]))
    natural = np.abs(poles) / (2.0 * np.pi)
    distance = np.where(poles.imag > 0, np.abs(natural - candidate[:, None]), np.inf)
    pick = np.argmin(distance, axis=1)
    chosen = poles[np.arange(rows), pick]
    none = ~np.isfinite(distance[np.arange(rows), pick])
    frequency = np.where(none, np.nan, np.abs(chosen) / (2.0 * np.pi))
    with np.errstate(invalid='ignore'):
        ratio = np.where(none, np.nan, -chosen.real / np.abs(chosen))
    return frequency, ratio


def ssi_cov_interval(x, fs, candidate):
    """
    Identify the mode, with 90 % intervals from batch means.

    ``x`` (B, N), ``candidate`` (B,) as :func:`ssi_cov`. Returns ``frequency``,
    ``damping_ratio`` and their half-widths (B,): t(0.95, BATCHES - 1) times the standard
    deviation of the parts' estimates over sqrt(BATCHES); NaN where a part has no pole.
    """
    rows, samples = x.shape
    frequency, ratio = ssi_cov(x, fs, candidate)
    part = samples // BATCHES
    parts = x[:, :part * BATCHES].reshape(rows * BATCHES, part)
    guess = np.repeat(np.where(np.isfinite(frequency), frequency, candidate), BATCHES)
    f_parts, z_parts = (v.reshape(rows, BATCHES) for v in ssi_cov(parts, fs, guess))
    quantile = scipy.special.stdtrit(BATCHES - 1, 0.95) / np.sqrt(BATCHES)
    return (frequency, ratio, quantile * np.std(f_parts, axis=1, ddof=1),
            quantile * np.std(z_parts, axis=1, ddof=1))
