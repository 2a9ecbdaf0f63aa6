"""
The analysis: a recording streamed through the monitor's core in chunks, as monitor_node runs it.

:func:`analyze` reads the recording in batches (:data:`CHUNK` messages or more, memory bounded
by the report; :meth:`~crb_stability.recording.Recording.batches`) and processes each batch as
one block per topic: the result is the same as message by message
(the monitor's rules depend on messages, order and arrival times only, ``doc/input-rules.md``).
Header stamps drive estimation, the bag's receive times are the arrival times, and assessments
fall when monitor_node would publish (:class:`~crb_stability.analyze.schedule.Schedule`).
"""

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
from ..monitor import (acceleration_note, check_declared, input_counts, Messages,
                       MONITOR_PARAMETERS, seconds_to_ns, stability_array, stability_scores,
                       StabilityMonitor, stale_hints, watchdog_period_ns)
from ..params import read_params_files, resolve
from ..recording import BagOutput, open_recording, select_connections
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
        except Exception as err:      # rosbags / storage errors mid-file: corrupt input
            raise AnalysisError(f'{", ".join(map(str, paths))}: corrupt or truncated '
                                f'recording ({type(err).__name__}: {err})') from None

    batch = following()
    while batch is not None:
        upcoming = following()
        yield batch, upcoming is None
        batch = upcoming


def command_topic_of(vibration):
    """Return the recording's topic of ``command_topic`` ('' for none), absolute as recorded."""
    if vibration is None or not vibration.command_topic:
        return ''
    topic = vibration.command_topic
    return topic if topic.startswith('/') else '/' + topic


def monitor_values(params_files=(), overrides=()):
    """
    Return monitor_node's values from parameters files and ``NAME:=VALUE`` overrides, checked.

    As the node takes them: names no node declares refused, the files in order, the overrides
    on top, validated, and the monitor's cross-checks made. Raises ParameterError.
    """
    check_declared(params_files, overrides)
    values = resolve(read_params_files(params_files, 'monitor_node', overrides),
                     MONITOR_PARAMETERS)
    StabilityMonitor.from_values(values)
    return values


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
        Topics of the link-side and (dual encoders) motor-side joint states.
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
    monitor = StabilityMonitor.from_values(values)
    dual = values['deflection_source'] == 'dual_encoder'
    vibration = monitor.vibration_settings
    reader = open_recording(paths)
    report = bag = vibration_report = None
    keep = False
    try:
        joint_connections = select_connections(reader, joint_topic)
        try:
            motor_connections = select_connections(reader, motor_topic) if dual else []
        except AnalysisError as err:
            # Motor states are needed only by dual encoders: say how to do without them.
            raise AnalysisError(f'{err} (deflection_source: dual_encoder reads the motor '
                                'states; without them use -p deflection_source:=torque_sensor, '
                                'where effort is the joint torque, or model; or --motor-states '
                                'TOPIC)') from None
        if dual and motor_topic == joint_topic:
            raise AnalysisError('--joint-states and --motor-states name the same topic')
        command_topic = command_topic_of(vibration)
        command_connections = ([c for c in reader.connections if c.topic == command_topic]
                               if command_topic else [])
        if command_connections:
            select_connections(reader, command_topic)          # a JointState, or an error
        connections = joint_connections + motor_connections + command_connections
        total = sum(c.msgcount for c in connections)
        ros1 = reader.ros1
        decoders = [JointStateDecoder(ros1) for _ in KINDS]
        start, end = reader.start_time, reader.end_time
        report = Report(out_dir, values['joint_names'], start, end, keep_values)
        if vibration is not None:
            vibration_report = report.vibration = VibrationReport(
                out_dir, values['joint_names'], start, end, vibration)
            if figures:
                monitor.keep_vibration_signal()
        if write_bag is not None:
            bag = BagOutput(write_bag, connections, ros1)
        schedule = Schedule(start, values['stability_rate_hz'],
                            watchdog_period_ns(values['stale_timeout']))
        max_age = seconds_to_ns(values['motor_state_max_age']) if dual else 0
        meter = Progress(total) if progress else None
        names, robot = values['joint_names'], values['robot_model']
        hardware_id = values['hardware_id'] or robot
        modes, _ = analyze_values(values)
        window_s = values['estimation_window']
        done = 0
        previous_now = start - 1
        advice = None
        batches = _with_last(reader.batches(
            [joint_connections, motor_connections, command_connections], CHUNK,
            keep_order=bag is not None), paths)
        for batch, finished in batches:
            raw_inputs = []
            if bag is not None:
                raw_inputs = [(t, bag.inputs[c.topic], bag.input_bytes(raw))
                              for c, t, raw in batch.ordered]
            done += batch.count
            if batch.last_time is None:
                now = previous_now + max_age + 1
            else:
                # Up to just before the batch's last receive time: a message of the next batch
                # may share it. The last batch settles every joint state still waiting.
                now = batch.last_time + max_age if finished else batch.last_time - 1
            # A batch whose messages all came when the last one ended does not advance time,
            # but its messages count all the same.
            now = max(now, previous_now)
            blocks = {}
            for kind in KINDS:
                data, times = batch.raws[kind], batch.times[kind]
                if data:
                    blocks[kind] = Messages(decoders[kind].decode(data),
                                            np.array(times, dtype=np.int64))
            # Ticks while the recording lasts; the last batch's joint states still waiting for
            # a motor state are settled after it (and assessed with rate 0).
            ticks, watchdog = schedule.ticks(previous_now, min(now, end))
            result = monitor.process(joint_states=blocks.get(JOINTS),
                                     motor_states=blocks.get(MOTORS), now_ns=now,
                                     assess_each=values['stability_rate_hz'] == 0,
                                     assess_at=ticks, command_states=blocks.get(COMMANDS))
            estimates = None
            if monitor.vibration is not None:
                estimates = monitor.vibration.take()
                vibration_report.add(estimates)
                if figures:
                    times, signal = monitor.vibration.drain_signal()
                    if times.size:
                        # The grid is on the stamps' clock; the figure on the receive clock.
                        vibration_report.add_signal(
                            times, signal, monitor.first_arrival_ns - monitor.first_stamp_ns,
                            monitor.vibration.top)
            previous_now = now
            kept = schedule.keep(result, ticks[watchdog])
            if not kept.all():
                result = type(result)(*(field[kept] for field in result))
            report.add(result)
            if advice is None and monitor.window_advice is not None:
                advice = monitor.window_advice
            if bag is not None:
                entries = raw_inputs
                hints = stale_hints(monitor)            # as the advice: after the batch
                for k in range(len(result)):
                    when = int(result.now_ns[k])
                    entries.append((when, bag.stability, stability_array(
                        result, k, names, hardware_id, monitor.window_advice, window_s,
                        hints)))
                    entries.append((when, bag.scores, stability_scores(result, k)))
                for k in range(0 if estimates is None else len(estimates)):
                    when = int(estimates.now_ns[k])
                    entries.append((when, bag.vibration, vibration_array(
                        estimates, k, names, hardware_id, modes)))
                    entries.append((when, bag.frequencies, vibration_frequencies(estimates, k)))
                bag.write(entries)
            if meter is not None:
                meter.update(done, final=finished)
        if monitor.accepted['joint_states'] == 0:
            counts = ', '.join(f'{key} {count}' for key, count in input_counts(monitor)
                               if count)
            cut = ''.join(f'; {note["message"]}' for note in reader.notes)
            raise AnalysisError(f'no usable joint state on {joint_topic} ({counts or "empty"})'
                                + cut)
        summary = {
            'version': __version__,
            'bags': [str(p) for p in paths],
            'robot_model': robot,
            'params_files': [str(p) for p in origin.get('params_files', ())],
            'overrides': list(origin.get('overrides', ())),
            'design': design_provenance(values),
            'deflection_source': values['deflection_source'],
            'time_base': TIME_BASE,
            'first_stamp': float(ns_text(start)),
            'last_stamp': float(ns_text(end - 1)),           # readers' end: the last + 1
            'duration_s': (end - start) * 1e-9,
            'assessments': report.count,
            'stability_rate_hz': values['stability_rate_hz'],
            'messages': dict(input_counts(monitor)),
            'window_advice': advice.message(window_s) if advice is not None else None,
            'acceleration_advice': acceleration_note(
                monitor, None if modes is None else modes.natural_frequency / (2 * np.pi),
                window_s, values['estimation_polyorder']),
            # rosbags skips a damaged MCAP chunk without an error: the index says what is lost.
            'messages_listed': total,
            'messages_unread': max(total - done, 0),
            'joints': report.joints(),
        }
        if vibration_report is not None:
            vibration_report.close(True)
            summary['vibration'] = {
                'rate_hz': vibration.rate_hz,
                'command_topic': command_topic if command_connections else None,
                'restarts': monitor.vibration.signal.restarts if monitor.vibration else 0,
                'bridged': monitor.vibration.signal.bridged if monitor.vibration else 0,
                'band_top_hz': monitor.vibration.top if monitor.vibration else None}
            for name, entry in vibration_report.joints().items():
                summary['joints'][name]['vibration'] = entry
        summary['warnings'] = find_warnings(summary, monitor, reader.notes)
        keep = True
        return report, monitor, summary
    finally:
        if vibration_report is not None:
            vibration_report.close(keep)
        if report is not None:
            report.close(keep)
        if bag is not None:
            bag.close(keep)
        reader.close()
