"""
The band plan: the vibration band cut into octaves, each read at a rate of its own.

One window and one spectrum for the whole band cannot serve it: a 0.5 Hz mode needs seconds
of data, a 50 Hz one a tenth of a second, and the arm's own motion fills the spectrum's low end.
So the band [``min_frequency``, top] is cut into octaves from the top down, each read from the
level of a decimation pyramid (:mod:`.pyramid`) that gives it at least
:data:`~.settings.LEVEL_SAMPLES_PER_CYCLE` samples per cycle of its highest frequency, after a
high-pass at half its lowest (what lies below, the motion, stays out of its spectrum and its
fits), with windows counted in cycles of its own lowest frequency. Every band costs about the
same samples, so the plan costs about (number of octaves) x (one band).

The top is ``max_frequency``, or with 0 (automatic) what the joint-state rate can show: a
quarter of it (:data:`~.settings.MIN_SAMPLES_PER_CYCLE`), at most
:data:`~.settings.AUTO_MAX_FREQUENCY`.
"""

import math
from typing import NamedTuple

import numpy as np
import scipy.signal

from .settings import (AUTO_MAX_FREQUENCY, DETECT_CYCLES, HIGHPASS_ORDER, LEVEL_SAMPLES_PER_CYCLE,
                       LOWPASS_CUTOFF, LOWPASS_ORDER, MIN_SAMPLES_PER_CYCLE, RUNNING_CYCLES)


class Band(NamedTuple):
    """One octave of the band: frequencies [Hz], where it is read, its windows [s]."""

    low: float            #: lowest frequency [Hz]
    high: float           #: highest frequency [Hz]
    level: int            #: the pyramid level it is read from
    rate: float           #: that level's sample rate [Hz]
    detect_s: float       #: the window of its spectral stage [s]
    run_s: float          #: the window of its running estimate (SSI-COV) [s]
    highpass: np.ndarray  #: the high-pass at low / 2 on that level (second-order sections)


#: Gains kept per plan (the whitening of each octave's spectrum, asked at every estimate).
GAIN_CACHE = 256


def band_top(settings, input_rate_hz):
    """Return the top of the band [Hz]: ``max_frequency``, or automatic (0) from the rate."""
    if settings.max_frequency > 0:
        return float(settings.max_frequency)
    return min(AUTO_MAX_FREQUENCY, input_rate_hz / MIN_SAMPLES_PER_CYCLE)


def butterworth_gain(frequency, cutoff, rate, order, highpass=False):
    """
    Return the gain of a digital Butterworth filter (bilinear transform) at ``frequency``.

    |H| = 1 / sqrt(1 + (tan(pi f / fs) / tan(pi fc / fs))^(2 order)), the reciprocal ratio
    for a high-pass; exact for ``scipy.signal.butter``'s design (tested against it).
    """
    ratio = np.tan(np.pi * np.minimum(np.asarray(frequency), 0.4999 * rate) / rate) \
        / math.tan(math.pi * cutoff / rate)
    with np.errstate(divide='ignore'):
        ratio = 1.0 / ratio if highpass else ratio
    return 1.0 / np.sqrt(1.0 + ratio ** (2 * order))


class BandPlan:
    """
    The octaves of the band for a stream of ``input_rate_hz``, and the pyramid that reads them.

    Parameters
    ----------
    settings : crb_stability.vibration.settings.VibrationSettings
    input_rate_hz : float
        The joint states' nominal rate [Hz].

    Attributes
    ----------
    top : float
        The band's top [Hz] (:func:`band_top`), at most what the rate shows (a quarter of it).
    grid_rate : float
        Level 0's rate [Hz]: the input's, divided by the largest integer that keeps
        :data:`~.settings.LEVEL_SAMPLES_PER_CYCLE` samples per cycle of ``top``.
    decimation : int
        Input samples per level-0 sample.
    antialias : ndarray or None
        The low-pass before level 0 (None: the input is not decimated).
    lowpass : ndarray
        The low-pass of each halving, level j to j + 1.
    levels : int
        Levels of the pyramid (1: level 0 only).
    bands : tuple of Band
        From the top down; empty when the rate shows nothing above ``min_frequency``.

    """

    def __init__(self, settings, input_rate_hz):
        # A band set above what the rate shows is read up to what it shows (and said: the
        # monitor's rate note).
        self.top = top = min(band_top(settings, input_rate_hz),
                             input_rate_hz / MIN_SAMPLES_PER_CYCLE)
        self.decimation = q = max(1, int(input_rate_hz // (LEVEL_SAMPLES_PER_CYCLE * top)))
        self.grid_rate = input_rate_hz / q
        # Butterworth low-passes (flat in the band, steep beyond it; LOWPASS_CUTOFF of the
        # highest frequency read from the level they feed): before level 0 only where it is
        # decimated, and before every halving.
        # (The grid holds LEVEL_SAMPLES_PER_CYCLE samples a cycle of the top at least: the
        # cutoff, LOWPASS_CUTOFF x top, is at most 0.3125 of its rate, below its Nyquist.)
        self.antialias = scipy.signal.butter(
            LOWPASS_ORDER, LOWPASS_CUTOFF * top, fs=input_rate_hz,
            output='sos') if q > 1 else None
        self.lowpass = scipy.signal.butter(LOWPASS_ORDER, LOWPASS_CUTOFF / LEVEL_SAMPLES_PER_CYCLE,
                                           output='sos')
        bands = []
        high = top
        while high > settings.min_frequency * (1 + 1e-9):
            low = max(high / 2.0, settings.min_frequency)
            level = max(0, int(math.floor(math.log2(self.grid_rate
                                                    / (LEVEL_SAMPLES_PER_CYCLE * high)))))
            rate = self.grid_rate / 2 ** level
            bands.append(Band(
                low, high, level, rate, min(settings.window, DETECT_CYCLES / low),
                min(settings.window, RUNNING_CYCLES / low),
                scipy.signal.butter(HIGHPASS_ORDER, low / 2.0, btype='highpass', fs=rate,
                                    output='sos')))
            high = low
        self.bands = tuple(bands)
        self.levels = 1 + max((b.level for b in bands), default=0)
        self._gains = {}                 # the same spectra's frequencies come every estimate

    def gain(self, k, frequency, highpass=True):
        """
        Return how band ``k``'s signal scales the input's at ``frequency`` [Hz], shape (R,).

        The anti-alias low-pass, the halvings to its level and (``highpass``) its high-pass:
        what an amplitude there is divided by to give the input's.
        """
        frequency = np.asarray(frequency)
        key = (k, highpass, frequency.shape, frequency.tobytes())
        cached = self._gains.get(key)
        if cached is not None:
            return cached
        band = self.bands[k]
        gain = (butterworth_gain(frequency, band.low / 2.0, band.rate, HIGHPASS_ORDER, True)
                if highpass else np.ones_like(frequency))
        for level in range(1, band.level + 1):
            rate = self.grid_rate / 2 ** (level - 1)
            gain = gain * butterworth_gain(frequency, LOWPASS_CUTOFF * rate / (
                2 * LEVEL_SAMPLES_PER_CYCLE), rate, LOWPASS_ORDER)
        if self.antialias is not None:
            gain = gain * butterworth_gain(frequency, LOWPASS_CUTOFF * self.top,
                                           self.grid_rate * self.decimation, LOWPASS_ORDER)
        if len(self._gains) >= GAIN_CACHE:
            self._gains.clear()
        gain = np.asarray(gain)
        gain.setflags(write=False)
        self._gains[key] = gain
        return gain
