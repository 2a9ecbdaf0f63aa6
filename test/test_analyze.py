"""stability_analyze on recordings written by rosbags: every storage, bad input, outputs."""

import csv
import io
import json
import math
import os
from pathlib import Path
import pty
import re
import shutil
import subprocess
import sys

from crb_stability.analyze import analyze
from crb_stability.analyze.cli import main
from crb_stability.errors import AnalysisError
from crb_stability.model import Stream
from crb_stability.monitor import batch_of, Messages, MONITOR_PARAMETERS, StabilityMonitor
from crb_stability.params import ParameterError, read_params_file, resolve
from crb_stability.recording import (ARRIVAL_DELAY_NS, open_writer, serializer, write_messages,
                                     write_stream)
import numpy as np
import pytest
from rosbags.highlevel import AnyReader

NAMES = tuple(f'joint_{i}' for i in range(1, 7))
DEFAULTS = read_params_file(None)
MS = 1_000_000
JOINT_STATE_TYPE = 'sensor_msgs/msg/JointState'
STORAGES = ('sqlite3', 'mcap', 'bare_mcap', 'ros1')


def _path(directory, storage):
    return directory / ('run.bag' if storage == 'ros1' else f'run_{storage}')


def _stamp_text(stamp_ns):
    """Return a stamp [ns] as the CSV writes it: exact decimal seconds."""
    stamp_ns = int(stamp_ns)
    return f'{stamp_ns // 10 ** 9}.{stamp_ns % 10 ** 9:09d}'


class _Terminal(io.StringIO):
    """A stream that says it is a terminal (progress is shown only on one)."""

    def isatty(self):
        return True


@pytest.fixture(scope='module')
def stream():
    return Stream(DEFAULTS, 100.0, 8.0, seed=5)


@pytest.fixture(scope='module')
def recordings(tmp_path_factory, stream):
    """Write the simulator's stream in every storage rosbags writes (bare .mcap: the file)."""
    directory = tmp_path_factory.mktemp('bags')
    paths = {}
    for storage in ('sqlite3', 'mcap', 'ros1'):
        path = _path(directory, storage)
        write_stream(path, storage, stream, NAMES)
        paths[storage] = path
    bare = directory / 'bare.mcap'
    shutil.copy(next(paths['mcap'].glob('*.mcap')), bare)
    paths['bare_mcap'] = bare
    return paths


def _values(**changes):
    given = dict(DEFAULTS)
    given.update(changes)
    return resolve(given, MONITOR_PARAMETERS)


def _read_csv(path):
    with open(path, encoding='utf-8') as stream:
        return list(csv.DictReader(stream))


def _reference(stream, values, joint_delay=ARRIVAL_DELAY_NS[1], motor_delay=ARRIVAL_DELAY_NS[0]):
    """Return the node's core's assessments, fed the recording message by message in order."""
    monitor = StabilityMonitor.from_values(values)
    position, velocity, effort = stream.joint_states()
    motor = stream.motor_states()[0]
    events = []
    for k, stamp in enumerate(stream.stamps_ns.tolist()):
        events.append((stamp + motor_delay, 'motor_states', (stamp, NAMES, motor[k], [], [])))
        events.append((stamp + joint_delay, 'joint_states',
                       (stamp, NAMES, position[k], velocity[k], effort[k])))
    events.sort(key=lambda e: e[0])
    rate = values['stability_rate_hz']
    period = round(1e9 / rate)
    start = events[0][0]
    next_tick = start + period
    rows = []
    for arrival, topic, fields in events:
        while next_tick < arrival:                 # a tick before this message arrives
            rows.append(monitor.assess(next_tick))
            next_tick += period
        message = Messages(batch_of([fields]), np.array([arrival]))
        monitor.process(now_ns=arrival, **{topic: message})
    while next_tick <= events[-1][0]:
        rows.append(monitor.assess(next_tick))
        next_tick += period
    return rows


@pytest.mark.parametrize('storage', STORAGES)
def test_every_storage_gives_the_live_cores_result(recordings, stream, storage, tmp_path):
    values = _values()
    report, monitor, summary = analyze([recordings[storage]], values, out_dir=tmp_path,
                                       progress=False)
    rows = _read_csv(tmp_path / 'stability.csv')
    reference = _reference(stream, values)
    assert len(rows) == 6 * len(reference) == 6 * summary['assessments']
    assert summary['assessments'] == 79                        # 7.99 s at 10 Hz
    for k, expected in enumerate(reference):
        for j, name in enumerate(NAMES):
            row = rows[6 * k + j]
            assert row['joint'] == name
            if expected.valid[0, j]:
                assert row['grade'] == expected.grade[0, j]
                for key in ('score', 'acceleration', 'deflection', 'index', 'moment_of_inertia'):
                    assert float(row[key]) == pytest.approx(getattr(expected, key)[0, j],
                                                            rel=1e-12, abs=1e-300)
            else:
                assert row['grade'] == 'stale' and row['score'] == ''
    assert summary['messages']['received_joint_states'] == 800
    assert summary['messages']['paired_exact'] == 800
    assert summary['messages']['rejected_no_motor_state'] == 0


def test_several_bags_are_read_as_one_recording(recordings, stream, tmp_path, capsys):
    """Topics split over two bags (two recorders), or time over two files: the same report."""
    position, velocity, effort = stream.joint_states()
    motor = stream.motor_states()
    messages = {}
    for storage in ('mcap', 'sqlite3', 'ros1'):
        _, serialize = serializer(storage)
        messages[storage] = [
            (topic, stamp + ARRIVAL_DELAY_NS[topic == '/joint_states'], serialize(
                stamp, NAMES, *(columns[k] for columns in (
                    (position, velocity, effort) if topic == '/joint_states' else motor))))
            for k, stamp in enumerate(stream.stamps_ns.tolist())
            for topic in ('/motor_states', '/joint_states')]
    write_messages(tmp_path / 'motor', 'mcap',
                   [m for m in messages['mcap'] if m[0] == '/motor_states'])
    write_messages(tmp_path / 'joint', 'sqlite3',
                   [m for m in messages['sqlite3'] if m[0] == '/joint_states'])
    write_messages(tmp_path / 'first.bag', 'ros1', messages['ros1'][:700])
    write_messages(tmp_path / 'second.bag', 'ros1', messages['ros1'][700:])
    expected = tmp_path / 'expected'
    assert main([str(recordings['mcap']), '--out', str(expected)]) == 0
    for k, bags in enumerate((['joint', 'motor'], ['second.bag', 'first.bag'])):
        out = tmp_path / f'out_{k}'
        assert main([str(tmp_path / bag) for bag in bags] + ['--out', str(out)]) == 0
        if k == 0:
            assert main([str(tmp_path / bag) for bag in bags] + [
                '--out', str(out), '--calibrate', str(tmp_path / 'fitted.yaml')]) == 0
            assert (tmp_path / 'fitted.yaml').read_text().splitlines()[1] == \
                f'# from {tmp_path / "joint"}, {tmp_path / "motor"}.'
        assert (out / 'stability.csv').read_text() == (expected / 'stability.csv').read_text()
        assert json.loads((out / 'summary.json').read_text())['bags'] == [
            str(tmp_path / bag) for bag in bags]
    capsys.readouterr()
    err = _fails(capsys, [str(tmp_path / 'first.bag'), str(tmp_path / 'joint'), '--out',
                          str(tmp_path / 'o')])
    assert err == ('stability_analyze: ROS 1 .bag files and rosbag2 recordings cannot be '
                   'mixed\n')


def test_all_storages_write_the_same_report(recordings, tmp_path):
    texts = []
    for storage in STORAGES:
        out = tmp_path / storage
        assert main([str(recordings[storage]), '--out', str(out)]) == 0
        texts.append((out / 'stability.csv').read_text())
    assert all(text == texts[0] for text in texts)


def test_report_files(recordings, stream, tmp_path, capsys):
    out = tmp_path / 'report'
    assert main([str(recordings['mcap']), '--out', str(out)]) == 0
    printed = capsys.readouterr()
    assert printed.err == ''                                  # silent: not a terminal
    assert printed.out.splitlines() == [str(out / name) for name in (   # what it wrote
        'stability.csv', 'vibration.csv', 'summary.json', 'summary.md', 'timeline.png',
        'vibration.png')]
    rows = _read_csv(out / 'stability.csv')
    assert list(rows[0]) == ['stamp', 'time', 'joint', 'grade', 'score', 'index',
                             'acceleration', 'deflection', 'moment_of_inertia']
    # Stamps are exact decimal seconds of the joint state used.
    assert all(len(row['stamp'].split('.')[1]) == 9 for row in rows)
    summary = json.loads((out / 'summary.json').read_text())
    # time: each assessment's own instant, s since the recording's first message (receive
    # time); at 10 Hz from the recording's start, the monitor_node's timer.
    times = [float(r['time']) for r in rows[::6]]
    assert times == pytest.approx([0.1 * (k + 1) for k in range(len(times))], abs=1e-9)
    first_receive = (int(stream.stamps_ns[0]) + ARRIVAL_DELAY_NS[0]) * 1e-9
    assert summary['first_stamp'] == pytest.approx(first_receive, abs=1e-9)
    assert summary['time_base'].startswith("s since the recording's first message")
    assert summary['duration_s'] == pytest.approx(8.0 - 0.01, abs=1e-3)
    for name, joint in summary['joints'].items():
        assert math.isclose(joint['low'] + joint['medium'] + joint['high'] + joint['stale'], 1.0)
        graded = [r for r in rows if r['joint'] == name and r['grade'] != 'stale']
        scores = [float(r['score']) for r in graded]
        assert joint['min_score'] == min(scores)
        lowest = next(r for r in graded if float(r['score']) == min(scores))
        assert joint['min_score_time'] == float(lowest['time'])
        assert joint['min_score_stamp'] == float(lowest['stamp'])
        assert joint['max_acceleration'] == max(float(r['acceleration']) for r in graded)
        assert joint['max_deflection'] == max(float(r['deflection']) for r in graded)
        assert joint['high'] == sum(r['grade'] == 'high' for r in graded) / (len(rows) / 6)
    text = (out / 'summary.md').read_text()
    assert '| joint_6 |' in text and '| paired_exact | 800 |' in text
    assert 'rejected_length_mismatch' not in text          # zero counters: in summary.json only
    png = (out / 'timeline.png').read_bytes()
    assert png.startswith(b'\x89PNG') and len(png) > 20000
    assert not list(out.glob('.*.tmp'))            # nothing left aside


@pytest.mark.parametrize('stale_timeout, watch_ms, watchdog_ticks', [
    (1.0, 500, 5), (0.4, 200, 14), (2.0, 500, 5)])
def test_rate_zero_gives_one_row_per_joint_state_and_the_watchdog_in_a_gap(
        tmp_path, stale_timeout, watch_ms, watchdog_ticks):
    stream = Stream(DEFAULTS, 100.0, 6.0, seed=1)
    position, velocity, effort = stream.joint_states()
    _, serialize = serializer('mcap')
    messages = []
    gap = (stream.stamps_ns >= stream.stamps_ns[200]) & (stream.stamps_ns < stream.stamps_ns[500])
    for k, stamp in enumerate(stream.stamps_ns.tolist()):
        if not gap[k]:                                      # 3 s without data
            messages.append(('/joint_states', stamp + MS,
                             serialize(stamp, NAMES, position[k], velocity[k], effort[k])))
    path = tmp_path / 'gap'
    write_messages(path, 'mcap', messages)
    values = _values(stability_rate_hz=0.0, deflection_source='torque_sensor',
                     stale_timeout=stale_timeout)
    report, monitor, summary = analyze([path], values, out_dir=tmp_path, progress=False)
    rows = _read_csv(tmp_path / 'stability.csv')
    stamps = [r['stamp'] for r in rows[::6]]
    used = monitor.accepted['joint_states']
    assert used == 300
    # The watchdog (every min(0.5, stale_timeout / 2) s from the start of the recording)
    # publishes when nothing was for that long: ticks a period after the last message on.
    first = stream.stamps_ns[0] + MS
    last_before = stream.stamps_ns[199] + MS
    resumed = stream.stamps_ns[500] + MS
    watch = watch_ms * MS
    ticks = [t for t in range(first + watch, resumed, watch) if t - last_before >= watch]
    assert len(ticks) == watchdog_ticks
    assert summary['assessments'] == used + len(ticks)
    # Watchdog rows carry the stamp of the newest joint state used, and go STALE after
    # stale_timeout (the gap is 3 s).
    last_stamp = _stamp_text(stream.stamps_ns[199])
    assert stamps.count(last_stamp) == 1 + len(ticks)
    watchdog_rows = [r for r in rows if r['stamp'] == last_stamp][6:]
    grades = [r['grade'] for r in watchdog_rows]
    assert grades[-6:] == ['stale'] * 6 and grades[:6] != ['stale'] * 6


def test_parameters_are_taken_as_the_node_takes_them(recordings, tmp_path):
    first, second = tmp_path / 'a.yaml', tmp_path / 'b.yaml'
    first.write_text('/**:\n  ros__parameters:\n    stability_rate_hz: 5.0\n'
                     'monitor_node:\n  ros__parameters:\n    stale_timeout: 2.0\n'
                     'sim_node:\n  ros__parameters:\n    stale_timeout: 9.0\n')
    second.write_text('monitor_node:\n  ros__parameters:\n    stability_rate_hz: 20.0\n')
    out = tmp_path / 'out'
    assert main([str(recordings['mcap']), '--out', str(out), '--params-file', str(first),
                 '--params-file', str(second)]) == 0
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['stability_rate_hz'] == 20.0 and summary['assessments'] == 159
    assert main([str(recordings['mcap']), '--out', str(out), '--params-file', str(first),
                 '--params-file', str(second), '-p', 'stability_rate_hz:=2']) == 0
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['stability_rate_hz'] == 2.0 and summary['assessments'] == 15


def test_an_invalid_parameter_is_the_nodes_error(recordings, tmp_path, capsys):
    assert main([str(recordings['mcap']), '--out', str(tmp_path / 'o'), '-p',
                 'estimation_polyorder:=0']) == 1
    err = capsys.readouterr().err
    with pytest.raises(ParameterError) as caught:
        resolve(dict(DEFAULTS, estimation_polyorder=0), MONITOR_PARAMETERS)
    assert err == f'stability_analyze: {caught.value}\n'
    assert "invalid parameter 'estimation_polyorder'" in err
    assert not (tmp_path / 'o' / 'stability.csv').exists()


def _fails(capsys, args, *fragments):
    assert main(args) == 1
    err = capsys.readouterr().err
    for fragment in fragments:
        assert fragment in err, err
    return err


def test_bad_input_is_a_clear_error_and_leaves_nothing(recordings, tmp_path, capsys):
    out = tmp_path / 'out'
    err = _fails(capsys, [str(tmp_path / 'nothing'), '--out', str(out)])
    assert err == f'stability_analyze: {tmp_path / "nothing"}: no such file or directory\n'
    plain = tmp_path / 'plain'
    plain.mkdir()
    err = _fails(capsys, [str(plain), '--out', str(out)])
    assert err == (f'stability_analyze: {plain}: not a rosbag2 recording (a directory without '
                   'metadata.yaml or .mcap / .db3 files)\n')
    text = tmp_path / 'notes.txt'
    text.write_text('hello')
    err = _fails(capsys, [str(recordings['mcap']), str(text), '--out', str(out)])
    assert err == (f'stability_analyze: {text}: not a recording (expected a rosbag2 directory, '
                   'an .mcap or .db3 file, or a ROS 1 .bag)\n')
    garbage = tmp_path / 'garbage.mcap'
    garbage.write_bytes(os.urandom(4096))
    # Not an MCAP file at all (it has no footer either: no salvage is tried).
    _fails(capsys, [str(garbage), '--out', str(out)],
           f'stability_analyze: {garbage}: cannot read the recording (not an MCAP file')
    broken = tmp_path / 'broken.db3'
    broken.write_bytes(b'SQLite format 3\x00' + os.urandom(2000))
    _fails(capsys, [str(broken), '--out', str(out)],
           f'stability_analyze: {broken}: cannot read the recording (')
    # The reader's error is named: its type, then its text.
    zeros = tmp_path / 'zeros.db3'
    zeros.write_bytes(b'SQLite format 3\x00' + bytes(2000))
    _fails(capsys, [str(zeros), '--out', str(out)],
           f'stability_analyze: {zeros}: cannot read the recording (ReaderError: Cannot open '
           f'database {zeros}: file is not a database)')
    _fails(capsys, [str(recordings['mcap']), str(garbage), '--out', str(out)],
           f'stability_analyze: {garbage}: cannot read the recording (not an MCAP file')
    _fails(capsys, [str(recordings['mcap']), str(broken), '--out', str(out)],
           f'stability_analyze: {recordings["mcap"]}, {broken}: cannot read the recording (')
    ros1 = recordings['ros1'].read_bytes()
    cut_bag = tmp_path / 'cut.bag'
    cut_bag.write_bytes(ros1[:len(ros1) // 2])
    _fails(capsys, [str(cut_bag), '--out', str(out)], 'cut.bag')
    # Damaged in the middle: found while reading, after the outputs were opened.
    damaged = tmp_path / 'damaged.bag'
    damaged.write_bytes(ros1[:len(ros1) // 2] + b'\x07' * 4096 + ros1[len(ros1) // 2 + 4096:])
    _fails(capsys, [str(damaged), '--out', str(out), '--write-bag', str(tmp_path / 'result')],
           f'stability_analyze: {damaged}: corrupt or truncated recording (ReaderError: ')
    assert not out.exists()                         # made by the run, removed with it
    assert not list(tmp_path.glob('result*'))
    # With others: every bag read is named.
    _fails(capsys, [str(recordings['ros1']), str(damaged), '--out', str(out)],
           f'stability_analyze: {recordings["ros1"]}, {damaged}: corrupt or truncated recording '
           '(ReaderError: ')


def test_messages_a_damaged_mcap_file_loses_are_counted_and_said(recordings, tmp_path,
                                                                 capsys):
    """A damaged chunk is skipped by rosbags silently; the index's counts show the loss."""
    data = next(recordings['mcap'].glob('*.mcap')).read_bytes()
    damaged = tmp_path / 'damaged.mcap'
    middle = len(data) // 2
    damaged.write_bytes(data[:middle] + b'\x07' * 4096 + data[middle + 4096:])
    out = tmp_path / 'out'
    assert main([str(damaged), '--out', str(out)]) == 0
    summary = json.loads((out / 'summary.json').read_text())
    messages = summary['messages']
    read = messages['received_joint_states'] + messages['received_motor_states']
    assert summary['messages_listed'] == 1600 and 0 < read < 1600
    assert summary['messages_unread'] == 1600 - read
    warning = (f'{1600 - read} of the 1600 messages the recording lists on the topics read '
               'could not be read (a damaged file?)')
    # What was read is also too short for the vibration band's bottom (vibration_short).
    err = capsys.readouterr().err.splitlines()
    assert err[0] == f'stability_analyze: warning: {warning}' and len(err) == 2
    assert err[1].startswith('stability_analyze: warning: the recording holds ')
    assert f'- **messages_unread**: {warning}.' in (out / 'summary.md').read_text(
        encoding='utf-8')
    assert summary['warnings'][0] == {'code': 'messages_unread', 'message': warning,
                                      'joints': []}
    assert [w['code'] for w in summary['warnings']] == ['messages_unread', 'vibration_short']
    assert main([str(recordings['mcap']), '--out', str(out)]) == 0
    assert json.loads((out / 'summary.json').read_text())['messages_unread'] == 0
    assert capsys.readouterr().err == ''


def test_missing_topic_lists_those_there_are(recordings, tmp_path, capsys):
    out = tmp_path / 'out'
    err = _fails(capsys, [str(recordings['sqlite3']), '--out', str(out), '--joint-states',
                          '/arm/js'])
    assert err == ('stability_analyze: no topic /arm/js in the recording; it has: /joint_states '
                   '(sensor_msgs/msg/JointState), /motor_states (sensor_msgs/msg/JointState)\n')
    writer, _ = open_writer(tmp_path / 'empty', 'mcap')
    writer.close()
    _fails(capsys, [str(tmp_path / 'empty'), '--out', str(out)],
           'no topic /joint_states in the recording; it has: no topics')
    err = _fails(capsys, [str(recordings['sqlite3']), '--out', str(out), '--motor-states', '/x'],
                 'no topic /x')
    assert err.endswith('(deflection_source: dual_encoder reads the motor states; without them '
                        'use -p deflection_source:=torque_sensor, where effort is the joint '
                        'torque, or model; or --motor-states TOPIC)\n')
    # Without dual encoders the motor-state topic is not needed.
    assert main([str(recordings['sqlite3']), '--out', str(out), '--motor-states', '/x', '-p',
                 'deflection_source:=torque_sensor']) == 0


def test_a_topic_of_another_type_is_refused(tmp_path, capsys):
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    writer, add = open_writer(tmp_path / 'typed', 'mcap')
    connection = add('/joint_states', 'std_msgs/msg/Float64MultiArray')
    array = store.types['std_msgs/msg/Float64MultiArray'](
        layout=store.types['std_msgs/msg/MultiArrayLayout'](dim=[], data_offset=0),
        data=np.zeros(6))
    writer.write(connection, 1, store.serialize_cdr(array, 'std_msgs/msg/Float64MultiArray'))
    writer.close()
    _fails(capsys, [str(tmp_path / 'typed'), '--out', str(tmp_path / 'out')],
           'topic /joint_states has type std_msgs/msg/Float64MultiArray',
           'expected sensor_msgs/msg/JointState')


def test_a_topic_of_two_other_types_names_both(tmp_path, capsys):
    from test_recording_merged import other_type_recordings
    _fails(capsys, [str(p) for p in other_type_recordings(tmp_path, 'mcap')] + [
        '--out', str(tmp_path / 'out')],
           'topic /joint_states has type std_msgs/msg/Float64, std_msgs/msg/String; expected '
           'sensor_msgs/msg/JointState')


def test_a_topic_that_also_carries_another_type_is_read_for_its_joint_states(tmp_path):
    # Two recordings merged: one's /joint_states are JointStates, the other's Float64s.
    # Before: "topic /joint_states has type ..., std_msgs/msg/Float64 ..." for the whole.
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    _, serialize = serializer('mcap')
    stream = Stream(DEFAULTS, 100.0, 3.0, seed=4)
    position, velocity, effort = stream.joint_states()
    write_messages(tmp_path / 'joints', 'mcap', [
        ('/joint_states', stamp + ARRIVAL_DELAY_NS[1], serialize(
            stamp, NAMES, position[k], velocity[k], effort[k]))
        for k, stamp in enumerate(stream.stamps_ns.tolist())])
    writer, add = open_writer(tmp_path / 'numbers', 'mcap')
    number = add('/joint_states', 'std_msgs/msg/Float64')
    value = store.serialize_cdr(store.types['std_msgs/msg/Float64'](data=1.0),
                                'std_msgs/msg/Float64')
    first = int(stream.stamps_ns[0]) + ARRIVAL_DELAY_NS[1]
    for k in range(7):
        # Within the joint states' span: the analysis's timers start with the recording.
        writer.write(number, first + 1 + k * 100_000_000, value)
    writer.close()
    torque = ['-p', 'deflection_source:=torque_sensor']
    assert main([str(tmp_path / 'joints'), '--out', str(tmp_path / 'alone'), *torque]) == 0
    assert main([str(tmp_path / 'joints'), str(tmp_path / 'numbers'), '--out',
                 str(tmp_path / 'merged'), *torque]) == 0
    assert (tmp_path / 'merged' / 'stability.csv').read_text() == \
        (tmp_path / 'alone' / 'stability.csv').read_text()
    summary = json.loads((tmp_path / 'merged' / 'summary.json').read_text(encoding='utf-8'))
    other, = [w for w in summary['warnings'] if w['code'] == 'other_types']
    assert other['message'] == ('topic /joint_states also carries std_msgs/msg/Float64 (7 '
                                'message(s), not read): its sensor_msgs/msg/JointState '
                                'messages are read')


def test_malformed_messages_in_a_bag_are_counted_as_the_node_counts_them(tmp_path):
    _, serialize = serializer('sqlite3')
    stream = Stream(DEFAULTS, 100.0, 3.0, seed=2)
    position, velocity, effort = stream.joint_states()
    stamps = stream.stamps_ns.tolist()
    messages = []
    for k, stamp in enumerate(stamps):
        p, v, names = position[k], velocity[k], list(NAMES)
        data = None
        if k in (10, 11, 12):
            p = p[:4]                                          # length_mismatch x3
        elif k in (20, 21):
            names[3] = 'joint_1'                               # duplicate_names x2
        elif k in (30, 31, 32, 33):
            v = v.copy()
            v[1] = float('nan')                                # non_finite x4
        elif k in (40,):
            names[5] = 'gripper'                               # unknown_joint x1
        elif k in (50, 51):
            data = bytes(serialize(stamp, names, p, v, effort[k]))[:-9]   # malformed x2
        elif k in (60, 61, 62, 63, 64):
            stamp = stamps[k - 5]                               # stamp_not_increasing x5
        elif k == 70:
            names = []                                          # empty_name x1
            p = v = []
        if data is None:
            data = serialize(stamp, names, p, v, effort[k][:len(names)])
        messages.append(('/joint_states', stamps[k] + MS, data))
    path = tmp_path / 'faulty'
    write_messages(path, 'sqlite3', messages)
    _, _, summary = analyze([path], _values(deflection_source='model'), progress=False)
    counts = summary['messages']
    assert counts['received_joint_states'] == 300
    assert {key: counts[f'rejected_{key}'] for key in (
        'length_mismatch', 'duplicate_names', 'non_finite', 'unknown_joint', 'malformed',
        'stamp_not_increasing', 'empty_name', 'no_known_joints', 'frozen')} == {
        'length_mismatch': 3, 'duplicate_names': 2, 'non_finite': 4, 'unknown_joint': 1,
        'malformed': 2, 'stamp_not_increasing': 5, 'empty_name': 1, 'no_known_joints': 0,
        'frozen': 0}
    assert counts['accepted_joint_states'] == 300 - 3 - 2 - 2 - 5 - 1


def test_other_topics_in_the_recording_are_not_read(tmp_path):
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    _, serialize = serializer('mcap')
    stream = Stream(DEFAULTS, 100.0, 2.0, seed=3)
    position, velocity, effort = stream.joint_states()
    writer, add = open_writer(tmp_path / 'mixed', 'mcap')
    joints, chatter = add('/joint_states'), add('/chatter', 'std_msgs/msg/String')
    text = store.serialize_cdr(store.types['std_msgs/msg/String'](data='hi'),
                               'std_msgs/msg/String')
    for k, stamp in enumerate(stream.stamps_ns.tolist()):
        writer.write(chatter, stamp, text)
        writer.write(joints, stamp + MS, serialize(stamp, NAMES, position[k], velocity[k],
                                                   effort[k]))
    writer.close()
    report, _, summary = analyze([tmp_path / 'mixed'], _values(deflection_source='model'),
                                 progress=False)
    assert report.values == []             # kept only when asked (for calibration)
    counts = summary['messages']
    assert counts['received_joint_states'] == counts['accepted_joint_states'] == 200
    assert counts['rejected_malformed'] == 0
    assert summary['messages_listed'] == 200 and summary['messages_unread'] == 0


@pytest.mark.parametrize('chunk', [None, 397])
def test_joint_states_waiting_for_a_motor_state_at_the_end_are_settled(tmp_path, monkeypatch,
                                                                       chunk):
    # Dual encoders, rate 0: the last 3 joint states have no motor state of their stamp.
    # After the recording they wait motor_state_max_age no more, and pair with the nearest;
    # also when the last chunk read is full and the next one empty (397 messages).
    import crb_stability.analyze.run as analyze_module
    if chunk is not None:
        monkeypatch.setattr(analyze_module, 'CHUNK', chunk)
    stream = Stream(DEFAULTS, 100.0, 2.0, seed=4)
    position, velocity, effort = stream.joint_states()
    motor = stream.motor_states()
    _, serialize = serializer('mcap')
    messages = []
    for k, stamp in enumerate(stream.stamps_ns.tolist()):
        if k < 197:
            messages.append(('/motor_states', stamp + MS, serialize(
                stamp, NAMES, motor[0][k], motor[1][k], motor[2][k])))
        messages.append(('/joint_states', stamp + 2 * MS, serialize(
            stamp, NAMES, position[k], velocity[k], effort[k])))
    write_messages(tmp_path / 'late', 'mcap', messages)
    _, _, summary = analyze([tmp_path / 'late'], _values(stability_rate_hz=0.0),
                            progress=False)
    counts = summary['messages']
    assert (counts['paired_exact'], counts['paired_approximate']) == (197, 3)
    assert summary['assessments'] == counts['accepted_joint_states'] == 200


def test_a_bag_without_a_usable_joint_state_is_an_error(tmp_path, capsys):
    _, serialize = serializer('mcap')
    messages = [('/joint_states', 1000 + k, serialize(1000 + k, ['a', 'b'], [0.0, 0.0],
                                                      [0.0, 0.0], [])) for k in range(20)]
    write_messages(tmp_path / 'other', 'mcap', messages)
    err = _fails(capsys, [str(tmp_path / 'other'), '--out', str(tmp_path / 'out'), '-p',
                          'deflection_source:=model'])
    assert err == ('stability_analyze: no usable joint state on /joint_states '
                   '(received_joint_states 20, rejected_no_known_joints 20)\n')
    assert not (tmp_path / 'out' / 'stability.csv').exists()
    # A topic with no message at all: said so.
    writer, add = open_writer(tmp_path / 'empty', 'sqlite3')
    add('/joint_states')
    writer.close()
    err = _fails(capsys, [str(tmp_path / 'empty'), '--out', str(tmp_path / 'out'), '-p',
                          'deflection_source:=model'])
    assert err == 'stability_analyze: no usable joint state on /joint_states (empty)\n'
    assert not list((tmp_path / 'out').glob('.stability.csv.*.tmp'))


@pytest.mark.parametrize('storage', ['mcap', 'ros1'])
def test_write_bag_holds_the_inputs_and_stability_as_published(recordings, storage, tmp_path):
    from rosbags.typesys import get_typestore, Stores
    out, bag = tmp_path / 'out', tmp_path / 'result'
    assert main([str(recordings[storage]), '--out', str(out), '--write-bag', str(bag)]) == 0
    rows = _read_csv(out / 'stability.csv')
    vibration_rows = _read_csv(out / 'vibration.csv')
    estimates = len(vibration_rows) // 6
    assert estimates == 8                     # 1 Hz
    times = [float(r['time']) for r in vibration_rows[::6]]
    # On the receive clock from the first message (a motor state): each estimate falls when
    # its joint state arrives, 0.05 ms after the motor state of the same stamp.
    after = (ARRIVAL_DELAY_NS[1] - ARRIVAL_DELAY_NS[0]) * 1e-9
    assert times == pytest.approx([t - 0.01 + after for t in range(1, 9)], abs=1e-9)
    levels = [r['level'] for r in vibration_rows]
    # From the first second: the bands above 3 Hz hold 3 cycles of their lowest frequency.
    assert 'stale' not in levels
    store = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([bag]) as reader:
        topics = {name: info.msgcount for name, info in reader.topics.items()}
        assert topics == {'/joint_states': 800, '/motor_states': 800, '/stability': 79,
                          '/stability_scores': 79, '/vibration': estimates,
                          '/vibration_frequencies': estimates}
        vibration = [store.deserialize_cdr(raw, c.msgtype) for c, _, raw in reader.messages(
            [c for c in reader.connections if c.topic == '/vibration'])]
        arrays = [store.deserialize_cdr(raw, c.msgtype) for c, _, raw in reader.messages(
            [c for c in reader.connections if c.topic == '/stability'])]
        scores = [store.deserialize_cdr(raw, c.msgtype) for c, _, raw in reader.messages(
            [c for c in reader.connections if c.topic == '/stability_scores'])]
        joints = [store.deserialize_cdr(raw, c.msgtype) for c, _, raw in reader.messages(
            [c for c in reader.connections if c.topic == '/joint_states'])]
    stream = Stream(DEFAULTS, 100.0, 8.0, seed=5)
    np.testing.assert_array_equal(joints[17].position, stream.joint_states()[0][17])
    for k, (array, score) in enumerate(zip(arrays, scores)):
        assert [s.name for s in array.status] == list(NAMES)
        assert score.layout.dim[0].label == 'joints' and score.layout.dim[0].size == 6
        for j, status in enumerate(array.status):
            row = rows[6 * k + j]
            values = {kv.key: kv.value for kv in status.values}
            assert values['grade'] == row['grade']
            if row['grade'] == 'stale':
                assert status.level == 3 and math.isnan(score.data[j])
            else:
                assert values['score'] == row['score'] and float(row['score']) == score.data[j]
                assert status.level == {'high': 0, 'medium': 1, 'low': 2}[row['grade']]
        sec, nsec = rows[6 * k]['stamp'].split('.')
        assert (array.header.stamp.sec, array.header.stamp.nanosec) == (int(sec), int(nsec))
    for k, array in enumerate(vibration):             # /vibration: vibration.csv's estimates
        for j, status in enumerate(array.status):
            row = vibration_rows[6 * k + j]
            values = {kv.key: kv.value for kv in status.values}
            assert status.name == row['joint'] and values['cause'] == row['cause']
            assert status.level == {'ok': 0, 'warn': 1, 'error': 2, 'stale': 3}[row['level']]
            if row['frequency']:
                assert values['frequency'] == row['frequency']
        sec, nsec = vibration_rows[6 * k]['stamp'].split('.')
        assert (array.header.stamp.sec, array.header.stamp.nanosec) == (int(sec), int(nsec))


@pytest.mark.parametrize('chunk', [1, 7, 100, 800])
def test_any_chunk_size_gives_the_same_report(recordings, tmp_path, monkeypatch, chunk):
    """Chunks end anywhere, also exactly at the end (1 600 messages): the report is the same."""
    import crb_stability.analyze.run as analyze_module
    expected = tmp_path / 'one_chunk'
    expected.mkdir()
    values = _values()
    _, _, summary = analyze([recordings['mcap']], values, out_dir=expected, progress=False)
    monkeypatch.setattr(analyze_module, 'CHUNK', chunk)
    chunked = tmp_path / 'chunked'
    chunked.mkdir()
    _, _, chunked_summary = analyze([recordings['mcap']], values, out_dir=chunked,
                                    progress=False)
    assert chunked_summary == summary and summary['assessments'] == 79
    assert (chunked / 'stability.csv').read_text() == (expected / 'stability.csv').read_text()


def test_a_tick_at_an_instant_split_between_chunks_sees_all_its_messages(tmp_path,
                                                                         monkeypatch):
    """Joint states 10 and 11 arrive at a rate tick; a chunk ends between them."""
    import crb_stability.analyze.run as analyze_module
    stream = Stream(DEFAULTS, 100.0, 1.0, seed=8)
    position, velocity, effort = stream.joint_states()
    _, serialize = serializer('mcap')
    start = int(stream.stamps_ns[0]) + MS
    arrival = [start + (k * 10 * MS if k not in (10, 11) else 100 * MS) for k in range(100)]
    arrival[9] = start + 95 * MS
    write_messages(tmp_path / 'tick', 'mcap', [
        ('/joint_states', arrival[k], serialize(stamp, NAMES, position[k], velocity[k],
                                                effort[k]))
        for k, stamp in enumerate(stream.stamps_ns.tolist())])
    rows = {}
    for chunk in (11, analyze_module.CHUNK):
        monkeypatch.setattr(analyze_module, 'CHUNK', chunk)
        (tmp_path / str(chunk)).mkdir()
        analyze([tmp_path / 'tick'], _values(deflection_source='torque_sensor'),
                out_dir=tmp_path / str(chunk), progress=False)
        rows[chunk] = _read_csv(tmp_path / str(chunk) / 'stability.csv')
    # The tick at 100 ms used joint state 11 (the newest of that instant) either way.
    assert rows[11][0]['stamp'] == _stamp_text(stream.stamps_ns[11])
    assert rows[11] == rows[analyze_module.CHUNK]


def test_messages_received_at_one_instant_are_all_used(tmp_path, monkeypatch, capsys):
    """A recording whose receive times are all equal (a converted bag) loses no chunk."""
    import crb_stability.analyze.run as analyze_module
    stream = Stream(DEFAULTS, 100.0, 3.0, seed=7)
    position, velocity, effort = stream.joint_states()
    motor = stream.motor_states()[0]
    _, serialize = serializer('mcap')
    when = int(stream.stamps_ns[-1])
    messages = []
    for k, stamp in enumerate(stream.stamps_ns.tolist()):
        messages.append(('/motor_states', when, serialize(stamp, NAMES, motor[k], [], [])))
        messages.append(('/joint_states', when, serialize(stamp, NAMES, position[k],
                                                          velocity[k], effort[k])))
    write_messages(tmp_path / 'flat', 'mcap', messages)
    for chunk in (100, 600, analyze_module.CHUNK):
        monkeypatch.setattr(analyze_module, 'CHUNK', chunk)
        _, monitor, summary = analyze([tmp_path / 'flat'], _values(), progress=False,
                                      write_bag=tmp_path / 'result')
        assert monitor.accepted == {'joint_states': 300, 'motor_states': 300,
                                    'command_states': 0}, chunk
        assert summary['messages']['paired_exact'] == 300
        # --write-bag keeps messages of one instant in the order they were recorded.
        with AnyReader([tmp_path / 'result']) as reader:
            topic = {c.id: c.topic for c in reader.connections}
        written = _mcap_messages(next((tmp_path / 'result').glob('*.mcap')))
        inputs = [topic[channel] for _, channel in written
                  if topic[channel] in ('/motor_states', '/joint_states')]
        assert inputs == [m[0] for m in messages]
    # No time passes, so no assessment: nothing to calibrate from.
    _fails(capsys, [str(tmp_path / 'flat'), '--out', str(tmp_path / 'out'), '--calibrate',
                    str(tmp_path / 'fitted.yaml')],
           "invalid parameter 'fuzzy.acceleration': no valid acceleration for joint(s) "
           "['joint_1', 'joint_2', 'joint_3', 'joint_4', 'joint_5', 'joint_6'] in the "
           'recording: cannot calibrate them')
    assert not (tmp_path / 'fitted.yaml').exists()


def test_the_same_topic_for_joint_and_motor_states_is_refused(recordings, tmp_path, capsys):
    err = _fails(capsys, [str(recordings['mcap']), '--out', str(tmp_path / 'o'),
                          '--motor-states', '/joint_states'])
    assert err == ('stability_analyze: --joint-states and --motor-states name the same topic\n')


def _mcap_messages(path):
    """Return (log time, channel id) of an uncompressed MCAP file's messages, in file order."""
    import struct
    data = path.read_bytes()

    def records(buffer, offset, end):
        while offset + 9 <= end:
            opcode, length = buffer[offset], struct.unpack_from('<Q', buffer, offset + 1)[0]
            yield opcode, offset + 9, length
            offset += 9 + length

    times = []
    for opcode, start, _ in records(data, 8, len(data) - 8):
        if opcode == 0x06:                                     # a chunk: its records inside
            name_length = struct.unpack_from('<I', data, start + 28)[0]
            assert data[start + 32:start + 32 + name_length] == b'', 'compressed chunk'
            size_at = start + 32 + name_length
            size = struct.unpack_from('<Q', data, size_at)[0]
            for inner, at, _ in records(data, size_at + 8, size_at + 8 + size):
                if inner == 0x05:                              # a message
                    channel, _, log_time = struct.unpack_from('<HIQ', data, at)
                    times.append((log_time, channel))
    return times


def test_the_written_bag_is_in_time_order_in_the_file(recordings, tmp_path):
    """A player reading the file front to back (no index) sees the messages in time order."""
    bag = tmp_path / 'result'
    assert main([str(recordings['mcap']), '--out', str(tmp_path / 'out'), '--write-bag',
                 str(bag)]) == 0
    times = [time for time, _ in _mcap_messages(next(bag.glob('*.mcap')))]
    assert len(times) == 800 + 800 + 79 + 79 + 8 + 8        # and 8 vibration estimates
    assert times == sorted(times)


def test_write_bag_replaces_its_own_earlier_result_and_nothing_beside_it(
        recordings, tmp_path, capsys):
    bag = tmp_path / 'result'
    partial = tmp_path / 'result.partial'            # a user's folder of that name: not ours
    partial.mkdir()
    (partial / 'metadata.yaml').write_text('not a bag')
    for _ in range(2):                               # the second run replaces the first's bag
        assert main([str(recordings['sqlite3']), '--out', str(tmp_path / 'out'), '--write-bag',
                     str(bag)]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == str(bag)
    assert sorted(p.name for p in tmp_path.iterdir()) == ['out', 'result', 'result.partial']
    assert (partial / 'metadata.yaml').read_text() == 'not a bag'
    # No 'partial' in any final name: the storage file is named after the bag, as recorded.
    assert sorted(p.name for p in bag.iterdir()) == ['metadata.yaml', 'result.mcap']
    assert 'result.mcap' in (bag / 'metadata.yaml').read_text()
    assert 'partial' not in (bag / 'metadata.yaml').read_text()
    with AnyReader([bag]) as reader:
        assert reader.topics['/stability'].msgcount == 79


def test_a_failed_analysis_leaves_no_bag_and_no_partial(tmp_path, capsys):
    _, serialize = serializer('mcap')
    messages = [('/joint_states', 1000 + k, serialize(1000 + k, ['a'], [0.0], [], []))
                for k in range(5)]
    write_messages(tmp_path / 'other', 'mcap', messages)
    _fails(capsys, [str(tmp_path / 'other'), '--out', str(tmp_path / 'out'), '--write-bag',
                    str(tmp_path / 'result'), '-p', 'deflection_source:=model'],
           'no usable joint state on /joint_states')
    # No bag, no partial, and no --out folder: it was made by this run and stayed empty.
    assert sorted(p.name for p in tmp_path.iterdir()) == ['other']
    # A folder that was there before is kept, and so is one with something in it.
    (tmp_path / 'kept').mkdir()
    _fails(capsys, [str(tmp_path / 'other'), '--out', str(tmp_path / 'kept'), '-p',
                    'deflection_source:=model'], 'no usable joint state on /joint_states')
    _fails(capsys, [str(tmp_path / 'nothing_here'), '--out', str(tmp_path / 'a' / 'b')],
           'nothing_here')
    assert sorted(p.name for p in tmp_path.iterdir()) == ['kept', 'other']


def test_a_malformed_ros1_message_is_written_to_the_bag_as_read(tmp_path):
    _, serialize = serializer('ros1')
    stream = Stream(DEFAULTS, 100.0, 1.0, seed=4)
    position, velocity, effort = stream.joint_states()
    messages = [('/joint_states', stamp + MS, serialize(stamp, NAMES, position[k], velocity[k],
                                                        effort[k]))
                for k, stamp in enumerate(stream.stamps_ns.tolist())]
    cut = bytes(messages[40][2])[:-9]
    messages[40] = (messages[40][0], messages[40][1], cut)
    source, bag = tmp_path / 'run.bag', tmp_path / 'result'
    write_messages(source, 'ros1', messages)
    report, monitor, summary = analyze([source], _values(deflection_source='torque_sensor'),
                                       write_bag=bag, progress=False)
    assert summary['messages']['rejected_malformed'] == 1
    with AnyReader([bag]) as reader:
        written = [bytes(raw) for c, _, raw in reader.messages(
            [c for c in reader.connections if c.topic == '/joint_states'])]
    assert len(written) == 100 and written[40] == cut
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    decoded = store.deserialize_cdr(written[41], JOINT_STATE_TYPE)  # the others: CDR
    np.testing.assert_array_equal(decoded.position, position[41])


def test_outputs_are_utf8_whatever_the_locale(tmp_path, capsys, c_locale):
    """Non-ASCII names and units survive a C locale (ASCII encoding outside UTF-8 mode)."""
    import yaml
    names = tuple(f'gelenk_{i}_ä' for i in range(1, 7))
    bag = tmp_path / 'run'          # ASCII: rosbags reads metadata.yaml in the locale's encoding
    write_stream(bag, 'mcap', Stream(DEFAULTS, 100.0, 5.0, seed=6), names)
    params = tmp_path / 'arm.yaml'
    params.write_text(yaml.safe_dump({'/**': {'ros__parameters': dict(
        DEFAULTS, joint_names=list(names))}}, allow_unicode=True), encoding='utf-8')
    out, calibration = tmp_path / 'out', tmp_path / 'fitted.yaml'
    with c_locale():
        code = main([str(bag), '--out', str(out), '--params-file', str(params), '--calibrate',
                     str(calibration), '-p', 'deflection_source:=torque_sensor'])
    assert code == 0, capsys.readouterr().err
    assert _read_csv(out / 'stability.csv')[5]['joint'] == 'gelenk_6_ä'
    assert list(json.loads((out / 'summary.json').read_text(encoding='utf-8'))['joints']) == \
        list(names)
    text = (out / 'summary.md').read_text(encoding='utf-8')
    assert '| gelenk_1_ä |' in text and 'max acceleration [m/s²]' in text
    assert calibration.read_text(encoding='utf-8').startswith('# crb_stability: a fuzzy design')


def test_progress_is_shown_on_a_terminal_only(recordings, tmp_path):
    controller, terminal = pty.openpty()
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parent.parent))
    process = subprocess.run([sys.executable, '-m', 'crb_stability.analyze',
                              str(recordings['mcap']), '--out', str(tmp_path / 'o')],
                             stdout=subprocess.PIPE, stderr=terminal, env=env, timeout=120)
    os.close(terminal)
    shown = b''
    while True:
        try:
            chunk = os.read(controller, 4096)
        except OSError:
            break
        if not chunk:
            break
        shown += chunk
    os.close(controller)
    assert process.returncode == 0
    assert b'1600/1600 messages (100 %)' in shown and b'messages/s' in shown


def test_progress_is_redrawn_at_most_every_0_2_s_and_ends_with_a_line(monkeypatch):
    import crb_stability.analyze.progress as analyze_module

    clock = iter([100.0, 100.1, 100.2, 100.35, 100.36])
    monkeypatch.setattr(analyze_module.time, 'monotonic', lambda: next(clock))
    terminal = _Terminal()
    progress = analyze_module.Progress(100_000, terminal)
    progress.update(1_500)                   # 0.1 s: shown (the first)
    progress.update(2_000)                   # 0.1 s later: not
    progress.update(5_000)                   # 0.25 s after the last shown
    progress.update(100_000, final=True)     # the last is always shown, with a new line
    assert terminal.getvalue() == (
        '\r1500/100000 messages (2 %), 15,000 messages/s'
        '\r5000/100000 messages (5 %), 14,286 messages/s'
        '\r100000/100000 messages (100 %), 277,778 messages/s\n')
    silent = io.StringIO()
    monkeypatch.setattr(analyze_module.time, 'monotonic', lambda: 1.0)
    quiet = analyze_module.Progress(0, silent)
    quiet.update(5, final=True)
    assert silent.getvalue() == ''
    # Right after the clock's origin the first update shows; 0.2 s later exactly, the next.
    clock = iter([0.0, 0.0, 0.2, 0.3])
    monkeypatch.setattr(analyze_module.time, 'monotonic', lambda: next(clock))
    early = _Terminal()
    one = analyze_module.Progress(1, early)
    one.update(0)
    one.update(1)
    one.update(1)
    assert early.getvalue() == ('\r0/1 messages (0 %), 0 messages/s'
                                '\r1/1 messages (100 %), 5 messages/s')
    clock = iter([5.0, 5.0])                 # no time passed, nothing to do: no division by 0
    monkeypatch.setattr(analyze_module.time, 'monotonic', lambda: next(clock))
    empty = _Terminal()
    analyze_module.Progress(0, empty).update(0, final=True)
    assert empty.getvalue() == '\r0/0 messages (0 %), 0 messages/s\n'


def test_progress_goes_to_the_stderr_of_the_moment(recordings, tmp_path, monkeypatch):
    """A caller that replaces sys.stderr (pytest, a GUI) gets progress there, not on the old."""
    import crb_stability.analyze.progress as analyze_module

    terminal = _Terminal()
    monkeypatch.setattr(sys, 'stderr', terminal)
    assert analyze_module.Progress(4).stream is terminal
    assert main([str(recordings['sqlite3']), '--out', str(tmp_path / 'o')]) == 0
    assert '1600/1600 messages (100 %)' in terminal.getvalue()


def test_relative_topics_are_read_from_the_root_as_the_recording_names_them(tmp_path):
    # As command_topic: `--joint-states arm/joint_states` is /arm/joint_states.
    bag = tmp_path / 'arm'
    write_stream(bag, 'mcap', Stream(DEFAULTS, 100.0, 2.0, seed=9), NAMES,
                 topics=('/arm/joint_states', '/arm/motor_states'))
    relative = analyze([bag], _values(), 'arm/joint_states', 'arm/motor_states',
                       progress=False)[2]
    absolute = analyze([bag], _values(), '/arm/joint_states', '/arm/motor_states',
                       progress=False)[2]
    assert relative['messages']['accepted_joint_states'] == 200
    assert relative['joints'] == absolute['joints']
    with pytest.raises(AnalysisError, match='no topic /joint_states in the recording'):
        analyze([bag], _values(), 'joint_states', 'arm/motor_states', progress=False)


def test_a_calibration_on_other_topics_reads_them_twice_and_shows_progress_once(
        tmp_path, monkeypatch):
    """--calibrate grades the recording again with the fitted design: same topics, silently."""
    bag = tmp_path / 'arm'
    write_stream(bag, 'mcap', Stream(DEFAULTS, 100.0, 5.0, seed=9), NAMES,
                 topics=('/arm/joint_states', '/arm/motor_states'))
    terminal = _Terminal()
    monkeypatch.setattr(sys, 'stderr', terminal)
    assert main([str(bag), '--out', str(tmp_path / 'o'), '--joint-states', '/arm/joint_states',
                 '--motor-states', '/arm/motor_states', '--calibrate',
                 str(tmp_path / 'fitted.yaml')]) == 0
    # The first analysis's progress only, and its one warning: 5 s hold no 3 cycles of 0.5 Hz.
    assert terminal.getvalue().count('\n') == 2
    assert terminal.getvalue().count('1000/1000 messages (100 %)') == 1
    assert terminal.getvalue().endswith(
        'stability_analyze: warning: the recording holds 4.99 s of joint states: no '
        'oscillation below 0.601 Hz could show its 3 cycles (vibration.min_frequency 0.5 Hz '
        'needs 6 s); record longer, or raise vibration.min_frequency\n')
    assert (tmp_path / 'fitted.yaml').read_text().startswith('# crb_stability')


def test_the_summary_keeps_the_first_window_advice_of_the_recording(tmp_path, monkeypatch):
    # 10 s at 5 Hz, then 10 s at 10 Hz, read in chunks of 16 messages: each part needs its own
    # advice; the summary gives the first, as the warning does.
    import crb_stability.analyze.run as analyze_module
    monkeypatch.setattr(analyze_module, 'CHUNK', 16)
    paths = [tmp_path / 'slow', tmp_path / 'faster']
    for path, rate, start in zip(paths, (5.0, 10.0), (START, START + 10 ** 10)):
        write_stream(path, 'mcap', Stream(DEFAULTS, rate, 10.0, start_ns=start, seed=3), NAMES,
                     velocity=False, motor_states=False)
    values = _values(deflection_source='model')
    faster = analyze(paths[1:], values, progress=False)[2]['window_advice']
    summary = analyze(paths, values, progress=False)[2]
    assert faster == ('estimation_window 0.1 s holds 2 sample(s) at the observed 10 Hz, the fit '
                      'needs 5: set estimation_window to at least 0.45 s')
    assert summary['window_advice'] == ('estimation_window 0.1 s holds 1 sample(s) at the '
                                        'observed 5 Hz, the fit needs 5: set estimation_window '
                                        'to at least 0.9 s')


def test_a_slow_position_only_stream_says_which_window_to_use(tmp_path, capsys):
    stream = Stream(DEFAULTS, 5.0, 30.0, seed=3)
    path = tmp_path / 'rws'
    write_stream(path, 'mcap', stream, NAMES, velocity=False, motor_states=False)
    out = tmp_path / 'out'
    assert main([str(path), '--out', str(out), '-p', 'deflection_source:=model']) == 0
    err = capsys.readouterr().err
    assert err.count('stability_analyze: warning:') == 2
    assert ('estimation_window 0.1 s holds 1 sample(s) at the observed 5 Hz, the fit needs 5: '
            'set estimation_window to at least 0.9 s') in err
    # The window is short: the acceleration is true to 11 Hz, above the modes (0.26-0.43 Hz).
    assert 'acceleration is true' not in err
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['window_advice'].startswith('estimation_window 0.1 s holds 1 sample(s)')
    assert all(joint['stale'] == 1.0 for joint in summary['joints'].values())
    assert [w['code'] for w in summary['warnings']] == ['window_advice', 'never_graded']
    assert main([str(path), '--out', str(out), '-p', 'deflection_source:=model', '-p',
                 'estimation_window:=0.9']) == 0
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['window_advice'] is None
    # A fit over 0.9 s is true only to 0.12 Hz (doc/model.md), below the modes; at 5 Hz only
    # degree 4 fits them (a window that holds 7 samples).
    assert [w['code'] for w in summary['warnings']] == ['acceleration_band']
    assert summary['acceleration_advice'] == (
        'the acceleration is true (gain within 5 %, phase within 10 deg) up to 0.122 Hz, below '
        "the model's mode of joint_1 0.299 Hz, joint_2 0.265 Hz, joint_3 0.376 Hz, joint_4 "
        '0.261 Hz, joint_5 0.409 Hz, joint_6 0.432 Hz: set estimation_polyorder 4 and '
        'estimation_window to at most 1.3 s (at degree 2 the window would be too short to hold '
        "the fit's samples at the observed rate) (doc/model.md)")
    assert main([str(path), '--out', str(out), '-p', 'deflection_source:=model', '-p',
                 'estimation_window:=1.3', '-p', 'estimation_polyorder:=4']) == 0
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['window_advice'] is None and summary['warnings'] == []
    assert all(joint['stale'] < 0.05 for joint in summary['joints'].values())


def test_a_written_bag_says_the_window_advice_in_its_stale_statuses(tmp_path):
    """As monitor_node's /stability does: the STALE message says which window to use."""
    from rosbags.typesys import get_typestore, Stores
    path, bag = tmp_path / 'rws', tmp_path / 'result'
    write_stream(path, 'mcap', Stream(DEFAULTS, 5.0, 30.0, seed=3), NAMES, velocity=False,
                 motor_states=False)
    assert main([str(path), '--out', str(tmp_path / 'out'), '--write-bag', str(bag), '-p',
                 'deflection_source:=model']) == 0
    store = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([bag]) as reader:
        messages = {status.message for c, _, raw in reader.messages(
            [c for c in reader.connections if c.topic == '/stability'])
            for status in store.deserialize_cdr(raw, c.msgtype).status}
    assert messages == {
        'no acceleration estimate: estimation_window 0.1 s holds 1 sample(s) at the observed '
        '5 Hz, the fit needs 5: set estimation_window to at least 0.9 s'}


def test_help_describes_every_option(capsys, monkeypatch):
    monkeypatch.setenv('COLUMNS', '100')
    with pytest.raises(SystemExit) as caught:
        main(['--help'])
    assert caught.value.code == 0
    assert capsys.readouterr().out == (
        'usage: stability_analyze [-h] --out DIR [--params-file F] [-p NAME:=VALUE]\n'
        '                         [--robot-description FILE.urdf] [--joint-states TOPIC]\n'
        '                         [--motor-states TOPIC] [--write-bag OUT] [--calibrate '
        'OUT.yaml]\n'
        '                         [--identify OUT.yaml] [--force] [--strict] [--jobs N]\n'
        '                         BAG [BAG ...]\n'
        '\n'
        'Grade the stability of every joint in a recording (rosbag2 or ROS 1 bag) as '
        'monitor_node would,\n'
        'and write a report.\n'
        '\n'
        'positional arguments:\n'
        '  BAG                   rosbag2 directory, .mcap or .db3 file, or ROS 1 .bag '
        'files\n'
        '\n'
        'options:\n'
        '  -h, --help            show this help message and exit\n'
        '  --out DIR             folder for stability.csv, vibration.csv, '
        'summary.json/.md, timeline.png,\n'
        '                        vibration.png\n'
        '  --params-file F       ROS 2 parameters file, as monitor_node takes it '
        '(repeatable; later files\n'
        '                        override earlier ones)\n'
        '  -p NAME:=VALUE        override one parameter, as ros2 run ... -p does\n'
        '  --robot-description FILE.urdf\n'
        "                        the arm's URDF (as robot_state_publisher takes it): each "
        "joint's moment of\n"
        '                        inertia M_ii(q) at its pose and the deflection less gravity '
        '(parameter\n'
        '                        robot_description; doc/model.md)\n'
        '  --joint-states TOPIC  JointState topic of the link side (default: /joint_states; '
        'with --jobs:\n'
        "                        joint_states in each recording's namespace)\n"
        '  --motor-states TOPIC  JointState topic of the motor side, read with '
        'dual_encoder (default:\n'
        '                        /motor_states; with --jobs: beside the joint states)\n'
        '  --write-bag OUT       also write a rosbag2 (MCAP) with the inputs, /stability '
        'and /vibration\n'
        '  --calibrate OUT.yaml  write a fuzzy design fitted to this recording of normal '
        'operation\n'
        "  --identify OUT.yaml   write the model's joint_stiffness and joint_damping "
        'identified from the\n'
        "                        recording's ringdowns\n"
        '  --force               replace outputs this tool did not write (only the files it '
        'writes;\n'
        '                        default: refuse them, and replace only its own earlier '
        'outputs)\n'
        '  --strict              exit 1 when the analysis has any warning (the outputs are '
        'written all the\n'
        '                        same)\n'
        '  --jobs N              analyse each BAG as a recording of its own, N at a time on '
        'local\n'
        '                        processes: DIR/<recording>/ each, and the fleet report (as '
        'stability_fleet\n'
        '                        --workers N)\n')


def test_a_name_no_node_declares_is_an_error_naming_the_nearest_one(recordings, tmp_path,
                                                                    capsys):
    """A typo is not silently the default: the file (or -p) and the nearest known name."""
    typo = tmp_path / 'my.yaml'
    typo.write_text('/**:\n  ros__parameters:\n    deflection_sorce: model\n')
    out = tmp_path / 'out'
    err = _fails(capsys, [str(recordings['mcap']), '--out', str(out), '--params-file',
                          str(typo)])
    assert err == (f"stability_analyze: {typo}: unknown parameter 'deflection_sorce' (did you "
                   "mean 'deflection_source'?)\n")
    err = _fails(capsys, [str(recordings['mcap']), '--out', str(out), '-p',
                          'stabilty_rate_hz:=5'])
    assert err == ("stability_analyze: -p: unknown parameter 'stabilty_rate_hz' (did you mean "
                   "'stability_rate_hz'?)\n")
    # A sim_node parameter in the shared section is known (sim_node reads the same file).
    shared = tmp_path / 'shared.yaml'
    shared.write_text('/**:\n  ros__parameters:\n    rate_hz: 100.0\n')
    assert main([str(recordings['mcap']), '--out', str(out), '--params-file', str(shared)]) == 0
    # A section without ros__parameters is one error with the file and line.
    bare = tmp_path / 'bare.yaml'
    bare.write_text('monitor_node:\n  deflection_source: model\n')
    err = _fails(capsys, [str(recordings['mcap']), '--out', str(tmp_path / 'out2'),
                          '--params-file', str(bare)])
    assert err == (f"stability_analyze: {bare}:1: section 'monitor_node' has no ros__parameters "
                   'mapping (expected monitor_node: {ros__parameters: {name: value, ...}})\n')
    assert not (tmp_path / 'out2').exists()


def test_the_recording_tools_help_describes_every_option_with_its_default(capsys):
    """Its --help: the output is OUT_BAG, every option described, the defaults shown."""
    from crb_stability.recording.cli import main as recording_main
    with pytest.raises(SystemExit):
        recording_main(['--help'])
    text = capsys.readouterr().out
    assert text.startswith('usage: crb_stability.recording [-h] [--seconds SECONDS]')
    assert 'OUT_BAG' in text and '(default: 60)' in text and '(default: 100)' in text
    assert '(default: mcap)' in text
    lines = text.split('options:', 1)[1].splitlines()
    entries = [k for k, line in enumerate(lines) if line.startswith('  -')]
    assert len(entries) == 10
    for k in entries:               # a description beside the option or on the next line
        beside = re.search(r'\S {2,}\S', lines[k].strip())
        below = k + 1 < len(lines) and lines[k + 1].startswith(' ' * 10)
        assert beside or below, lines[k]


def test_a_parameter_set_the_monitor_refuses_fails_before_any_output(recordings, tmp_path,
                                                                     capsys):
    import yaml
    without = {k: v for k, v in DEFAULTS.items() if k != 'joint_stiffness'}
    without['joint_names'] = [f'axis_{i}' for i in range(6)]   # not the packaged arm's
    params = tmp_path / 'arm.yaml'
    params.write_text(yaml.safe_dump({'/**': {'ros__parameters': without}}))
    out = tmp_path / 'out'
    err = _fails(capsys, [str(recordings['mcap']), '--out', str(out), '--params-file',
                          str(params), '-p', 'deflection_source:=model'])
    assert err == ("stability_analyze: invalid parameter 'joint_stiffness': missing; "
                   'deflection_source model needs it (one positive value per joint '
                   '[N m/rad])\n')
    assert not out.exists()


def test_usage_errors_exit_2(capsys, monkeypatch):
    with pytest.raises(SystemExit) as caught:
        main(['some.bag'])                                      # no --out
    assert caught.value.code == 2
    # Without arguments given, main reads the command line.
    monkeypatch.setattr(sys, 'argv', ['stability_analyze', '--help'])
    with pytest.raises(SystemExit) as caught:
        main()
    assert caught.value.code == 0 and capsys.readouterr().out.startswith('usage: ')


def test_the_output_folder_is_made_with_its_parents(recordings, tmp_path):
    out = tmp_path / 'reports' / 'today' / 'arm1'
    assert main([str(recordings['sqlite3']), '--out', str(out)]) == 0
    assert (out / 'stability.csv').is_file()
    assert main([str(recordings['sqlite3']), '--out', str(out)]) == 0   # and again: it exists


# ---- the report's pieces on hand-made assessments ------------------------------------------

START = 1_700_000_000 * 10 ** 9


def _assessments(valid, score, grade, acceleration, deflection, stamp_ns, now_ns,
                 requested=None):
    from crb_stability.monitor import Assessments
    valid = np.array(valid, dtype=bool)
    score = np.array(score, dtype=float)
    return Assessments(
        valid=valid, acceleration=np.array(acceleration, dtype=float),
        deflection=np.array(deflection, dtype=float),
        moment_of_inertia=np.full(valid.shape, 0.75), score=score, grade=np.array(grade),
        index=score * 2.0, age=np.zeros(valid.shape), frozen_for=np.full(valid.shape, np.nan),
        stamp_ns=np.array(stamp_ns, dtype=np.int64), now_ns=np.array(now_ns, dtype=np.int64),
        requested=np.zeros(len(now_ns), bool) if requested is None else np.array(requested))


def _hand_made_report(out_dir, keep_values=False):
    """Joints 'a', 'b,c' (a name the CSV must quote) and 'never' (never valid), over 1 s."""
    from crb_stability.analyze import Report
    report = Report(out_dir, ('a', 'b,c', 'never'), START, START + 10 ** 9, keep_values)
    report.add(_assessments(                       # two rows in bin 300 (0.25 s of 1 s)
        valid=[[True, False, False], [True, True, False]],
        score=[[0.5, np.nan, np.nan], [0.2, 0.9, np.nan]],
        grade=[['medium', 'low', 'low'], ['low', 'high', 'low']],
        acceleration=[[1.0, 99.0, 99.0], [3.0, 2.0, 99.0]],
        deflection=[[0.1, 99.0, 99.0], [0.05, 0.3, 99.0]],
        stamp_ns=[START + 100 * MS, START + 200 * MS],
        now_ns=[START + 250 * MS, START + 250 * MS + 500_000]))
    report.add(_assessments(                       # at the end: the last bin
        valid=[[False, True, False]], score=[[np.nan, 0.1, np.nan]],
        grade=[['low', 'low', 'low']], acceleration=[[50.0, 4.0, 99.0]],
        deflection=[[50.0, 0.01, 99.0]], stamp_ns=[START + 600 * MS],
        now_ns=[START + 10 ** 9]))
    report.add(_assessments(valid=np.zeros((0, 3)), score=np.zeros((0, 3)),
                            grade=np.zeros((0, 3), str), acceleration=np.zeros((0, 3)),
                            deflection=np.zeros((0, 3)), stamp_ns=[], now_ns=[]))
    return report


def test_report_counts_grades_and_extremes_of_valid_joints_only(tmp_path):
    report = _hand_made_report(tmp_path)
    assert report.count == 3
    joints = report.joints()
    assert joints == {
        'a': {'low': 1 / 3, 'medium': 1 / 3, 'high': 0.0, 'stale': 1 / 3, 'min_score': 0.2,
              'min_score_stamp': 1_700_000_000.2, 'min_score_time': 0.2505,
              'max_acceleration': 3.0, 'max_deflection': 0.1},
        'b,c': {'low': 1 / 3, 'medium': 0.0, 'high': 1 / 3, 'stale': 1 / 3, 'min_score': 0.1,
                'min_score_stamp': 1_700_000_000.6, 'min_score_time': 1.0,
                'max_acceleration': 4.0, 'max_deflection': 0.3},
        'never': {'low': 0.0, 'medium': 0.0, 'high': 0.0, 'stale': 1.0, 'min_score': None,
                  'min_score_stamp': None, 'min_score_time': None, 'max_acceleration': None,
                  'max_deflection': None}}
    assert all(type(v) in (float, type(None)) for joint in joints.values()
               for v in joint.values())
    report.close(keep=True)


def test_report_of_one_or_no_assessment_has_fractions_of_that_count():
    from crb_stability.analyze import Report
    one = Report(None, ('a', 'b'), START, START + 10 ** 9)
    one.add(_assessments([[True, False]], [[0.5, np.nan]], [['high', 'low']], [[1.0, 9.0]],
                         [[0.1, 9.0]], [START], [START]))
    assert [one.joints()[j][g] for j, g in (('a', 'high'), ('b', 'stale'))] == [1.0, 1.0]
    # None: every fraction 0 (not a division by zero), no extremes.
    empty = Report(None, ('a',), START, START + 10 ** 9).joints()['a']
    assert empty == {'low': 0.0, 'medium': 0.0, 'high': 0.0, 'stale': 0.0, 'min_score': None,
                     'min_score_stamp': None, 'min_score_time': None, 'max_acceleration': None,
                     'max_deflection': None}


def test_report_csv_names_are_fields_as_the_csv_module_writes_them(tmp_path):
    import csv
    from crb_stability.analyze import Report
    # Quoted only where csv quotes; kept whole otherwise (a trailing space, a trailing X).
    names = ('tail ', 'X', 'b,c', 'say "hi"', 'line\nbreak')
    report = Report(tmp_path, names, START, START + 10 ** 9)
    report.add(_assessments([[False] * 5], [[np.nan] * 5], [['low'] * 5], [[0.0] * 5],
                            [[0.0] * 5], [START], [START]))
    report.close(keep=True)
    with open(tmp_path / 'stability.csv', newline='', encoding='utf-8') as stream:
        text = stream.read()
    assert text.split('\r\n', 1)[1] == ''.join(
        f'1700000000.000000000,0.0,{field},stale,,,,,\r\n' for field in (
            'tail ', 'X', '"b,c"', '"say ""hi"""', '"line\nbreak"'))
    with open(tmp_path / 'stability.csv', newline='', encoding='utf-8') as stream:
        assert [row[2] for row in csv.reader(stream)][1:] == list(names)


def test_report_csv_rows_are_exact(tmp_path):
    report = _hand_made_report(tmp_path)
    aside = [p.name for p in tmp_path.iterdir()]           # written aside until kept
    assert len(aside) == 1 and re.fullmatch(r'\.stability\.csv\.[0-9a-f]{8}\.tmp', aside[0])
    report.close(keep=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ['stability.csv']
    with open(tmp_path / 'stability.csv', newline='', encoding='utf-8') as stream:
        text = stream.read()
    assert text == (
        'stamp,time,joint,grade,score,index,acceleration,deflection,moment_of_inertia\r\n'
        '1700000000.100000000,0.25,a,medium,0.5,1.0,1.0,0.1,0.75\r\n'
        '1700000000.100000000,0.25,"b,c",stale,,,,,\r\n'
        '1700000000.100000000,0.25,never,stale,,,,,\r\n'
        '1700000000.200000000,0.2505,a,low,0.2,0.4,3.0,0.05,0.75\r\n'
        '1700000000.200000000,0.2505,"b,c",high,0.9,1.8,2.0,0.3,0.75\r\n'
        '1700000000.200000000,0.2505,never,stale,,,,,\r\n'
        '1700000000.600000000,1.0,a,stale,,,,,\r\n'
        '1700000000.600000000,1.0,"b,c",low,0.1,0.2,4.0,0.01,0.75\r\n'
        '1700000000.600000000,1.0,never,stale,,,,,\r\n')


def test_a_report_not_kept_leaves_no_csv(tmp_path):
    _hand_made_report(tmp_path).close(keep=False)
    assert list(tmp_path.iterdir()) == []
    report = _hand_made_report(tmp_path)                 # its file aside already gone: fine
    next(tmp_path.glob('.stability.csv.*.tmp')).unlink()
    report.close(keep=False)
    assert list(tmp_path.iterdir()) == []
    _hand_made_report(None).close(keep=True)           # no folder: nothing written


def test_report_keeps_valid_values_for_calibration_as_float32(tmp_path):
    report = _hand_made_report(None, keep_values=True)
    assert len(report.values) == 2
    acceleration, deflection = report.values[0]
    assert acceleration.dtype == deflection.dtype == np.float32
    np.testing.assert_array_equal(acceleration, np.float32([[1.0, np.nan, np.nan],
                                                            [3.0, 2.0, np.nan]]))
    np.testing.assert_array_equal(report.values[1][1], np.float32([[np.nan, 0.01, np.nan]]))
    assert _hand_made_report(None).values == []


def test_report_bins_hold_per_time_bin_extremes_and_stale():
    report = _hand_made_report(None)
    bins = report.bins
    nan = np.nan
    np.testing.assert_array_equal(bins['score_min'][300], [0.2, 0.9, nan])
    np.testing.assert_array_equal(bins['score_max'][300], [0.5, 0.9, nan])
    np.testing.assert_array_equal(bins['acceleration'][300], [3.0, 2.0, nan])
    np.testing.assert_array_equal(bins['deflection'][300], [0.1, 0.3, nan])
    np.testing.assert_array_equal(bins['stale'][300], [False, True, True])
    np.testing.assert_array_equal(bins['score_min'][1199], [nan, 0.1, nan])
    np.testing.assert_array_equal(bins['stale'][1199], [True, False, True])
    for key in ('score_min', 'score_max', 'acceleration', 'deflection'):
        assert np.count_nonzero(~np.isnan(bins[key])) == 3
    assert np.count_nonzero(bins['stale']) == 4
    # A recording of one instant: its assessments go to the first bin, a later one to the last.
    from crb_stability.analyze import Report
    short = Report(None, ('a',), START, START)
    short.add(_assessments([[True]], [[0.5]], [['medium']], [[1.0]], [[0.1]], [START], [START]))
    short.add(_assessments([[True]], [[0.6]], [['medium']], [[1.0]], [[0.1]], [START],
                           [START + 1]))
    assert np.flatnonzero(~np.isnan(short.bins['score_min'][:, 0])).tolist() == [0, 1199]
    assert short.values == []                   # by default no values are kept (memory)
    # One just before the start (a chunk cut inside the first receive instant): the first bin.
    second = Report(None, ('a',), START, START + 10 ** 9)
    second.add(_assessments([[True]], [[0.7]], [['high']], [[1.0]], [[0.1]], [START],
                            [START - 1]))
    assert np.flatnonzero(~np.isnan(second.bins['score_min'][:, 0])).tolist() == [0]


def test_a_recording_whose_clock_jumps_by_years_is_one_line_not_a_memory_error(tmp_path,
                                                                               capsys):
    # Another topic received 22 years before the joint states: the timers start with the
    # recording, and 7e9 ticks at 10 Hz were a MemoryError (52 GiB).
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    _, serialize = serializer('mcap')
    writer, add = open_writer(tmp_path / 'jump', 'mcap')
    joint, number = add('/joint_states'), add('/clock_unset', 'std_msgs/msg/Float64')
    writer.write(number, 10 ** 18, store.serialize_cdr(
        store.types['std_msgs/msg/Float64'](data=1.0), 'std_msgs/msg/Float64'))
    for k in range(5):
        stamp = 1_700_000_000 * 10 ** 9 + k * 10_000_000
        writer.write(joint, stamp, serialize(stamp, NAMES, [0.0] * 6, [0.0] * 6, [0.0] * 6))
    writer.close()
    _fails(capsys, [str(tmp_path / 'jump'), '--out', str(tmp_path / 'out'), '-p',
                    'deflection_source:=torque_sensor'],
           'the recording would be assessed 7000000000 times between', '8101.9 days',
           'clock that was never set')


def test_a_stretch_of_the_most_ticks_is_assessed_and_one_more_refused(monkeypatch):
    from crb_stability.analyze import schedule
    monkeypatch.setattr(schedule, 'MAX_TICKS', 10)
    ticks = schedule.Schedule(START, 10.0, 10 ** 12).ticks
    assert ticks(START, START + 10 ** 9)[0].size == 10          # 100 ms to 1 s: 10
    with pytest.raises(AnalysisError, match='^the recording would be assessed 11 times '):
        ticks(START, START + 11 * 10 ** 8)


def test_schedule_ticks_of_the_rate_and_the_watchdog():
    from crb_stability.analyze import Schedule
    schedule = Schedule(START, 10.0, 250 * MS)
    times, watchdog = schedule.ticks(START, START + 10 ** 9)
    # Rate ticks every 0.1 s from 0.1 s; watchdog ticks every 0.25 s except on a rate tick.
    assert ((times - START) // MS).tolist() == [100, 200, 250, 300, 400, 500, 600, 700, 750,
                                                800, 900, 1000]
    assert np.flatnonzero(watchdog).tolist() == [2, 8]
    assert times.dtype == np.int64 and watchdog.dtype == bool
    # (after, upto]: a timer's first tick is a period after the start, never at it.
    times, _ = schedule.ticks(START - 5, START + 150 * MS)
    assert ((times - START) // MS).tolist() == [100]
    times, _ = schedule.ticks(START + 100 * MS, START + 200 * MS)
    assert ((times - START) // MS).tolist() == [200]
    times, watchdog = schedule.ticks(START + 10 * MS, START + 20 * MS)
    assert times.size == watchdog.size == 0 and times.dtype == np.int64
    assert watchdog.dtype == bool
    # Rate 0: the watchdog only.
    times, watchdog = Schedule(START, 0.0, 250 * MS).ticks(START, START + 600 * MS)
    assert ((times - START) // MS).tolist() == [250, 500] and watchdog.all()
    assert Schedule(START, 3.0, 250 * MS).period == 333_333_333
    assert Schedule(START, 0.5, 250 * MS).period == 2 * 10 ** 9     # below 1 Hz: a rate too


def test_schedule_keeps_a_watchdog_array_only_after_a_quiet_watch_period():
    from crb_stability.analyze import Schedule
    schedule = Schedule(START, 10.0, 250 * MS)

    def keep(now_ms, requested, watchdog_ms):
        rows = _assessments(np.ones((len(now_ms), 1)), np.ones((len(now_ms), 1)),
                            np.full((len(now_ms), 1), 'high'), np.ones((len(now_ms), 1)),
                            np.ones((len(now_ms), 1)), [0] * len(now_ms),
                            [START + t * MS for t in now_ms], requested)
        return schedule.keep(rows, np.array([START + t * MS for t in watchdog_ms],
                                            dtype=np.int64)).tolist()

    # A joint state, a rate tick, a watchdog tick 0.15 s after the rate tick: not published.
    assert keep([50, 100, 250], [False, True, True], [250]) == [True, True, False]
    # Later blocks remember the last publication that always happens (0.1 s).
    assert keep([340, 350], [True, True], [340, 350]) == [False, True]
    # A joint state at a watchdog instant is always published; it then counts as the last.
    assert keep([500, 600], [False, True], [500, 600]) == [True, False]
    assert keep([], [], []) == []
    assert schedule.last_always == START + 500 * MS


def test_summary_files_are_the_summary_as_json_and_tables(tmp_path):
    from crb_stability.analyze import write_summary
    joint = {'low': 0.25, 'medium': 0.5, 'high': 0.0, 'stale': 0.25, 'min_score': 0.12345,
             'min_score_stamp': 1_700_000_000.25, 'min_score_time': 0.5,
             'max_acceleration': 12345.6, 'max_deflection': 0.0000123456}
    never = {'low': 0.0, 'medium': 0.0, 'high': 0.0, 'stale': 1.0, 'min_score': None,
             'min_score_stamp': None, 'min_score_time': None, 'max_acceleration': None,
             'max_deflection': None}
    advice = {'code': 'window_advice', 'message': 'estimation_window 0.1 s is short',
              'joints': []}
    summary = {'version': '9.9.9', 'bags': ['a.mcap', 'b'], 'robot_model': 'Arm X',
               'params_files': ['arm.yaml', 'fit.yaml'], 'overrides': ['stale_timeout:=2.0'],
               'design': {'method': 'sugeno', 'and_method': 'product', 'kind': 'calibrated',
                          'source': 'calibrated from normal.mcap'},
               'deflection_source': 'model', 'time_base': 's since the first message',
               'first_stamp': 1_700_000_000.0, 'last_stamp': 1_700_000_012.34,
               'duration_s': 12.34, 'assessments': 3, 'stability_rate_hz': 10.0,
               'messages': {'received_joint_states': 5, 'rejected_frozen': 0,
                            'rejected_malformed': 1},
               'window_advice': 'estimation_window 0.1 s is short',
               'messages_listed': 8, 'messages_unread': 0,
               'joints': {'j1': joint, 'j_2': never}, 'warnings': [advice]}
    json_path, md_path = write_summary(summary, tmp_path)
    assert (json_path, md_path) == (tmp_path / 'summary.json', tmp_path / 'summary.md')
    text = json_path.read_text(encoding='utf-8')
    assert text.startswith('{\n  "version": "9.9.9",\n  "bags": [\n    "a.mcap",\n')
    assert text.endswith('}\n') and json.loads(text) == summary
    head = ('# Stability analysis\n\nRecording: a.mcap, b (12.3 s, stamps 1700000000.000 to '
            '1700000012.340 s), 3 assessments at 10 Hz, deflection from model.\n\n'
            'Computed by crb_stability 9.9.9 for robot_model Arm X; design: calibrated from '
            'normal.mcap (sugeno, and: product); parameters files: arm.yaml, fit.yaml; '
            'overrides: `stale_timeout:=2.0`.\n\n')
    warnings = ('## Warnings\n\n- **window_advice**: estimation_window 0.1 s is short.\n\n')
    table = ('## Joints\n\nTimes in s since the first message.\n\n'
             '| joint | low | medium | high | stale | min score | at [s] | max acceleration '
             '[m/s²] | max deflection [m] |\n'
             '|---|---|---|---|---|---|---|---|---|\n'
             '| j1 | 25.0 % | 50.0 % | 0.0 % | 25.0 % | 0.123 | 0.500 | 1.235e+04 | '
             '1.235e-05 |\n'
             '| j_2 | 0.0 % | 0.0 % | 0.0 % | 100.0 % | – | – | – | – |\n'
             '\n## Messages\n\n| counter | messages |\n|---|---|\n'
             '| received_joint_states | 5 |\n| rejected_malformed | 1 |\n')
    md = md_path.read_text(encoding='utf-8')
    assert md.startswith(head + warnings + '## What the grades mean\n\nUnder a design '
                         'calibrated from a recording, the grades are relative')
    assert 'about half the time is *high* by construction' in md and md.endswith(table)
    assert '\n\nA low grade: look at when it happened' in md
    # No warning: no section; the paper's design: absolute grades.
    write_summary(dict(summary, warnings=[], design=dict(
        summary['design'], kind='paper', source="the paper's Table 6")), tmp_path)
    md = md_path.read_text(encoding='utf-8')
    assert '## Warnings' not in md and md.endswith(table)
    assert "Under the paper's Table 6 design the grades are absolute" in md
    assert 'high 1472 m/s²' in md and 'high 49.2 mm' in md


def test_the_timeline_shows_each_joints_bins_on_the_grade_bands():
    from crb_stability.analyze import TIMELINE_BINS, timeline_figure
    from matplotlib.colors import to_hex
    report = _hand_made_report(None)
    figure = timeline_figure(report)
    axes = figure.axes
    assert len(axes) == 9                                 # 2 rows per joint, then the twins
    t = (np.arange(TIMELINE_BINS) + 0.5) / TIMELINE_BINS  # bin centres of the 1 s recording
    for j, name in enumerate(('a', 'b,c', 'never')):
        score_axes, kin_axes, twin = axes[2 * j], axes[2 * j + 1], axes[6 + j]
        held = report.bins['stale'][:, j] | ~np.isnan(report.bins['score_min'][:, j])
        assert score_axes.get_ylabel() == f'{name}\nscore' and score_axes.get_ylim() == (0, 1)
        assert [(band.get_y(), band.get_y() + band.get_height(), to_hex(band.get_facecolor()))
                for band in score_axes.patches] == [(0.0, 0.25, '#f4c7c3'),
                                                    (0.25, 0.75, '#fce8b2'),
                                                    (0.75, 1.0, '#b7e1cd')]
        line, = score_axes.lines
        np.testing.assert_allclose(line.get_xdata(), t[held], rtol=1e-12)
        np.testing.assert_array_equal(line.get_ydata(), report.bins['score_min'][held, j])
        assert to_hex(line.get_color()) == '#1a73e8'
        # The score band, and the grey stale shading where the joint was STALE.
        fills = score_axes.collections
        assert len(fills) == 2
        band, stale = fills
        assert to_hex(band.get_facecolor()[0]) == '#1a73e8'
        # The band spans each bin's lowest to highest score, at the bin's time.
        corners = np.concatenate([path.vertices for path in band.get_paths()] or [
            np.zeros((0, 2))])
        scores = report.bins['score_min'][held, j], report.bins['score_max'][held, j]
        assert set(corners[:, 1]) <= set(np.concatenate(scores).tolist())
        assert set(np.round(corners[:, 0], 9)) <= set(np.round(t[held], 9))
        assert to_hex(stale.get_facecolor()[0]) == '#595959'
        # Grey over exactly the STALE bins, a whole bin wide (a lone one too), from 0 to 1.
        runs = {'a': [(1199, 1200)], 'b,c': [(300, 301)], 'never': [(300, 301), (1199, 1200)]}
        assert [(p.vertices[:, 0].min(), p.vertices[:, 0].max(), p.vertices[:, 1].min(),
                 p.vertices[:, 1].max()) for p in stale.get_paths()] == [
            (pytest.approx(first / TIMELINE_BINS), pytest.approx(after / TIMELINE_BINS), 0, 1)
            for first, after in runs[name]]
        np.testing.assert_array_equal(
            np.flatnonzero(report.bins['stale'][:, j]),
            [k for first, after in runs[name] for k in range(first, after)])
        # Each band named; in its own band (a fraction of the axes: the score is 0 to 1).
        assert [(text.get_text(), text.get_position()[1]) for text in score_axes.texts] == [
            ('low', 0.04), ('medium', 0.44), ('high', 0.80)]
        acceleration, = kin_axes.lines
        np.testing.assert_allclose(acceleration.get_xdata(), t[held], rtol=1e-12)
        np.testing.assert_array_equal(acceleration.get_ydata(),
                                      report.bins['acceleration'][held, j])
        assert to_hex(acceleration.get_color()) == '#d93025'
        assert kin_axes.get_ylabel() == 'acc.\n[m/s²]'
        deflection, = twin.lines
        np.testing.assert_allclose(deflection.get_xdata(), t[held], rtol=1e-12)
        np.testing.assert_array_equal(deflection.get_ydata(),
                                      report.bins['deflection'][held, j])
        assert to_hex(deflection.get_color()) == '#188038' and twin.get_ylabel() == 'defl.\n[m]'
        # Every tick has its own exponent: no offset text above the axes to misread.
        for ax in (kin_axes, twin):
            formatter = ax.yaxis.get_major_formatter()
            assert formatter(1.234e-5, 0) == '1.23e-05' and formatter(250.0, 0) == '250'
    assert axes[5].get_xlabel() == (
        "time [s since the recording's first message, by receive time (the bag's clock, as "
        'rosbag players show it)]')
    assert figure.get_suptitle() == (
        'Stability per joint: score (line: lowest per time bin; band: to the highest) on the '
        'grade bands, grey = stale;\nacceleration (red) and deflection (green) beneath, highest '
        'per bin')
    # A report where no joint was ever STALE has no grey shading.
    from crb_stability.analyze import Report
    clean = Report(None, ('a',), START, START + 10 ** 9)
    clean.add(_assessments([[True]], [[0.5]], [['medium']], [[1.0]], [[0.1]], [START],
                           [START + 1]))
    assert len(timeline_figure(clean).axes[0].collections) == 1


def test_the_timeline_style(tmp_path):
    """The look as designed: sizes, line widths, transparency, fonts (a change is deliberate)."""
    from crb_stability.analyze import timeline_figure, write_timeline
    import matplotlib.image
    report = _hand_made_report(None)
    figure = timeline_figure(report)
    axes = figure.axes
    assert tuple(figure.get_size_inches()) == (10.0, 2.3 * 3 + 0.6)
    score, kinematics = axes[0].get_position(), axes[1].get_position()
    assert score.height == pytest.approx(2 * kinematics.height)      # height ratios 2 : 1
    assert score.x0 < 0.1                     # tight layout (matplotlib's default: 0.125)
    assert axes[0].get_shared_x_axes().joined(axes[0], axes[5])
    assert [line.get_linewidth() for line in axes[0].lines + axes[1].lines + axes[6].lines] == \
        [0.9, 0.8, 0.8]
    assert [(c.get_alpha(), c.get_linewidth()[0]) for c in axes[0].collections] == \
        [(0.35, 0), (0.4, 0)]
    assert [band.get_linewidth() for band in axes[0].patches] == [0.0, 0.0, 0.0]
    assert [(text.get_position(), text.get_fontsize()) for text in axes[0].texts] == \
        [((0.005, 0.04), 6.0), ((0.005, 0.44), 6.0), ((0.005, 0.80), 6.0)]
    assert all(text.get_transform() == axes[0].transAxes for text in axes[0].texts)
    assert [axes[k].yaxis.label.get_fontsize() for k in (0, 1, 6)] == [8.0, 7.0, 7.0]
    assert [axes[k].yaxis.label.get_color() for k in (1, 6)] == ['#d93025', '#188038']
    assert {label.get_fontsize() for k in (0, 1, 6)
            for label in axes[k].yaxis.get_majorticklabels()} == {7.0}
    assert figure.get_suptitle().count('\n') == 1 and figure._suptitle.get_fontsize() == 9.0
    assert matplotlib.image.imread(write_timeline(report, tmp_path)).shape == (675, 900, 4)


# ---- calibration ---------------------------------------------------------------------------

@pytest.fixture(scope='module')
def normal_run(tmp_path_factory):
    directory = tmp_path_factory.mktemp('normal')
    stream = Stream(DEFAULTS, 100.0, 40.0, seed=8)
    write_stream(directory / 'normal', 'mcap', stream, NAMES)
    return directory / 'normal', stream


def _fractions(summary):
    return {name: {g: joint[g] for g in ('low', 'medium', 'high', 'stale')}
            for name, joint in summary['joints'].items()}


def _mean_score(csv_path):
    scores = [float(r['score']) for r in _read_csv(csv_path) if r['grade'] != 'stale']
    return sum(scores) / len(scores)


def test_a_calibrated_design_discriminates_and_trouble_lowers_it(normal_run, tmp_path):
    path, stream = normal_run
    calibration = tmp_path / 'fitted.yaml'
    assert main([str(path), '--out', str(tmp_path / 'before'), '--calibrate',
                 str(calibration)]) == 0
    text = calibration.read_text()
    assert 'grades on that recording' in text.lower()
    fitted = read_params_file(calibration)
    assert {f'fuzzy.{i}.{k}' for i in ('acceleration', 'deflection', 'moment_of_inertia')
            for k in ('joint_scale', 'universe', 'low', 'medium', 'high')} | {
                'fuzzy.calibrated_from'} == set(fitted)
    assert fitted['fuzzy.calibrated_from'] == str(path)
    before = json.loads((tmp_path / 'before' / 'summary.json').read_text())
    assert before['design'] == {'method': 'mamdani', 'and_method': 'min', 'kind': 'paper',
                                'source': "the paper's Table 6 (Mustary et al. 2023), as "
                                'packaged'}
    assert main([str(path), '--out', str(tmp_path / 'after'), '--params-file',
                 str(calibration)]) == 0
    after = json.loads((tmp_path / 'after' / 'summary.json').read_text())
    # The report says which design graded it, and what its grades mean.
    assert after['design'] == {'method': 'mamdani', 'and_method': 'min', 'kind': 'calibrated',
                               'source': f'calibrated from {path}'}
    assert after['params_files'] == [str(calibration)]
    md = (tmp_path / 'after' / 'summary.md').read_text()
    assert f'design: calibrated from {path} (mamdani, and: min)' in md
    assert 'about half the time is *high* by construction' in md
    # Not degenerate on its own recording: no grade above 90 % of the time on any joint.
    for name, fractions in _fractions(after).items():
        assert max(fractions.values()) <= 0.9, (name, fractions)
    normal_score = _mean_score(tmp_path / 'after' / 'stability.csv')
    # Trouble 1: a heavier payload (the at-capacity inertia).
    assert main([str(path), '--out', str(tmp_path / 'payload'), '--params-file',
                 str(calibration), '-p', 'payload_attached:=true']) == 0
    # Measured: mean score 0.695 -> 0.302, no joint graded high any more.
    assert _mean_score(tmp_path / 'payload' / 'stability.csv') < normal_score - 0.3
    # Trouble 2: ten times the deflection at the same motion (a softer joint). Table 6's rules
    # let deflection lower the grade only where the acceleration is low (with a low moment of
    # inertia, medium and high acceleration read high whatever the deflection), so the effect
    # is smaller: measured 0.695 -> 0.664 (x3: 0.689).
    position, velocity, effort = stream.joint_states()
    motor = stream.motor_states()[0]
    deflected = tmp_path / 'deflected'
    _, serialize = serializer('mcap')
    messages = []
    for k, stamp in enumerate(stream.stamps_ns.tolist()):
        beta = position[k] - motor[k]
        messages.append(('/motor_states', stamp + ARRIVAL_DELAY_NS[0],
                         serialize(stamp, NAMES, position[k] - 10.0 * beta, [], [])))
        messages.append(('/joint_states', stamp + ARRIVAL_DELAY_NS[1],
                         serialize(stamp, NAMES, position[k], velocity[k], effort[k])))
    write_messages(deflected, 'mcap', messages)
    assert main([str(deflected), '--out', str(tmp_path / 'defl'), '--params-file',
                 str(calibration)]) == 0
    assert _mean_score(tmp_path / 'defl' / 'stability.csv') < normal_score - 0.02


def _grade_fractions(csv_path):
    rows = _read_csv(csv_path)
    return {g: sum(r['grade'] == g for r in rows) / len(rows)
            for g in ('low', 'medium', 'high', 'stale')}


def test_the_calibration_file_says_where_it_came_from_one_line_per_parameter(normal_run,
                                                                             tmp_path, capsys):
    import yaml
    path, _ = normal_run
    calibration = tmp_path / 'fitted.yaml'
    assert main([str(path), '--out', str(tmp_path / 'before'), '--calibrate',
                 str(calibration)]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == str(calibration)
    assert main([str(path), '--out', str(tmp_path / 'after'), '--params-file',
                 str(calibration)]) == 0
    before = _grade_fractions(tmp_path / 'before' / 'stability.csv')
    after = _grade_fractions(tmp_path / 'after' / 'stability.csv')
    lines = calibration.read_text().splitlines()

    def fractions(f):
        return (f'low {f["low"]:.2f}, medium {f["medium"]:.2f}, high {f["high"]:.2f}, '
                f'stale {f["stale"]:.2f}')

    assert lines[:9] == [
        '# crb_stability: a fuzzy design calibrated by stability_analyze --calibrate',
        f'# from {path}.',
        '# Table 6 rule base and output terms kept; input terms from the recording: per joint,',
        '# acceleration and deflection scaled by their median, terms peaking at the 10th / 50th',
        '# / 90th percentile of the scaled values; moment of inertia scaled by',
        '# inertia_at_capacity (see crb_stability.calibration).',
        '# Grades on that recording (fractions of assessments, all joints): before '
        + fractions(before),
        '# after ' + fractions(after),
        '# Use: --params-file <robot>.yaml --params-file <this file> (later files override).']
    assert lines[9:12] == ['/**:', '  ros__parameters:', '    fuzzy:']
    keys = ('joint_scale', 'universe', 'low', 'medium', 'high')
    expected = []
    for name in ('acceleration', 'deflection', 'moment_of_inertia'):
        expected.append(f'      {name}:')
        expected += [f'        {key}: [' for key in keys]
    expected.append(f'      calibrated_from: {path}')       # the design's source, for reports
    assert [line[:line.index('[') + 1] if '[' in line else line for line in lines[12:]] == \
        expected
    assert all(line.endswith(']') for line in lines[12:] if '[' in line)
    nested = yaml.safe_load('\n'.join(lines))['/**']['ros__parameters']['fuzzy']
    assert len(nested['acceleration']['joint_scale']) == 6
    assert nested['moment_of_inertia']['universe'] == [0.0, 1.2]


def test_calibration_refuses_a_recording_without_motion(tmp_path, capsys):
    _, serialize = serializer('mcap')
    messages = [('/joint_states', 10 ** 9 + k * 10 * MS,
                 serialize(10 ** 9 + k * 10 * MS, NAMES, np.full(6, 0.1 * k), np.zeros(6),
                           np.zeros(6))) for k in range(200)]
    write_messages(tmp_path / 'still', 'mcap', messages)
    _fails(capsys, [str(tmp_path / 'still'), '--out', str(tmp_path / 'o'), '--calibrate',
                    str(tmp_path / 'c.yaml'), '-p', 'deflection_source:=torque_sensor'],
           "invalid parameter 'fuzzy.acceleration'", 'is zero most of the recording')
    assert not (tmp_path / 'c.yaml').exists()
