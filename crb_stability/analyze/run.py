"""
The analysis: a recording streamed through the monitor's core in chunks, as monitor_node runs it.

:func:`analyze` reads the recording in batches (:data:`CHUNK` messages or more, memory bounded
by the report; :meth:`~crb_stability.recording.Recording.batches`) and processes each batch as
one block per topic: the result is the same as message by message
(the monitor's rules depend on messages, order and arrival times only, ``doc/input-rules.md``).
Header stamps drive estimation, the bag's receive times are the arrival times, and assessments
fall when monitor_node would publish (:class:`~crb_stability.analyze.schedule.Schedule`).
"""

from typing import NamedTuple

import numpy as np

from .csv_output import ns_text
from .findings import find_warnings
from .progress import Progress
from .report import Report, TIME_BASE
from .schedule import Schedule
from .vibration_report import VibrationReport
from .. import __version__
from ..errors import AnalysisError
from ..fuzzy import design_provenance
from ..model import analyze_values
from ..monitor import (acceleration_note, check_declared, described_values, input_counts,
                       Messages, MONITOR_PARAMETERS, seconds_to_ns, stability_array,
                       stability_scores, StabilityMonitor, stale_hints, watchdog_period_ns)
from ..params import read_params_files, resolve
from ..recording import BagOutput, open_recording, recorded_text, select_connections
from ..serde import JointStateDecoder
from ..vibration import vibration_array, vibration_frequencies

#: Messages read and processed as one block (whole MCAP chunks: at least as many).
CHUNK = 16384
#: The topics read: joint states, motor states (dual encoders), commands (command_topic).
KINDS = JOINTS, MOTORS, COMMANDS = (0, 1, 2)


def _with_last(batches, paths):
    """Yield ``(batch, is the last)``; a reading error is an AnalysisError naming ``paths``."""
    def following():
        try:
            return next(batches, None)
        except AnalysisError:         # already one line naming what is wrong (a bomb)
            raise
        except Exception as err:      # rosbags / storage errors mid-file: corrupt input
            raise AnalysisError(f'{", ".join(map(str, paths))}: corrupt or truncated '
                                f'recording ({type(err).__name__}: {err})') from None

    batch = following()
    while batch is not None:
        upcoming = following()
        yield batch, upcoming is None
        batch = upcoming


def absolute(topic):
    """Return a topic as a recording names it, rooted: ``joint_states`` is ``/joint_states``."""
    return topic if topic.startswith('/') else '/' + topic


def command_topic_of(vibration):
    """Return the recording's topic of ``command_topic`` ('' for none), absolute as recorded."""
    if vibration is None or not vibration.command_topic:
        return ''
    return absolute(vibration.command_topic)


def monitor_values(params_files=(), overrides=(), robot_description=None, recording=None):
    """
    Return monitor_node's values from parameters files and ``NAME:=VALUE`` overrides, checked.

    As the node takes them: names no node declares refused, the files in order, the overrides
    on top, ``robot_description`` (a URDF's text; None: as they give it) over them,
    validated, and the monitor's cross-checks made. Where the URDF is to come from
    ``robot_description_topic``, it is the last message of that topic in ``recording`` (bag
    paths), an error without one. With a URDF, what it gives (``link_length``, the inertia
    columns) is in the values. Raises ParameterError, AnalysisError.
    """
    check_declared(params_files, overrides)
    given = read_params_files(params_files, 'monitor_node', overrides)
    if robot_description is not None:
        given['robot_description'] = robot_description
    values = resolve(given, MONITOR_PARAMETERS)
    topic = values['robot_description_topic']
    if recording is not None and topic and not values['robot_description']:
        text = recorded_text(recording, topic)
        if text is None:
            raise AnalysisError(f'robot_description_topic {topic}: the recording has no '
                                'message there; give the URDF with --robot-description FILE')
        values = resolve(dict(given, robot_description=text), MONITOR_PARAMETERS)
    description = StabilityMonitor.from_values(values).description
    return values if description is None else described_values(values, description)


def analyze(paths, values, joint_topic='/joint_states', motor_topic='/motor_states',
            out_dir=None, write_bag=None, keep_values=False, progress=True, figures=True,
            origin=None):
    """
    Run the monitor over a recording.

    Parameters
    ----------
    paths : sequence of path-like
        Bags, read as one recording.
    values : mapping
        Validated monitor parameters (:func:`~crb_stability.params.resolve`).
    joint_topic, motor_topic : str
        Topics of the link-side and (dual encoders) motor-side joint states (relative ones
        taken from the root, as a recording names them).
    out_dir : Path, optional
        Where to write ``stability.csv`` (nothing written when None).
    write_bag : path-like or BagTarget, optional
        Where to write the result as a rosbag2 (MCAP); a path is claimed here
        (:func:`~crb_stability.recording.bag_output_target`: an existing bag of another tool,
        or anything else, is refused with OutputError), a BagTarget was claimed already.
    keep_values : bool
        Keep every valid acceleration and deflection (for calibration).
    progress : bool
        Show progress on a terminal (stderr).
    figures : bool
        Keep what the vibration figure needs (its spectrogram).
    origin : mapping, optional
        ``params_files`` and ``overrides`` (``NAME:=VALUE`` strings) the values came from, in
        the order given: the summary records them.

    Returns
    -------
    (Report, StabilityMonitor, dict)
        The report (its ``vibration`` the VibrationReport, None when vibration monitoring is
        off), the monitor after the recording, and the summary.

    Raises
    ------
    AnalysisError
        A path that is no recording, a corrupt one, a missing topic or one of another type, no
        usable joint state.

    """
    origin = origin or {}
    joint_topic, motor_topic = absolute(joint_topic), absolute(motor_topic)
    monitor = StabilityMonitor.from_values(values)
    reader = open_recording(paths)
    analysis = _Analysis(monitor, values)
    keep = False
    try:
        inputs = open_inputs(reader, values, joint_topic, motor_topic,
                             monitor.vibration_settings)
        analysis.open_outputs(reader, inputs, out_dir, write_bag, keep_values, progress,
                              figures)
        for batch, finished in _with_last(reader.batches(
                inputs.by_kind, CHUNK, keep_order=analysis.bag is not None), paths):
            analysis.step(batch, finished)
        if monitor.accepted['joint_states'] == 0:
            counts = ', '.join(f'{key} {count}' for key, count in input_counts(monitor)
                               if count)
            cut = ''.join(f'; {note["message"]}' for note in reader.notes)
            raise AnalysisError(f'no usable joint state on {joint_topic} ({counts or "empty"})'
                                + cut)
        summary = analysis.summary(paths, origin, reader.notes)
        keep = True
        return analysis.report, monitor, summary
    finally:
        analysis.close(keep)
        reader.close()


class Inputs(NamedTuple):
    """The connections an analysis reads, per kind (:data:`KINDS`), and the command's topic."""

    joints: list
    motors: list
    commands: list
    command_topic: str

    @property
    def by_kind(self):
        """Return the connections of each kind, in the order of :data:`KINDS`."""
        return [self.joints, self.motors, self.commands]

    @property
    def every(self):
        """Return every connection read."""
        return self.joints + self.motors + self.commands


def open_inputs(reader, values, joint_topic, motor_topic, vibration):
    """Return the :class:`Inputs` of a recording; raise AnalysisError for a missing topic."""
    dual = values['deflection_source'] == 'dual_encoder'
    joints = select_connections(reader, joint_topic)
    try:
        motors = select_connections(reader, motor_topic) if dual else []
    except AnalysisError as err:
        # Motor states are needed only by dual encoders: say how to do without them.
        raise AnalysisError(f'{err} (deflection_source: dual_encoder reads the motor '
                            'states; without them use -p deflection_source:=torque_sensor, '
                            'where effort is the joint torque, or model; or --motor-states '
                            'TOPIC)') from None
    if dual and motor_topic == joint_topic:
        raise AnalysisError('--joint-states and --motor-states name the same topic')
    command_topic = command_topic_of(vibration)
    recorded = command_topic and any(c.topic == command_topic for c in reader.connections)
    # A JointState topic (its other types left out, said), or an error.
    commands = select_connections(reader, command_topic) if recorded else []
    return Inputs(joints, motors, commands, command_topic)


def _description_summary(description):
    """Return what the summary says of the arm's URDF (None without one)."""
    if description is None:
        return None
    payload = description.payload
    return {'tool_frame': description.tool_frame,
            'link_length_m': description.link_length.tolist(),
            'locked_joints': list(description.locked_joints),
            'light_links': list(description.light_links),
            'payload_mass_kg': None if payload is None else float(payload.mass)}


class _Analysis:
    """One analysis through its batches: the monitor, its schedule, and what it writes."""

    def __init__(self, monitor, values):
        self.monitor, self.values = monitor, values
        self.report = self.bag = self.vibration_report = None
        self.modes, _ = analyze_values(values)
        self.names = values['joint_names']
        self.hardware_id = values['hardware_id'] or values['robot_model']
        self.done = 0                   # messages read
        self.advice = None              # the first window advice of the recording

    def open_outputs(self, reader, inputs, out_dir, write_bag, keep_values, progress, figures):
        """Open the outputs; the schedule of assessments and the decoders."""
        values, monitor = self.values, self.monitor
        self.inputs, self.figures = inputs, figures
        self.start, self.end = reader.start_time, reader.end_time
        self.total = sum(c.msgcount for c in inputs.every)
        self.decoders = [JointStateDecoder(reader.ros1) for _ in KINDS]
        self.report = Report(out_dir, self.names, self.start, self.end, keep_values,
                             monitor.description is not None)
        vibration = monitor.vibration_settings
        if vibration is not None:
            self.vibration_report = self.report.vibration = VibrationReport(
                out_dir, self.names, self.start, self.end, vibration)
            if figures:
                monitor.keep_vibration_signal()
            # Each ringdown's pose, for --identify (M_ii there: nothing without a URDF).
            monitor.vibration_feed.keep_poses()
        if write_bag is not None:
            self.bag = BagOutput(write_bag, inputs.every, reader.ros1)
        self.schedule = Schedule(self.start, values['stability_rate_hz'],
                                 watchdog_period_ns(values['stale_timeout']))
        self.max_age = (seconds_to_ns(values['motor_state_max_age'])
                        if values['deflection_source'] == 'dual_encoder' else 0)
        self.meter = Progress(self.total) if progress else None
        self.previous_now = self.start - 1

    def step(self, batch, finished):
        """Process one batch (``finished``: the last) and write what it gives."""
        monitor = self.monitor
        raw_inputs = []
        if self.bag is not None:
            raw_inputs = [(t, self.bag.inputs[c.topic], self.bag.input_bytes(raw))
                          for c, t, raw in batch.ordered]
        self.done += batch.count
        now = self._now(batch, finished)
        blocks = self._blocks(batch)
        # Ticks while the recording lasts; the last batch's joint states still waiting for a
        # motor state are settled after it (and assessed with rate 0).
        ticks, watchdog = self.schedule.ticks(self.previous_now, min(now, self.end))
        result = monitor.process(joint_states=blocks.get(JOINTS),
                                 motor_states=blocks.get(MOTORS), now_ns=now,
                                 assess_each=self.values['stability_rate_hz'] == 0,
                                 assess_at=ticks, command_states=blocks.get(COMMANDS))
        estimates = self._vibration()
        self.previous_now = now
        kept = self.schedule.keep(result, ticks[watchdog])
        if not kept.all():
            result = type(result)(*(field if field is None else field[kept]
                                    for field in result))
        self.report.add(result)
        if self.advice is None and monitor.window_advice is not None:
            self.advice = monitor.window_advice
        if self.bag is not None:
            self._write_bag(raw_inputs, result, estimates)
        if self.meter is not None:
            self.meter.update(self.done, final=finished)

    def _now(self, batch, finished):
        """Return the instant [ns] a batch is processed at, on the receive clock."""
        if batch.last_time is None:
            now = self.previous_now + self.max_age + 1
        else:
            # Up to just before the batch's last receive time: a message of the next batch may
            # share it. The last batch settles every joint state still waiting.
            now = batch.last_time + self.max_age if finished else batch.last_time - 1
        # A batch whose messages all came when the last one ended does not advance time, but
        # its messages count all the same.
        return max(now, self.previous_now)

    def _blocks(self, batch):
        """Return the batch's messages per kind, decoded (kinds without any left out)."""
        blocks = {}
        for kind in KINDS:
            data, times = batch.raws[kind], batch.times[kind]
            if data:
                blocks[kind] = Messages(self.decoders[kind].decode(data),
                                        np.array(times, dtype=np.int64))
        return blocks

    def _vibration(self):
        """Take the vibration estimates (None without) and the figure's signal into the report."""
        vibration = self.monitor.vibration
        if vibration is None:
            return None
        estimates = vibration.take()
        self.vibration_report.add(estimates,
                                  self.monitor.vibration_feed.arm_inertia_at(estimates.stamp_ns))
        if self.figures:
            times, signal = vibration.drain_signal()
            if times.size:
                # The grid is on the stamps' clock; the figure on the receive clock.
                monitor = self.monitor
                self.vibration_report.add_signal(
                    times, signal, monitor.first_arrival_ns - monitor.first_stamp_ns,
                    vibration.top)
        return estimates

    def _write_bag(self, entries, result, estimates):
        """Write the batch's inputs (``entries``) and what monitor_node would publish."""
        bag, monitor, names = self.bag, self.monitor, self.names
        window_s = self.values['estimation_window']
        hints = stale_hints(monitor)            # as the advice: after the batch
        for k in range(len(result)):
            when = int(result.now_ns[k])
            entries.append((when, bag.stability, stability_array(
                result, k, names, self.hardware_id, monitor.window_advice, window_s, hints)))
            entries.append((when, bag.scores, stability_scores(result, k)))
        for k in range(0 if estimates is None else len(estimates)):
            when = int(estimates.now_ns[k])
            entries.append((when, bag.vibration, vibration_array(
                estimates, k, names, self.hardware_id, self.modes)))
            entries.append((when, bag.frequencies, vibration_frequencies(estimates, k)))
        bag.write(entries)

    def summary(self, paths, origin, notes):
        """Return the summary of the analysis (``notes``: the reader's, as ``cut_off``)."""
        values, monitor, modes = self.values, self.monitor, self.modes
        window_s = values['estimation_window']
        summary = {
            'version': __version__,
            'bags': [str(p) for p in paths],
            'robot_model': values['robot_model'],
            'params_files': [str(p) for p in origin.get('params_files', ())],
            'overrides': list(origin.get('overrides', ())),
            'design': design_provenance(values),
            'deflection_source': values['deflection_source'],
            'time_base': TIME_BASE,
            'first_stamp': float(ns_text(self.start)),
            'last_stamp': float(ns_text(self.end - 1)),      # readers' end: the last + 1
            'duration_s': (self.end - self.start) * 1e-9,
            'assessments': self.report.count,
            'stability_rate_hz': values['stability_rate_hz'],
            'messages': dict(input_counts(monitor)),
            'window_advice': (self.advice.message(window_s) if self.advice is not None
                              else None),
            'acceleration_advice': acceleration_note(
                monitor, None if modes is None else modes.natural_frequency / (2 * np.pi),
                window_s, values['estimation_polyorder']),
            # rosbags skips a damaged MCAP chunk without an error: the index says what is lost.
            'messages_listed': self.total,
            'messages_unread': max(self.total - self.done, 0),
            'joints': self.report.joints(),
            'arm_description': _description_summary(monitor.description),
        }
        if self.vibration_report is not None:
            self._vibration_summary(summary)
        summary['warnings'] = find_warnings(summary, monitor, notes)
        return summary

    def _vibration_summary(self, summary):
        """Add the vibration monitor's counts and each joint's entry to ``summary``."""
        self.vibration_report.close(True)
        vibration = self.monitor.vibration
        summary['vibration'] = {
            'rate_hz': self.monitor.vibration_settings.rate_hz,
            'command_topic': self.inputs.command_topic if self.inputs.commands else None,
            'restarts': vibration.signal.restarts if vibration else 0,
            'bridged': vibration.signal.bridged if vibration else 0,
            'band_top_hz': vibration.top if vibration else None}
        for name, entry in self.vibration_report.joints().items():
            summary['joints'][name]['vibration'] = entry

    def close(self, keep):
        """Close the outputs (``keep``: the analysis finished; else what was written goes)."""
        for output in (self.vibration_report, self.report, self.bag):
            if output is not None:
                output.close(keep)
