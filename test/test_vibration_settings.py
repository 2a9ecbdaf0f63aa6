"""
The vibration monitor's settings (vibration.settings), and the relations between them.

From parameter values, and what no single range can check, each named in its error.
"""

import dataclasses

from crb_stability.errors import ParameterError
from crb_stability.vibration.settings import VibrationSettings
import pytest


def test_every_setting_comes_from_its_parameter():
    values = {'vibration.enabled': False, 'vibration.rate_hz': 2.5, 'vibration.window': 12.0,
              'vibration.min_frequency': 0.75, 'vibration.max_frequency': 40.0,
              'vibration.amplitude_warn': 2e-4, 'vibration.min_cycles': 7.0,
              'vibration.command_field': 'effort', 'command_topic': '/cmd'}
    got = VibrationSettings.from_values(values)
    assert dataclasses.asdict(got) == {
        'enabled': False, 'rate_hz': 2.5, 'window': 12.0, 'min_frequency': 0.75,
        'max_frequency': 40.0, 'amplitude_warn': 2e-4, 'min_cycles': 7.0,
        'command_field': 'effort', 'command_topic': '/cmd'}


@pytest.mark.parametrize('low, high', [(20.0, 20.0), (25.0, 20.0), (0.9, 0.5)])
def test_the_lowest_frequency_must_lie_below_the_highest(low, high):
    with pytest.raises(ParameterError) as raised:
        VibrationSettings(min_frequency=low, max_frequency=high, window=60.0)
    assert raised.value.name == 'vibration.min_frequency'
    assert str(raised.value) == (f"invalid parameter 'vibration.min_frequency': got {low:g} "
                                 f'Hz; must be below vibration.max_frequency ({high:g} Hz)')


def test_an_automatic_top_has_no_relation_to_check():
    assert VibrationSettings(min_frequency=300.0, max_frequency=0.0, window=1.0).min_frequency \
        == 300.0
    assert VibrationSettings(min_frequency=19.9, max_frequency=20.0).max_frequency == 20.0


def test_the_window_must_hold_three_cycles_of_the_lowest_frequency():
    with pytest.raises(ParameterError) as raised:
        VibrationSettings(min_frequency=0.5, window=5.99)
    assert raised.value.name == 'vibration.window'
    assert str(raised.value) == ("invalid parameter 'vibration.window': got 5.99 s; must hold 3 "
                                 'cycles of vibration.min_frequency (0.5 Hz): at least 6 s')
    assert VibrationSettings(min_frequency=0.5, window=6.0).window == 6.0     # exactly 3
