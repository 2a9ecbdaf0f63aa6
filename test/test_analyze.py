"""stability_analyze on recordings written by rosbags: every storage, bad input, outputs."""

import csv
import json
import math
import os
from pathlib import Path
import pty
import shutil
import subprocess
import sys

from crb_stability.analyze import analyze, main
from crb_stability.monitor import (batch_of, Messages, MONITOR_PARAMETERS, StabilityMonitor)
from crb_stability.params import ParameterError, read_params_file, resolve
from crb_stability.recording import (ARRIVAL_DELAY_NS, open_writer, serializer, Stream,
                                     write_messages, write_stream)
import numpy as np
import pytest
from rosbags.highlevel import AnyReader

NAMES = tuple(f'joint_{i}' for i in range(1, 7))
DEFAULTS = read_params_file(None)
MS = 1_000_000
STORAGES = ('sqlite3', 'mcap', 'bare_mcap', 'ros1')


def _path(directory, storage):
    return directory / ('run.bag' if storage == 'ros1' else f'run_{storage}')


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


def test_all_storages_write_the_same_report(recordings, tmp_path):
    texts = []
    for storage in STORAGES:
        out = tmp_path / storage
        assert main([str(recordings[storage]), '--out', str(out)]) == 0
        texts.append((out / 'stability.csv').read_text())
    assert all(text == texts[0] for text in texts)


def test_report_files(recordings, tmp_path, capsys):
    out = tmp_path / 'report'
    assert main([str(recordings['mcap']), '--out', str(out)]) == 0
    assert capsys.readouterr().err == ''                      # silent: not a terminal
    rows = _read_csv(out / 'stability.csv')
    assert list(rows[0]) == ['stamp', 'joint', 'grade', 'score', 'index', 'acceleration',
                             'deflection', 'moment_of_inertia']
    # Stamps are exact decimal seconds of the joint state used.
    assert all(len(row['stamp'].split('.')[1]) == 9 for row in rows)
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['duration_s'] == pytest.approx(8.0 - 0.01, abs=1e-3)
    for name, joint in summary['joints'].items():
        assert math.isclose(joint['low'] + joint['medium'] + joint['high'] + joint['stale'], 1.0)
        graded = [r for r in rows if r['joint'] == name and r['grade'] != 'stale']
        scores = [float(r['score']) for r in graded]
        assert joint['min_score'] == min(scores)
        assert joint['max_acceleration'] == max(float(r['acceleration']) for r in graded)
        assert joint['max_deflection'] == max(float(r['deflection']) for r in graded)
        assert joint['high'] == sum(r['grade'] == 'high' for r in graded) / (len(rows) / 6)
    text = (out / 'summary.md').read_text()
    assert '| joint_6 |' in text and 'rejected_length_mismatch' in text
    png = (out / 'timeline.png').read_bytes()
    assert png.startswith(b'\x89PNG') and len(png) > 20000
    assert not list(out.glob('*.partial'))


def test_rate_zero_gives_one_row_per_joint_state_and_the_watchdog_in_a_gap(tmp_path):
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
    values = _values(stability_rate_hz=0.0, deflection_source='torque_sensor')
    report, monitor, summary = analyze([path], values, out_dir=tmp_path, progress=False)
    rows = _read_csv(tmp_path / 'stability.csv')
    stamps = [r['stamp'] for r in rows[::6]]
    used = monitor.accepted['joint_states']
    assert used == 300
    # The watchdog (every min(0.5, stale_timeout / 2) = 0.5 s from the start of the
    # recording) publishes when nothing was for 0.5 s: ticks 0.5 s after the last message.
    first = stream.stamps_ns[0] + MS
    last_before = stream.stamps_ns[199] + MS
    resumed = stream.stamps_ns[500] + MS
    ticks = [t for t in range(first + 500 * MS, resumed, 500 * MS) if t - last_before >= 500 * MS]
    assert len(ticks) == 5
    assert summary['assessments'] == used + len(ticks)
    # Watchdog rows carry the stamp of the newest joint state used, and go STALE after 1 s.
    last_stamp = f'{stream.stamps_ns[199] // 10 ** 9}.{stream.stamps_ns[199] % 10 ** 9:09d}'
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
    _fails(capsys, [str(tmp_path / 'nothing'), '--out', str(out)], 'no such file')
    plain = tmp_path / 'plain'
    plain.mkdir()
    _fails(capsys, [str(plain), '--out', str(out)], 'without metadata.yaml')
    text = tmp_path / 'notes.txt'
    text.write_text('hello')
    _fails(capsys, [str(text), '--out', str(out)], 'not a recording')
    garbage = tmp_path / 'garbage.mcap'
    garbage.write_bytes(os.urandom(4096))
    _fails(capsys, [str(garbage), '--out', str(out)], 'garbage.mcap')
    broken = tmp_path / 'broken.db3'
    broken.write_bytes(b'SQLite format 3\x00' + os.urandom(2000))
    _fails(capsys, [str(broken), '--out', str(out)], 'broken.db3')
    # A recording cut in the middle (a recorder killed, a copy interrupted).
    truncated = tmp_path / 'truncated.mcap'
    data = next(recordings['mcap'].glob('*.mcap')).read_bytes()
    truncated.write_bytes(data[:len(data) // 2])
    _fails(capsys, [str(truncated), '--out', str(out)], 'truncated.mcap')
    ros1 = recordings['ros1'].read_bytes()
    cut_bag = tmp_path / 'cut.bag'
    cut_bag.write_bytes(ros1[:len(ros1) // 2])
    _fails(capsys, [str(cut_bag), '--out', str(out)], 'cut.bag')
    assert not out.exists() or not any(out.iterdir())


def test_missing_topic_lists_those_there_are(recordings, tmp_path, capsys):
    out = tmp_path / 'out'
    _fails(capsys, [str(recordings['sqlite3']), '--out', str(out), '--joint-states', '/arm/js'],
           'no topic /arm/js', '/joint_states (sensor_msgs/msg/JointState)',
           '/motor_states (sensor_msgs/msg/JointState)')
    _fails(capsys, [str(recordings['sqlite3']), '--out', str(out), '--motor-states', '/x'],
           'no topic /x')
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


def test_a_bag_without_a_usable_joint_state_is_an_error(tmp_path, capsys):
    _, serialize = serializer('mcap')
    messages = [('/joint_states', 1000 + k, serialize(1000 + k, ['a', 'b'], [0.0, 0.0],
                                                      [0.0, 0.0], [])) for k in range(20)]
    write_messages(tmp_path / 'other', 'mcap', messages)
    _fails(capsys, [str(tmp_path / 'other'), '--out', str(tmp_path / 'out'), '-p',
                    'deflection_source:=model'],
           'no usable joint state on /joint_states', 'rejected_no_known_joints 20')
    assert not (tmp_path / 'out' / 'stability.csv').exists()
    assert not (tmp_path / 'out' / 'stability.csv.partial').exists()


@pytest.mark.parametrize('storage', ['mcap', 'ros1'])
def test_write_bag_holds_the_inputs_and_stability_as_published(recordings, storage, tmp_path):
    from rosbags.typesys import get_typestore, Stores
    out, bag = tmp_path / 'out', tmp_path / 'result'
    assert main([str(recordings[storage]), '--out', str(out), '--write-bag', str(bag)]) == 0
    rows = _read_csv(out / 'stability.csv')
    store = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([bag]) as reader:
        topics = {name: info.msgcount for name, info in reader.topics.items()}
        assert topics == {'/joint_states': 800, '/motor_states': 800, '/stability': 79,
                          '/stability_scores': 79}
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


def test_progress_goes_to_the_stderr_of_the_moment(recordings, tmp_path, monkeypatch):
    """A caller that replaces sys.stderr (pytest, a GUI) gets progress there, not on the old."""
    import io
    import crb_stability.analyze as analyze_module

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    terminal = Terminal()
    monkeypatch.setattr(sys, 'stderr', terminal)
    assert analyze_module.Progress(4).stream is terminal
    assert main([str(recordings['sqlite3']), '--out', str(tmp_path / 'o')]) == 0
    assert '1600/1600 messages (100 %)' in terminal.getvalue()


def test_a_slow_position_only_stream_says_which_window_to_use(tmp_path, capsys):
    stream = Stream(DEFAULTS, 5.0, 30.0, seed=3)
    path = tmp_path / 'rws'
    write_stream(path, 'mcap', stream, NAMES, velocity=False, motor_states=False)
    out = tmp_path / 'out'
    assert main([str(path), '--out', str(out), '-p', 'deflection_source:=model']) == 0
    err = capsys.readouterr().err
    assert err.count('warning') == 1
    assert ('estimation_window 0.1 s holds 1 sample(s) at the observed 5 Hz, the fit needs 5: '
            'set estimation_window to at least 0.9 s') in err
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['window_advice'].startswith('estimation_window 0.1 s holds 1 sample(s)')
    assert all(joint['stale'] == 1.0 for joint in summary['joints'].values())
    assert main([str(path), '--out', str(out), '-p', 'deflection_source:=model', '-p',
                 'estimation_window:=0.9']) == 0
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['window_advice'] is None
    assert all(joint['stale'] < 0.05 for joint in summary['joints'].values())


def test_usage_errors_exit_2(capsys):
    with pytest.raises(SystemExit) as caught:
        main(['some.bag'])                                      # no --out
    assert caught.value.code == 2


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
            for k in ('joint_scale', 'universe', 'low', 'medium', 'high')} == set(fitted)
    assert main([str(path), '--out', str(tmp_path / 'after'), '--params-file',
                 str(calibration)]) == 0
    after = json.loads((tmp_path / 'after' / 'summary.json').read_text())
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
