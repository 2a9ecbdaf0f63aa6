"""
The acceleration estimate's frequency response: its gain and phase against the true one.

``python -m bench.bench_acceleration``. monitor_node's acceleration is the first derivative of
a local polynomial fit of the link velocity (``estimation_polyorder`` 2) over
``estimation_window``, evaluated at the window's newest sample
(:class:`crb_stability.monitor.LocalPolynomial`). On a velocity sine of f Hz sampled at the
rate, the estimate is G(f) times the true acceleration: |G| its gain, arg G its phase
[degrees, + = leads]. Fitted over 200 windows ending at random phases; the same for
``numpy.polyfit`` window by window (the reference, same run): the two must agree.
"""

import sys

from crb_stability.monitor import LocalPolynomial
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


def _package(window_s):
    fit = LocalPolynomial(int(window_s * 1e9), 2, 1)

    def estimate(t, v):
        stamps = np.round(t * 1e9).astype(np.int64)
        return float(fit.evaluate(stamps, v[:, None], [0], [t.size - 1])[0, 0])
    return estimate


def _polyfit(t, v):
    coefficients = np.polyfit(t - t[-1], v, 2)
    return float(coefficients[-2])                 # the slope at the newest sample


def main(argv=None):
    rng = np.random.default_rng(0)
    rows = []
    for rate, window_s in ((1000.0, 0.1), (1000.0, 0.05), (1000.0, 0.02), (100.0, 0.1)):
        package = _package(window_s)
        for f in FREQUENCIES:
            if f * 4 > rate:
                continue
            g = _response(package, f, rate, window_s, rng)
            ref = _response(_polyfit, f, rate, window_s, np.random.default_rng(1))
            rows.append([f'{rate:g} Hz, window {window_s:g} s', f, abs(g),
                         np.degrees(np.angle(g)), abs(g - ref)])
    report('acceleration_response', 'Acceleration estimate: gain and phase against the true '
           'acceleration (velocity given, polyorder 2)',
           ['joint states, estimation_window', 'f [Hz]', 'gain', 'phase [deg]',
            '|G - G(numpy.polyfit)|'], rows)
    return 0


if __name__ == '__main__':
    sys.exit(main())
