"""No tool deletes or overwrites what it did not write: every output claimed, written aside."""

import os
from pathlib import Path
import shutil

from crb_stability.analyze.cli import main
from crb_stability.errors import OutputError
from crb_stability.model import Stream
from crb_stability.params import read_params_file
from crb_stability.recording import write_stream
from crb_stability.recording.cli import main as recording_main
from crb_stability.targets import (BagTarget, check_apart, claim_file, claim_folder,
                                   read_capped, ReplacingFile)
import pytest
from rosbags.highlevel import AnyReader

ROOT = Path(__file__).resolve().parent.parent
NAMES = tuple(f'joint_{i}' for i in range(1, 7))
REPORT = ['stability.csv', 'summary.json', 'summary.md', 'timeline.png', 'vibration.csv',
          'vibration.png']


@pytest.fixture(scope='module')
def recording(tmp_path_factory):
    path = tmp_path_factory.mktemp('input') / 'sim_copy'
    write_stream(path, 'mcap', Stream(read_params_file(None), 100.0, 3.0, seed=2), NAMES)
    return path


def _snapshot(root):
    """Return every file, folder and symlink under ``root``: its bytes, or its link."""
    out = {}
    for path in sorted(Path(root).rglob('*')):
        key = str(path.relative_to(root))
        if path.is_symlink():
            out[key] = ('link', os.readlink(path))
        elif path.is_dir():
            out[key] = ('folder',)
        else:
            out[key] = ('file', path.read_bytes())
    return out


@pytest.fixture
def tree(tmp_path, recording):
    """Make a user's files: a folder, a robot file, a file outside, a copy of the recording."""
    (tmp_path / 'victim' / 'sub').mkdir(parents=True)
    (tmp_path / 'victim' / 'a.txt').write_text('a user file')
    (tmp_path / 'victim' / 'sub' / 'b.txt').write_text('another')
    shutil.copy(ROOT / 'config' / 'crb15000.yaml', tmp_path / 'robot.yaml')
    (tmp_path / 'outside.txt').write_text('outside the outputs')
    shutil.copytree(recording, tmp_path / 'sim_copy')
    return tmp_path


def _one_line_error(capsys, argv, *parts, tool=main):
    """Run a tool that must refuse: exit 1, one stderr line naming ``parts``, no traceback."""
    assert tool([str(a) for a in argv]) == 1
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'Traceback' not in err, err
    for part in parts:
        assert part in err, (part, err)
    return err


def _no_aside(folder):
    assert not list(Path(folder).rglob('.*.tmp')), list(Path(folder).rglob('.*.tmp'))


def test_write_bag_refuses_a_folder_it_did_not_write_and_leaves_it_as_it_was(tree, capsys):
    before = _snapshot(tree)
    _one_line_error(capsys, [tree / 'sim_copy', '--out', tree / 'out', '--write-bag',
                             tree / 'victim'], '--write-bag', str(tree / 'victim'),
                    'is a folder stability_analyze --write-bag did not write', '--force')
    assert _snapshot(tree) == before               # and no --out made: claimed before any work
    _no_aside(tree)


def test_write_bag_refuses_the_recording_itself_and_a_folder_holding_it(tree, capsys):
    before = _snapshot(tree)
    _one_line_error(capsys, [tree / 'sim_copy', '--out', tree / 'out', '--write-bag',
                             tree / 'sim_copy'], 'is the recording', 'never an input')
    _one_line_error(capsys, [tree / 'sim_copy', '--out', tree / 'out', '--write-bag', tree,
                             '--force'], 'holds the recording')
    # Nothing is written into a recording's folder either.
    _one_line_error(capsys, [tree / 'sim_copy', '--out', tree / 'sim_copy' / 'report'],
                    'lies inside the recording')
    assert _snapshot(tree) == before


def test_two_outputs_at_one_path_are_refused(tree, capsys):
    before = _snapshot(tree)
    _one_line_error(capsys, [tree / 'sim_copy', '--out', tree / 'out5', '--write-bag',
                             tree / 'out5'], '--write-bag', 'is also --out')
    _one_line_error(capsys, [tree / 'sim_copy', '--out', tree / 'out', '--calibrate',
                             tree / 'out' / 'summary.json'], '--calibrate', 'is also --out')
    assert _snapshot(tree) == before


@pytest.mark.parametrize('where, why', [('.', 'is a folder'), ('..', 'holds the recording')])
def test_dot_and_dot_dot_are_refused_in_one_line(tree, capsys, monkeypatch, where, why):
    (tree / 'work').mkdir()
    monkeypatch.chdir(tree / 'work')
    before = _snapshot(tree)
    _one_line_error(capsys, [tree / 'sim_copy', '--out', tree / 'out', '--write-bag', where],
                    '--write-bag', why)
    assert _snapshot(tree) == before


def test_calibrate_never_replaces_the_robot_file_it_reads(tree, capsys):
    before = _snapshot(tree)
    _one_line_error(capsys, [tree / 'sim_copy', '--out', tree / 'out', '--params-file',
                             tree / 'robot.yaml', '--calibrate', tree / 'robot.yaml',
                             '--force'], '--calibrate', 'is the parameters file')
    # ... nor through a symlink to it.
    (tree / 'alias.yaml').symlink_to(tree / 'robot.yaml')
    _one_line_error(capsys, [tree / 'sim_copy', '--out', tree / 'out', '--params-file',
                             tree / 'robot.yaml', '--calibrate', tree / 'alias.yaml'],
                    'is the parameters file')
    (tree / 'alias.yaml').unlink()
    assert _snapshot(tree) == before


@pytest.mark.parametrize('option', ['--calibrate', '--identify'])
def test_a_file_the_tool_did_not_write_is_refused_and_force_replaces_only_it(
        tree, capsys, option):
    (tree / 'mine.yaml').write_text('# my notes\n')
    before = _snapshot(tree)
    _one_line_error(capsys, [tree / 'sim_copy', '--out', tree / 'out', option,
                             tree / 'mine.yaml'], option, 'is a file', 'did not write')
    assert _snapshot(tree) == before
    # A symlink at the name is refused, and with --force replaced, never followed.
    (tree / 'link.yaml').symlink_to(tree / 'outside.txt')
    _one_line_error(capsys, [tree / 'sim_copy', '--out', tree / 'out', option,
                             tree / 'link.yaml'], 'is a symlink')
    assert (tree / 'outside.txt').read_text() == 'outside the outputs'


def test_calibrate_replaces_its_own_file_and_with_force_a_symlink_not_its_target(tree, capsys):
    (tree / 'link.yaml').symlink_to(tree / 'outside.txt')
    assert main([str(tree / 'sim_copy'), '--out', str(tree / 'out'), '--calibrate',
                 str(tree / 'link.yaml'), '--force']) == 0
    assert not (tree / 'link.yaml').is_symlink()
    assert (tree / 'outside.txt').read_text() == 'outside the outputs'
    first = (tree / 'link.yaml').read_text()
    assert first.startswith('# crb_stability: a fuzzy design calibrated by stability_analyze')
    (tree / 'link.yaml').write_text(first + '# edited by hand\n')
    assert main([str(tree / 'sim_copy'), '--out', str(tree / 'out'), '--calibrate',
                 str(tree / 'link.yaml')]) == 0               # its own: replaced, no --force
    assert (tree / 'link.yaml').read_text() == first
    capsys.readouterr()
    _no_aside(tree)


def test_out_keeps_files_it_does_not_write_and_refuses_those_at_its_names(tree, capsys):
    out = tree / 'report'
    out.mkdir()
    (out / 'notes.txt').write_text('my notes')
    (out / 'stability.csv').write_text('my own table')
    before = _snapshot(tree)
    _one_line_error(capsys, [tree / 'sim_copy', '--out', out], '--out',
                    str(out / 'stability.csv'), 'did not write')
    assert _snapshot(tree) == before
    assert main([str(tree / 'sim_copy'), '--out', str(out), '--force']) == 0
    assert (out / 'notes.txt').read_text() == 'my notes'
    assert (out / 'stability.csv').read_text().startswith('stamp,time,joint')
    assert sorted(p.name for p in out.iterdir()) == sorted(REPORT + ['notes.txt'])
    _no_aside(tree)


def test_a_symlink_planted_in_out_is_refused_and_never_written_through(tree, capsys):
    out = tree / 'report'
    assert main([str(tree / 'sim_copy'), '--out', str(out)]) == 0      # the tool's own report
    capsys.readouterr()                      # its warnings (a 3 s recording: vibration_short)
    (out / 'summary.json').rename(out / 'kept.json')
    (out / 'summary.json').symlink_to(tree / 'outside.txt')    # no summary: none of it is own
    before = _snapshot(tree)
    _one_line_error(capsys, [tree / 'sim_copy', '--out', out], 'stability.csv', 'did not write')
    assert _snapshot(tree) == before
    assert main([str(tree / 'sim_copy'), '--out', str(out), '--force']) == 0
    capsys.readouterr()
    assert not (out / 'summary.json').is_symlink()
    assert (tree / 'outside.txt').read_text() == 'outside the outputs'
    # Within its own report too: a planted link at one of its names is refused.
    (out / 'timeline.png').unlink()
    (out / 'timeline.png').symlink_to(tree / 'outside.txt')
    _one_line_error(capsys, [tree / 'sim_copy', '--out', out], 'timeline.png', 'is a symlink')
    assert (tree / 'outside.txt').read_text() == 'outside the outputs'


def test_a_rerun_replaces_its_own_report_and_removes_its_stale_files(tree, capsys):
    out = tree / 'report'
    assert main([str(tree / 'sim_copy'), '--out', str(out)]) == 0
    (out / 'notes.txt').write_text('my notes')
    assert main([str(tree / 'sim_copy'), '--out', str(out), '-p',
                 'vibration.enabled:=false']) == 0
    # vibration.csv / .png of the first run would contradict the summary: removed.
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ['notes.txt', 'stability.csv', 'summary.json', 'summary.md', 'timeline.png'])
    capsys.readouterr()


def test_a_failed_rerun_leaves_the_earlier_outputs_as_they_were(tree, capsys):
    out, bag = tree / 'report', tree / 'result'
    assert main([str(tree / 'sim_copy'), '--out', str(out), '--write-bag', str(bag),
                 '--calibrate', str(tree / 'fitted.yaml')]) == 0
    capsys.readouterr()
    before = _snapshot(tree)
    _one_line_error(capsys, [tree / 'sim_copy', '--out', out, '--write-bag', bag,
                             '--calibrate', tree / 'fitted.yaml', '--joint-states', '/nothing'],
                    '/nothing')
    assert _snapshot(tree) == before
    _no_aside(tree)


def test_write_bag_with_force_adds_the_bag_and_keeps_the_rest_of_the_folder(tree, capsys):
    assert main([str(tree / 'sim_copy'), '--out', str(tree / 'out'), '--write-bag',
                 str(tree / 'victim'), '--force']) == 0
    assert (tree / 'victim' / 'a.txt').read_text() == 'a user file'
    assert (tree / 'victim' / 'sub' / 'b.txt').read_text() == 'another'
    with AnyReader([tree / 'victim']) as reader:
        assert reader.topics['/stability'].msgcount > 0
    capsys.readouterr()
    _no_aside(tree)


def test_the_recording_tool_refuses_what_it_did_not_write(tree, capsys):
    before = _snapshot(tree)
    _one_line_error(capsys, [tree / 'victim', '--seconds', '1'], 'OUT_BAG',
                    'is a folder crb_stability.recording did not write', tool=recording_main)
    _one_line_error(capsys, [tree / 'outside.txt', '--seconds', '1', '--storage', 'ros1'],
                    'is a file crb_stability.recording did not write', tool=recording_main)
    _one_line_error(capsys, [tree / 'robot.yaml', '--seconds', '1', '--storage', 'ros1',
                             '--params-file', tree / 'robot.yaml', '--force'],
                    'is the parameters file', tool=recording_main)
    assert _snapshot(tree) == before
    # Its own rosbag2 recording is replaced (the storage may change); --force adds one to a
    # user's folder and keeps the rest.
    run = tree / 'run'
    for storage in ('mcap', 'sqlite3'):
        assert recording_main([str(run), '--seconds', '1', '--storage', storage]) == 0
    assert sorted(p.name for p in run.iterdir()) == ['metadata.yaml', 'run.db3']
    assert recording_main([str(tree / 'victim'), '--seconds', '1', '--force']) == 0
    assert (tree / 'victim' / 'sub' / 'b.txt').read_text() == 'another'
    # A ROS 1 bag carries no mark: replacing one takes --force.
    assert recording_main([str(tree / 'x.bag'), '--seconds', '1', '--storage', 'ros1']) == 0
    _one_line_error(capsys, [tree / 'x.bag', '--seconds', '1', '--storage', 'ros1'],
                    'x.bag', tool=recording_main)
    assert recording_main([str(tree / 'x.bag'), '--seconds', '1', '--storage', 'ros1',
                           '--force']) == 0
    with AnyReader([tree / 'x.bag']) as reader:
        assert reader.topics['/joint_states'].msgcount == 100
    _no_aside(tree)


def test_a_fleet_refuses_outputs_it_did_not_write_before_any_worker(tree, capsys):
    out = tree / 'fleet'
    (out / 'sim_copy').mkdir(parents=True)
    (out / 'sim_copy' / 'summary.md').write_text('my summary')
    before = _snapshot(tree)
    _one_line_error(capsys, [tree / 'sim_copy', '--out', out, '--jobs', '1'], '--out',
                    str(out / 'sim_copy' / 'summary.md'), 'did not write')
    (out / 'fleet.md').write_text('# not a fleet report\n')
    shutil.rmtree(out / 'sim_copy')
    _one_line_error(capsys, [tree / 'sim_copy', '--out', out, '--jobs', '1'], 'fleet.md')
    assert (out / 'fleet.md').read_text() == '# not a fleet report\n'
    del before


# The module's rules, one by one.

def test_replacing_file_is_written_aside_and_renamed_over_a_symlink(tmp_path):
    (tmp_path / 'target').write_text('kept')
    (tmp_path / 'out').symlink_to(tmp_path / 'target')
    file = ReplacingFile(tmp_path / 'out')
    file.stream.write('new')
    assert (tmp_path / 'out').is_symlink() and file.temporary.parent == tmp_path
    file.commit()
    assert (tmp_path / 'out').read_text() == 'new' and not (tmp_path / 'out').is_symlink()
    assert (tmp_path / 'target').read_text() == 'kept'
    with pytest.raises(RuntimeError):
        with ReplacingFile(tmp_path / 'out') as stream:
            stream.write('half')
            raise RuntimeError
    assert (tmp_path / 'out').read_text() == 'new'
    assert sorted(p.name for p in tmp_path.iterdir()) == ['out', 'target']


def test_replacing_file_never_opens_an_existing_name(tmp_path, monkeypatch):
    """A name drawn that exists (even as a symlink) is drawn again, never opened."""
    import secrets
    draws = iter(['aaaaaaaa', 'bbbbbbbb'])
    monkeypatch.setattr(secrets, 'token_hex', lambda n: next(draws))
    (tmp_path / '.f.aaaaaaaa.tmp').symlink_to(tmp_path / 'elsewhere')
    file = ReplacingFile(tmp_path / 'f')
    assert file.temporary.name == '.f.bbbbbbbb.tmp'
    file.discard()
    assert not (tmp_path / 'elsewhere').exists()
    assert [p.name for p in tmp_path.iterdir()] == ['.f.aaaaaaaa.tmp']


def test_replacing_file_gets_the_modes_of_the_umask(tmp_path):
    old = os.umask(0o022)
    try:
        with ReplacingFile(tmp_path / 'f') as stream:
            stream.write('x')
    finally:
        os.umask(old)
    assert (tmp_path / 'f').stat().st_mode & 0o777 == 0o644


def test_read_capped_reads_regular_files_only_and_no_further_than_asked(tmp_path):
    (tmp_path / 'f').write_bytes(b'0123456789')
    assert read_capped(tmp_path / 'f', 4) == b'0123'
    (tmp_path / 'link').symlink_to(tmp_path / 'f')
    assert read_capped(tmp_path / 'link') is None
    os.mkfifo(tmp_path / 'fifo')                   # would block a plain open
    assert read_capped(tmp_path / 'fifo') is None
    assert read_capped(tmp_path) is None
    assert read_capped(tmp_path / 'missing') is None


def test_claim_file_rules(tmp_path):
    claim_file('--x', tmp_path / 'free', lambda p: False)
    (tmp_path / 'mine').write_text('mine')
    claim_file('--x', tmp_path / 'mine', lambda p: True)
    with pytest.raises(OutputError, match=r'^--x: .*mine exists and is a file tool did not '):
        claim_file('--x', tmp_path / 'mine', lambda p: False, tool='tool')
    claim_file('--x', tmp_path / 'mine', lambda p: False, force=True)
    with pytest.raises(OutputError, match='is a folder'):
        claim_file('--x', tmp_path, lambda p: True, force=True)
    (tmp_path / 'link').symlink_to(tmp_path / 'mine')
    with pytest.raises(OutputError, match='is a symlink'):
        claim_file('--x', tmp_path / 'link', lambda p: True)       # own or not: a link


def test_claim_folder_rules(tmp_path):
    assert claim_folder('--out', tmp_path / 'new', ['a'], lambda f: True) is False
    (tmp_path / 'file').write_text('')
    with pytest.raises(OutputError, match='is a file, not a folder'):
        claim_folder('--out', tmp_path / 'file', ['a'], lambda f: True, force=True)
    folder = tmp_path / 'f'
    folder.mkdir()
    (folder / 'other').write_text('')
    assert claim_folder('--out', folder, ['a'], lambda f: False) is False
    (folder / 'a').write_text('')
    assert claim_folder('--out', folder, ['a'], lambda f: True) is True
    with pytest.raises(OutputError, match='did not write'):
        claim_folder('--out', folder, ['a'], lambda f: False)
    assert claim_folder('--out', folder, ['a'], lambda f: False, force=True) is False
    (folder / 'b').mkdir()
    with pytest.raises(OutputError, match='is a folder'):
        claim_folder('--out', folder, ['b'], lambda f: True, force=True)


def test_check_apart_rules(tmp_path):
    rec = tmp_path / 'rec'
    rec.mkdir()
    check_apart([('the recording', rec)], [('--out', tmp_path / 'out', False),
                                           ('--bag', tmp_path / 'bag', True)])
    with pytest.raises(OutputError, match='^--out: is the recording'):
        check_apart([('the recording', rec)], [('--out', rec, False)])
    with pytest.raises(OutputError, match='^--out: lies inside the recording'):
        check_apart([('the recording', rec)], [('--out', rec / 'x', False)])
    with pytest.raises(OutputError, match='^--bag: holds the recording'):
        check_apart([('the recording', rec)], [('--bag', tmp_path, True)])
    # An output folder that is not replaced whole may hold an input, and another output.
    check_apart([('the recording', rec)], [('--out', tmp_path, False),
                                           ('--cal', tmp_path / 'c.yaml', False)])
    with pytest.raises(OutputError, match='^--b: is also --a'):
        check_apart([], [('--a', tmp_path / 'x', False), ('--b', tmp_path / 'x', False)])
    with pytest.raises(OutputError, match='^--b: is also --a'):
        check_apart([], [('--a', tmp_path / 'x', True), ('--b', tmp_path / 'x' / 'y', False)])
    with pytest.raises(OutputError, match='^--b: is also --a'):
        check_apart([], [('--a', tmp_path / 'x' / 'y', False), ('--b', tmp_path / 'x', True)])
    # A prefix of a name is not a folder: rec2 is not inside rec.
    check_apart([('the recording', rec)], [('--out', tmp_path / 'rec2', True)])


def test_bag_target_moves_a_whole_bag_in_and_discards_cleanly(tmp_path):
    target = BagTarget('--b', tmp_path / 'bag', lambda p: False)
    target.temporary.mkdir()
    (target.temporary / 'metadata.yaml').write_text('m')
    target.commit()
    assert [p.name for p in tmp_path.iterdir()] == ['bag']
    with pytest.raises(OutputError, match='is a folder this tool did not write'):
        BagTarget('--b', tmp_path / 'bag', lambda p: False)
    with pytest.raises(OutputError, match='names no file or folder'):
        BagTarget('--b', '/', lambda p: True)
    file_target = BagTarget('--b', tmp_path / 'x.bag', lambda p: False, folder=False)
    file_target.temporary.write_text('bag')
    file_target.discard()
    assert [p.name for p in tmp_path.iterdir()] == ['bag']
    with pytest.raises(OutputError, match='is a folder: nothing was written'):
        BagTarget('--b', tmp_path / 'bag', lambda p: True, force=True, folder=False)


@pytest.mark.parametrize('args, line', [
    (['--seconds', 'nan'], '--seconds must be > 0 and <= 1e+06, got nan'),
    (['--seconds', '-5'], '--seconds must be > 0 and <= 1e+06, got -5'),
    (['--rate-hz', '0'], '--rate-hz must be > 0 and <= 10000, got 0'),
    # 1e9 s at 1e9 Hz had asked numpy for 6.94 EiB.
    (['--seconds', '1e6', '--rate-hz', '1e4'],
     '--seconds x --rate-hz must be at most 2e+07 joint states (got 1e+10)'),
    (['--params-file', 'missing.yaml'], "[Errno 2] No such file or directory: 'missing.yaml'"),
])
def test_the_recording_tool_refuses_bad_values_in_one_line(
        tmp_path, capsys, monkeypatch, args, line):
    monkeypatch.chdir(tmp_path)
    assert recording_main(['out'] + args) == 1
    err = capsys.readouterr().err
    assert err == f'crb_stability.recording: {line}\n'
    assert not (tmp_path / 'out').exists()
