"""
Vibration offline: stability_analyze on a recording of a stiff arm that moves and stops.

The README's worked example: a 10 Hz flexible mode per joint (S = I (2 pi 10)^2), the
``stop_and_go`` profile, the applied voltages recorded as the command. The truth is the
configured stiffness and damping and the model's modes from them.
"""

import csv
import math
from pathlib import Path

from crb_stability.analyze import analyze
from crb_stability.analyze.cli import main
from crb_stability.model import analyze as modal_analysis, Stream
from crb_stability.monitor import Messages, MONITOR_PARAMETERS, StabilityMonitor
from crb_stability.params import read_params_file, read_params_files, resolve, RobotParams
from crb_stability.recording import serializer, write_stream
from crb_stability.serde import JointStateDecoder
import numpy as np
import pytest
import yaml

RATE_HZ, SECONDS = 250.0, 60.0
#: The README's stiffer arm: joint_stiffness = I (2 pi 10 Hz)^2, stop_and_go at 0.2 Hz.
STIFF_FILE = Path(__file__).resolve().parent.parent / 'config' / 'stiff_arm.yaml'


def _stiff_values():
    return read_params_file(STIFF_FILE)


@pytest.fixture(scope='module')
def example(tmp_path_factory):
    """Write the recording and the params file, run stability_analyze --identify once."""
    root = tmp_path_factory.mktemp('vibration_example')
    values = _stiff_values()
    params = STIFF_FILE
    full = dict(read_params_file(None), **values)
    stream = Stream(full, RATE_HZ, SECONDS, seed=21)
    bag = root / 'stiff_arm'
    write_stream(bag, 'mcap', stream, tuple(full['joint_names']), applied_voltages=True)
    out, identified = root / 'out', root / 'identified.yaml'
    code = main([str(bag), '--out', str(out), '--params-file', str(params),
                 '--identify', str(identified)])
    robot = RobotParams.from_values(full)
    return {'code': code, 'out': out, 'bag': bag, 'params': params, 'identified': identified,
            'robot': robot, 'modes': modal_analysis(robot), 'values': full}


def _rows(path):
    with open(path, newline='', encoding='utf-8') as stream:
        return list(csv.DictReader(stream))


def test_vibration_csv_has_a_row_per_estimate_and_joint_with_the_models_mode(example):
    assert example['code'] == 0
    path = example['out'] / 'vibration.csv'
    header = path.read_bytes().split(b'\r\n', 1)[0].decode()
    assert header == ('stamp,time,joint,level,frequency,damping_ratio,amplitude,cycles,cause,'
                      'estimate')
    rows = _rows(path)
    names = list(example['robot'].joint_names)
    assert len(rows) == 6 * 60                          # 1 Hz over 60 s
    assert [r['joint'] for r in rows[:6]] == names
    assert {r['level'] for r in rows} <= {'ok', 'warn', 'error', 'stale'}
    truth = example['modes'].natural_frequency / (2 * math.pi)
    for j, name in enumerate(names):
        ringing = [r for r in rows if r['joint'] == name and r['frequency']
                   and r['cause'] == 'mechanical' and r['level'] == 'ok']
        if j == 3:                  # zeta 0.18: a few ringdowns (3), fitted from their onset
            continue
        assert len(ringing) >= 10
        found = np.array([float(r['frequency']) for r in ringing])
        np.testing.assert_allclose(np.median(found), truth[j], rtol=0.01)
    # No oscillation: the number fields are empty, the cause 'none' (or STALE at the start).
    quiet = [r for r in rows if not r['frequency']]
    assert all(r['damping_ratio'] == r['amplitude'] == r['cycles'] == '' for r in quiet)
    assert all(r['cause'] == 'none' or r['level'] == 'stale' for r in quiet)
    assert all(r['estimate'] == '' for r in quiet)
    # What each estimate rests on: the stop-and-go arm's ringdowns.
    assert {r['estimate'] for r in rows if r['frequency']} <= {'ringdown', 'running', 'transient'}
    assert sum(r['estimate'] == 'ringdown' for r in rows) >= 5 * 10
    # time counts from the first joint state; stamps step by 1 s (vibration.rate_hz).
    times = [float(r['time']) for r in rows[::6]]
    np.testing.assert_allclose(np.diff(times), 1.0, atol=1e-9)


def test_the_summary_gives_each_joints_frequency_lowest_damping_and_episodes(example):
    import json
    summary = json.loads((example['out'] / 'summary.json').read_text())
    truth = example['modes'].natural_frequency / (2 * math.pi)
    zeta = example['modes'].damping_ratio
    assert summary['vibration']['command_topic'] == '/applied_voltages'
    assert summary['vibration']['restarts'] == summary['vibration']['bridged'] == 0
    assert summary['vibration']['band_top_hz'] == pytest.approx(62.5)    # 250 Hz / 4
    for j, name in enumerate(example['robot'].joint_names):
        entry = summary['joints'][name]['vibration']
        assert set(entry) == {'dominant_frequency', 'lowest_damping_ratio',
                              'lowest_damping_time', 'episodes', 'warn_s', 'error_s',
                              'worst_episode'}
        # A stable arm: never growing, so no ERROR (the new ringdown of each stop is a sudden
        # onset, not growth).
        assert entry['error_s'] == 0.0
        # joint_4 too (zeta 0.18): its ringdowns lose 99.7 % in 5 cycles, 40 dB above the
        # noise at their onset; the spectra missed them, the octave's events do not.
        assert entry['dominant_frequency'] == pytest.approx(truth[j], rel=0.02)
        assert 0 < entry['lowest_damping_ratio'] < 1.5 * zeta[j]
        assert 0 <= entry['lowest_damping_time'] <= SECONDS
        assert entry['warn_s'] % 1.0 == 0                       # whole estimates
        worst = entry['worst_episode']
        assert (entry['episodes'] > 0) == (entry['warn_s'] > 0)    # runs of WARN
        if entry['warn_s']:
            assert worst['level'] == 'warn' and worst['start_time'] < worst['end_time']
            assert worst['peak_amplitude'] > 0.001               # above amplitude_warn
        else:
            assert worst is None
    markdown = (example['out'] / 'summary.md').read_text()
    section = markdown.split('## Vibration', 1)[1]
    assert 'command: /applied_voltages' in section
    for name in example['robot'].joint_names:
        assert f'| {name} | ' in section


def test_the_figure_shows_the_mode_where_the_model_has_it(example):
    """The spectrogram of the same report peaks at each joint's mode."""
    png = (example['out'] / 'vibration.png').read_bytes()
    assert png[:8] == b'\x89PNG\r\n\x1a\n'
    values = resolve(dict(example['values']), MONITOR_PARAMETERS)
    report, _, _ = analyze([example['bag']], values, progress=False)
    times, freqs, power = report.vibration.spectrogram()
    assert power.shape == (times.size - 1, freqs.size - 1, 6)
    centres = (freqs[:-1] + freqs[1:]) / 2
    truth = example['modes'].natural_frequency / (2 * math.pi)
    mean = np.nanmean(power, axis=0)                            # over time (bins, joints)
    for j in (0, 1, 2, 4, 5):
        assert abs(centres[np.argmax(mean[:, j])] - truth[j]) <= freqs[1] - freqs[0]


def test_identify_writes_the_stiffness_and_damping_that_were_configured(example, capsys):
    text = example['identified'].read_text()
    configured = read_params_file(None)
    stiffness = np.array(example['values']['joint_stiffness'])
    damping = np.array(configured['joint_damping'])
    found = yaml.safe_load(text)['/**']['ros__parameters']
    assert set(found) == {'joint_stiffness', 'joint_damping'}
    # All six: joint_4's ringdowns (zeta 0.18) are now found too (see the summary's test).
    identified = list(range(6))
    np.testing.assert_allclose(np.array(found['joint_stiffness'])[identified],
                               stiffness[identified], rtol=0.02)
    np.testing.assert_allclose(np.array(found['joint_damping'])[identified],
                               damping[identified], rtol=0.15)
    assert 'not identified' not in text
    assert f'# from the ringdowns of {example["bag"]}.' in text
    assert text.count(' Hz, damping ratio ') == 6 and text.count('+/-') == 24
    # Each joint's S and Ct with their 90 % intervals, at the configured (constant) inertia:
    # the intervals hold the configured stiffness, and the damping in 5 joints of 6 at least.
    lines = [x for x in text.splitlines() if x.startswith('#     joint_stiffness ')]
    held = []
    for j, line in enumerate(lines):
        words = line.split()
        s, s_half, ct, ct_half = (float(words[i]) for i in (2, 4, 8, 10))
        assert s == pytest.approx(found['joint_stiffness'][j], rel=1e-4)
        assert abs(s - stiffness[j]) <= s_half
        held.append(abs(ct - damping[j]) <= ct_half)
        inertia = example['robot'].arm_inertia[j]
        assert line.endswith(f'(90 %), at the configured I_arm {inertia:.4g} kg m^2')
    assert len(lines) == 6 and sum(held) >= 5


def test_the_identified_file_is_a_parameters_file_the_nodes_take_after_the_robots(example):
    """It reads in rclpy as a node reads it; with it, the model's modes are those measured."""
    from rclpy.parameter import parameter_dict_from_yaml_file
    parameters = parameter_dict_from_yaml_file(str(example['identified']), use_wildcard=True)
    assert set(parameters) == {'joint_stiffness', 'joint_damping'}
    merged = dict(read_params_file(None), **read_params_files(
        [example['params'], example['identified']], 'sim_node'))
    modes = modal_analysis(RobotParams.from_values(merged))
    text = example['identified'].read_text()
    for j, name in enumerate(example['robot'].joint_names):
        if j == 3:
            continue
        line = next(x for x in text.splitlines() if x.startswith(f'#   {name}: '))
        measured = float(line.split(': ', 1)[1].split(' +/-')[0])
        assert modes.natural_frequency[j] / (2 * math.pi) == pytest.approx(measured, rel=1e-3)


def test_identify_refuses_without_vibration_or_the_model(example, tmp_path, capsys):
    args = [str(example['bag']), '--out', str(tmp_path / 'out'), '--params-file',
            str(example['params']), '--identify', str(tmp_path / 'x.yaml')]
    assert main(args + ['-p', 'vibration.enabled:=false']) == 1
    assert capsys.readouterr().err == (
        "stability_analyze: invalid parameter 'vibration.enabled': false; --identify needs the "
        'vibration estimates (set it true)\n')
    assert not (tmp_path / 'x.yaml').exists()


def test_a_command_topic_whose_joints_do_not_match_is_counted_and_gives_cause_unknown():
    """Commands naming other joints: rejected and counted; the cause is then unknown."""
    full = dict(read_params_file(None), **_stiff_values())
    values = resolve(full, MONITOR_PARAMETERS)
    monitor = StabilityMonitor.from_values(values)
    stream = Stream(full, RATE_HZ, 12.0, seed=4)
    _, serialize = serializer('mcap')
    names = tuple(values['joint_names'])
    other = tuple(f'other_{k}' for k in range(6))
    decoder = JointStateDecoder()
    link, motor = stream.joint_states(), stream.motor_states()
    empty = np.zeros(0)
    for k, stamp in enumerate(stream.stamps_ns.tolist()):
        def block(*fields, joints=names):
            return Messages(decoder.decode([serialize(stamp, joints, *fields)]),
                            np.array([stamp]))
        monitor.process(now_ns=stamp,
                        motor_states=block(motor[0][k], motor[1][k], motor[2][k]),
                        joint_states=block(link[0][k], link[1][k], link[2][k]),
                        command_states=block(empty, empty, stream.voltages[k], joints=other))
    assert monitor.received['command_states'] == stream.stamps_ns.size
    assert monitor.accepted['command_states'] == 0
    assert monitor.rejected['no_known_joints'] == stream.stamps_ns.size
    estimates = monitor.vibration.take()
    oscillating = np.isfinite(estimates.frequency)
    assert oscillating.any()
    from crb_stability.vibration import CAUSES
    assert {CAUSES[c] for c in estimates.cause[oscillating]} == {'unknown'}
