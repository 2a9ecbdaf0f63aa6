"""
Streams shaped like a real arm's, with known truth: the tests' and benchmarks' vibration inputs.

Plain numpy, written apart from the package (nothing here calls the code it is used to check):

- :func:`point_to_point`: minimum-jerk moves between random targets with rests between them,
  the link angle and its exact acceleration;
- :class:`Mode`: ringdowns (an impulse response, at any instant: the end of a move or mid-move),
  growth, a sustained oscillation or random excitation of one flexible mode, as tip deflection;
- :func:`stamps`: joint-state stamps at a rate, with jitter and dropped messages;
- :func:`arm_signal`: what the vibration monitor is given for a deflection source, from the
  rigid motion's inertial deflection (eq. 10, -I alpha / S), gravity's sag, the modes and noise.

Units: s, rad, m (tip = beta L), Hz.
"""

from typing import NamedTuple

import numpy as np
import scipy.signal


def point_to_point(rng, t, move_s=(2.0, 4.0), rest_s=(0.5, 1.5), reach_rad=0.6, start_s=0.0):
    """
    Return the link angle q (N,) [rad], its acceleration (N,) [rad/s^2] and the moves.

    Minimum-jerk moves of ``move_s`` seconds (uniform) to targets within ``reach_rad`` of 0,
    each followed by a rest of ``rest_s`` seconds; at rest before ``start_s``. ``moves`` is a
    list of (start, end) [s].
    """
    q, alpha = np.zeros(t.size), np.zeros(t.size)
    moves = []
    now, here = start_s + rng.uniform(*rest_s), 0.0
    while now < t[-1]:
        duration = rng.uniform(*move_s)
        target = rng.uniform(-reach_rad, reach_rad)
        s = np.clip((t - now) / duration, 0.0, 1.0)
        inside = (t >= now) & (t <= now + duration)
        delta = target - here
        q = np.where(t >= now, here + delta * (10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5), q)
        alpha = np.where(inside, delta / duration ** 2 * (60 * s - 180 * s ** 2 + 120 * s ** 3),
                         alpha)
        moves.append((now, now + duration))
        here = target
        now += duration + rng.uniform(*rest_s)
    return q, alpha, moves


def _mean_rate(t):
    """
    Return the mean sample rate [Hz] of times ``t`` [s].

    A response is computed per sample at this rate: on jittered stamps, the first interval
    alone (2 % jitter) put a mode 5 % away from its stated frequency.
    """
    return (t.size - 1) / (t[-1] - t[0])


class Mode(NamedTuple):
    """One flexible mode: natural frequency [Hz] and damping ratio (negative: growing)."""

    frequency: float
    damping_ratio: float

    def impulse(self, t, onset, amplitude):
        """
        Return a ringdown from ``onset`` [s]: its first peak about ``amplitude``.

        The response to an impulse (a stop, a bump): sin(omega_d t) exp(-sigma t), scaled so
        that its envelope at the onset is ``amplitude``; 0 before the onset.
        """
        w = 2 * np.pi * self.frequency
        zeta = self.damping_ratio
        tau = np.maximum(t - onset, 0.0)
        wave = amplitude * np.exp(-zeta * w * tau) * np.sin(w * np.sqrt(1 - zeta ** 2) * tau)
        return np.where(t >= onset, wave, 0.0)

    def sine(self, t, amplitude, phase=0.0, wander=0.0, wander_s=20.0):
        """Return a sustained oscillation at the natural frequency, its envelope wandering."""
        envelope = amplitude * (1.0 + wander * np.sin(2 * np.pi * t / wander_s))
        return envelope * np.sin(2 * np.pi * self.frequency * t + phase)

    def _poles(self, fs, damping_ratio):
        """Return the denominator of the mode's response per sample at ``fs`` [Hz]."""
        r = np.exp(-damping_ratio * 2 * np.pi * self.frequency / fs)
        theta = 2 * np.pi * self.frequency * np.sqrt(1 - damping_ratio ** 2) / fs
        return [1.0, -2 * r * np.cos(theta), r * r]

    def response(self, t, forcing):
        """Return the mode's response to ``forcing`` (N,), one value per sample of ``t`` [s]."""
        return scipy.signal.lfilter([1.0], self._poles(_mean_rate(t), self.damping_ratio),
                                    forcing)

    def random(self, rng, t, rms):
        """Return the mode's response to white forcing, scaled to ``rms`` (stationary)."""
        fs = _mean_rate(t)
        settle = int(20 * fs / (self.damping_ratio * 2 * np.pi * self.frequency)) + 1
        y = self.response(t, rng.normal(size=settle + t.size))[settle:]
        return y * rms / y.std()

    def turning(self, rng, t, rms, onset, damping_after):
        """
        Return the mode's response to white forcing, its damping ratio changed at ``onset``.

        From ``onset`` [s] on, ``damping_after`` (below 0: it turns unstable), the state
        carried across; scaled to ``rms`` before the onset.
        """
        fs = _mean_rate(t)
        settle = int(20 * fs / (self.damping_ratio * 2 * np.pi * self.frequency)) + 1
        forcing = rng.normal(size=settle + t.size)
        split = settle + int(np.searchsorted(t, onset))
        before = scipy.signal.lfilter([1.0], self._poles(fs, self.damping_ratio),
                                      forcing[:split])
        after_poles = self._poles(fs, damping_after)
        state = scipy.signal.lfiltic([1.0], after_poles, before[::-1][:2])
        after = scipy.signal.lfilter([1.0], after_poles, forcing[split:], zi=state)[0]
        y = np.concatenate([before, after])[settle:]
        return y * rms / y[:split - settle].std()


def feed(monitor, ns, x, step=20, command=None):
    """
    Feed a VibrationMonitor in blocks of ``step``; return what it estimated.

    Stamps ``ns`` (N,) [ns], signal ``x`` (N, n), and commands (N, n) with their states if
    given, as a node gets them.
    """
    for a in range(0, ns.size, step):
        b = min(a + step, ns.size)
        if command is not None:
            monitor.add_commands(ns[a:b], command[a:b])
        monitor.add(ns[a:b], x[a:b], np.zeros(b - a, dtype=bool))
    return monitor.take()


def stamps(rng, seconds, rate_hz, jitter=0.02, drop_every=0, drop=0, start_s=1_800_000_000.0):
    """
    Return joint-state stamps [ns] (int64) and their times [s] from the first.

    ``jitter``: Gaussian, as a share of the period. ``drop`` messages are missing every
    ``drop_every`` (0: none).
    """
    period = 1.0 / rate_hz
    k = np.arange(int(round(seconds * rate_hz)))
    t = k * period + rng.normal(0.0, jitter * period, k.size)
    t[0] = 0.0
    t = np.maximum.accumulate(t + 1e-9 * np.arange(k.size))
    if drop_every and drop:
        keep = (k % drop_every) >= drop
        keep[:drop_every] = True
        t = t[keep]
    ns = np.round((start_s + t) * 1e9).astype(np.int64)
    return ns, (ns - ns[0]) * 1e-9


class ArmSignal(NamedTuple):
    """What a stream carries, per sample (N,): the monitor's inputs and their truth."""

    position: np.ndarray      #: link angle [rad]
    velocity: np.ndarray      #: link speed [rad/s] (NaN: the driver has none)
    effort: np.ndarray        #: joint torque S beta [N m]
    motor: np.ndarray         #: motor-side angle [rad] (dual encoders)
    deflection: np.ndarray    #: beta [rad]: the inertial deflection, gravity and the modes


def arm_signal(t, q, alpha, oscillation, stiffness, inertia, noise_rad, rng, gravity_rad=0.0,
               model_noise_rad=1e-6):
    """
    Return an :class:`ArmSignal`: the rigid motion's deflection plus ``oscillation`` (beta).

    beta = -I alpha / S (eq. 10, the inertial deflection of the motion) + gravity's sag
    (``gravity_rad`` cos q) + ``oscillation`` [rad] + white noise of ``noise_rad``. The link
    angle carries the oscillation too, so that the ``model`` source sees it: a flexible mode
    moves the link by its deflection (eq. 10 at the mode: the link's acceleration is -S / I
    beta, and omega^2 = S / I there), so the link angle is q + the oscillation.
    """
    beta = -inertia * alpha / stiffness + gravity_rad * np.cos(q) + oscillation
    position = q + oscillation + rng.normal(0.0, model_noise_rad, t.size)
    velocity = np.gradient(position, t)
    measured = beta + rng.normal(0.0, noise_rad, t.size)
    return ArmSignal(position, velocity, stiffness * measured, position - measured, measured)


class StruckArm(NamedTuple):
    """A moving arm's monitor input and its ringdowns' truth (:func:`struck_while_moving`)."""

    stamps_ns: np.ndarray     #: (N,) int64
    signal: np.ndarray        #: (N, joints): beta (deflection sources) or the link angle (model)
    kind: str                 #: the VibrationMonitor's kind: 'deflection' or 'position'
    scale: np.ndarray         #: (joints,) tip per unit of beta's shape [m]
    onsets: list              #: per joint, the ringdowns' onsets [s] from the first stamp


def struck_while_moving(rng, rate_hz, source, mode, seconds=40.0, joints=3, amplitude=1e-3):
    """
    Return a :class:`StruckArm`: point-to-point moves, each ending in a ringdown or struck.

    Half the moves ring down at their end, half are struck mid-move (uniform). A deflection
    source (torque sensor, dual encoder) carries the move's inertial deflection, as large as
    the ringdowns (``amplitude``), and white noise 20 dB below the ringdown's RMS at onset;
    the model source sees the link angle with 1 urad of encoder noise. Link length 1 m.
    """
    ns, t = stamps(rng, seconds, rate_hz)
    f = mode.frequency
    signal, onsets = [], []
    for _ in range(joints):
        q, alpha, moves = point_to_point(rng, t)
        starts = [b if rng.random() < 0.5 else rng.uniform(a, b) for a, b in moves]
        starts = [o for o in starts if o + 6 / f < t[-1]]
        ringing = sum(mode.impulse(t, o, amplitude) for o in starts)
        if source == 'model':
            signal.append(q + ringing + rng.normal(0, 1e-6, t.size))
        else:
            inertial = -amplitude / np.abs(alpha).max() * alpha
            signal.append(inertial + ringing
                          + rng.normal(0, amplitude / np.sqrt(2) / 10, t.size))
        onsets.append(starts)
    # The model source's tip per unit of link acceleration: 1 / omega^2 at the mode (eq. 10).
    scale = np.full(joints, 1.0 / (2 * np.pi * f) ** 2 if source == 'model' else 1.0)
    return StruckArm(ns, np.array(signal).T, 'position' if source == 'model' else 'deflection',
                     scale, onsets)
