"""
The acceleration estimate's frequency response: its gain and phase against the true one.

``python -m bench.bench_acceleration``. monitor_node's acceleration is the first derivative of
a local polynomial fit of the link velocity (degree ``estimation_polyorder``) over
``estimation_window``, evaluated at the window's newest sample
(:class:`crb_stability.monitor.LocalPolynomial`). On a velocity sine of f Hz sampled at the
rate, the estimate is G(f) times the true acceleration: |G| its gain, arg G its phase
[degrees, + = leads]. Fitted over 200 windows ending at random phases; the same for
``numpy.polyfit`` window by window (the reference, same run): the two must agree. The
frequencies include ``true_up_to_hz`` (gain within 5 %, phase within 10 deg up to it), and the
last column is the noise gain: the estimate's standard deviation per unit of white velocity
noise [1/s] (the norm of the fit's weights), the price of a flatter band.
"""

import sys

from crb_stability.monitor import LocalPolynomial, true_up_to_hz
import numpy as np

from .common import report

FREQUENCIES = (1.0, 2.0, 5.0, 10.0, 20.0)


def _response(estimate, f, rate, window_s, rng):
    """Return the complex gain of ``estimate(t, v)`` (derivative at t[-1]) at f Hz."""
    w = 2 * np.pi * f
    true, got = [], []
    for _ in range(200):
        end = rng.uniform(0.0, 1.0 / f)
        t = end - np.arange(int(round(window_s * rate)), -1, -1) / rate
        got.append(estimate(t, np.sin(w * t)))
        true.append(1j * w * np.exp(1j * w * end))   # v = Im(e^{iwt}): dv/dt = Im(i w e^{iwt})
    # got = Im(G true) = G_r Im(true) + G_i Re(true): least squares for (G_r, G_i).
    true = np.array(true)
    basis = np.stack([true.imag, true.real], axis=1)
    (real, imag), *_ = np.linalg.lstsq(basis, np.array(got), rcond=None)
    return complex(real, imag)


def _package(window_s, polyorder):
    fit = LocalPolynomial(int(window_s * 1e9), polyorder, 1)

    def estimate(t, v):
        stamps = np.round(t * 1e9).astype(np.int64)
        return float(fit.evaluate(stamps, v[:, None], [0], [t.size - 1])[0, 0])
    return estimate


def _polyfit(polyorder):
    def estimate(t, v):
        coefficients = np.polyfit(t - t[-1], v, polyorder)
        return float(coefficients[-2])             # the slope at the newest sample
    return estimate


def _noise_gain(window_s, polyorder, rate):
    """Return the estimate's standard deviation per unit of white velocity noise [1/s]."""
    t = -np.arange(int(round(window_s * rate)), -1, -1) / rate
    weights = np.linalg.pinv(t[:, None] ** np.arange(polyorder + 1))[1]
    return float(np.linalg.norm(weights))


#: (rate [Hz], estimation_window [s], estimation_polyorder): the default first, then shorter
#: windows, config/stiff_arm.yaml's design (true at its 10-10.9 Hz modes), a slow stream.
DESIGNS = ((1000.0, 0.1, 2), (1000.0, 0.05, 2), (1000.0, 0.02, 2), (1000.0, 0.05, 4),
           (250.0, 0.05, 4), (100.0, 0.1, 2))


def main(argv=None):
    rng = np.random.default_rng(0)
    rows = []
    for rate, window_s, polyorder in DESIGNS:
        package = _package(window_s, polyorder)
        top = true_up_to_hz(window_s, polyorder, 1)
        noise = _noise_gain(window_s, polyorder, rate)
        for f in sorted(set(FREQUENCIES) | {top}):
            if f * 4 > rate:
                continue
            g = _response(package, f, rate, window_s, rng)
            ref = _response(_polyfit(polyorder), f, rate, window_s, np.random.default_rng(1))
            rows.append([f'{rate:g} Hz, {window_s:g} s, degree {polyorder}',
                         f'{f:.3g}' + (' (true up to)' if f == top else ''), abs(g),
                         np.degrees(np.angle(g)), abs(g - ref), noise])
    report('acceleration_response', 'Acceleration estimate: gain and phase against the true '
           'acceleration (velocity given)',
           ['joint states, estimation_window, estimation_polyorder', 'f [Hz]', 'gain',
            'phase [deg]', '|G - G(numpy.polyfit)|', 'noise gain [1/s]'], rows)
    return 0


if __name__ == '__main__':
    sys.exit(main())
