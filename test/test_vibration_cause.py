"""
The cause of an oscillation (vibration.cause), on signals whose relation is known.

A command and a signal that are the same sine up to a gain and a phase (coherence 1 by
Cauchy-Schwarz), independent noises (coherence 1 / K over K blocks, in the mean), commands
that do not move at the frequency, and the decision table of the cause.
"""

from crb_stability.vibration import cause
from crb_stability.vibration.cause import (cause_of, CAUSES, command_component, resonant_gain,
                                           row_causes)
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


def test_a_short_record_is_cut_into_three_blocks_of_two_cycles():
    size = int(cause.BLOCK_CYCLES * FS / F)            # 40 samples
    assert size == 40
    x, u = wave(3 * size, 2.0, 0.4), wave(3 * size)
    coherence, amplitude_x, _ = command_component(x, u, FS, F)
    assert coherence == pytest.approx(1.0, abs=1e-12)
    # Over 2 cycles the ramp removed and the taper's leakage from -f read 5 % high.
    assert amplitude_x == pytest.approx(2.0, rel=0.1)
    # One sample more: still three blocks of 40 (the 121st left out), the same coefficients.
    longer = command_component(wave(3 * size + 1, 2.0, 0.4), wave(3 * size + 1), FS, F)
    assert longer[0] == pytest.approx(1.0, abs=1e-12)


def test_a_record_shorter_than_three_blocks_of_two_cycles_is_cut_into_three():
    # A ringdown's 5 cycles (100 samples): three blocks of 33, a command at f is coherent
    # (but for the taper's leakage from -f, which differs from block to block of 1.65
    # cycles), a command that stands still has no component there.
    x = wave(100, 2.0, 0.4)
    assert command_component(x, wave(100), FS, F)[0] == pytest.approx(1.0, abs=1e-3)
    assert command_component(x, np.full(100, 0.7), FS, F)[0] == 0.0
    # Its amplitude over 33 samples, 1.65 cycles, with the taper's gain divided out: what the
    # coefficients of x and of 2 x say, in proportion.
    one, two = (command_component(a * x, wave(100), FS, F)[1] for a in (1.0, 2.0))
    assert two == pytest.approx(2 * one, rel=1e-12) and one == pytest.approx(2.0, rel=0.3)


def test_blocks_of_fewer_than_one_point_two_cycles_give_nothing():
    # 1.2 cycles of 20 samples: blocks of 24 samples, a record of 72 (or 74: three of 24).
    assert cause.MIN_BLOCK_CYCLES == 1.2
    for samples in (72, 74):
        coherence = command_component(wave(samples, 2.0, 0.4), wave(samples), FS, F)[0]
        assert coherence > 0.87                             # the worst of the phases
    assert np.isnan(command_component(wave(71), wave(71), FS, F)).all()     # blocks of 23


def test_blocks_of_fewer_than_four_samples_give_nothing():
    # 150 Hz at 200 Hz: a period of 1.33 samples (1.2 cycles: 1.6 samples); 24 samples make
    # blocks of 3.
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


# ---- the causes of a batch of rows ---------------------------------------------------------


def rows_of(x, command, fitted=(True,), judged=None, model=np.nan, response=None,
            per_unit=1.0):
    """Return the row causes' names of one or more rows of x (R, N) at F."""
    x = np.atleast_2d(x)
    rows = x.shape[0]
    judged = np.full(rows, x.shape[1]) if judged is None else np.asarray(judged)
    got = row_causes(x, FS, np.asarray(fitted), np.full(rows, F), np.full(rows, 0.02), judged,
                     np.full(rows, per_unit), np.full(rows, model), command, response)
    return [CAUSES[c] for c in got]


def test_rows_not_fitted_have_no_cause_and_without_a_command_it_is_unknown():
    x = wave(400, 2.0)[None, :]
    assert rows_of(np.repeat(x, 2, axis=0), None, fitted=(False, True)) == ['none', 'unknown']


def test_a_coherent_command_is_the_cause_only_where_it_could_produce_the_amplitude():
    # Tip 2 m per unit of x x 2 = 4 m; the command's component 1: its response bound R. The
    # command is the cause where 4 <= RESPONSE_MARGIN R.
    x, u = wave(400, 2.0, 0.5)[None, :], wave(400)[None, :]
    assert cause.RESPONSE_MARGIN == 2.0
    for bound, expected in ((2.0 * 1.01, 'command'), (2.0 * 0.99, 'mechanical'),
                            (np.nan, 'unknown')):
        got = rows_of(x, u, per_unit=2.0,
                      response=lambda f, ratio, b=bound: np.full(f.size, b))
        assert got == [expected]
    assert rows_of(x, u) == ['unknown']                   # no response: no bound either way


def test_the_response_is_asked_at_the_rows_frequency_and_damping_ratio():
    seen = []

    def response(frequency, ratio):
        seen.append((frequency.tolist(), ratio.tolist()))
        return np.full(frequency.size, 10.0)

    rows_of(wave(400, 2.0)[None, :], wave(400)[None, :], response=response)
    assert seen == [([F], [0.02])]


def test_a_command_with_a_gap_in_the_judged_record_is_no_command():
    u = wave(400)
    u[300] = np.nan
    x = wave(400, 2.0)[None, :]
    assert rows_of(x, u[None, :]) == ['unknown']
    # Judged on the last 80 samples only, the gap is before them: a command, coherent.
    bound = (lambda f, ratio: np.full(f.size, 10.0))
    assert rows_of(x, u[None, :], judged=[80], response=bound) == ['command']


def test_only_the_judged_record_is_compared():
    # The command moves at F for the first 300 samples, then stands still: judged on the
    # last 100 it has no component there (a ringdown after its stop).
    u = np.concatenate([wave(300), np.zeros(100)])[None, :]
    x = wave(400, 2.0)[None, :]
    bound = (lambda f, ratio: np.full(f.size, 10.0))
    assert rows_of(x, u, judged=[400], response=bound) == ['command']
    assert rows_of(x, u, judged=[100], response=bound) == ['mechanical']
    # And against the model's mode: 'mechanical' only near it.
    assert rows_of(x, u, judged=[100], response=bound, model=2 * F) == ['unknown']
