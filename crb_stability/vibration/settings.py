"""
The vibration monitor's parameters, its settings, and the fixed choices behind them.

Every parameter is in ``doc/parameters.md``; why each constant below has its value is in
``doc/vibration.md``, next to the measurement that chose it.
"""

from dataclasses import dataclass

from ..errors import ParameterError
from ..params import ParamSpec

#: The command's fields that a command topic's JointState may carry the command in.
COMMAND_FIELDS = ('position', 'velocity', 'effort')

VIBRATION_SPECS = (
    ParamSpec('vibration.enabled', 'bool', '', "Estimate each joint's dominant oscillation "
              '(frequency, damping, amplitude, cause) and publish it on vibration.'),
    ParamSpec('vibration.rate_hz', 'float', 'Hz', 'How often the oscillation is estimated, on '
              "the joint states' stamps; vibration is published at this rate.", low=1e-3,
              high=100.0),
    ParamSpec('vibration.window', 'float', 's', 'The longest window a band reads (each octave '
              'of the band reads 16 cycles of its lowest frequency for its spectrum and 200 for '
              'its running estimate, at most this); it must hold 3 cycles of '
              'vibration.min_frequency.', low=1e-3, high=600.0),
    ParamSpec('vibration.min_frequency', 'float', 'Hz', 'Lowest oscillation frequency looked '
              'for.', low=1e-3, high=1e4),
    ParamSpec('vibration.max_frequency', 'float', 'Hz', 'Highest oscillation frequency looked '
              'for; 0: what the joint-state rate can show (a quarter of it, at most 100 Hz). A '
              'value set: the joint-state rate must give 4 samples per cycle of it.', low=0.0,
              high=1e4, nonzero_low=1e-3),
    ParamSpec('vibration.amplitude_warn', 'float', 'm', 'A sustained oscillation whose tip '
              'amplitude |beta| L stays above this for vibration.min_cycles cycles is WARN.',
              low=1e-9, high=100.0),
    ParamSpec('vibration.min_cycles', 'float', '', 'Cycles a sustained oscillation must last '
              'to be WARN, and the length of the recent fit that tells sustained, decaying and '
              'growing apart.', low=3.0, high=1000.0),
    ParamSpec('vibration.command_field', 'string', '', 'The field of the command_topic '
              'JointState that carries the command.', choices=COMMAND_FIELDS),
    ParamSpec('command_topic', 'string', '', 'JointState topic of the command (desired '
              'positions, as drivers and trajectory controllers publish them; sim_node: '
              'applied_voltages); empty: none, and the cause of an oscillation is unknown.',
              read_only=True),
)

#: At least this many samples per cycle of the highest frequency observed (Nyquist is 2); the
#: automatic band (max_frequency 0) reaches a quarter of the joint-state rate.
MIN_SAMPLES_PER_CYCLE = 4
#: The automatic band's top at most [Hz]: a 1 kHz stream could show 250 Hz, but arms' modes
#: and ripples of interest lie below 100 Hz, and each octave more costs as much as one band
#: (measured: bench/bench_vibration.py, cost).
AUTO_MAX_FREQUENCY = 100.0
#: Each band is read at this many samples per cycle of its highest frequency at least (where
#: the input allows): the pyramid level it is read from.
LEVEL_SAMPLES_PER_CYCLE = 8
#: The pyramid's low-passes (Butterworth, this order) cut at this multiple of the highest
#: frequency read from the level they feed: flat in the band (gain 1 - 1e-5 at its top),
#: -100 dB where the halving would fold content into it.
LOWPASS_ORDER, LOWPASS_CUTOFF = 6, 2.5
#: Each band's high-pass (Butterworth, this order) at half its lowest frequency: the arm's
#: motion below it, and gravity's sag, stay out of its spectrum and fits.
HIGHPASS_ORDER = 4
#: A band's spectral window, in cycles of its lowest frequency (three half-overlapping Hann
#: segments of 8 cycles: a resolution of an eighth of it).
DETECT_CYCLES = 16
#: A band's running window (SSI-COV) at most, in cycles of its lowest frequency.
RUNNING_CYCLES = 200
#: A frequency is looked for once the data hold this many cycles of it.
MIN_WINDOW_CYCLES = 3
#: A hole in a joint's samples (a gap, missing samples) shorter than this share of a band's
#: shortest period is bridged by linear interpolation there (an error of at most 1 - cos(pi/8),
#: 8 %, within it); longer, that band's window starts again after it.
BRIDGE_FRACTION = 0.125
#: A spectral peak is a candidate when pure noise would reach it with this probability per
#: frequency bin, against the local noise floor (the running median of the spectrum around it,
#: whitened by the band's own filters): about 1e-4 per estimate over every band's bins.
PEAK_FALSE_ALARM = 1e-6
#: The running median that gives a bin's noise floor spans this many bins either side.
FLOOR_BINS = 6
#: Decaying means the recent fit's envelope falls by this share at least over its cycles
#: (and significantly): an amplitude that wanders by a few % is not a decay.
DECAY_MIN_FALL = 0.1
#: Coherence between command and signal at the frequency above which the command carries it.
COMMAND_COHERENCE = 0.5
#: A mechanical oscillation is within this fraction of the model's mode, where there is one.
MODEL_TOLERANCE = 0.3
#: A growing oscillation's fit must explain this share of the variance (noise does not).
GROWTH_MIN_R2 = 0.5


@dataclass(frozen=True)
class VibrationSettings:
    """The vibration monitor's settings (see VIBRATION_SPECS); times in s, frequencies in Hz."""

    enabled: bool = True
    rate_hz: float = 10.0
    window: float = 30.0
    min_frequency: float = 0.5
    max_frequency: float = 0.0
    amplitude_warn: float = 0.001
    min_cycles: float = 5.0
    command_field: str = 'position'
    command_topic: str = ''

    def __post_init__(self):
        """Check the relations no single range can express."""
        if 0 < self.max_frequency <= self.min_frequency:
            raise ParameterError('vibration.min_frequency', f'got {self.min_frequency:g} Hz; '
                                 'must be below vibration.max_frequency '
                                 f'({self.max_frequency:g} Hz)')
        if self.window * self.min_frequency < MIN_WINDOW_CYCLES:
            raise ParameterError('vibration.window', f'got {self.window:g} s; must hold '
                                 f'{MIN_WINDOW_CYCLES} cycles of vibration.min_frequency '
                                 f'({self.min_frequency:g} Hz): at least '
                                 f'{MIN_WINDOW_CYCLES / self.min_frequency:g} s')

    @classmethod
    def from_values(cls, values):
        """Take the settings from validated parameter values."""
        return cls(enabled=values['vibration.enabled'], rate_hz=values['vibration.rate_hz'],
                   window=values['vibration.window'],
                   min_frequency=values['vibration.min_frequency'],
                   max_frequency=values['vibration.max_frequency'],
                   amplitude_warn=values['vibration.amplitude_warn'],
                   min_cycles=values['vibration.min_cycles'],
                   command_field=values['vibration.command_field'],
                   command_topic=values['command_topic'])
