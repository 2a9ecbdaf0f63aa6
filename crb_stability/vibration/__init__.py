"""
Vibration monitoring: each joint's oscillation frequency, damping, amplitude, cause and level.

- :mod:`.monitor`: :class:`VibrationMonitor`, estimates of every joint at a rate on the joint
  states' stamps, from its signal kept on a uniform grid (:mod:`.grid`) and cut into octaves
  (:mod:`.bands`), each read at its own rate through a decimation pyramid (:mod:`.pyramid`);
- the estimate of a band (:mod:`.estimate`): a spectral stage against the local noise floor
  (:mod:`.spectrum`), ringdown and trend fits (:mod:`.ringdown`; a batch's, and its
  ringdowns from their onsets: :mod:`.decays`), the oscillation's shape in time
  (:mod:`.shapes`), SSI-COV on running data (:mod:`.subspace`), the cause (:mod:`.cause`);
- :mod:`.identification`: the model's stiffness and damping from the ringdowns;
- :mod:`.statuses`: the estimates as diagnostic statuses, in words;
- :mod:`.settings`: ``vibration.*`` parameters and the fixed choices behind them.

How it works and what was measured: ``doc/vibration.md``. No rclpy import here.
"""

from ..lazy import exports

#: The names of each submodule (imported on first use: :mod:`crb_stability.lazy`).
_EXPORTS = {
    'assessments': ('VibrationAssessments',),
    'bands': ('Band', 'band_top', 'BandPlan'),
    'cause': ('CAUSES', 'command_component', 'resonant_gain'),
    'estimate': ('estimate_band', 'ESTIMATES', 'Estimates', 'NOTES', 'supported'),
    'grid': ('UniformSignal',),
    'identification': ('Identified', 'identify', 'RingdownEpisodes', 'ringdowns',
                       'stiffness_and_damping'),
    'monitor': ('VibrationMonitor',),
    'pyramid': ('Pyramid',),
    'ringdown': ('DampedSine', 'fit_damped_sine', 'fit_damped_sines', 'matrix_pencil'),
    'settings': ('COMMAND_FIELDS', 'VIBRATION_SPECS', 'VibrationSettings'),
    'spectrum': ('dominant_peaks', 'welch'),
    'statuses': ('message_of', 'vibration_array', 'vibration_frequencies', 'vibration_statuses'),
    'subspace': ('ssi_cov', 'ssi_cov_interval'),
}

__all__ = [
    'Band', 'BandPlan', 'CAUSES', 'COMMAND_FIELDS', 'DampedSine', 'ESTIMATES', 'Estimates',
    'Identified', 'NOTES', 'Pyramid', 'RingdownEpisodes', 'UniformSignal', 'VIBRATION_SPECS',
    'VibrationAssessments', 'VibrationMonitor', 'VibrationSettings', 'band_top',
    'command_component', 'resonant_gain', 'dominant_peaks', 'estimate_band', 'fit_damped_sine',
    'fit_damped_sines', 'identify', 'matrix_pencil', 'message_of', 'ringdowns', 'ssi_cov',
    'ssi_cov_interval', 'stiffness_and_damping', 'supported', 'vibration_array',
    'vibration_frequencies', 'vibration_statuses', 'welch',
]

__getattr__, __dir__ = exports(__name__, _EXPORTS)
