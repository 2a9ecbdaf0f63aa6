"""
What an analysis accumulates of vibration: vibration.csv, per-joint episodes, a spectrogram.

Memory is bounded by the report: the spectrogram keeps a fixed number of time columns (each a
mean of the Welch spectra that fall in it), the estimates only what the summary and the
identification read (the ringdowns, the episodes, the extremes).
"""

import math

import numpy as np

from .csv_output import csv_fields, ns_text, PartialCsv
from .report import track_minimum
from ..serde import ERROR, OK, STALE, WARN
from ..vibration import CAUSES, ESTIMATES, RingdownEpisodes, supported
from ..vibration.settings import AUTO_MAX_FREQUENCY

TRANSIENT = ESTIMATES.index('transient')

VIBRATION_COLUMNS = ('stamp', 'time', 'joint', 'level', 'frequency', 'damping_ratio',
                     'amplitude', 'cycles', 'cause', 'estimate')
LEVEL_NAMES = {OK: 'ok', WARN: 'warn', ERROR: 'error', STALE: 'stale'}
#: Time columns of the spectrogram at most, and its frequency bins.
SPECTROGRAM_COLUMNS, SPECTROGRAM_BINS = 600, 128
#: Length of the spectrogram's segments [s] at most (a quarter of the window otherwise).
SEGMENT_S = 1.0
#: Samples of a segment at least.
MIN_SEGMENT = 16


class VibrationReport:
    """
    Accumulates the vibration estimates of an analysis.

    Parameters
    ----------
    out_dir : Path or None
        Where ``vibration.csv`` goes (None: no file).
    joint_names : sequence of str
    start_ns, end_ns : int
        The recording's time span [ns] (the spectrogram's columns).
    settings : crb_stability.vibration.VibrationSettings

    """

    def __init__(self, out_dir, joint_names, start_ns, end_ns, settings):
        self.names = list(joint_names)
        n = len(self.names)
        self.settings = settings
        self.period_s = 1.0 / settings.rate_hz
        self._csv = PartialCsv(out_dir, 'vibration.csv', VIBRATION_COLUMNS) if out_dir else None
        self._names = csv_fields(self.names)
        self.count = 0
        self.level_counts = {level: np.zeros(n, dtype=np.int64) for level in LEVEL_NAMES}
        self.frequencies = [[] for _ in range(n)]       # of every estimate with one [Hz]
        self.lowest_damping = np.full(n, np.inf)
        self.lowest_damping_now = np.full(n, -1, dtype=np.int64)   # its estimate's instant
        self._episode = [None] * n                      # running (start, end, level, peak)
        self.worst = [None] * n                         # the worst episode so far
        self.episodes = [[] for _ in range(n)]          # (start, end, level) for the figure
        #: the ringdowns seen, for identification
        self.ringdowns = RingdownEpisodes(n)
        self.start, self.end = start_ns, max(end_ns, start_ns + 1)
        self.spectrum = None                            # (columns, bins, n), filled lazily
        self.top = None                                 # the spectrogram's top [Hz]
        self._spectrum_counts = np.zeros(SPECTROGRAM_COLUMNS)
        self._carry = None

    def add(self, v, arm_inertia=None):
        """
        Take VibrationAssessments (times: their ``now_ns``, on the analysis's time base).

        ``arm_inertia`` (K, n): M_ii at each estimate's pose [kg m^2] (NaN or None: unknown),
        kept with the ringdowns for identification.
        """
        k = len(v)
        if not k:
            return
        self.count += k
        for level in LEVEL_NAMES:
            self.level_counts[level] += (v.level == level).sum(axis=0)
        oscillating = np.isfinite(v.frequency) & (v.level != STALE)
        for j in range(len(self.names)):
            self.frequencies[j].extend(v.frequency[oscillating[:, j], j].tolist())
        # The lowest damping of the mode: a transient's (a start, a forced response) is none,
        # nor one whose 90 % interval is wider than itself (the lowest of those is the noise's).
        judged = (oscillating & ((v.estimate != TRANSIENT) | (v.level == ERROR))
                  & supported(v.damping_ratio, v.damping_low, v.damping_high))
        track_minimum(np.where(judged, v.damping_ratio, np.inf), self.lowest_damping,
                      ((v.now_ns, self.lowest_damping_now),))
        self._track_episodes(v)
        self.ringdowns.add(v, arm_inertia)
        if self._csv is not None:
            self._write_rows(v)

    def _track_episodes(self, v):
        """Follow runs of WARN / ERROR per joint: their extent, level and peak amplitude."""
        for j in range(len(self.names)):
            for k in range(len(v)):
                level, stamp = int(v.level[k, j]), int(v.now_ns[k])
                episode = self._episode[j]
                if level in (WARN, ERROR):
                    amplitude = float(v.amplitude[k, j]) if np.isfinite(v.amplitude[k, j]) \
                        else 0.0
                    if episode is None:
                        self._episode[j] = [stamp, stamp, level, amplitude]
                    else:
                        episode[1] = stamp
                        episode[2] = max(episode[2], level)
                        episode[3] = max(episode[3], amplitude)
                elif episode is not None:
                    self._end_episode(j)

    def _end_episode(self, j):
        start, end, level, peak = self._episode[j]
        self._episode[j] = None
        self.episodes[j].append((start, end + round(self.period_s * 1e9), level))
        worst = self.worst[j]
        key = (level, end - start, peak)
        if worst is None or key > (worst[2], worst[1] - worst[0], worst[3]):
            self.worst[j] = (start, end, level, peak)

    def _write_rows(self, v):
        lines = []
        for k in range(len(v)):
            head = f'{ns_text(int(v.stamp_ns[k]))},{self.time(int(v.now_ns[k]))!r},'
            for j, name in enumerate(self._names):
                level = LEVEL_NAMES[int(v.level[k, j])]
                cause = CAUSES[int(v.cause[k, j])]
                if np.isfinite(v.frequency[k, j]) and level != 'stale':
                    # A value the data cannot support (NaN) is left empty.
                    numbers = ','.join(repr(float(x[k, j])) if np.isfinite(x[k, j]) else ''
                                       for x in (v.frequency, v.damping_ratio, v.amplitude,
                                                 v.cycles))
                else:
                    numbers = ',,,'
                estimate = ESTIMATES[int(v.estimate[k, j])]    # '' without one
                lines.append(f'{head}{name},{level},{numbers},{cause},{estimate}\r\n')
        self._csv.write(''.join(lines))

    def time(self, now_ns):
        """Return an instant of the receive clock [ns] on the analysis's time base [s]."""
        return (now_ns - self.start) * 1e-9

    def add_signal(self, times, values, offset_ns=0, top=None):
        """
        Add grid samples (m,) [ns], (m, n) tip displacement [m] to the spectrogram.

        ``times`` are on the stamps' clock; ``offset_ns`` takes them to the receive clock.
        ``top`` [Hz]: the band's top in force (the first one given sets the figure's axis; by
        default ``max_frequency``).
        """
        if self.top is None:
            self.top = top or self.settings.max_frequency
        times = times + offset_ns
        if self._carry is not None:
            times = np.concatenate([self._carry[0], times])
            values = np.concatenate([self._carry[1], values])
        if times.size < MIN_SEGMENT:
            self._carry = (times, values)
            return
        dt = (times[-1] - times[0]) / (times.size - 1) * 1e-9
        segment = max(MIN_SEGMENT, int(round(min(SEGMENT_S, self.settings.window / 4) / dt)))
        hop = segment // 2
        count = (times.size - segment) // hop + 1 if times.size >= segment else 0
        if not count:
            self._carry = (times, values)
            return
        frames = np.lib.stride_tricks.sliding_window_view(values, segment, axis=0)[::hop]
        frames = frames - frames.mean(axis=2, keepdims=True)           # (count, n, segment)
        taper = np.hanning(segment)
        power = np.abs(np.fft.rfft(frames * taper, axis=2)) ** 2 / np.sum(taper ** 2) * dt
        power[..., 1:(segment + 1) // 2] *= 2          # one-sided [m^2/Hz]: as scipy's welch
        freqs = np.fft.rfftfreq(segment, dt)
        centres = (np.arange(SPECTROGRAM_BINS) + 0.5) * self.top / SPECTROGRAM_BINS
        binned = np.empty((count, SPECTROGRAM_BINS, power.shape[1]))
        for j in range(power.shape[1]):
            for c in range(count):
                binned[c, :, j] = np.interp(centres, freqs, power[c, j])
        # Each segment's spectrum counts in every column its time span covers.
        starts = np.arange(count) * hop
        span = np.stack([times[starts], times[starts + segment - 1]], axis=1)
        columns = ((span - self.start) * SPECTROGRAM_COLUMNS // (self.end - self.start)).clip(
            0, SPECTROGRAM_COLUMNS - 1)
        if self.spectrum is None:
            self.spectrum = np.zeros((SPECTROGRAM_COLUMNS, SPECTROGRAM_BINS, power.shape[1]))
        for (first, last), spectrum in zip(columns.tolist(), binned):
            self.spectrum[first:last + 1] += spectrum
            self._spectrum_counts[first:last + 1] += 1
        self._carry = (times[count * hop:], values[count * hop:])

    def spectrogram(self):
        """Return (time edges [s] (C + 1,), frequency edges [Hz] (B + 1,), power (C, B, n))."""
        counts = np.maximum(self._spectrum_counts, 1)[:, None, None]
        power = (self.spectrum / counts if self.spectrum is not None
                 else np.zeros((SPECTROGRAM_COLUMNS, SPECTROGRAM_BINS, len(self.names))))
        power[self._spectrum_counts == 0] = np.nan
        times = np.linspace(0.0, (self.end - self.start) * 1e-9, SPECTROGRAM_COLUMNS + 1)
        top = self.top or self.settings.max_frequency or AUTO_MAX_FREQUENCY    # no signal yet
        return times, np.linspace(0.0, top, SPECTROGRAM_BINS + 1), power

    def close(self, keep):
        """End the running episodes; keep (rename) or remove vibration.csv."""
        for j in range(len(self.names)):
            if self._episode[j] is not None:
                self._end_episode(j)
        if self._csv is not None:
            self._csv.close(keep)

    def joints(self):
        """Return the summary's ``vibration`` entry of every joint."""
        out = {}
        seconds = self.time
        for j, name in enumerate(self.names):
            lowest = self.lowest_damping[j]
            worst = self.worst[j]
            out[name] = {
                'dominant_frequency': (float(np.median(self.frequencies[j]))
                                       if self.frequencies[j] else None),
                'lowest_damping_ratio': float(lowest) if math.isfinite(lowest) else None,
                'lowest_damping_time': (seconds(int(self.lowest_damping_now[j]))
                                        if math.isfinite(lowest) else None),
                'episodes': len(self.episodes[j]),
                'warn_s': float(self.level_counts[WARN][j] * self.period_s),
                'error_s': float(self.level_counts[ERROR][j] * self.period_s),
                'worst_episode': None if worst is None else {
                    'level': LEVEL_NAMES[worst[2]], 'start_time': seconds(worst[0]),
                    'end_time': seconds(worst[1]) + self.period_s,
                    'peak_amplitude': worst[3]},
            }
        return out
