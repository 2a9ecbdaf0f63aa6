"""
What the fits read where the source is a velocity or a position: derivatives, and their gains.

A source whose signal is the first or second integral of beta's shape (``power`` 1, 2: a
velocity; a position whose acceleration is the shape) is fitted on its level differentiated
as often, by central differences only: a one-sided difference at the newest sample has
another gain and phase (it biased the damping ratio by +15 % at 12 Hz, zeta 0.02). A central
difference multiplies a sine of angular frequency omega by ``sin(omega dt) / dt`` (for the
derivative's ``omega``: by ``sin(omega dt) / (omega dt)``) and white noise's density by
``sin(omega dt)^2 / dt^2``. :func:`fit_gains` divides those out.
"""

from typing import Callable, NamedTuple

import numpy as np

#: Frequencies the noise's mean spectral density on the fits' samples is taken over.
COLOUR_POINTS = 64


def differentiated(level, lengths, dt, power):
    """
    Return ``level`` (R, N) differentiated ``power`` times, and each row's valid samples.

    Each central difference drops a sample at either end: ``(R, N - 2 power)``, and
    ``lengths - 2 power`` (at least 0). A difference at a row's first valid sample reads the
    zeros before it; it is not among the valid ones.
    """
    values, lengths = level, np.asarray(lengths)
    for _ in range(power):
        values = (values[:, 2:] - values[:, :-2]) / (2.0 * dt)
        lengths = np.maximum(lengths - 2, 0)
    return values, lengths


class FitGains(NamedTuple):
    """A band's gains per frequency [Hz] (each a callable of an array, shape kept)."""

    tip_gain: Callable          #: the fitted signal per unit of the source's beta shape
    band_per_fit: Callable      #: the band's signal per unit of the fitted one
    noise_colour: Callable      #: white input noise's density on the fitted samples / its mean


def fit_gains(gain, level_gain, dt, power):
    """
    Return a band's :class:`FitGains`, ``dt`` [s] apart.

    ``gain`` and ``level_gain``: its filters' gains to its signal and to its level, which the
    fits differentiate ``power`` times.
    """
    def tip_gain(frequency):
        omega_dt = 2 * np.pi * frequency * dt
        return level_gain(frequency) * (np.sin(omega_dt) / omega_dt) ** power

    def band_per_fit(frequency):
        return gain(frequency) / level_gain(frequency) / (
            np.sin(2 * np.pi * frequency * dt) / dt) ** power

    def noise_colour(frequency):
        return _noise_colour(frequency, level_gain, dt, power)
    return FitGains(tip_gain, band_per_fit, noise_colour)


def _noise_colour(frequency, level_gain, dt, power):
    """
    Return the noise's colour on the fits' samples at ``frequency`` [Hz] (R,).

    White input noise through the filters (``level_gain``) and ``power`` central differences:
    its spectral density at the frequency over its mean on [0, fs / 2], which is what the fits'
    residuals measure.
    """
    def fit_power(f):
        return (level_gain(f) * np.sin(2 * np.pi * f * dt) ** power) ** 2
    grid = (np.arange(COLOUR_POINTS) + 0.5) * (0.5 / dt / COLOUR_POINTS)
    return fit_power(frequency) / np.mean(fit_power(grid))
