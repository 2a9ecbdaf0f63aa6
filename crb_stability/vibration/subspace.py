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
import scipy.fft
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
#: Close modes: lags per cycle and block rows of the longer Hankel matrix that resolves two
#: modes a few per cent apart (its lags span 16 cycles; the estimate's spans 2, and reads two
#: modes 5 % apart as one pole between them).
CLOSE_LAGS_PER_CYCLE = 4
CLOSE_BLOCK_ROWS = 32
#: Close modes: how near the estimate [share of its frequency] and how lightly damped both
#: poles must be.
CLOSE_RANGE = 0.2
CLOSE_MAX_DAMPING = 0.1
#: Close modes: the error of each resolved pole's frequency [share of it] added to the
#: widened interval (p90 0.5-2.5 % measured on pairs 5-10 % apart, zeta 0.005-0.02).
CLOSE_MARGIN = 0.025


def _autocorrelation(x, max_lag):
    """
    Return the unbiased autocorrelation (rows of x, lags 0 .. max_lag < N) via the FFT.

    Each lag k divided by the N - k products it sums: the biased estimate (divided by N)
    tapers the correlations by (1 - k / N), which SSI-COV reads as extra damping, about
    1 / (2 pi f T) (2 Hz, zeta 0.01, over 10 s: 0.0207 instead of 0.01). Zero-padded to
    N + max_lag samples at least (no lag up to max_lag wraps around), a size the FFT is fast
    at.
    """
    samples = x.shape[1]
    size = scipy.fft.next_fast_len(samples + max_lag, real=True)
    spectrum = scipy.fft.rfft(x - x.mean(axis=1, keepdims=True), size)
    power = spectrum.real ** 2 + spectrum.imag ** 2
    return (scipy.fft.irfft(power, size)[:, :max_lag + 1]
            / (samples - np.arange(max_lag + 1)))


def _spacing(fs, frequency, lags_per_cycle):
    """Return the lag spacing d [samples] (B,): ``lags_per_cycle`` lags a cycle, at least 1."""
    return np.maximum(1, np.round(fs / (frequency * lags_per_cycle))).astype(np.int64)


def _hankel_svd(x, fs, frequency, lags_per_cycle, block_rows, correlation=None):
    """
    Return the SVD (u, s) of each row's block_rows x block_rows Hankel matrix of correlations.

    The lags are d, 2d, ..., 2 block_rows d, d = fs / (lags_per_cycle frequency) samples
    (at least 1): ``spacing`` (B,) is returned with u (B, R, R) and s (B, R). ``correlation``:
    the rows' :func:`_autocorrelation` where the caller has it (computed again if it does not
    reach the longest lag).
    """
    spacing = _spacing(fs, frequency, lags_per_cycle)
    rows = x.shape[0]
    longest = 2 * block_rows * int(spacing.max())
    if correlation is None or correlation.shape[1] <= longest:
        correlation = _autocorrelation(x, longest)
    lags = (np.arange(block_rows)[:, None] + np.arange(block_rows)[None, :] + 1).ravel()
    hankel = correlation[np.arange(rows)[:, None], lags[None, :] * spacing[:, None]]
    u, s, _ = np.linalg.svd(hankel.reshape(rows, block_rows, block_rows))
    return u, s, spacing


def _poles(u, s, order, fs, spacing):
    """Return the ``order`` continuous-time poles [rad/s] (B, order) of the shift invariance."""
    observability = u[:, :, :order] * np.sqrt(s[:, None, :order])
    state = np.linalg.pinv(observability[:, :-1, :]) @ observability[:, 1:, :]
    with np.errstate(divide='ignore', invalid='ignore'):
        return np.log(np.linalg.eigvals(state).astype(complex)) * (fs / spacing[:, None])


def ssi_cov(x, fs, candidate, correlation=None):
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
    correlation : ndarray, shape (B, L), optional
        The rows' autocorrelation to lag L - 1 (:func:`_autocorrelation`), where the caller
        has it.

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
            frequency[usable], ratio[usable] = ssi_cov(
                x[usable], fs, candidate[usable],
                None if correlation is None else correlation[usable])
        return frequency, ratio
    if x.shape[1] <= 2 * BLOCK_ROWS * int(_spacing(fs, candidate, LAGS_PER_CYCLE).max()):
        return np.full(rows, np.nan), np.full(rows, np.nan)
    u, s, spacing = _hankel_svd(x, fs, candidate, LAGS_PER_CYCLE, BLOCK_ROWS, correlation)
    # Two modes where the second carries energy, else one (the rest is noise: its poles are
    # spurious, and may even look unstable).
    second = s[:, 2] >= SECOND_MODE * s[:, 0]
    poles = np.full((rows, ORDER), np.nan, dtype=complex)
    for order, these in ((ORDER, second), (2, ~second)):
        if these.any():
            poles[these, :order] = _poles(u[these], s[these], order, fs, spacing[these])
    natural = np.abs(poles) / (2.0 * np.pi)
    distance = np.where(poles.imag > 0, np.abs(natural - candidate[:, None]), np.inf)
    pick = np.argmin(distance, axis=1)
    chosen = poles[np.arange(rows), pick]
    none = ~np.isfinite(distance[np.arange(rows), pick])
    frequency = np.where(none, np.nan, np.abs(chosen) / (2.0 * np.pi))
    with np.errstate(invalid='ignore'):
        ratio = np.where(none, np.nan, -chosen.real / np.abs(chosen))
    return frequency, ratio


def close_pair(natural, ratio, share, frequency):
    """
    Return the two close modes among identified poles, where they are resolved.

    Parameters
    ----------
    natural, ratio : ndarray, shape (B, P)
        The poles' natural frequencies [Hz] and damping ratios (NaN: no pole; a conjugate's
        ratio may be given as NaN to leave it out).
    share : ndarray, shape (B,)
        The second pair of singular values over the first.
    frequency : ndarray, shape (B,)
        The estimate [Hz].

    Returns
    -------
    pair_frequency, pair_damping_ratio : ndarray, shape (B, 2)
        The two, lower frequency first; NaN where: ``share`` below :data:`SECOND_MODE`; not
        exactly two poles within :data:`CLOSE_RANGE` of ``frequency`` damped in
        (0, :data:`CLOSE_MAX_DAMPING`); or the two nearer than their half-power bandwidths
        (zeta1 f1 + zeta2 f2 apart: one broad mode, not two).

    """
    near = ((ratio > 0) & (ratio < CLOSE_MAX_DAMPING)
            & (np.abs(natural - frequency[:, None]) < CLOSE_RANGE * frequency[:, None]))
    order = np.argsort(np.where(near, natural, np.inf))[:, :2]      # along the poles
    f_two = np.take_along_axis(natural, order)
    z_two = np.take_along_axis(ratio, order)
    resolved = ((near.sum(axis=1) == 2) & (share >= SECOND_MODE)
                & (f_two[:, 1] - f_two[:, 0] > (z_two * f_two).sum(axis=1)))
    return (np.where(resolved[:, None], f_two, np.nan),
            np.where(resolved[:, None], z_two, np.nan))


def close_modes(x, fs, frequency, correlation=None):
    """
    Resolve two lightly damped modes near ``frequency`` where the data hold them.

    ``x`` (B, N) and ``correlation`` as :func:`ssi_cov`, ``frequency`` (B,) the estimate
    [Hz]. A longer Hankel matrix (:data:`CLOSE_BLOCK_ROWS`, its lags spanning 16 cycles) of
    :data:`ORDER` states;
    the two poles as :func:`close_pair` returns them, (B, 2) each. NaN where ``frequency`` is
    none, or the record is shorter than twice the longest lag.
    """
    rows = x.shape[0]
    pair_f, pair_z = np.full((rows, 2), np.nan), np.full((rows, 2), np.nan)
    usable = np.flatnonzero(frequency > 0)
    if not usable.size:
        return pair_f, pair_z
    longest = int(_spacing(fs, frequency[usable], CLOSE_LAGS_PER_CYCLE).max())
    if x.shape[1] <= 4 * CLOSE_BLOCK_ROWS * longest:
        return pair_f, pair_z
    u, s, spacing = _hankel_svd(x[usable], fs, frequency[usable], CLOSE_LAGS_PER_CYCLE,
                                CLOSE_BLOCK_ROWS,
                                None if correlation is None else correlation[usable])
    poles = _poles(u, s, ORDER, fs, spacing)
    upper = np.where(poles.imag > 0, poles, np.nan)      # one of each conjugate pair
    pair_f[usable], pair_z[usable] = close_pair(np.abs(upper) / (2.0 * np.pi),
                                                -upper.real / np.abs(upper),
                                                s[:, 2] / s[:, 0], frequency[usable])
    return pair_f, pair_z


def ssi_cov_interval(x, fs, candidate):
    """
    Identify the mode, with 90 % intervals from batch means.

    ``x`` (B, N), ``candidate`` (B,) as :func:`ssi_cov`. Returns ``frequency``,
    ``damping_ratio`` and their half-widths (B,): t(0.95, BATCHES - 1) times the standard
    deviation of the parts' estimates over sqrt(BATCHES); NaN where a part has no pole.
    """
    rows, samples = x.shape
    # One autocorrelation for the estimate and the close modes' longer lags: to half the
    # record, as far as the close modes may reach (an estimate's lags beyond it, of a record
    # barely long enough, are computed again).
    correlation = _autocorrelation(x, samples // 2)
    frequency, ratio = ssi_cov(x, fs, candidate, correlation)
    part = samples // BATCHES
    parts = x[:, :part * BATCHES].reshape(rows * BATCHES, part)
    guess = np.repeat(np.where(np.isfinite(frequency), frequency, candidate), BATCHES)
    f_parts, z_parts = (v.reshape(rows, BATCHES) for v in ssi_cov(parts, fs, guess))
    quantile = scipy.special.stdtrit(BATCHES - 1, 0.95) / np.sqrt(BATCHES)
    f_half = quantile * np.std(f_parts, axis=1, ddof=1)
    z_half = quantile * np.std(z_parts, axis=1, ddof=1)
    # Two modes closer than this fit resolves, its one pole between them: the interval is
    # widened to hold both (each to its own error).
    pair_f, pair_z = close_modes(x, fs, frequency, correlation)
    f_reach = np.max(np.abs(pair_f - frequency[:, None]) + CLOSE_MARGIN * pair_f, axis=1)
    z_reach = np.max(np.abs(pair_z - ratio[:, None]), axis=1)
    pair = np.isfinite(f_reach)
    f_half[pair] = np.maximum(f_half[pair], f_reach[pair])
    z_half[pair] = np.maximum(z_half[pair], z_reach[pair])
    return frequency, ratio, f_half, z_half
