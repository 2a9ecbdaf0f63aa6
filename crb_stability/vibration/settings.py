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
              "the joint states' stamps; vibration is published at this rate.", low=0.0,
              low_open=True, high=100.0),
    ParamSpec('vibration.window', 'float', 's', 'Window of the running estimate (spectrum and '
              'SSI-COV); it must hold 3 cycles of vibration.min_frequency.', low=0.0,
              low_open=True, high=600.0),
    ParamSpec('vibration.min_frequency', 'float', 'Hz', 'Lowest oscillation frequency looked '
              'for.', low=0.0, low_open=True, high=1e4),
    ParamSpec('vibration.max_frequency', 'float', 'Hz', 'Highest oscillation frequency looked '
              'for; the joint-state rate must give 4 samples per cycle of it.', low=0.0,
              low_open=True, high=1e4),
    ParamSpec('vibration.amplitude_warn', 'float', 'm', 'A sustained oscillation whose tip '
              'amplitude |beta| L stays above this for vibration.min_cycles cycles is WARN.',
              low=0.0, low_open=True, high=100.0),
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

#: A spectral peak this many dB above the median of the band is an oscillation (Welch, three
#: half-window segments: pure noise reaches it with a probability of about 1e-9 per update).
PEAK_PROMINENCE_DB = 10.0
#: At least this many samples per cycle of the highest frequency observed (Nyquist is 2).
MIN_SAMPLES_PER_CYCLE = 4
#: The uniform grid keeps this many samples per cycle of vibration.max_frequency (decimation).
GRID_SAMPLES_PER_CYCLE = 8
#: A window must hold this many cycles of a frequency before it is looked for.
MIN_WINDOW_CYCLES = 3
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
    window: float = 10.0
    min_frequency: float = 0.5
    max_frequency: float = 20.0
    amplitude_warn: float = 0.001
    min_cycles: float = 5.0
    command_field: str = 'position'
    command_topic: str = ''

    def __post_init__(self):
        """Check the relations no single range can express."""
        if self.min_frequency >= self.max_frequency:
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
