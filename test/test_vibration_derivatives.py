"""
The fits' samples at a velocity or position source (vibration.derivatives), measured.

Central differences against a quadratic's exact derivative; the gains against the amplitude
of sampled sines after differences, fitted by least squares; the noise's colour in closed
form (a white noise's density times sin(omega dt)^2 per difference, over its mean 1/2 or 3/8).
"""

from crb_stability.vibration.derivatives import _noise_colour, differentiated, fit_gains
import numpy as np
import pytest

FS = 200.0


def unit(frequency):
    return np.ones_like(np.asarray(frequency, dtype=float))


def amplitude(x, f, t):
    """Return the least-squares amplitude of a sine of ``f`` [Hz] in ``x`` at times ``t``."""
    basis = np.stack([np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t)], axis=1)
    return float(np.hypot(*np.linalg.lstsq(basis, x, rcond=None)[0]))


@pytest.mark.parametrize('power', [0, 1, 2])
def test_central_differences_give_a_quadratics_derivatives_and_drop_two_samples_each(power):
    dt = 0.01
    t = np.arange(50) * dt
    level = np.stack([3.0 * t ** 2 - t + 2.0, -t ** 2])
    values, lengths = differentiated(level, [50, 3], dt, power)
    exact = [level, np.stack([6.0 * t - 1.0, -2.0 * t]), np.stack([6.0 + 0 * t, -2.0 + 0 * t])]
    np.testing.assert_allclose(values, exact[power][:, power:50 - power], atol=1e-9)
    np.testing.assert_array_equal(lengths, [[50, 3], [48, 1], [46, 0]][power])


def level_gain(f):
    return 0.5 + np.asarray(f) / 100.0


def band_gain(f):
    return 1.0 / (1.0 + np.asarray(f) / 30.0)


@pytest.mark.parametrize('power', [1, 2])
@pytest.mark.parametrize('f', [3.0, 12.0, 40.0, 70.0])
def test_the_gains_are_the_sampled_sines_own_after_the_differences(power, f):
    # beta's shape sin(omega t); the source its power-th integral, through the filters to the
    # level (level_gain) and to the band (band_gain); the fits read the level differenced.
    dt = 1 / FS
    t = np.arange(400) * dt
    omega = 2 * np.pi * f
    source = (-np.cos(omega * t) / omega if power == 1 else -np.sin(omega * t) / omega ** 2)
    fitted = differentiated(level_gain(f) * source[None, :], [t.size], dt, power)[0][0]
    band = band_gain(f) * source
    gains = fit_gains(band_gain, level_gain, dt, power)
    fit_amplitude = amplitude(fitted, f, t[power:t.size - power])
    assert gains.tip_gain(np.array([f]))[0] == pytest.approx(fit_amplitude, rel=1e-9)
    assert gains.band_per_fit(np.array([f]))[0] == pytest.approx(
        amplitude(band, f, t) / fit_amplitude, rel=1e-9)
    assert gains.noise_colour(np.array([f]))[0] == pytest.approx(
        _noise_colour(np.array([f]), level_gain, dt, power)[0], rel=1e-12)


def test_without_derivatives_the_gains_are_the_filters():
    gains = fit_gains(band_gain, level_gain, 1 / FS, 0)
    f = np.array([2.0, 20.0, 90.0])
    np.testing.assert_allclose(gains.tip_gain(f), level_gain(f), rtol=1e-12)
    np.testing.assert_allclose(gains.band_per_fit(f), band_gain(f) / level_gain(f), rtol=1e-12)


@pytest.mark.parametrize('f', [1.0, 7.5, 25.0, 49.0, 80.0])
def test_the_noise_colour_is_that_of_white_noise_through_central_differences(f):
    # A central difference's gain is sin(omega dt) / dt; white noise's density over [0, fs/2]
    # then has the mean of sin^2 (1/2) or sin^4 (3/8): the colour is their ratio.
    dt = 1 / FS
    s = np.sin(2 * np.pi * f * dt)
    frequency = np.array([f])
    assert _noise_colour(frequency, unit, dt, 0) == pytest.approx([1.0], rel=1e-12)
    assert _noise_colour(frequency, unit, dt, 1) == pytest.approx([s ** 2 / 0.5], rel=1e-12)
    assert _noise_colour(frequency, unit, dt, 2) == pytest.approx([s ** 4 / 0.375], rel=1e-12)


def test_the_noise_colour_weighs_the_filters_gain_over_the_whole_spectrum():
    # A filter passing [0, fs/4] only (gain 1 there, 0 above): the mean density is half.
    dt = 1 / FS

    def half_band(f):
        return (np.asarray(f) <= FS / 4).astype(float)
    colour = _noise_colour(np.array([10.0, 30.0, 60.0]), half_band, dt, 0)
    np.testing.assert_allclose(colour, [2.0, 2.0, 0.0], rtol=1e-12)

    def slope(f):
        return np.asarray(f, dtype=float) / FS
    # The mean of (f / fs)^2 on the 64 mid-points of [0, fs/2]: ((k + 1/2) / 128)^2.
    mean = np.mean(((np.arange(64) + 0.5) / 128) ** 2)
    colour = _noise_colour(np.array([20.0, 50.0]), slope, dt, 0)
    np.testing.assert_allclose(colour, [(0.1 ** 2) / mean, (0.25 ** 2) / mean], rtol=1e-12)
