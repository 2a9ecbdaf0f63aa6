"""
Time-domain fits of one damped oscillation: a ringdown, a growth, or a sustained oscillation.

x(t) = exp(-sigma t) (a cos(omega t) + b sin(omega t)) + c(t), c a polynomial of the record's
time of degree 0 (a constant) or more (the arm's motion under the oscillation, a smooth trend
over a few cycles), fitted to short records by
weighted nonlinear least squares (Gauss-Newton with step halving), all records of a batch at
once, from a starting pole: the spectral peak (sigma 0), an earlier fit, or the matrix pencil's
pole (Hua and Sarkar: the Hankel matrix of the record, its signal subspace and the shift between
its rows). The covariance of each fit, s^2 (J^T J)^-1 (times the noise's colour, where the
noise is not white), gives the 90 % intervals of the natural frequency, the damping ratio and
the amplitude at the record's end (t quantiles, delta method).
Only a free decay gives the mode's damping this way; on a forced or a random response the
fitted sigma is the trend of the envelope: positive decaying, 0 sustained, negative growing.
"""

from typing import NamedTuple

import numpy as np
import scipy.special

#: Gauss-Newton iterations at most (it converges in 3 to 6 from a pole within 10 %).
ITERATIONS = 10
#: Halvings of a step that makes a fit worse, at most.
HALVINGS = 5
#: A fit has converged when its pole moves by less than this share of its magnitude (far
#: below any interval: a frequency's is 1e-4 of it at the least).
TOLERANCE = 1e-6
#: Decay rates are kept within +/- this many per record length (an envelope that changes by
#: e^40 is no oscillation; the exponential stays finite).
MAX_DECAY = 40.0
#: Columns of the matrix pencil's Hankel matrix at most (a few more than its order suffice).
PENCIL_COLUMNS = 24
_QUANTILES = {}


class DampedSine(NamedTuple):
    """Fitted damped oscillations, arrays of shape (B,); NaN where a fit failed."""

    frequency: np.ndarray         #: natural frequency |lambda| / 2 pi [Hz]
    damping_ratio: np.ndarray     #: sigma / |lambda| (negative: growing)
    amplitude_start: np.ndarray   #: envelope at the record's start [signal unit]
    amplitude_end: np.ndarray     #: envelope at the record's end
    frequency_half: np.ndarray    #: half-width of the 90 % interval of ``frequency``
    damping_half: np.ndarray      #: ... of ``damping_ratio``
    amplitude_half: np.ndarray    #: ... of ``amplitude_end``
    r2: np.ndarray                #: share of the record's variance the fit explains
    duration: np.ndarray          #: length of the record [s]


def matrix_pencil(x, dt, order=2):
    """Return the continuous poles [1/s] of ``x`` (N,) by the matrix pencil (complex, (order,))."""
    samples = x.size
    pencil = max(order + 1, min(samples // 3, PENCIL_COLUMNS))
    hankel = np.lib.stride_tricks.sliding_window_view(x, pencil + 1)
    _, _, vt = np.linalg.svd(hankel, full_matrices=False)
    first, shifted = vt[:order, :-1].T, vt[:order, 1:].T
    with np.errstate(divide='ignore', invalid='ignore'):
        shift = np.linalg.solve(first.T @ first, first.T @ shifted)
        return np.log(np.linalg.eigvals(shift).astype(complex)) / dt


def _quantile(dof):
    value = _QUANTILES.get(dof)
    if value is None:
        value = _QUANTILES[dof] = float(scipy.special.stdtrit(dof, 0.95))
    return value


def _model(t, powers, p):
    """
    Return the model (B, N) and its Jacobian (B, N, P) at parameters p (B, P).

    ``powers`` (B, N, P - 4): the trend's basis, the record's scaled time to 0, 1, ...
    """
    sigma, omega, a, b = (p[:, i, None] for i in range(4))
    envelope = np.exp(np.clip(-sigma * t, -MAX_DECAY, MAX_DECAY))
    cos, sin = np.cos(omega * t), np.sin(omega * t)
    oscillation = envelope * (a * cos + b * sin)
    jacobian = np.empty(t.shape + (p.shape[1],))
    jacobian[..., 0] = -t * oscillation
    jacobian[..., 1] = t * envelope * (b * cos - a * sin)
    jacobian[..., 2] = envelope * cos
    jacobian[..., 3] = envelope * sin
    jacobian[..., 4:] = powers
    return oscillation + np.einsum('bnk,bk->bn', powers, p[:, 4:]), jacobian


def fit_damped_sines(x, weight, dt, sigma, omega, residuals=False, trend=0, noise_colour=None,
                     parts=False):
    """
    Fit one damped oscillation to each record of a batch.

    Parameters
    ----------
    x : ndarray, shape (B, N)
        The records, right-aligned: each ends at the last column; where ``weight`` is 0 a
        record has no sample (its start lies later).
    weight : ndarray, shape (B, N)
        1 where a record has a sample, 0 elsewhere.
    dt : float
        Sample spacing [s].
    sigma, omega : ndarray, shape (B,)
        The starting pole: decay rate [1/s] and angular frequency [rad/s].

    residuals : bool
        Also return the residuals (B, N), 0 where a record has no sample.
    trend : int
        Degree of the polynomial under the oscillation (0: a constant).
    noise_colour : ndarray, shape (B,), optional
        The noise's spectral density at the oscillation's frequency over its mean (1, the
        default: white). The residuals measure the noise's mean power, the parameters feel its
        power near the frequency: the covariance is scaled by it.
    parts : bool
        Return ``(DampedSine, residuals, oscillation)``: the fitted damped oscillation alone
        too (B, N), without the trend, 0 where a record has no sample.

    Returns
    -------
    DampedSine
        NaN where a fit does not converge to an oscillation (omega > 0, finite); with
        ``residuals``, ``(DampedSine, residuals)``.

    """
    rows, samples = x.shape
    counts = weight.sum(axis=1)
    first = samples - counts.astype(np.intp)
    # Each record's own time, 0 at its first sample (its start).
    t = (np.arange(samples)[None, :] - first[:, None]) * dt * weight
    x = x * weight
    # The trend in the record's time scaled to [-1, 1] (a well-conditioned basis).
    span = np.maximum(t.max(axis=1, keepdims=True), dt)
    scaled = (2.0 * t / span - 1.0) * weight
    powers = scaled[..., None] ** np.arange(trend + 1) * weight[..., None]
    envelope = np.exp(-sigma[:, None] * t)
    basis = np.concatenate([np.stack([envelope * np.cos(omega[:, None] * t),
                                      envelope * np.sin(omega[:, None] * t)], axis=2), powers],
                           axis=2)
    basis *= weight[:, :, None]
    size = basis.shape[2]
    normal = np.einsum('bni,bnj->bij', basis, basis) + 1e-300 * np.eye(size)
    linear = np.linalg.solve(normal, np.einsum('bni,bn->bi', basis, x)[..., None])[..., 0]
    p = np.concatenate([sigma[:, None], omega[:, None], linear], axis=1)

    def evaluate(params):
        value, jacobian = _model(t, powers, params)
        jacobian *= weight[:, :, None]
        residual = (x - value) * weight
        return residual, jacobian, np.einsum('bn,bn->b', residual, residual)

    residual, jacobian, cost = evaluate(p)
    active = np.ones(rows, dtype=bool)
    for _ in range(ITERATIONS):
        if not active.any():
            break
        transposed = jacobian.transpose(0, 2, 1)
        normal = transposed @ jacobian
        normal[~active] = np.eye(size + 2)
        gradient = (transposed @ residual[..., None])[..., 0]
        gradient[~active] = 0.0
        try:
            step = np.linalg.solve(normal, gradient[..., None])[..., 0]
        except np.linalg.LinAlgError:
            step = _solve_each(normal, gradient, active)     # a singular row stops alone
        step[~active] = 0.0
        trial = p + step
        trial_residual, trial_jacobian, trial_cost = evaluate(trial)
        for _ in range(HALVINGS):
            worse = np.flatnonzero(active & ~(trial_cost <= cost))
            if not worse.size:
                break
            step[worse] *= 0.5
            trial[worse] = p[worse] + step[worse]
            value, jacobian_worse = _model(t[worse], powers[worse], trial[worse])
            jacobian_worse *= weight[worse, :, None]
            trial_residual[worse] = (x[worse] - value) * weight[worse]
            trial_jacobian[worse] = jacobian_worse
            trial_cost[worse] = np.einsum('bn,bn->b', trial_residual[worse],
                                          trial_residual[worse])
        better = active & (trial_cost <= cost)
        gain = np.where(better, cost - trial_cost, 0.0)
        p[better], residual[better], jacobian[better], cost[better] = \
            trial[better], trial_residual[better], trial_jacobian[better], trial_cost[better]
        # Converged when the pole moves by less than TOLERANCE of its magnitude, or the fit
        # no longer improves (a noise-only record), or cannot.
        moved = np.abs(step[:, 0]) + np.abs(step[:, 1])
        active &= (better & (moved > TOLERANCE * np.abs(p[:, 1]))
                   & (gain > TOLERANCE * TOLERANCE * cost))
    colour = np.ones(rows) if noise_colour is None else np.asarray(noise_colour, dtype=float)
    fit = _statistics(x, weight, t, p, jacobian, cost, counts, powers, colour)
    if parts:
        return fit, residual, _model(t, powers[..., :0], p[:, :4])[0] * weight
    return (fit, residual) if residuals else fit


def _solve_each(matrices, right, usable):
    """
    Solve ``matrices`` (B, P, P) for ``right`` (B, P) or (B, P, P), row by row.

    Where the batch's solve failed: a row whose matrix is singular (a record without an
    oscillation: its pole has no gradient) is left 0 and marked not ``usable`` (in place),
    and the other rows are solved as alone.
    """
    out = np.zeros(right.shape)
    for k in np.flatnonzero(usable):
        try:
            out[k] = np.linalg.solve(matrices[k], right[k])
        except np.linalg.LinAlgError:
            usable[k] = False
    return out


def _statistics(x, weight, t, p, jacobian, cost, counts, powers, colour):
    """Return the DampedSine of converged parameters, with their intervals."""
    sigma, omega, a, b = p.T[:4]
    size = p.shape[1]
    dof = np.maximum(counts - size, 1)
    normal = jacobian.transpose(0, 2, 1) @ jacobian
    good = np.isfinite(p).all(axis=1) & (omega > 0) & (counts >= 8)
    normal[~good] = np.eye(size)
    try:
        inverse = np.linalg.inv(normal)
    except np.linalg.LinAlgError:
        inverse = _solve_each(normal, np.broadcast_to(np.eye(size), normal.shape), good)
    covariance = (cost * colour / dof)[:, None, None] * inverse
    natural = np.hypot(sigma, omega)
    duration = t.max(axis=1)
    magnitude = np.hypot(a, b)
    decay = np.exp(np.clip(-sigma * duration, -MAX_DECAY, MAX_DECAY))
    end = magnitude * decay
    safe = np.where(natural > 0, natural, 1.0)
    safe_magnitude = np.where(magnitude > 0, magnitude, 1.0)
    zeros = np.zeros_like(sigma)
    trend = [zeros] * (size - 4)
    # Gradients for the delta method: f = |lambda| / 2 pi, zeta = sigma / |lambda|,
    # the envelope at the end sqrt(a^2 + b^2) exp(-sigma T).
    grad_f = np.stack([sigma, omega, zeros, zeros, *trend], 1) / (safe * 2 * np.pi)[:, None]
    grad_z = np.stack([omega ** 2, -sigma * omega, zeros, zeros, *trend], 1) / \
        (safe ** 3)[:, None]
    grad_a = np.stack([-duration * end, zeros, a * decay / safe_magnitude,
                       b * decay / safe_magnitude, *trend], 1)
    quantile = np.array([_quantile(int(d)) for d in dof])

    def half(gradient):
        variance = np.einsum('bi,bij,bj->b', gradient, covariance, gradient)
        return quantile * np.sqrt(np.maximum(variance, 0.0))

    # The share of the record's variance about its trend alone (the polynomial fitted by
    # itself) that the oscillation explains: a motion the trend follows explains nothing.
    detrended = least_squares_residual(x, powers * weight[..., None], weight)
    spread = np.einsum('bn,bn->b', detrended, detrended)
    r2 = np.where(spread > 0, 1.0 - cost / np.where(spread > 0, spread, 1.0), 0.0)
    fields = (natural / (2 * np.pi), sigma / safe, magnitude, end, half(grad_f), half(grad_z),
              half(grad_a), r2, duration)
    return DampedSine(*(np.where(good, v, np.nan) for v in fields))


def least_squares_residual(x, basis, weight):
    """Return rows ``x`` (B, N) less their least-squares fit on ``basis`` (B, N, P), weighted."""
    normal = np.einsum('bni,bnj->bij', basis, basis) + 1e-300 * np.eye(basis.shape[2])
    coefficients = np.linalg.solve(normal, np.einsum('bni,bn->bi', basis, x)[..., None])
    return (x - np.einsum('bni,bi->bn', basis, coefficients[..., 0])) * weight


def fit_damped_sine(x, dt, candidate, pole=None):
    """
    Fit one damped oscillation to one record ``x`` (N,) near ``candidate`` [Hz].

    Starts from ``pole`` (sigma [1/s], omega [rad/s]) if given, else from the matrix pencil's
    pole nearest the candidate (of the record less its mean), or, with none within half the
    candidate's frequency of it, from (0, 2 pi candidate). Returns a DampedSine of shape (1,).
    """
    if pole is None:
        poles = matrix_pencil(x - x.mean(), dt)
        oscillating = poles[np.isfinite(poles) & (np.abs(poles.imag) > 0)]
        target = 2 * np.pi * candidate
        pole = (0.0, target)
        if oscillating.size:
            best = oscillating[np.argmin(np.abs(np.abs(oscillating.imag) - target))]
            if abs(abs(best.imag) - target) < 0.5 * target:
                pole = (-best.real, abs(best.imag))
    return fit_damped_sines(x[None, :], np.ones((1, x.size)), dt, np.array([pole[0]]),
                            np.array([pole[1]]))
