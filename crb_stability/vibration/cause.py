"""
The cause of an oscillation: the command, the mechanics, or not known.

The command carries an oscillation when command and signal are coherent at its frequency:
the magnitude-squared coherence |sum X_k U_k*|^2 / (sum |X_k|^2 sum |U_k|^2) of their Fourier
coefficients at that frequency over consecutive one-cycle blocks of the estimate's own record
(Welch's estimate with rectangular windows, at one frequency). A command that does not move
there (the stop after which a ringdown rings) has no coefficient: coherence 0.
"""

import numpy as np

from .settings import COMMAND_COHERENCE, MODEL_TOLERANCE

CAUSES = ('none', 'mechanical', 'command', 'unknown')


def coherence_at(signal, command, fs, frequency):
    """
    Return the coherence of ``signal`` and ``command`` (N,) at ``frequency`` [Hz], in [0, 1].

    Over one-cycle blocks (at least 3; fewer: NaN); 0 when the command has no component there.
    """
    period = int(round(fs / frequency))
    blocks = signal.size // period if period >= 2 else 0
    if blocks < 3:
        return np.nan
    size = blocks * period
    t = np.arange(size) / fs
    phasor = np.exp(-2j * np.pi * frequency * t).reshape(blocks, period)
    x = (signal[-size:] - signal[-size:].mean()).reshape(blocks, period)
    u = (command[-size:] - command[-size:].mean()).reshape(blocks, period)
    sx, su = (x * phasor).sum(axis=1), (u * phasor).sum(axis=1)
    power_u = float(np.sum(np.abs(su) ** 2))
    scale = float(np.sum(u ** 2))
    if power_u <= 1e-12 * max(scale, 1e-300) or scale == 0.0:
        return 0.0
    power_x = float(np.sum(np.abs(sx) ** 2))
    if power_x == 0.0:
        return 0.0
    return float(np.abs(np.sum(sx * su.conj())) ** 2 / (power_x * power_u))


def cause_of(frequency, coherence, model_frequency):
    """
    Return the cause of an oscillation at ``frequency`` [Hz].

    ``coherence`` with the command there (None: no command to compare with), and
    ``model_frequency`` [Hz], the model's mode (None: no model).
    """
    if coherence is None or not np.isfinite(coherence):
        return 'unknown'
    if coherence >= COMMAND_COHERENCE:
        return 'command'
    if model_frequency is not None and np.isfinite(model_frequency) and \
            abs(frequency - model_frequency) > MODEL_TOLERANCE * model_frequency:
        return 'unknown'
    return 'mechanical'
