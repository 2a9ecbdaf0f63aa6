"""
The analyser says what a new user must know: warnings, provenance, one time base, cut-off files.

Recordings are written by rosbags' writers (a killed writer process for the cut-off ones);
expected values come from how each recording was made.
"""

import json
from pathlib import Path
import re
import signal
import subprocess
import sys
import time

from crb_stability.analyze.cli import main
from crb_stability.fuzzy import paper_design, write_fis
from crb_stability.model import Stream
from crb_stability.params import read_params_file
from crb_stability.recording import ARRIVAL_DELAY_NS, serializer, write_messages, write_stream
import pytest

ROOT = Path(__file__).resolve().parents[1]
DEFAULTS = read_params_file(None)
NAMES = tuple(f'joint_{i}' for i in range(1, 7))
MS = 1_000_000


@pytest.fixture(scope='module')
def stream():
    return Stream(DEFAULTS, 100.0, 8.0, seed=5)


@pytest.fixture(scope='module')
def recording(tmp_path_factory, stream):
    path = tmp_path_factory.mktemp('bags') / 'run'
    write_stream(path, 'mcap', stream, NAMES)
    return path


def _run(tmp_path, bags, *args, name='out'):
    out = tmp_path / name
    bags = bags if isinstance(bags, list) else [bags]
    code = main([str(b) for b in bags] + ['--out', str(out), *args])
    summary = json.loads((out / 'summary.json').read_text(encoding='utf-8'))
    return code, summary, (out / 'summary.md').read_text(encoding='utf-8')


def _codes(summary):
    return [w['code'] for w in summary['warnings']]


def _joint_states(stream, names=NAMES, stamp=None, keep=None):
    """Return the stream's joint states alone (torque_sensor needs no motor state)."""
    _, serialize = serializer('mcap')
    position, velocity, effort = stream.joint_states()
    out = []
    for k, t in enumerate(stream.stamps_ns.tolist()):
        columns = keep(k) if keep else slice(None)
        message_names = names(k) if callable(names) else names
        out.append(('/joint_states', t + ARRIVAL_DELAY_NS[1], serialize(
            t if stamp is None else stamp, message_names, position[k][columns],
            velocity[k][columns], effort[k][columns])))
    return out


TORQUE = ('-p', 'deflection_source:=torque_sensor')


def test_the_report_says_what_it_was_computed_with(recording, stream, tmp_path):
    params = tmp_path / 'arm.yaml'
    params.write_text('/**:\n  ros__parameters:\n    stale_timeout: 2.0\n')
    code, summary, md = _run(tmp_path, recording, '--params-file', str(params), '-p',
                             'stability_rate_hz:=5', '-p', 'estimation_window:=0.2')
    assert code == 0
    version = re.search(r"version='([^']+)'", (ROOT / 'setup.py').read_text()).group(1)
    assert summary['version'] == version
    assert summary['robot_model'] == 'ABB CRB 15000'
    assert summary['params_files'] == [str(params)]
    assert summary['overrides'] == ['stability_rate_hz:=5', 'estimation_window:=0.2']
    assert summary['deflection_source'] == 'dual_encoder'
    assert summary['design'] == {'method': 'mamdani', 'and_method': 'min', 'kind': 'paper',
                                 'source': "the paper's Table 6 (Mustary et al. 2023), as "
                                 'packaged'}
    # The recording's first message (a motor state) and last (a joint state), receive time.
    first = int(stream.stamps_ns[0]) + ARRIVAL_DELAY_NS[0]
    last = int(stream.stamps_ns[-1]) + ARRIVAL_DELAY_NS[1]
    assert (summary['first_stamp'], summary['last_stamp']) == (
        pytest.approx(first * 1e-9, abs=1e-9), pytest.approx(last * 1e-9, abs=1e-9))
    assert list(summary)[:10] == ['version', 'bags', 'robot_model', 'params_files', 'overrides',
                                  'design', 'deflection_source', 'time_base', 'first_stamp',
                                  'last_stamp']
    assert (f'Computed by crb_stability {version} for robot_model ABB CRB 15000; design: the '
            "paper's Table 6 (Mustary et al. 2023), as packaged (mamdani, and: min); parameters "
            f'files: {params}; overrides: `stability_rate_hz:=5`, `estimation_window:=0.2`.'
            ) in md
    # A .fis design is named as one, with its own method.
    fis = write_fis(paper_design('sugeno', 'product'), tmp_path / 'paper.fis')
    _, summary, md = _run(tmp_path, recording, '-p', f'fuzzy.fis_file:={fis}', name='fis')
    assert summary['design'] == {'method': 'sugeno', 'and_method': 'product', 'kind': 'fis',
                                 'source': f'the .fis file {fis}'}
    assert 'what its author built them to mean' in md


def test_a_joint_that_never_appears_is_said_with_the_names_there_are(stream, tmp_path,
                                                                     capsys):
    bag = tmp_path / 'renamed'
    write_messages(bag, 'mcap', _joint_states(stream, NAMES[:5] + ('wrist_3',)))
    code, summary, md = _run(tmp_path, bag, *TORQUE)
    assert code == 0
    message = ('joint_6 never appears in the recording, which names instead: wrist_3; set '
               'joint_names to the names the driver publishes')
    assert summary['warnings'] == [{'code': 'missing_joints', 'message': message,
                                    'joints': ['joint_6']}]
    assert capsys.readouterr().err == f'stability_analyze: warning: {message}\n'   # once
    assert f'## Warnings\n\n- **missing_joints**: {message}.\n' in md
    # --strict: the same outputs, exit 1.
    assert main([str(bag), '--out', str(tmp_path / 'strict'), '--strict', *TORQUE]) == 1
    assert capsys.readouterr().err == (f'stability_analyze: warning: {message}\n'
                                       'stability_analyze: --strict: 1 warning(s)\n')
    assert (tmp_path / 'strict' / 'stability.csv').read_text() == \
        (tmp_path / 'out' / 'stability.csv').read_text()


def test_stamps_that_never_advance_are_said_once_not_as_a_rejection_rate(
        stream, tmp_path, capsys):
    bag = tmp_path / 'zeros'
    write_messages(bag, 'mcap', _joint_states(stream, stamp=0))
    code, summary, md = _run(tmp_path, bag, *TORQUE)
    assert code == 0
    received = len(stream.stamps_ns)
    assert summary['messages']['rejected_stamp_not_increasing'] == received - 1
    assert _codes(summary) == ['stamps_not_advancing', 'never_graded']
    assert summary['warnings'][0]['message'] == (
        "the joint states' header stamps never advance (all zero): "
        f'{received - 1} of {received} were rejected as stamp_not_increasing; the driver must '
        'stamp each message with the time of its measurement')
    assert summary['warnings'][1]['joints'] == list(NAMES)
    assert all(joint['stale'] == 1.0 for joint in summary['joints'].values())
    assert capsys.readouterr().err.count('stability_analyze: warning:') == 2
    assert main([str(bag), '--out', str(tmp_path / 'strict'), '--strict', *TORQUE]) == 1


def test_most_joint_states_rejected_is_said_with_the_reasons(stream, tmp_path):
    doubled = NAMES[:5] + ('joint_1',)                     # duplicate names: rejected whole
    bad = [k % 5 < 3 for k in range(len(stream.stamps_ns))]          # 60 %
    bag = tmp_path / 'duplicates'
    write_messages(bag, 'mcap', _joint_states(stream, lambda k: doubled if bad[k] else NAMES))
    code, summary, _ = _run(tmp_path, bag, *TORQUE)
    assert code == 0
    rejected, received = sum(bad), len(bad)
    assert summary['warnings'][0] == {
        'code': 'mostly_rejected', 'joints': [], 'message':
        f'{rejected} of the {received} joint states (60 %) were rejected (duplicate_names '
        f'{rejected}); the input rules: doc/input-rules.md'}


def test_a_joint_stale_most_of_the_time_is_said(stream, tmp_path):
    steps = len(stream.stamps_ns)
    # joint_6 is in the first 30 % of the joint states only.
    bag = tmp_path / 'lost'
    write_messages(bag, 'mcap', _joint_states(
        stream, lambda k: NAMES if k < 0.3 * steps else NAMES[:5],
        keep=lambda k: slice(None) if k < 0.3 * steps else slice(0, 5)))
    code, summary, _ = _run(tmp_path, bag, *TORQUE)
    stale = summary['joints']['joint_6']['stale']
    assert stale > 0.5 and all(summary['joints'][n]['stale'] < 0.1 for n in NAMES[:5])
    warning, = [w for w in summary['warnings'] if w['code'] == 'mostly_stale']
    assert warning['joints'] == ['joint_6']
    assert warning['message'].startswith(f'joint_6 is STALE more than 50 % of the time (most: '
                                         f'{100 * stale:.0f} %)')


def test_one_grade_all_the_time_says_the_design_does_not_fit(recording, tmp_path):
    rules = DEFAULTS['fuzzy.rules']
    always_high = [rule.split('->')[0] + '-> high' for rule in rules]
    design = tmp_path / 'always_high.yaml'
    design.write_text('/**:\n  ros__parameters:\n    fuzzy:\n      rules: ['
                      + ', '.join(f'"{rule}"' for rule in always_high) + ']\n')
    code, summary, _ = _run(tmp_path, recording, '--params-file', str(design))
    assert code == 0
    assert summary['design']['kind'] == 'custom'
    assert all(joint['high'] == 1.0 for joint in summary['joints'].values())
    warning, = summary['warnings']
    assert warning['code'] == 'one_grade' and warning['joints'] == list(NAMES)
    assert warning['message'].startswith(
        f'{", ".join(NAMES)} are graded high at least 100 % of the time: the design (fuzzy.* '
        "parameters other than the paper's Table 6) does not fit this arm; fit a design to a "
        'recording of normal operation of this arm: stability_analyze BAG --out DIR '
        '--calibrate design.yaml')


def test_every_row_sits_at_its_own_instant_when_the_source_dies(stream, tmp_path):
    """Joint states stop after 4 s; the motor states go on: STALE rows, each at its time."""
    _, serialize = serializer('mcap')
    position, velocity, effort = stream.joint_states()
    motor = stream.motor_states()
    messages = []
    for k, t in enumerate(stream.stamps_ns.tolist()):
        messages.append(('/motor_states', t + ARRIVAL_DELAY_NS[0],
                         serialize(t, NAMES, motor[0][k], motor[1][k], motor[2][k])))
        if k < 400:
            messages.append(('/joint_states', t + ARRIVAL_DELAY_NS[1],
                             serialize(t, NAMES, position[k], velocity[k], effort[k])))
    bag = tmp_path / 'dies'
    write_messages(bag, 'mcap', messages)
    code, summary, _ = _run(tmp_path, bag)
    assert code == 0
    import csv
    with open(tmp_path / 'out' / 'stability.csv', encoding='utf-8') as f:
        rows = list(csv.DictReader(f))[::6]
    stale = [r for r in rows if r['grade'] == 'stale']
    assert len(stale) > 20
    # The stamp is /stability's (the last joint state used); the time moves on: 10 Hz.
    assert len({r['stamp'] for r in stale}) == 1
    times = [float(r['time']) for r in rows]
    assert times == pytest.approx([0.1 * (k + 1) for k in range(len(rows))], abs=1e-9)


def _bytes_in(directory):
    """Bytes in the files of ``directory`` now (sqlite's journal comes and goes while we look)."""
    written = 0
    for file in directory.glob('*'):
        try:
            written += file.stat().st_size
        except FileNotFoundError:
            pass
    return written


def _killed_recorder(path, storage):
    """
    Run the simulated recorder and kill it (SIGKILL) once it has written 2.5 MB.

    Return the bag it left: the recording tool writes a bag aside and moves it to ``path``
    when whole, so a killed one leaves it aside (``.NAME.XXXXXXXX.tmp/NAME``), where a killed
    ``ros2 bag record`` would have left it at its path; nothing is at ``path``.
    """
    process = subprocess.Popen(
        [sys.executable, '-m', 'crb_stability.recording', str(path), '--seconds', '900',
         '--storage', storage], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 300
        aside = []
        while time.monotonic() < deadline and process.poll() is None:
            aside = list(path.parent.glob(f'.{path.name}.*.tmp/{path.name}'))
            if aside and _bytes_in(aside[0]) > 2_500_000:
                break
            time.sleep(0.05)
        assert process.poll() is None, 'the recorder ended before it was killed'
    finally:
        process.send_signal(signal.SIGKILL)
        process.wait()
    assert not path.exists()
    bag, = aside
    assert not (bag / 'metadata.yaml').exists()             # written on close only
    return bag


def test_a_killed_recorders_mcap_is_analysed_up_to_where_it_ends(tmp_path, capsys):
    bag = _killed_recorder(tmp_path / 'killed', 'mcap')
    storage, = bag.glob('*.mcap')
    code, summary, md = _run(tmp_path, bag)
    assert code == 0
    read = summary['messages']['received_joint_states']
    assert read > 1000
    warning = summary['warnings'][0]
    assert warning['code'] == 'cut_off'
    assert warning['message'].startswith(
        f'{bag} was cut off (no metadata.yaml: the recorder writes it when it closes; '
        f'{storage.name} without its index (footer)): read up to where it ends, {2 * read} '
        'messages over ')
    assert f'{storage.stat().st_size:,} bytes' in warning['message']
    assert '- **cut_off**:' in md
    assert 'cut off' in capsys.readouterr().err


def test_a_truncated_mcap_gives_the_whole_files_grades_up_to_the_cut(tmp_path):
    # 40 s: several of the writer's 1 MiB chunks, so that a cut leaves whole ones.
    recording = tmp_path / 'long'
    write_stream(recording, 'mcap', Stream(DEFAULTS, 100.0, 40.0, seed=2), NAMES)
    data = next(recording.glob('*.mcap')).read_bytes()
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(data[:len(data) * 6 // 10])
    _, whole, _ = _run(tmp_path, recording, name='whole')
    code, summary, _ = _run(tmp_path, cut, name='cut')
    assert code == 0 and _codes(summary)[0] == 'cut_off'
    assert f'{len(data) * 6 // 10:,} bytes' in summary['warnings'][0]['message']
    import csv

    def rows(name):
        with open(tmp_path / name / 'stability.csv', encoding='utf-8') as f:
            return list(csv.DictReader(f))

    end = summary['last_stamp'] - summary['first_stamp']
    assert 2.0 < end < whole['last_stamp'] - whole['first_stamp'] - 1.0
    # Up to a second before the cut, the rows are the whole recording's.
    before = [r for r in rows('cut') if float(r['time']) < end - 1.0]
    assert len(before) > 100 and before == rows('whole')[:len(before)]


def test_a_cut_off_mcap_beside_its_metadata_is_salvaged_too(tmp_path):
    # The folder kept its metadata.yaml (a split recording's earlier metadata, an interrupted
    # copy, a full disk): the analysis had stopped at "cannot read the recording
    # (ReaderError: File end magic is invalid.)".
    recording = tmp_path / 'copied'
    write_stream(recording, 'mcap', Stream(DEFAULTS, 100.0, 40.0, seed=2), NAMES)
    storage, = recording.glob('*.mcap')
    data = storage.read_bytes()
    storage.write_bytes(data[:len(data) * 6 // 10])
    assert (recording / 'metadata.yaml').is_file()
    code, summary, _ = _run(tmp_path, recording, name='copied_report')
    assert code == 0
    warning = summary['warnings'][0]
    assert warning['code'] == 'cut_off'
    assert warning['message'].startswith(f'{recording} was cut off ({storage.name} without its '
                                         'index (footer)): read up to where it ends')
    assert summary['messages']['received_joint_states'] > 1000


def test_an_sqlite_recording_without_metadata_reads_as_the_closed_one(stream, tmp_path):
    bag = tmp_path / 'unclosed'
    write_stream(bag, 'sqlite3', stream, NAMES)
    _, closed, _ = _run(tmp_path, bag, name='closed')
    (bag / 'metadata.yaml').unlink()
    code, summary, _ = _run(tmp_path, bag, name='unclosed_report')
    assert code == 0
    assert (tmp_path / 'unclosed_report' / 'stability.csv').read_text() == \
        (tmp_path / 'closed' / 'stability.csv').read_text()
    warning, = summary['warnings']
    assert warning['message'].startswith(f'{bag} was cut off (no metadata.yaml: the recorder '
                                         'writes it when it closes): read up to where it ends, '
                                         f'{2 * len(stream.stamps_ns)} messages over 8.0 s')


def test_a_killed_writer_that_committed_nothing_is_a_clear_error(tmp_path, capsys):
    """Killed, rosbags' sqlite writer (it commits on close) leaves topics and no message."""
    bag = _killed_recorder(tmp_path / 'killed', 'sqlite3')
    assert main([str(bag), '--out', str(tmp_path / 'out')]) == 1
    err = capsys.readouterr().err
    assert err.startswith('stability_analyze: no usable joint state on /joint_states (empty); '
                          f'{bag} was cut off (no metadata.yaml')
    assert not (tmp_path / 'out').exists()


def test_the_simulated_arm_deflects_about_as_far_as_table6s_high_deflection(tmp_path):
    """What the README and the demo's banner say of the paper's design on the simulator."""
    import csv
    import numpy as np
    bag = tmp_path / 'sim'
    write_stream(bag, 'mcap', Stream(DEFAULTS, 100.0, 30.0, seed=4), NAMES)
    code, summary, md = _run(tmp_path, bag)
    assert code == 0 and summary['design']['kind'] == 'paper'
    with open(tmp_path / 'out' / 'stability.csv', encoding='utf-8') as f:
        graded = [r for r in csv.DictReader(f) if r['grade'] != 'stale']
    deflection = np.array([float(r['deflection']) for r in graded])
    high = 0.0492                                   # Table 6's high deflection [m]
    assert 0.5 * high < np.median(deflection) < 2 * high
    # Above it a joint reads low; below it medium (or low); never high.
    above = deflection > high
    grades = np.array([r['grade'] for r in graded])
    assert (grades[above] == 'low').mean() > 0.95
    assert set(grades[~above]) <= {'low', 'medium'} and 'high' not in grades
    assert "Under the paper's Table 6 design the grades are absolute" in md
