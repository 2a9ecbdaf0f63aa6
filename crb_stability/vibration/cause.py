"""
The cause of an oscillation: the command, the mechanics, or not known.

The command carries an oscillation when two things hold at its frequency f:

- **coherence**: the magnitude-squared coherence |sum X_b U_b*|^2 / (sum |X_b|^2 sum |U_b|^2)
  of the signal's and the command's Fourier coefficients at f over consecutive blocks of the
  estimate's own record (each block :data:`BLOCK_CYCLES` cycles or more where the record holds
  three such blocks, a third of it otherwise, :data:`MIN_BLOCK_CYCLES` at least;
  Hann-tapered, its linear trend removed: a move's ramp is not a component at f) is at least
  :data:`~.settings.COMMAND_COHERENCE`;
- **amplitude**: the command's component at f could produce the oscillation measured: the
  tip amplitude is at most :data:`RESPONSE_MARGIN` times the command's amplitude there times
  the largest response from command to tip at f (the model's, or a stated bound: see
  :mod:`.monitor`). A line in the command far too small to drive what is measured (a
  quantised ramp's) is coherent by chance, not the cause.

A command that does not move at f (the stop after which a ringdown rings) has no component
there: coherence 0.
"""

import numpy as np

from .settings import COMMAND_COHERENCE, MODEL_TOLERANCE

CAUSES = ('none', 'mechanical', 'command', 'unknown')
#: Cycles of a coherence block where the record holds three such blocks (more where it is long;
#: a longer block resolves f better: 2 cycles resolve it to about f / 2). A shorter record (a
#: ringdown's, which must not reach back to the stop that excited it) is cut into three blocks
#: of a third of it, down to :data:`MIN_BLOCK_CYCLES`.
BLOCK_CYCLES = 2
#: Cycles of a coherence block at least (a shorter record: NaN). Over blocks of 1.2 cycles a
#: signal that is the command through a gain and a lag is coherent by 0.87 at worst (phases,
#: 100-500 Hz; 0.86 at 1.1 cycles, 0.50 at 0.6), its amplitude read within 8 %: the taper's
#: leakage from -f, which differs from block to block, grows as the block shortens.
MIN_BLOCK_CYCLES = 1.2
#: Blocks a long record is cut into: a noise command's coherence over K blocks exceeds 0.5
#: with a probability of 0.5^(K - 1) (0.8 % at 8; at 3 blocks it was 25 %).
COHERENCE_BLOCKS = 8
#: The measured amplitude may exceed the command's times the response by this factor (the
#: response is a model's, or a bound).
RESPONSE_MARGIN = 2.0
#: The damping ratio below which :func:`resonant_gain` takes this one (an estimate's may be
#: near 0 or NaN): a bound of 50.
BOUND_DAMPING = 0.01


def resonant_gain(damping_ratio):
    """
    Return Q = 1 / (2 zeta), the largest gain of a mode of ``damping_ratio`` (R,) to its input.

    A second-order mode driven at its natural frequency amplifies its input's motion by Q; no
    frequency does more. Without a model, a position command of amplitude u moves the tip by
    at most Q u L. ``damping_ratio`` below :data:`BOUND_DAMPING` (or NaN) is taken as it.
    """
    ratio = np.asarray(damping_ratio)
    return 1.0 / (2.0 * np.where(ratio > BOUND_DAMPING, ratio, BOUND_DAMPING))


def command_component(signal, command, fs, frequency):
    """
    Return ``(coherence, signal_amplitude, command_amplitude)`` at ``frequency`` [Hz].

    Over :data:`COHERENCE_BLOCKS` blocks of ``signal`` and ``command`` (N,), each
    :data:`BLOCK_CYCLES` cycles at least, or three blocks of a third of a shorter record
    (blocks under :data:`MIN_BLOCK_CYCLES` cycles or 4 samples: NaN). Amplitudes are
    of the component at the frequency, in each signal's unit (the Hann taper's gain divided
    out). Coherence 0 when the command has no component there.
    """
    period = fs / frequency
    size = max(min(int(BLOCK_CYCLES * period), signal.size // 3),
               signal.size // COHERENCE_BLOCKS)
    if size < max(4, MIN_BLOCK_CYCLES * period):
        return np.nan, np.nan, np.nan
    blocks = signal.size // size
    span = blocks * size
    taper = np.hanning(size)
    t = np.arange(size) / fs
    phasor = taper * np.exp(-2j * np.pi * frequency * t)
    ramp = np.linspace(-1.0, 1.0, size)

    def coefficients(x):
        x = x[x.size - span:].reshape(blocks, size)
        x = x - x.mean(axis=1, keepdims=True)
        slope = (x @ ramp) / (ramp @ ramp)
        return (x - slope[:, None] * ramp) @ phasor

    sx, su = coefficients(signal), coefficients(command)
    gain = taper.sum() / 2.0                 # a unit sine's coefficient through the taper
    amplitude_x = float(np.sqrt(np.mean(np.abs(sx) ** 2))) / gain
    amplitude_u = float(np.sqrt(np.mean(np.abs(su) ** 2))) / gain
    power_x, power_u = float(np.sum(np.abs(sx) ** 2)), float(np.sum(np.abs(su) ** 2))
    scale = float(np.sum(np.asarray(command) ** 2))
    if power_u <= 1e-24 * max(scale, 1e-300) or power_x == 0.0:
        return 0.0, amplitude_x, amplitude_u
    return (float(np.abs(np.sum(sx * su.conj())) ** 2 / (power_x * power_u)), amplitude_x,
            amplitude_u)


def cause_of(frequency, coherence, plausible, model_frequency):
    """
    Return the cause of an oscillation at ``frequency`` [Hz].

    ``coherence`` with the command there (None or NaN: no command to compare with),
    ``plausible`` whether the command's component could produce the amplitude measured
    (None: no bound is known, and a coherent command is then no proof either way), and
    ``model_frequency`` [Hz], the model's mode (None: no model).
    """
    if coherence is None or not np.isfinite(coherence):
        return 'unknown'
    if coherence >= COMMAND_COHERENCE:
        return 'command' if plausible else 'unknown' if plausible is None else \
            _mechanical(frequency, model_frequency)
    return _mechanical(frequency, model_frequency)


def _mechanical(frequency, model_frequency):
    if model_frequency is not None and np.isfinite(model_frequency) and \
            abs(frequency - model_frequency) > MODEL_TOLERANCE * model_frequency:
        return 'unknown'
    return 'mechanical'


def row_causes(x, fs, fitted, frequency, ratio, judged, tip_per_unit, model_frequency, command,
               response):
    """
    Return the cause of each row (R,): an index into :data:`CAUSES` (0 where not ``fitted``).

    ``x`` (R, N): the signal the fits read, ``command`` (R, N) or None, each row judged on its
    last ``judged`` samples; ``frequency`` [Hz] and ``ratio`` the estimate's, ``tip_per_unit``
    the tip displacement [m] per unit of ``x`` at the frequency, ``model_frequency`` [Hz]
    (NaN: no model). ``response(frequency, ratio)`` (R,): the largest tip amplitude per unit of
    command [m] (None: no bound). A command with a NaN in the record is none.
    """
    rows, length = x.shape
    cause = np.zeros(rows, dtype=np.int8)
    bound = None if response is None else response(frequency, ratio)
    for k in np.flatnonzero(fitted):
        coherence = plausible = None
        start = length - judged[k]
        if command is not None and np.all(np.isfinite(command[k, start:])):
            coherence, signal_amplitude, command_amplitude = command_component(
                x[k, start:], command[k, start:], fs, frequency[k])
            if bound is not None and np.isfinite(bound[k]):
                tip = signal_amplitude * tip_per_unit[k]
                plausible = bool(tip <= RESPONSE_MARGIN * bound[k] * command_amplitude)
        cause[k] = CAUSES.index(cause_of(frequency[k], coherence, plausible, model_frequency[k]))
    return cause
