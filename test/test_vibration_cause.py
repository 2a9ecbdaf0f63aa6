"""
The cause of an oscillation (vibration.cause), on signals whose relation is known.

A command and a signal that are the same sine up to a gain and a phase (coherence 1 by
Cauchy-Schwarz), independent noises (coherence 1 / K over K blocks, in the mean), commands
that do not move at the frequency, and the decision table of the cause.
"""

from crb_stability.vibration import cause
from crb_stability.vibration.cause import cause_of, command_component, resonant_gain
from crb_stability.vibration.settings import COMMAND_COHERENCE, MODEL_TOLERANCE
import numpy as np
import pytest

FS, F = 200.0, 10.0
#: A numpy warning is an error here: none may reach the user.
pytestmark = pytest.mark.filterwarnings('error')


def wave(samples, amplitude=1.0, phase=0.0, f=F):
    """Return amplitude sin(2 pi f t + phase) over ``samples`` samples at FS."""
    return amplitude * np.sin(2 * np.pi * f * np.arange(samples) / FS + phase)


def test_the_resonant_gain_is_one_over_twice_the_damping_ratio_bounded_at_fifty():
    got = resonant_gain(np.array([0.05, 0.25, 0.0101, 0.01, 0.002, -0.1, np.nan]))
    assert got == pytest.approx([10.0, 2.0, 1 / 0.0202, 50.0, 50.0, 50.0, 50.0])
    assert resonant_gain(0.1) == pytest.approx(5.0)


def test_a_signal_that_is_the_command_through_a_gain_and_a_lag_is_fully_coherent():
    command = wave(2000)
    coherence, amplitude_x, amplitude_u = command_component(wave(2000, 3.0, 0.7), command,
                                                            FS, F)
    assert coherence == pytest.approx(1.0, abs=1e-12)
    # Each block holds 250 samples, 12.5 cycles: the Hann taper's leakage from -f is small.
    assert amplitude_x == pytest.approx(3.0, rel=1e-3)
    assert amplitude_u == pytest.approx(1.0, rel=1e-3)


def test_an_offset_and_a_ramp_are_no_component_at_the_frequency():
    # A move's ramp under the oscillation, removed block by block with its mean.
    t = np.arange(2000) / FS
    x = wave(2000, 3.0, 0.7) + 5.0 + 2.0 * t
    coherence, amplitude_x, _ = command_component(x, wave(2000), FS, F)
    assert coherence == pytest.approx(1.0, abs=1e-9)
    assert amplitude_x == pytest.approx(3.0, rel=2e-3)


def test_independent_noises_are_coherent_by_one_over_the_blocks_in_the_mean():
    # Magnitude-squared coherence of independent Gaussian signals over K blocks: a Beta(1,
    # K - 1), mean 1 / K (1 / 8 = 0.125; 1 / 7 = 0.143, 1 / 9 = 0.111).
    rng = np.random.default_rng(1)
    got = [command_component(rng.normal(size=2000), rng.normal(size=2000), FS, F)[0]
           for _ in range(1500)]
    assert np.mean(got) == pytest.approx(1 / cause.COHERENCE_BLOCKS, abs=0.008)
    assert cause.COHERENCE_BLOCKS == 8


def test_a_short_record_is_cut_into_three_blocks_of_two_cycles_and_no_fewer():
    size = int(cause.BLOCK_CYCLES * FS / F)            # 40 samples
    assert size == 40
    x, u = wave(3 * size, 2.0, 0.4), wave(3 * size)
    coherence, amplitude_x, _ = command_component(x, u, FS, F)
    assert coherence == pytest.approx(1.0, abs=1e-12)
    # Over 2 cycles the ramp removed and the taper's leakage from -f read 5 % high.
    assert amplitude_x == pytest.approx(2.0, rel=0.1)
    assert np.isnan(command_component(x[1:], u[1:], FS, F)).all()


def test_blocks_of_fewer_than_four_samples_give_nothing():
    # 150 Hz at 200 Hz: a period of 1.33 samples; 24 samples make blocks of 3.
    x = wave(24, f=150.0)
    assert np.isnan(command_component(x, x, FS, 150.0)).all()
    x = wave(32, f=150.0)                                # blocks of 4
    assert np.isfinite(command_component(x, x, FS, 150.0)[0])


@pytest.mark.parametrize('command', ['stopped', 'constant', 'ramp', 'falling'])
def test_a_command_that_does_not_move_at_the_frequency_has_coherence_zero(command):
    t = np.arange(2000) / FS
    u = {'stopped': np.zeros(t.size), 'constant': np.full(t.size, 0.7),
         'ramp': 0.3 * t - 1.0, 'falling': -0.3 * t - 1.0}[command]
    # (The falling ramp's detrended blocks keep rounding residues of 1e-16: no component,
    # against the command's energy, which is positive whatever its sign.)
    coherence, amplitude_x, amplitude_u = command_component(wave(2000, 3.0), u, FS, F)
    assert coherence == 0.0
    assert amplitude_x == pytest.approx(3.0, rel=1e-3)
    assert amplitude_u < 1e-12


def test_a_tiny_command_is_compared_as_a_large_one():
    # The threshold of "no component" is relative to the command's own energy.
    coherence, _, amplitude_u = command_component(wave(2000, 3.0, 0.7), wave(2000, 1e-20),
                                                  FS, F)
    assert coherence == pytest.approx(1.0, abs=1e-9)
    assert amplitude_u == pytest.approx(1e-20, rel=1e-3)


def test_a_silent_signal_is_coherent_with_nothing():
    coherence, amplitude_x, amplitude_u = command_component(np.zeros(2000), wave(2000), FS, F)
    assert (coherence, amplitude_x) == (0.0, 0.0)
    assert amplitude_u == pytest.approx(1.0, rel=1e-3)


@pytest.mark.parametrize('coherence, plausible, model, expected', [
    (None, True, None, 'unknown'),                       # no command to compare with
    (np.nan, True, 10.0, 'unknown'),
    (0.9, True, None, 'command'),
    (COMMAND_COHERENCE, True, 10.0, 'command'),          # at the limit
    (np.nextafter(COMMAND_COHERENCE, 0.0), True, 10.0, 'mechanical'),
    (0.9, None, 10.0, 'unknown'),                        # coherent, no bound: no proof
    (0.9, False, 10.0, 'mechanical'),                    # coherent by chance: too small
    (0.9, False, 20.0, 'unknown'),                       # ... and far from the model's mode
    (0.1, None, None, 'mechanical'),
    (0.1, None, np.nan, 'mechanical'),
    (0.1, None, 5.0, 'unknown'),
])
def test_the_cause_of_an_oscillation_at_ten_hertz(coherence, plausible, model, expected):
    assert cause_of(10.0, coherence, plausible, model) == expected


def test_mechanical_is_within_the_model_tolerance_of_its_mode_and_no_further():
    model = 20.0
    edge = model * (1 + MODEL_TOLERANCE)                 # 26.0, exactly in floating point
    assert edge - model == MODEL_TOLERANCE * model
    assert cause_of(edge, 0.0, None, model) == 'mechanical'
    assert cause_of(np.nextafter(edge, 30.0), 0.0, None, model) == 'unknown'
    assert cause_of(model * (1 - MODEL_TOLERANCE), 0.0, None, model) == 'mechanical'
    assert cause_of(np.nextafter(model * (1 - MODEL_TOLERANCE), 0.0), 0.0, None,
                    model) == 'unknown'
