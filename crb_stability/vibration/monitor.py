"""
Vibration monitoring of a stream: the joints' signal and command in, estimates out, in order.

:class:`VibrationMonitor` takes the samples the stability monitor uses (the deflection angle
beta, or, with the ``model`` source, the link velocity or position) and the commands, keeps
them on a uniform grid (:mod:`.grid`), and makes an estimate of every joint
(:mod:`.estimate`) each time the joint states' stamps pass a multiple of 1 / ``rate_hz``: right
after that joint state. Estimates depend on the samples alone, in order, so the live node and
the analyser of a recording make the same estimates after the same joint states.
"""

from typing import NamedTuple

import numpy as np

from .assessments import VibrationAssessments
from .estimate import empty_estimates, estimate_windows, Estimates
from .grid import UniformSignal
from .history import TimedRows
from .settings import MIN_SAMPLES_PER_CYCLE
from .statuses import message_of
from ..params import NEVER, seconds_to_ns

#: Samples kept back at most before they go onto the grid (between two estimates), and command
#: blocks before they are merged.
PENDING_SAMPLES, PENDING_BLOCKS = 256, 64
#: History kept beyond the window [s] (the grid trims amortised).
KEEP_MARGIN_S = 2.0
#: Signals the monitor may be given, and how often each is differentiated to beta's shape.
KINDS = {'deflection': 0, 'velocity': 1, 'position': 2}


class VibrationMonitor:
    """
    Every joint's dominant oscillation, estimated at a rate on the joint states' stamps.

    Parameters
    ----------
    settings : crb_stability.vibration.settings.VibrationSettings
    scale : ndarray, shape (n,)
        Tip displacement per unit of the signal [m]: the link length L for beta; for the
        ``model`` source, L I_arm / S, which turns a link acceleration into beta's tip
        displacement (eq. 10).
    kind : {'deflection', 'velocity', 'position'}
        The signal given: beta itself, or the link velocity or position, differentiated once
        or twice on the grid to the link acceleration.
    stale_ns : int
        ``stale_timeout`` [ns]: a joint without a valid sample this long before an estimate
        is STALE.
    model_frequency : ndarray, shape (n,), optional
        The model's flexible mode per joint [Hz].

    """

    def __init__(self, settings, scale, kind='deflection', stale_ns=10 ** 9,
                 model_frequency=None):
        self.settings = settings
        self.scale = np.asarray(scale, dtype=float)
        self.kind = kind
        self._derivatives = KINDS[kind]
        self.n = n = self.scale.size
        self._stale_ns = int(stale_ns)
        self._stale_s = self._stale_ns * 1e-9
        self.model_frequency = model_frequency
        self._window_ns = seconds_to_ns(settings.window)
        keep = self._window_ns + seconds_to_ns(KEEP_MARGIN_S)
        self._signal = UniformSignal(n, settings.max_frequency, keep)
        self._pending = []                 # blocks not on the grid yet (no tick in them)
        self._pending_samples = 0
        self._keep_ns = keep
        self._period_ns = max(1, seconds_to_ns(1.0 / settings.rate_hz))
        self._last_tick = None
        self._commands = TimedRows(n)
        self._pending_commands = []        # command blocks not merged yet
        self._made = []                    # VibrationAssessments not taken yet
        #: the newest estimate of every joint (VibrationAssessments, K = 1; None: none yet)
        self.latest = None

    @property
    def signal(self):
        """Return the joints' signal on the grid (UniformSignal), all samples given on it."""
        self._flush()
        return self._signal

    def _flush(self):
        """Put the pending blocks onto the grid (cut anywhere, the grid is the same)."""
        if self._pending:
            pending, self._pending, self._pending_samples = self._pending, [], 0
            parts = [np.concatenate(field) for field in zip(*pending)]
            self._signal.append(*parts)

    def reconfigure(self, scale, model_frequency):
        """Swap what needs no new history (payload, the model's mode)."""
        self.scale = np.asarray(scale, dtype=float)
        self.model_frequency = model_frequency

    def keep_signal(self):
        """From now on keep every grid point for :meth:`drain_signal` (the analyser's)."""
        if self.signal.tap is None:
            self.signal.tap = []

    def drain_signal(self):
        """
        Return the grid points made since the last call, as tip displacement [m].

        ``(times (m,) [ns], displacement (m, n))``: beta L, or for the ``model`` source the
        link acceleration turned into beta's tip displacement (each block differentiated on
        its own: a sample at a block's edge is less exact).
        """
        tap = self.signal.tap or []
        self.signal.tap = [] if self.signal.tap is not None else None
        if not tap:
            return np.zeros(0, dtype=np.int64), np.zeros((0, self.n))
        times = np.concatenate([t for t, _ in tap])
        values = np.concatenate([v for _, v in tap])
        if self._derivatives and values.shape[0] > 1:
            dt = self.signal.dt_ns * 1e-9
            for _ in range(self._derivatives):
                values = np.gradient(values, dt, axis=0)
        return times, values * self.scale

    def rate_note(self):
        """Return what is wrong with the joint-state rate for the band, in words, or None."""
        rate = self.signal.input_rate_hz
        if rate is None:
            return None
        wanted = self.settings.max_frequency
        if self.model_frequency is not None and np.isfinite(self.model_frequency).any():
            wanted = max(wanted, float(np.nanmax(self.model_frequency)))
        if rate >= MIN_SAMPLES_PER_CYCLE * wanted:
            return None
        return (f'joint-state rate {rate:.3g} Hz too low for vibration up to {wanted:.3g} Hz '
                f'(needs {MIN_SAMPLES_PER_CYCLE * wanted:.3g} Hz: {MIN_SAMPLES_PER_CYCLE} '
                'samples per cycle; lower vibration.max_frequency or raise the rate)')

    def add_commands(self, stamps_ns, values):
        """Keep commands (k,) stamps [ns] and (k, n) values, NaN where a joint is absent."""
        if stamps_ns.size:
            # Kept back until an estimate reads them (or many wait): one merge, not one a block.
            self._pending_commands.append((stamps_ns, values))
            if len(self._pending_commands) >= PENDING_BLOCKS:
                self._merge_commands()

    def _merge_commands(self):
        """Add the pending commands to those kept, in stamp order, and forget the old ones."""
        if not self._pending_commands:
            return
        stamps_ns, values = (np.concatenate(field) for field in zip(*self._pending_commands))
        self._pending_commands = []
        commands = self._commands
        if np.any(np.diff(stamps_ns) < 0) or (len(commands)
                                              and stamps_ns[0] < commands.times[-1]):
            # Out of order (another publisher, a replay): sort what is kept once.
            stamps = np.concatenate([commands.times, stamps_ns])
            order = np.argsort(stamps, kind='stable')
            commands.replace(stamps[order],
                             np.concatenate([commands.values, values])[order])
        else:
            commands.append(stamps_ns, values)
        commands.forget_before(commands.times[-1] - self._keep_ns)

    def add(self, stamps_ns, signal, restart, ready_ns=None):
        """
        Add samples (k,) stamps [ns], (k, n) signal, (k,) restart flags, in use order.

        ``ready_ns`` (k,): when each was used [ns] (the estimates' ``now_ns``; default: the
        stamps).

        An estimate is made after each sample whose stamp is in another 1 / ``rate_hz`` tick
        than the one before it; all the estimates a block makes are computed together.
        """
        k = stamps_ns.size
        if not k:
            return
        ticks = stamps_ns // self._period_ns
        if self._last_tick is not None and np.all(ticks == self._last_tick):
            # No estimate due: keep the block; the grid takes blocks in hundreds (its cost is
            # per call: that was most of the monitor's per joint state at 1 kHz).
            self._pending.append((stamps_ns, signal, restart))
            self._pending_samples += k
            if self._pending_samples >= PENDING_SAMPLES:
                self._flush()
            return
        self._flush()
        previous = np.concatenate([[ticks[0] if self._last_tick is None else self._last_tick],
                                   ticks[:-1]])
        triggers = np.flatnonzero(ticks != previous)
        self._last_tick = int(ticks[-1])
        begin = 0
        snapshots = []
        for row in triggers.tolist():
            self._signal.append(stamps_ns[begin:row + 1], signal[begin:row + 1],
                                restart[begin:row + 1])
            begin = row + 1
            snapshot = self._snapshot(int(stamps_ns[row]))
            if snapshot is not None:
                snapshots.append(snapshot + (int(stamps_ns[row] if ready_ns is None
                                                 else ready_ns[row]),))
        if begin < k:
            self._signal.append(stamps_ns[begin:], signal[begin:], restart[begin:])
        if snapshots:
            self._made.append(self._estimate(snapshots))

    def take(self):
        """Return the estimates made since the last call (VibrationAssessments)."""
        made, self._made = self._made, []
        return VibrationAssessments.concat(made, self.n)

    def _snapshot(self, stamp_ns):
        """Return what an estimate after the joint state of ``stamp_ns`` reads, or None."""
        signal = self._signal
        if signal.dt_ns is None:
            return None                        # the rate is not known yet: nothing to read
        times, values, starts = signal.window(self._window_ns)
        dt = signal.dt_ns * 1e-9
        for _ in range(self._derivatives):
            values = np.gradient(values, dt, axis=0) if values.shape[0] > 1 else \
                np.zeros_like(values)
        if self._derivatives:
            # Differences across a joint's restart are not its motion: skip two samples.
            starts = np.minimum(starts + 2 * self._derivatives, times.size)
        newest = signal.newest_valid_ns
        age = np.where(newest == NEVER, np.inf, (stamp_ns - newest) * 1e-9)
        return stamp_ns, dt, values, times.size - starts, age, self._command_on(times)

    def _estimate(self, snapshots):
        """Estimate every joint at every snapshot: one batch of K n windows."""
        n = self.n
        size = max(s[2].shape[0] for s in snapshots)
        rows = len(snapshots) * n
        windows = np.zeros((rows, size))
        lengths = np.zeros(rows, dtype=np.intp)
        command = None if snapshots[0][5] is None else np.full((rows, size), np.nan)
        ages = np.zeros(rows)
        dts = {s[1] for s in snapshots}
        parts = []
        for dt in sorted(dts):
            chosen = [i for i, s in enumerate(snapshots) if s[1] == dt]
            index = np.concatenate([np.arange(i * n, (i + 1) * n) for i in chosen])
            for i in chosen:
                _, _, values, valid, age, joint_command, _ = snapshots[i]
                rows_i = slice(i * n, (i + 1) * n)
                windows[rows_i, size - values.shape[0]:] = values.T
                lengths[rows_i] = valid
                ages[rows_i] = age
                if command is not None:
                    command[rows_i, size - values.shape[0]:] = joint_command.T
            model = None if self.model_frequency is None else np.tile(self.model_frequency,
                                                                      len(chosen))
            # One sample spacing (the usual case): the windows as they are, not a copy.
            every = len(chosen) == len(snapshots)
            estimates = estimate_windows(
                windows if every else windows[index], lengths[index], dt, self.settings,
                np.tile(self.scale, len(chosen)), model,
                command if command is None or every else command[index])
            parts.append((index, estimates))
        out = empty_estimates(rows, 'no oscillation')
        for index, estimates in parts:
            for field, value in zip(out, estimates):
                field[index] = value
        stale = ages > self._stale_s
        for field, value in zip(out, empty_estimates(int(stale.sum()), 'stale')):
            field[stale] = value
        rate = self.signal.rate_hz
        model = (np.full(n, np.nan) if self.model_frequency is None
                 else np.asarray(self.model_frequency))
        messages = [message_of(_row(out, ages, r), self.settings, rate, model[r % n])
                    for r in range(rows)]
        assessments = VibrationAssessments.of(out, ages, messages, [s[0] for s in snapshots],
                                              [s[6] for s in snapshots])
        self.latest = VibrationAssessments(*(field[-1:] for field in assessments))
        return assessments

    def _command_on(self, times):
        """Return the commands at the grid ``times`` (N, n), NaN for a joint without; or None."""
        if not self.settings.command_topic:
            return None
        out = np.full((times.size, self.n), np.nan)
        self._merge_commands()
        stamps, values = self._commands.times, self._commands.values
        if not times.size or not stamps.size:
            return out
        for j in range(self.n):
            have = np.isfinite(values[:, j])
            # Commands must reach the window's end (a topic that stopped is no command).
            if have.sum() >= 2 and times[-1] - stamps[have][-1] <= self._stale_ns:
                out[:, j] = np.interp(times, stamps[have], values[have, j])
        return out


def _row(estimates, ages, r):
    """Return row ``r`` of Estimates (with its age) as a namedtuple, for its message."""
    return _EstimateRow(*(field[r] for field in estimates), ages[r])


_EstimateRow = NamedTuple('_EstimateRow', [(name, object) for name in Estimates._fields]
                          + [('age', float)])
