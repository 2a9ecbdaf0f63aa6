"""
Vibration monitoring of a stream: the joints' signal and command in, estimates out, in order.

:class:`VibrationMonitor` takes the samples the stability monitor uses (the deflection angle
beta, or, with the ``model`` source, the link velocity or position), keeps them on a uniform
grid and its band pyramid (:mod:`.grid`, :mod:`.pyramid`), and makes an estimate of every
joint each time the joint states' stamps pass a multiple of 1 / ``rate_hz``: right after that
joint state. Each octave of the band is estimated on its own signal and window
(:func:`~.estimate.estimate_band`), and each joint's dominant oscillation is the most severe of
its bands' (ERROR, WARN, OK), the largest at the tip among equals. Estimates depend on the
samples alone, in order, so the live node and the analyser of a recording make the same
estimates after the same joint states.
"""

from typing import NamedTuple

import numpy as np

from .assessments import VibrationAssessments
from .detect import BandWindows, candidates_of_bands
from .estimate import empty_estimates, estimate_band, Estimates, NOTES, put
from .grid import UniformSignal
from .history import TimedRows
from .settings import BRIDGE_FRACTION, MIN_SAMPLES_PER_CYCLE
from .spectrum import EDGE_OVERLAP
from .statuses import message_of
from ..params import NEVER, seconds_to_ns
from ..serde import ERROR, STALE, WARN

#: Samples kept back at most before they go onto the grid (between two estimates), and command
#: blocks before they are merged.
PENDING_SAMPLES, PENDING_BLOCKS = 256, 64
#: Commands kept beyond the longest band window [s].
KEEP_MARGIN_S = 2.0
#: Signals the monitor may be given, and how many integrals of beta's shape each is.
KINDS = {'deflection': 0, 'velocity': 1, 'position': 2}


class VibrationMonitor:
    """
    Every joint's dominant oscillation, estimated at a rate on the joint states' stamps.

    Parameters
    ----------
    settings : crb_stability.vibration.settings.VibrationSettings
    scale : ndarray, shape (n,)
        Tip displacement per unit of beta's shape [m]: the link length L for beta; for the
        ``model`` source, L I_arm / S, which turns a link acceleration into beta's tip
        displacement (eq. 10).
    kind : {'deflection', 'velocity', 'position'}
        Beta, or the link velocity or position, whose derivative (the link acceleration) has
        beta's shape: detected as given (no noise made to rise with frequency), fitted on
        central differences (their gain divided out).
    stale_ns : int
        ``stale_timeout`` [ns]: a joint without a valid sample this long before an estimate
        is STALE.
    model_frequency : ndarray, shape (n,), optional
        The model's flexible mode per joint [Hz].
    response : callable, optional
        ``response(frequency, damping_ratio, joints)`` (R,): the largest tip amplitude [m] a
        unit of command can produce (NaN: unknown; without it a coherent command: ``unknown``).

    """

    def __init__(self, settings, scale, kind='deflection', stale_ns=10 ** 9,
                 model_frequency=None, response=None):
        self.settings = settings
        self.scale = np.asarray(scale, dtype=float)
        self.kind = kind                   # the feed picks the joint states' field by it
        self._power = KINDS[kind]
        self.n = n = self.scale.size
        self._stale_ns = int(stale_ns)
        self._stale_s = self._stale_ns * 1e-9
        self.model_frequency = model_frequency
        self.response = response
        bridge = min(BRIDGE_FRACTION / (2 * settings.min_frequency), self._stale_s)
        self._signal = UniformSignal(n, settings, seconds_to_ns(bridge))
        self._pending = []                 # blocks not on the grid yet (no tick in them)
        self._pending_samples = 0
        self._keep_ns = seconds_to_ns(settings.window + KEEP_MARGIN_S)
        self._period_ns = max(1, seconds_to_ns(1.0 / settings.rate_hz))
        self._last_tick = None
        self._commands = TimedRows(n)
        self._pending_commands = []        # command blocks not merged yet
        self._made = []                    # VibrationAssessments not taken yet
        #: the newest estimate of every joint (VibrationAssessments, K = 1; None: none yet)
        self.latest = None
        #: per joint, the strongest line seen above the band so far [Hz] (NaN: none)
        self.above_band = np.full(n, np.nan)

    @property
    def signal(self):
        """Return the joints' signal on the grid (UniformSignal), all samples given on it."""
        self._flush()
        return self._signal

    @property
    def top(self):
        """Return the band's top [Hz] in force (None before the input rate is known)."""
        plan = self.signal.plan
        return None if plan is None else plan.top

    def _flush(self):
        """Put the pending blocks onto the grid (cut anywhere, the grid is the same)."""
        if self._pending:
            pending, self._pending, self._pending_samples = self._pending, [], 0
            parts = [np.concatenate(field) for field in zip(*pending)]
            self._signal.append(*parts)

    def reconfigure(self, scale, model_frequency, response=None):
        """Swap what needs no new history (payload, the model's mode, the response)."""
        self.scale = np.asarray(scale, dtype=float)
        self.model_frequency = model_frequency
        self.response = response

    def keep_signal(self):
        """From now on keep every grid point for :meth:`drain_signal` (the analyser's)."""
        if self.signal.tap is None:
            self.signal.tap = []

    def drain_signal(self):
        """
        Return the level-0 points made since the last call, as tip displacement [m].

        ``(times (m,) [ns], displacement (m, n))``: beta L, or for the ``model`` source the
        link acceleration (each block differentiated on its own: a sample at a block's edge is
        less exact; for the figure) turned into beta's tip displacement.
        """
        tap = self.signal.tap or []
        self.signal.tap = [] if self.signal.tap is not None else None
        if not tap:
            return np.zeros(0, dtype=np.int64), np.zeros((0, self.n))
        times = np.concatenate([t for t, _ in tap])
        values = np.concatenate([v for _, v in tap])
        if self._power:
            dt = self.signal.dt_ns * 1e-9
            for _ in range(self._power):
                # One point alone has no derivative.
                values = (np.gradient(values, dt, axis=0) if values.shape[0] > 1
                          else np.full_like(values, np.nan))
        return times, values * self.scale

    def _wanted(self):
        """Return the highest frequency the rate must show [Hz]: a band set, a model's mode."""
        wanted = self.settings.max_frequency
        if self.model_frequency is not None and np.isfinite(self.model_frequency).any():
            wanted = max(wanted, float(np.nanmax(self.model_frequency)))
        return wanted

    def rate_note(self):
        """Return what is wrong with the joint-state rate for the band, in words, or None."""
        rate = self.signal.input_rate_hz
        if rate is None:
            return None
        wanted = self._wanted()
        if rate >= MIN_SAMPLES_PER_CYCLE * wanted:
            return None
        return (f'joint-state rate {rate:.3g} Hz too low for vibration up to {wanted:.3g} Hz '
                f'(needs {MIN_SAMPLES_PER_CYCLE * wanted:.3g} Hz: {MIN_SAMPLES_PER_CYCLE} '
                'samples per cycle; lower vibration.max_frequency or raise the rate)')

    def above_note(self, joint_names):
        """Return where a line above the band was seen, in words, or None."""
        seen = np.flatnonzero(np.isfinite(self.above_band))
        if not seen.size or self.top is None:
            return None
        j = int(seen[np.argmax(self.above_band[seen])])
        return (f'a spectral line at {self.above_band[j]:.3g} Hz above the vibration band (up '
                f'to {self.top:.3g} Hz) on {joint_names[j]}: vibration.max_frequency '
                f'{1.25 * self.above_band[j]:.3g} would see it')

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
            snapshots.append(self._snapshot(int(stamps_ns[row]), int(
                stamps_ns[row] if ready_ns is None else ready_ns[row])))
        if begin < k:
            self._signal.append(stamps_ns[begin:], signal[begin:], restart[begin:])
        if snapshots:
            self._made.append(self._estimate(snapshots))

    def take(self):
        """Return the estimates made since the last call (VibrationAssessments)."""
        made, self._made = self._made, []
        return VibrationAssessments.concat(made, self.n)

    def _snapshot(self, stamp_ns, now_ns):
        """Return what an estimate after the joint state of ``stamp_ns`` reads."""
        signal = self._signal
        newest = signal.newest_valid_ns
        age = np.where(newest == NEVER, np.inf, (stamp_ns - newest) * 1e-9)
        bands = []
        if signal.pyramid is not None:
            for k, band in enumerate(signal.plan.bands):
                times, values, level, starts = signal.pyramid.window(
                    k, seconds_to_ns(band.run_s))
                bands.append((values, level, times.size - starts, self._command_on(times)))
        return _Snapshot(stamp_ns, now_ns, signal.plan, bands, age)

    def _estimate(self, snapshots):
        """Estimate every joint at every snapshot: each band one batch of K n windows."""
        n, count = self.n, len(snapshots)
        rows = count * n
        out = empty_estimates(rows, 'collecting')
        plans = {id(s.plan): s.plan for s in snapshots if s.plan is not None}
        for plan in plans.values():
            mine = [i for i, s in enumerate(snapshots) if s.plan is plan]
            index = np.concatenate([np.arange(i * n, (i + 1) * n) for i in mine])
            inputs = [_band_input(n, plan, k, [snapshots[i].bands[k] for i in mine], len(mine))
                      for k in range(len(plan.bands))]
            found = candidates_of_bands([BandWindows(
                x, lengths, band.rate, band, (lambda f, k=k: plan.gain(k, f)),
                _above_limit(plan, k), _overlap(plan, k)) for k, (band, x, _, lengths, _) in
                enumerate(inputs)])
            for k, (band_input, band_found) in enumerate(zip(inputs, found)):
                _merge(out, index, self._estimate_band(plan, k, band_input, band_found,
                                                       _other_lines(found, k)))
        ages = np.concatenate([s.age for s in snapshots])
        stale = ages > self._stale_s
        put(out, np.flatnonzero(stale), empty_estimates(int(stale.sum()), 'stale'))
        self._rate_check(out)
        # The highest line seen above the band (fmax: a NaN, none seen, gives way).
        self.above_band = np.fmax(self.above_band,
                                  np.fmax.reduce(out.above_band.reshape(count, n)))
        model = (np.full(n, np.nan) if self.model_frequency is None
                 else np.asarray(self.model_frequency))
        input_rate = self.signal.input_rate_hz
        messages = [message_of(_row(out, ages, r), self.settings, input_rate, model[r % n],
                               snapshots[r // n].plan) for r in range(rows)]
        assessments = VibrationAssessments.of(out, ages, messages, [s.stamp for s in snapshots],
                                              [s.now for s in snapshots])
        self.latest = VibrationAssessments(*(field[-1:] for field in assessments))
        return assessments

    def _estimate_band(self, plan, k, band_input, found, others):
        """Estimate band ``k`` from its :func:`_band_input`, candidates and ``others`` lines."""
        band, x, level_x, lengths, command = band_input
        joints = np.tile(np.arange(self.n), x.shape[0] // self.n)
        model = None if self.model_frequency is None else np.asarray(self.model_frequency)[
            joints]
        response = None if self.response is None else (
            lambda frequency, ratio, rows: self.response(frequency, ratio, joints[rows]))
        return estimate_band(
            x, level_x, lengths, 1.0 / band.rate, band, self.settings, self.scale[joints],
            (self.settings.min_frequency, plan.top), self._power,
            (lambda f: plan.gain(k, f), lambda f: plan.gain(k, f, highpass=False)),
            model, command, response, above_limit=_above_limit(plan, k), found=found,
            others=others)

    def _rate_check(self, out):
        """Flag a rate too low for the band asked for (or the model's mode): WARN."""
        rate = self.signal.input_rate_hz
        if rate is None:
            return
        out.rate_too_low[:] = rate < MIN_SAMPLES_PER_CYCLE * self._wanted()
        slow = out.rate_too_low & (out.level != ERROR) & (out.level != STALE)
        out.level[slow] = WARN

    def _command_on(self, times):
        """Return the commands at the grid ``times`` (N, n), NaN for a joint without; or None."""
        if not self.settings.command_topic:
            return None
        out = np.full((times.size, self.n), np.nan)
        self._merge_commands()
        stamps, values = self._commands.times, self._commands.values
        if not times.size or not stamps.size:
            return out
        # On a clock from the first command: float64 stamps of today's ns are 256 ns apart.
        at, since = (times - stamps[0]).astype(float), (stamps - stamps[0]).astype(float)
        for j in range(self.n):
            have = np.isfinite(values[:, j])
            # Commands must reach the window's end (a topic that stopped is no command).
            if have.sum() >= 2 and times[-1] - stamps[have][-1] <= self._stale_ns:
                out[:, j] = np.interp(at, since[have], values[have, j])
        return out


def _band_input(n, plan, k, windows, count):
    """
    Return band ``k``'s rows of ``count`` snapshots' windows (signal, level, valid, command).

    ``(band, x, level, lengths, command)``: each (count n, N), lengths (count n,).
    """
    band = plan.bands[k]
    size = max(values.shape[0] for values, _, _, _ in windows)
    x = np.zeros((count * n, size))
    level_x = np.zeros((count * n, size))
    lengths = np.zeros(count * n, dtype=np.intp)
    command = None if windows[0][3] is None else np.full((count * n, size), np.nan)
    for i, (values, level, valid, joint_command) in enumerate(windows):
        rows = slice(i * n, (i + 1) * n)
        x[rows, size - values.shape[0]:] = values.T
        level_x[rows, size - values.shape[0]:] = level.T
        lengths[rows] = valid
        if command is not None:
            command[rows, size - values.shape[0]:] = joint_command.T
    return band, x, level_x, lengths, command


def _other_lines(found, k):
    """Return the lines band ``k``'s rows have elsewhere (R, M) [Hz]: other octaves', above."""
    return np.stack([part[0] for j, part in enumerate(found) if j != k] + [found[0][2]], axis=1)


def _overlap(plan, k):
    """Return how far octave ``k`` reaches below and above it (shares): where it has neighbours."""
    return (0.0 if k == len(plan.bands) - 1 else EDGE_OVERLAP, 0.0 if k == 0 else EDGE_OVERLAP)


def _above_limit(plan, k):
    """Return how far above the band the top octave looks [Hz] (None: the others)."""
    return min(2.0 * plan.top, 0.4 * plan.bands[0].rate) if k == 0 else None


class _Snapshot(NamedTuple):
    stamp: int
    now: int
    plan: object
    bands: list
    age: np.ndarray


def _merge(out, index, part):
    """
    Take a band's estimates ``part`` of rows ``index`` where they are the dominant so far.

    A row's dominant oscillation is its most severe (ERROR, WARN, then OK), then the largest
    at the tip. A band that could observe the row (any) lifts it out of 'collecting'.
    """
    current = Estimates(*(field[index] for field in out))
    observable = np.isfinite(part.observed_low)
    has = np.isfinite(part.frequency)
    # Severity: ERROR > WARN > OK (their codes' order; STALE never comes from a band).
    new_key = np.where(has, part.level.astype(int) + 1, 0)
    old = np.isfinite(current.frequency)
    old_key = np.where(old, current.level.astype(int) + 1, 0)
    amplitude = np.where(np.isfinite(part.amplitude), part.amplitude, 0.0)
    old_amplitude = np.where(np.isfinite(current.amplitude), current.amplitude, 0.0)
    better = has & ((new_key > old_key) | ((new_key == old_key) & (amplitude > old_amplitude)))
    collecting = current.note == NOTES.index('collecting')
    take = better | (observable & collecting & ~old)
    observed = np.fmin(current.observed_low, part.observed_low)
    above = np.where(np.isfinite(part.above_band), part.above_band, current.above_band)
    duration = np.fmax(current.duration, part.duration)
    no_fit = (part.note == NOTES.index('no fit')) & ~old & ~better
    put(out, index[take], Estimates(*(field[take] for field in part)))
    out.observed_low[index] = observed
    out.above_band[index] = above
    out.duration[index] = duration
    out.note[index[no_fit]] = NOTES.index('no fit')


def _row(estimates, ages, r):
    """Return row ``r`` of Estimates (with its age) as a namedtuple, for its message."""
    return _EstimateRow(*(field[r] for field in estimates), ages[r])


_EstimateRow = NamedTuple('_EstimateRow', [(name, object) for name in Estimates._fields]
                          + [('age', float)])
