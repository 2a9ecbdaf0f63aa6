"""Built-in armature voltage profiles of the simulator, vectorised over joints."""

import numpy as np


def voltage_profile(kind, time, amplitude, voltage_max, frequency, chirp_end_frequency,
                    chirp_duration, step_time):
    """
    Armature voltage of every joint at ``time``.

    Parameters
    ----------
    kind : {'constant', 'step', 'sine', 'chirp', 'stop_and_go'}
        ``constant``: ``amplitude``. ``step``: 0 before ``step_time``, ``amplitude`` from then.
        ``sine``: ``amplitude * sin(2 pi frequency t)``. ``chirp``: a sine whose frequency rises
        linearly from ``frequency`` to ``chirp_end_frequency`` over ``chirp_duration``, then
        starts again. ``stop_and_go``: moves and stops, so that the flexible mode rings down
        after each stop: per period 1 / ``frequency``, ``amplitude`` for the first quarter, 0
        for the second, ``-amplitude`` for the third (back again), 0 for the fourth.
    time : float
        Time since the profile started [s].
    amplitude : array_like, shape (n,)
        Amplitude per joint [V].
    voltage_max : float
        Va [V]; the result is clamped to ``[-voltage_max, voltage_max]``.
    frequency, chirp_end_frequency : float
        [Hz].
    chirp_duration, step_time : float
        [s].

    Returns
    -------
    ndarray, shape (n,)
        Voltage [V].

    """
    amplitude = np.asarray(amplitude)
    if kind == 'constant':
        shape = 1.0
    elif kind == 'step':
        shape = 1.0 if time >= step_time else 0.0
    elif kind == 'sine':
        shape = np.sin(2.0 * np.pi * frequency * time)
    elif kind == 'chirp':
        tau = np.fmod(time, chirp_duration)
        sweep = (chirp_end_frequency - frequency) / chirp_duration
        shape = np.sin(2.0 * np.pi * (frequency * tau + 0.5 * sweep * tau * tau))
    elif kind == 'stop_and_go':
        quarter = int(np.floor(4.0 * frequency * time)) % 4
        shape = (1.0, 0.0, -1.0, 0.0)[quarter]
    else:
        raise ValueError(f'unknown voltage profile {kind!r}; expected constant, step, sine, '
                         'chirp or stop_and_go')
    return np.clip(amplitude * shape, -voltage_max, voltage_max)
