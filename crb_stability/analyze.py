"""
stability_analyze: a recording in, a stability report out.

``stability_analyze BAG [BAG ...] --out DIR [--params-file F ...] [-p NAME:=VALUE ...]``
reads rosbag2 recordings (a directory with ``metadata.yaml``, sqlite3 or MCAP storage, or a bare
``.mcap``) and ROS 1 ``.bag`` files without ROS, through the ``rosbags`` library, and runs what
monitor_node runs (:class:`~crb_stability.monitor.StabilityMonitor`) on them: header stamps for
estimation, the bag's receive times as arrival, assessments at ``stability_rate_hz`` on bag
time (0: after every joint state used, plus monitor_node's watchdog arrays in gaps). Parameters
are taken exactly as monitor_node takes them: the same YAML files (``/**`` and
``monitor_node:`` sections, later files over earlier ones), ``-p NAME:=VALUE`` over those,
the same validation and messages.

Into DIR: ``stability.csv`` (one row per assessment and joint), ``summary.json`` and
``summary.md`` (messages counted by reason, grade fractions and extremes per joint),
``timeline.png`` (per joint the score on the grade bands, acceleration and deflection beneath).
``--write-bag OUT`` writes a rosbag2 (MCAP) with the input topics, ``/stability`` and
``/stability_scores`` as the node publishes them; ``--calibrate OUT.yaml`` a parameters file
with a fuzzy design fitted to the recording (:mod:`crb_stability.calibration`).

The recording is streamed in chunks (memory bounded by the report, not the recording) and each
chunk is processed as one block: the result is the same as message by message (the monitor's
rules depend on messages, order and arrival times only). Exit status 0, 1 on bad input or
parameters (nothing partial is left behind), 2 on a usage error.
"""

import argparse
import csv
import io
import itertools
import json
import math
import os
from pathlib import Path
import shutil
import sys
import time

import numpy as np

from .calibration import calibrate
from .cdr import JointStateDecoder, MalformedMessage, ros1_joint_state_to_cdr
from .monitor import (Messages, MONITOR_PARAMETERS, seconds_to_ns, StabilityMonitor,
                      watchdog_period_ns)
from .params import ArmParams, ParameterError, read_params_files, resolve
from .statuses import array_stamp, input_counts, stability_array, stability_scores

JOINT_STATE = 'sensor_msgs/msg/JointState'
CSV_COLUMNS = ('stamp', 'joint', 'grade', 'score', 'index', 'acceleration', 'deflection',
               'moment_of_inertia')
TERMS = ('low', 'medium', 'high')
#: Messages read and processed as one block.
CHUNK = 16384
#: Time bins of timeline.png.
TIMELINE_BINS = 1200


class AnalysisError(Exception):
    """Bad input: the message says what and where; exit status 1."""


def _csv_fields(texts):
    """Return each text as the csv module writes it as one field."""
    out = []
    for text in texts:
        line = io.StringIO()
        csv.writer(line).writerow([text])
        out.append(line.getvalue().rstrip('\r\n'))
    return out


def _ns_text(stamp_ns):
    """Return an integer-nanosecond stamp as exact decimal seconds."""
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    return f'{sec}.{nsec:09d}'


class Recording:
    """
    Bags opened with rosbags, read as one recording.

    One rosbag2 recording is read with ``rosbags.rosbag2.Reader``; several, or ROS 1 bags,
    with ``rosbags.highlevel.AnyReader``, which merges them in time order.
    """

    def __init__(self, reader, ros1):
        self.reader = reader
        self.ros1 = ros1
        self.connections = reader.connections
        self.topics = reader.topics
        self.start_time = reader.start_time
        self.end_time = reader.end_time

    def messages(self, connections):
        """Yield ``(connection, receive time [ns], raw bytes)`` in time order."""
        return self.reader.messages(connections=connections)

    def close(self):
        """Close the bags."""
        self.reader.close()


def open_recording(paths):
    """Open bags (:class:`Recording`); raise AnalysisError with what is wrong."""
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import Reader
    paths = [Path(p) for p in paths]
    for path in paths:
        if not path.exists():
            raise AnalysisError(f'{path}: no such file or directory')
        if path.is_dir() and not (path / 'metadata.yaml').is_file():
            raise AnalysisError(f'{path}: not a rosbag2 recording (a directory without '
                                'metadata.yaml)')
        if path.is_file() and path.suffix not in ('.bag', '.mcap', '.db3'):
            raise AnalysisError(f'{path}: not a recording (expected a rosbag2 directory, an '
                                '.mcap or .db3 file, or a ROS 1 .bag)')
    if len({p.suffix == '.bag' for p in paths}) > 1:
        raise AnalysisError('ROS 1 .bag files and rosbag2 recordings cannot be mixed')
    ros1 = paths[0].suffix == '.bag'
    try:
        reader = Reader(paths[0]) if len(paths) == 1 and not ros1 else AnyReader(paths)
        reader.open()
        return Recording(reader, ros1)
    except Exception as err:          # rosbags, sqlite, mcap and yaml errors: all bad input
        raise AnalysisError(f'{", ".join(map(str, paths))}: cannot read the recording '
                            f'({type(err).__name__}: {err})') from None


def _topics_text(reader):
    return ', '.join(f'{name} ({info.msgtype})' for name, info in sorted(reader.topics.items()))


def select_connections(reader, topic):
    """Return the connections of ``topic`` (a JointState topic), or raise AnalysisError."""
    connections = [c for c in reader.connections if c.topic == topic]
    if not connections:
        raise AnalysisError(f'no topic {topic} in the recording; it has: '
                            f'{_topics_text(reader) or "no topics"}')
    wrong = {c.msgtype for c in connections} - {JOINT_STATE}
    if wrong:
        raise AnalysisError(f'topic {topic} has type {", ".join(sorted(wrong))}; expected '
                            f'{JOINT_STATE}')
    return connections


class Progress:
    """Messages done / total and the rate, redrawn on a terminal; silent otherwise."""

    def __init__(self, total, stream=None):
        self.total = total
        # sys.stderr looked up per call: a default bound at import outlives a replaced stderr.
        self.stream = sys.stderr if stream is None else stream
        self.enabled = self.stream.isatty()
        self.start = time.monotonic()
        self.shown = -math.inf          # the first update is always shown

    def update(self, done, final=False):
        if not self.enabled:
            return
        now = time.monotonic()
        if not final and now - self.shown < 0.2:
            return
        self.shown = now
        rate = done / max(now - self.start, 1e-9)
        share = 100.0 * done / max(self.total, 1)
        self.stream.write(f'\r{done}/{self.total} messages ({share:.0f} %), {rate:,.0f} '
                          'messages/s' + ('\n' if final else ''))
        self.stream.flush()


class Schedule:
    """
    When monitor_node would publish: every 1/``stability_rate_hz`` (none at 0) and its watchdog.

    The watchdog runs every ``watch_ns`` and publishes when nothing was published for that long.
    Timers start with the recording (the live node's phase is not recorded).
    """

    def __init__(self, origin_ns, rate_hz, watch_ns):
        self.origin = origin_ns
        self.period = round(1e9 / rate_hz) if rate_hz > 0 else None
        self.watch = watch_ns
        self.last_always = None            # last publication that always happens

    def ticks(self, after, upto):
        """Return (instants in (after, upto], is-watchdog flags), in time order."""
        parts, flags = [], []
        for period, watchdog in ((self.period, False), (self.watch, True)):
            if period is None:
                continue
            first = max((after - self.origin) // period + 1, 1)      # a timer's first tick
            last = (upto - self.origin) // period
            if last >= first:
                times = self.origin + np.arange(first, last + 1, dtype=np.int64) * period
                parts.append(times)
                flags.append(np.full(times.size, watchdog))
        if not parts:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=bool)
        if len(parts) == 2:          # a watchdog tick at a rate tick finds it just published
            keep = ~np.isin(parts[1], parts[0])
            parts[1], flags[1] = parts[1][keep], flags[1][keep]
        times, flags = np.concatenate(parts), np.concatenate(flags)
        order = np.argsort(times)            # no ties: each timer's ticks are distinct
        return times[order], flags[order]

    def keep(self, assessments, watchdog_at):
        """
        Return which assessments monitor_node publishes.

        Per joint state and rate ticks always; a watchdog tick when nothing was published for
        ``watch_ns`` before it (consecutive watchdog ticks are ``watch_ns`` apart, so in a gap
        every one after the first that qualifies does too).
        """
        requested = assessments.requested
        is_watchdog = np.zeros(len(assessments), dtype=bool)
        if watchdog_at.size:
            is_watchdog[requested] = np.isin(assessments.now_ns[requested], watchdog_at)
        always = ~is_watchdog
        previous = np.where(always, assessments.now_ns, np.iinfo(np.int64).min)
        previous = np.maximum.accumulate(previous)
        start = self.last_always if self.last_always is not None else np.iinfo(np.int64).min
        previous = np.maximum(previous, start)
        keep = always | (assessments.now_ns - previous >= self.watch)
        if always.any():
            self.last_always = int(assessments.now_ns[always][-1])
        return keep


class Report:
    """Accumulates what the analysis writes: CSV rows, per-joint statistics, the timeline."""

    def __init__(self, out_dir, joint_names, start_ns, end_ns, keep_values=False):
        self.names = joint_names
        n = len(joint_names)
        self.csv_path = out_dir / 'stability.csv.partial' if out_dir else None
        self._csv = None
        if self.csv_path is not None:
            self._stream = open(self.csv_path, 'w', newline='', encoding='utf-8')
            self._csv = csv.writer(self._stream)
            self._csv.writerow(CSV_COLUMNS)
            # Rows are written as text for speed: names quoted the way the csv module does.
            self._csv_names = _csv_fields(joint_names)
        self.count = 0
        self.grades = {term: np.zeros(n, dtype=np.int64) for term in TERMS + ('stale',)}
        self.min_score = np.full(n, np.inf)
        self.min_score_stamp = np.full(n, -1, dtype=np.int64)
        self.max_acceleration = np.full(n, -np.inf)
        self.max_deflection = np.full(n, -np.inf)
        self.start, self.end = start_ns, max(end_ns, start_ns + 1)
        shape = (TIMELINE_BINS, n)
        self.bins = {'score_min': np.full(shape, np.nan), 'score_max': np.full(shape, np.nan),
                     'acceleration': np.full(shape, np.nan),
                     'deflection': np.full(shape, np.nan), 'stale': np.zeros(shape, bool)}
        self.keep_values = keep_values
        self.values = []               # (acceleration, deflection) of valid joints, calibration

    def add(self, a):
        k = len(a)
        if not k:
            return
        self.count += k
        valid = a.valid
        for term in TERMS:
            self.grades[term] += ((a.grade == term) & valid).sum(axis=0)
        self.grades['stale'] += (~valid).sum(axis=0)
        score = np.where(valid, a.score, np.inf)
        row = np.argmin(score, axis=0)
        lowest = score[row, np.arange(score.shape[1])]
        better = lowest < self.min_score
        self.min_score[better] = lowest[better]
        self.min_score_stamp[better] = a.stamp_ns[row[better]]
        self.max_acceleration = np.maximum(self.max_acceleration,
                                           np.where(valid, a.acceleration, -np.inf).max(axis=0))
        self.max_deflection = np.maximum(self.max_deflection,
                                         np.where(valid, a.deflection, -np.inf).max(axis=0))
        self._bin(a)
        if self.keep_values:
            self.values.append((np.where(valid, a.acceleration, np.nan).astype(np.float32),
                                np.where(valid, a.deflection, np.nan).astype(np.float32)))
        if self._csv is not None:
            self._write_rows(a)

    def _bin(self, a):
        where = ((a.now_ns - self.start) * TIMELINE_BINS // (self.end - self.start)).clip(
            0, TIMELINE_BINS - 1)
        valid = a.valid
        bins = self.bins
        for key, values, ufunc in (('score_min', a.score, np.fmin),
                                   ('score_max', a.score, np.fmax),
                                   ('acceleration', a.acceleration, np.fmax),
                                   ('deflection', a.deflection, np.fmax)):
            ufunc.at(bins[key], where, np.where(valid, values, np.nan))
        np.logical_or.at(bins['stale'], where, ~valid)

    def _write_rows(self, a):
        n = len(self.names)
        stamps = [_ns_text(array_stamp(a, k)) for k in range(len(a)) for _ in range(n)]
        numbers = [map(repr, values.ravel().tolist()) for values in (
            a.score, a.index, a.acceleration, a.deflection, a.moment_of_inertia)]
        self._stream.write(''.join([
            f'{stamp},{name},{grade},{score},{index},{acc},{defl},{mi}\r\n' if valid
            else f'{stamp},{name},stale,,,,,\r\n'
            for stamp, name, valid, grade, score, index, acc, defl, mi in zip(
                stamps, self._csv_names * len(a), a.valid.ravel().tolist(),
                a.grade.ravel().tolist(), *numbers)]))

    def close(self, keep):
        if self._csv is not None:
            self._stream.close()
            if keep:
                os.replace(self.csv_path, self.csv_path.with_suffix(''))
            else:
                self.csv_path.unlink(missing_ok=True)

    def joints(self):
        out = {}
        total = max(self.count, 1)
        for j, name in enumerate(self.names):
            entry = {term: self.grades[term][j] / total for term in TERMS + ('stale',)}
            finite = math.isfinite(self.min_score[j])
            entry.update(
                min_score=float(self.min_score[j]) if finite else None,
                min_score_stamp=float(_ns_text(self.min_score_stamp[j])) if finite else None,
                max_acceleration=(float(self.max_acceleration[j])
                                  if math.isfinite(self.max_acceleration[j]) else None),
                max_deflection=(float(self.max_deflection[j])
                                if math.isfinite(self.max_deflection[j]) else None))
            out[name] = {k: (float(v) if isinstance(v, np.floating) else v)
                         for k, v in entry.items()}
        return out


class BagOutput:
    """The ``--write-bag`` recording: input topics as read, ``/stability`` as published."""

    def __init__(self, path, connections, ros1):
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import get_typestore, Stores
        self.path = Path(path)
        self.partial = self.path.with_name(self.path.name + '.partial')
        shutil.rmtree(self.partial, ignore_errors=True)
        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        self.ros1 = ros1
        self.writer = Writer(self.partial, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.inputs = {}
        for connection in connections:
            if connection.topic not in self.inputs:
                self.inputs[connection.topic] = self.writer.add_connection(
                    connection.topic, JOINT_STATE, typestore=self.typestore)
        self.stability = self.writer.add_connection(
            '/stability', 'diagnostic_msgs/msg/DiagnosticArray', typestore=self.typestore)
        self.scores = self.writer.add_connection(
            '/stability_scores', 'std_msgs/msg/Float64MultiArray', typestore=self.typestore)

    def write(self, entries):
        """Write ``(time_ns, connection, bytes)`` entries in time order."""
        entries.sort(key=lambda entry: entry[0])
        for stamp, connection, data in entries:
            self.writer.write(connection, int(stamp), data)

    def input_bytes(self, raw):
        """Return the CDR bytes of an input message (ROS 1 messages are converted)."""
        if self.ros1:
            try:
                return ros1_joint_state_to_cdr(raw)
            except MalformedMessage:
                return bytes(raw)           # written as read; counted as malformed anyway
        return bytes(raw)

    def close(self, keep):
        self.writer.close()
        if keep:
            shutil.rmtree(self.path, ignore_errors=True)
            os.replace(self.partial, self.path)
        else:
            shutil.rmtree(self.partial, ignore_errors=True)


def analyze(paths, values, joint_topic='/joint_states', motor_topic='/motor_states',
            out_dir=None, write_bag=None, keep_values=False, progress=True):
    """
    Run the monitor over a recording.

    Parameters
    ----------
    paths : sequence of path-like
        Bags, read as one recording.
    values : mapping
        Validated monitor parameters (:func:`~crb_stability.params.resolve`).
    joint_topic, motor_topic : str
        Topics of the link-side and (dual encoders) motor-side joint states.
    out_dir : Path, optional
        Where to write ``stability.csv`` (nothing written when None).
    write_bag : path-like, optional
        Where to write the result as a rosbag2 (MCAP).
    keep_values : bool
        Keep every valid acceleration and deflection (for calibration).
    progress : bool
        Show progress on a terminal (stderr).

    Returns
    -------
    (Report, StabilityMonitor, dict)
        The report, the monitor after the recording, and the summary.

    Raises
    ------
    AnalysisError
        A path that is no recording, a corrupt one, a missing topic or one of another type, no
        usable joint state.

    """
    monitor = StabilityMonitor.from_values(values)
    dual = values['deflection_source'] == 'dual_encoder'
    reader = open_recording(paths)
    report = bag = None
    keep = False
    try:
        joint_connections = select_connections(reader, joint_topic)
        motor_connections = select_connections(reader, motor_topic) if dual else []
        if dual and motor_topic == joint_topic:
            raise AnalysisError('--joint-states and --motor-states name the same topic')
        connections = joint_connections + motor_connections
        is_motor = {id(c): c in motor_connections for c in connections}
        total = sum(c.msgcount for c in connections)
        ros1 = reader.ros1
        decoders = {False: JointStateDecoder(ros1), True: JointStateDecoder(ros1)}
        start, end = reader.start_time, reader.end_time
        report = Report(out_dir, values['joint_names'], start, end, keep_values)
        if write_bag is not None:
            bag = BagOutput(write_bag, connections, ros1)
        schedule = Schedule(start, values['stability_rate_hz'],
                            watchdog_period_ns(values['stale_timeout']))
        max_age = seconds_to_ns(values['motor_state_max_age']) if dual else 0
        meter = Progress(total) if progress else None
        names, robot = values['joint_names'], values['robot_model']
        window_s = values['estimation_window']
        done = 0
        previous_now = start - 1
        advice = None
        messages = reader.messages(connections)
        finished = False
        while not finished:
            try:
                read = list(itertools.islice(messages, CHUNK))
            except Exception as err:      # rosbags / storage errors mid-file: corrupt input
                raise AnalysisError(f'{", ".join(map(str, paths))}: corrupt or truncated '
                                    f'recording ({type(err).__name__}: {err})') from None
            finished = len(read) < CHUNK
            count = len(read)
            last_time = read[-1][1] if read else None
            raw_inputs = []
            if bag is not None:
                raw_inputs = [(t, bag.inputs[c.topic], bag.input_bytes(raw))
                              for c, t, raw in read]
            if motor_connections:
                motor = [is_motor[id(c)] for c, _, _ in read]
                chunk = {kind: ([m[2] for m, k in zip(read, motor) if k is kind],
                                [m[1] for m, k in zip(read, motor) if k is kind])
                         for kind in (False, True)}
            else:
                chunk = {False: ([m[2] for m in read], [m[1] for m in read]), True: ([], [])}
            del read
            done += count
            if last_time is None:
                now = previous_now + max_age + 1
            else:
                # Up to just before the chunk's last receive time: a message of the next chunk
                # may share it. The last chunk settles every joint state still waiting.
                now = last_time + max_age if finished else last_time - 1
            # A chunk whose messages all came when the last one ended does not advance time,
            # but its messages count all the same.
            now = max(now, previous_now)
            blocks = {}
            for motor in (False, True):
                data, times = chunk[motor]
                if data:
                    blocks[motor] = Messages(decoders[motor].decode(data),
                                             np.array(times, dtype=np.int64))
            # Ticks while the recording lasts; the last chunk's joint states still waiting for
            # a motor state are settled after it (and assessed with rate 0).
            ticks, watchdog = schedule.ticks(previous_now, min(now, end))
            result = monitor.process(joint_states=blocks.get(False),
                                     motor_states=blocks.get(True), now_ns=now,
                                     assess_each=values['stability_rate_hz'] == 0,
                                     assess_at=ticks)
            previous_now = now
            kept = schedule.keep(result, ticks[watchdog])
            if not kept.all():
                result = type(result)(*(field[kept] for field in result))
            report.add(result)
            if advice is None and monitor.window_advice is not None:
                advice = monitor.window_advice
            if bag is not None:
                entries = raw_inputs
                for k in range(len(result)):
                    when = int(result.now_ns[k])
                    entries.append((when, bag.stability, stability_array(
                        result, k, names, robot, monitor.window_advice, window_s)))
                    entries.append((when, bag.scores, stability_scores(result, k)))
                bag.write(entries)
            if meter is not None:
                meter.update(done, final=finished)
        if monitor.accepted['joint_states'] == 0:
            counts = ', '.join(f'{key} {count}' for key, count in input_counts(monitor)
                               if count)
            raise AnalysisError(f'no usable joint state on {joint_topic} ({counts or "empty"})')
        summary = {
            'bags': [str(p) for p in paths],
            'duration_s': (end - start) * 1e-9,
            'assessments': report.count,
            'stability_rate_hz': values['stability_rate_hz'],
            'deflection_source': values['deflection_source'],
            'messages': dict(input_counts(monitor)),
            'window_advice': advice.message(window_s) if advice is not None else None,
            # rosbags skips a damaged MCAP chunk without an error: the index says what is lost.
            'messages_listed': total,
            'messages_unread': max(total - done, 0),
            'joints': report.joints(),
        }
        keep = True
        return report, monitor, summary
    finally:
        if report is not None:
            report.close(keep)
        if bag is not None:
            bag.close(keep)
        reader.close()


def warnings(summary):
    """Return what the user should be told about the analysis (said on stderr and in the md)."""
    out = []
    if summary['window_advice']:
        out.append(summary['window_advice'])
    if summary['messages_unread']:
        out.append(f'{summary["messages_unread"]} of the {summary["messages_listed"]} messages '
                   'the recording lists on the topics read could not be read (a damaged file?)')
    return out


def write_summary(summary, out_dir):
    """Write summary.json and summary.md; return their paths."""
    json_path, md_path = out_dir / 'summary.json', out_dir / 'summary.md'
    json_path.write_text(json.dumps(summary, indent=2) + '\n', encoding='utf-8')
    lines = ['# Stability analysis', '',
             f'Recording: {", ".join(summary["bags"])} ({summary["duration_s"]:.1f} s), '
             f'{summary["assessments"]} assessments at '
             f'{summary["stability_rate_hz"]:g} Hz (0 = per joint state), deflection from '
             f'{summary["deflection_source"]}.', '']
    for warning in warnings(summary):
        lines += [f'**Warning:** {warning}.', '']
    lines += ['| joint | low | medium | high | stale | min score | at stamp [s] | '
              'max acceleration [m/s²] | max deflection [m] |', '|---' * 9 + '|']

    def cell(value, form):
        return '–' if value is None else format(value, form)

    for name, entry in summary['joints'].items():
        lines.append(
            f'| {name} | ' + ' | '.join(f'{100 * entry[t]:.1f} %' for t in TERMS + ('stale',))
            + f' | {cell(entry["min_score"], ".3f")} | {cell(entry["min_score_stamp"], ".3f")}'
            f' | {cell(entry["max_acceleration"], ".4g")} | '
            f'{cell(entry["max_deflection"], ".4g")} |')
    lines += ['', '## Messages', '', '| count | value |', '|---|---|']
    lines += [f'| {key} | {value} |' for key, value in summary['messages'].items()]
    md_path.write_text('\n'.join(lines) + '\n', encoding='utf-8')
    return json_path, md_path


def timeline_figure(report):
    """
    Return the timeline (a matplotlib Figure, no pyplot state): per joint two rows.

    Per time bin of the report: above, the lowest score (line) to the highest (band) on the
    grade bands, grey where a joint was STALE; beneath, the highest acceleration (red, left axis)
    and deflection (green, right axis). Axes: the 2 n rows in joint order, then the n twins.
    """
    from matplotlib.figure import Figure

    n = len(report.names)
    bins = report.bins
    width = (report.end - report.start) / TIMELINE_BINS * 1e-9         # of a bin [s]
    t = (np.arange(TIMELINE_BINS) + 0.5) * width
    figure = Figure(figsize=(10, 2.3 * n + 0.6))
    axes = figure.subplots(2 * n, 1, sharex=True, gridspec_kw={'height_ratios': [2, 1] * n},
                           squeeze=False)[:, 0]
    for j, name in enumerate(report.names):
        score_axes, kin_axes = axes[2 * j], axes[2 * j + 1]
        # Bins that hold an assessment; NaN where only stale ones: lines break there.
        stale = bins['stale'][:, j]
        held = stale | ~np.isnan(bins['score_min'][:, j])
        x = t[held]
        low_score, high_score = bins['score_min'][held, j], bins['score_max'][held, j]
        for low, high, colour in ((0.0, 0.25, '#f4c7c3'), (0.25, 0.75, '#fce8b2'),
                                  (0.75, 1.0, '#b7e1cd')):
            score_axes.axhspan(low, high, color=colour, lw=0)
        score_axes.fill_between(x, low_score, high_score, color='#1a73e8', alpha=0.35, lw=0)
        score_axes.plot(x, low_score, color='#1a73e8', lw=0.9)
        if stale.any():
            # One grey bar per run of STALE bins, whole bins wide: a lone stale bin shows too.
            edges = np.flatnonzero(np.diff(np.concatenate([[0], stale.astype(np.int8), [0]])))
            first, after = edges[::2], edges[1::2]               # bins [first, after)
            score_axes.broken_barh(np.column_stack([first, after - first]) * width, (0, 1),
                                   color='0.35', alpha=0.4, lw=0)
        score_axes.set_ylim(0, 1)
        score_axes.set_ylabel(f'{name}\nscore', fontsize=8)
        score_axes.text(0.005, 0.04, 'low', transform=score_axes.transAxes, fontsize=6)
        score_axes.text(0.005, 0.80, 'high', transform=score_axes.transAxes, fontsize=6)
        kin_axes.plot(x, bins['acceleration'][held, j], color='#d93025', lw=0.8)
        kin_axes.set_ylabel('acc.\n[m/s²]', fontsize=7, color='#d93025')
        twin = kin_axes.twinx()
        twin.plot(x, bins['deflection'][held, j], color='#188038', lw=0.8)
        twin.set_ylabel('defl.\n[m]', fontsize=7, color='#188038')
        for ax in (score_axes, kin_axes, twin):
            ax.tick_params(labelsize=7)
    axes[-1].set_xlabel('time since the start of the recording [s]')
    figure.suptitle('Stability per joint: score (line: lowest per time bin; band: to the '
                    'highest) on the grade bands, grey = stale;\nacceleration (red) and '
                    'deflection (green) beneath, highest per bin', fontsize=9)
    figure.tight_layout()
    return figure


def write_timeline(report, out_dir):
    """Write timeline.png (:func:`timeline_figure`); return its path."""
    path = out_dir / 'timeline.png'
    timeline_figure(report).savefig(path, dpi=90)
    return path


def write_calibration(path, design, paths, before, after):
    """Write the calibrated design as a ROS 2 parameters file with its provenance."""
    import yaml
    nested = {}
    for name, value in design.items():
        node = nested
        parts = name.split('.')
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = value
    header = [
        '# crb_stability: a fuzzy design calibrated by stability_analyze --calibrate',
        f'# from {", ".join(map(str, paths))}.',
        '# Table 6 rule base and output terms kept; input terms from the recording: per joint,',
        '# acceleration and deflection scaled by their median, terms peaking at the 10th / 50th',
        '# / 90th percentile of the scaled values; moment of inertia scaled by',
        '# inertia_at_capacity (see crb_stability.calibration).',
        '# Grades on that recording (fractions of assessments, all joints): before '
        + ', '.join(f'{t} {before[t]:.2f}' for t in TERMS + ('stale',)),
        '# after ' + ', '.join(f'{t} {after[t]:.2f}' for t in TERMS + ('stale',)),
        '# Use: --params-file <robot>.yaml --params-file <this file> (later files override).']
    # Lists in flow style and never wrapped: one line per parameter, so that a diff of two
    # calibrations shows the parameters that changed.
    body = yaml.safe_dump({'/**': {'ros__parameters': nested}}, default_flow_style=None,
                          sort_keys=False, width=math.inf)
    Path(path).write_text('\n'.join(header) + '\n' + body, encoding='utf-8')


def _overall(summary):
    joints = summary['joints'].values()
    return {t: float(np.mean([j[t] for j in joints])) for t in TERMS + ('stale',)}


def main(argv=None):
    """Command line entry point; returns the exit code."""
    parser = argparse.ArgumentParser(
        prog='stability_analyze', description='Grade the stability of every joint in a '
        'recording (rosbag2 or ROS 1 bag) as monitor_node would, and write a report.')
    parser.add_argument('bags', nargs='+', metavar='BAG',
                        help='rosbag2 directory, .mcap or .db3 file, or ROS 1 .bag files')
    parser.add_argument('--out', required=True, type=Path, metavar='DIR',
                        help='folder for stability.csv, summary.json/.md, timeline.png')
    parser.add_argument('--params-file', action='append', default=[], metavar='F',
                        help='ROS 2 parameters file, as monitor_node takes it (repeatable; later '
                        'files override earlier ones)')
    parser.add_argument('-p', action='append', default=[], metavar='NAME:=VALUE', dest='set',
                        help='override one parameter, as ros2 run ... -p does')
    parser.add_argument('--joint-states', default='/joint_states', metavar='TOPIC',
                        help='JointState topic of the link side (default: %(default)s)')
    parser.add_argument('--motor-states', default='/motor_states', metavar='TOPIC',
                        help='JointState topic of the motor side, read with dual_encoder '
                        '(default: %(default)s)')
    parser.add_argument('--write-bag', type=Path, metavar='OUT',
                        help='also write a rosbag2 (MCAP) with the inputs and /stability')
    parser.add_argument('--calibrate', type=Path, metavar='OUT.yaml',
                        help='write a fuzzy design fitted to this recording of normal operation')
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        values = resolve(read_params_files(args.params_file, 'monitor_node', args.set),
                         MONITOR_PARAMETERS)
        StabilityMonitor.from_values(values)          # cross-checks, as the node makes them
        args.out.mkdir(parents=True, exist_ok=True)
        report, _, summary = analyze(args.bags, values, args.joint_states, args.motor_states,
                                     args.out, args.write_bag, keep_values=bool(args.calibrate))
        written = [args.out / 'stability.csv', *write_summary(summary, args.out),
                   write_timeline(report, args.out)]
        for warning in warnings(summary):
            print(f'stability_analyze: warning: {warning}', file=sys.stderr)
        if args.calibrate:
            acceleration = np.concatenate([v[0] for v in report.values]) if report.values \
                else np.zeros((0, len(values['joint_names'])))
            deflection = np.concatenate([v[1] for v in report.values]) if report.values \
                else acceleration
            design = calibrate(ArmParams.from_values(values), acceleration, deflection)
            calibrated = resolve(dict(values) | design, MONITOR_PARAMETERS)
            _, _, after = analyze(args.bags, calibrated, args.joint_states, args.motor_states,
                                  progress=False)
            write_calibration(args.calibrate, design, args.bags, _overall(summary),
                              _overall(after))
            written.append(args.calibrate)
        if args.write_bag:
            written.append(args.write_bag)
    except (AnalysisError, ParameterError, OSError) as err:
        print(f'stability_analyze: {err}', file=sys.stderr)
        return 1
    for path in written:
        print(path)
    return 0


if __name__ == '__main__':
    sys.exit(main())
