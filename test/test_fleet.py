"""
Fleets of recordings on Dask: the same results as one analysis at a time, failures reported.

The tests run on a real ``distributed.LocalCluster`` (two worker processes) that stability_fleet
reaches through ``--scheduler``, as it would a cluster; ``stability_analyze --jobs`` starts its
own. Recordings are written by rosbags' writers.
"""

import csv
import json
import logging
import os
from pathlib import Path
import subprocess
import sys

from crb_stability.analyze import local_cluster, LOCAL_CLUSTER_CONFIG
from crb_stability.analyze.cli import main as analyze_main
from crb_stability.analyze.fleet import expand_recordings, output_names, recording_topics
from crb_stability.analyze.fleet_cli import main
from crb_stability.analyze.fleet_report import FLEET_COLUMNS
from crb_stability.model import Stream
from crb_stability.params import read_params_file
from crb_stability.recording import write_stream
import pytest

DEFAULTS = read_params_file(None)
NAMES = tuple(f'joint_{i}' for i in range(1, 7))
#: The fleet report's files, in the order the command prints them.
REPORT = ('fleet.csv', 'fleet.md', 'fleet.png')


@pytest.fixture(scope='module')
def cluster():
    from distributed import LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=':0', silence_logs=logging.ERROR) as running:
        yield running


@pytest.fixture(scope='module')
def fleet(tmp_path_factory):
    """Two arms (namespaces /arm1, /arm2), a plain recording, and one that is no recording."""
    root = tmp_path_factory.mktemp('fleet')
    arms = (('arm1_monday', 'mcap', '/arm1'), ('arm2_monday', 'sqlite3', '/arm2'),
            ('plain', 'mcap', ''))
    for k, (name, storage, namespace) in enumerate(arms):
        write_stream(root / name, storage, Stream(DEFAULTS, 100.0, 6.0, seed=k), NAMES,
                     topics=(f'{namespace}/joint_states', f'{namespace}/motor_states',
                             f'{namespace}/applied_voltages'))
    (root / 'broken.mcap').write_bytes(os.urandom(2048))
    return root


def _csv(path):
    with open(path, encoding='utf-8') as stream:
        return list(csv.DictReader(stream))


def test_a_fleet_gives_what_each_analysis_gives_and_reports_the_failure(fleet, cluster,
                                                                        tmp_path, capsys):
    out = tmp_path / 'fleet'
    code = main([str(fleet / '*_monday'), str(fleet / 'plain'), str(fleet / 'broken.mcap'),
                 '--out', str(out), '--scheduler', cluster.scheduler_address])
    assert code == 1                                    # one failed; the others are done
    captured = capsys.readouterr()
    assert captured.out.splitlines() == [str(out / n) for n in REPORT]
    assert f'stability_fleet: {fleet / "broken.mcap"}: ' in captured.err
    assert 'stability_fleet: 1 of 4 recordings failed' in captured.err
    # Each recording's outputs are those of stability_analyze on it alone (its topics named).
    for name, namespace in (('arm1_monday', '/arm1'), ('arm2_monday', '/arm2'),
                            ('plain', '')):
        alone = tmp_path / f'alone_{name}'
        assert analyze_main([str(fleet / name), '--out', str(alone), '--joint-states',
                             f'{namespace}/joint_states', '--motor-states',
                             f'{namespace}/motor_states']) == 0
        for output in ('stability.csv', 'vibration.csv', 'summary.json'):
            assert (out / name / output).read_text() == (alone / output).read_text(), output
    assert not (out / 'broken').exists()               # a failure leaves no folder
    # fleet.csv: a row per recording and joint; the failure one row with its error.
    rows = _csv(out / 'fleet.csv')
    assert tuple(rows[0]) == FLEET_COLUMNS
    assert [(r['recording'], r['namespace']) for r in rows[::6][:3]] == [
        (str(fleet / 'arm1_monday'), '/arm1'), (str(fleet / 'arm2_monday'), '/arm2'),
        (str(fleet / 'plain'), '/')]
    failed, = [r for r in rows if r['error']]
    assert failed['recording'] == str(fleet / 'broken.mcap') and failed['joint'] == ''
    assert 'not an MCAP file' in failed['error']
    summary = json.loads((out / 'arm1_monday' / 'summary.json').read_text())
    arm1 = [r for r in rows if r['recording'] == str(fleet / 'arm1_monday')]
    assert [r['joint'] for r in arm1] == list(NAMES)
    for row in arm1:
        entry = summary['joints'][row['joint']]
        assert float(row['low']) == entry['low'] and float(row['min_score']) == \
            entry['min_score']
        assert float(row['time_low_s']) == entry['low'] * summary['duration_s']
        assert int(row['vibration_episodes']) == entry['vibration']['episodes']
    # fleet.md: the failure, the worst joints ranked, the robots grouped by model and
    # namespace.
    md = (out / 'fleet.md').read_text()
    assert '4 recordings, 1 failed' in md and f'| {fleet / "broken.mcap"} | ' in md
    lowest = md.split('## Lowest score', 1)[1].split('\n## ', 1)[0]
    scores = [float(line.split('|')[5]) for line in lowest.splitlines()
              if line.startswith('| ABB')]
    graded = [float(r['min_score']) for r in rows if r['min_score']]
    assert scores == [round(score, 3) for score in sorted(graded)[:10]]
    robots = md.split('## Robots', 1)[1]
    assert [line.split('|')[1:4] for line in robots.splitlines() if line.startswith('| ABB')] \
        == [[' ABB CRB 15000 ', ' / ', ' 1 '], [' ABB CRB 15000 ', ' /arm1 ', ' 1 '],
            [' ABB CRB 15000 ', ' /arm2 ', ' 1 ']]
    assert (out / 'fleet.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_stability_analyze_jobs_runs_the_fleet_on_local_processes(fleet, tmp_path, capsys):
    out = tmp_path / 'jobs'
    # Its topics are relative, as stability_fleet's: each recording's namespace.
    assert analyze_main([str(fleet / 'plain'), str(fleet / 'arm1_monday'), '--out', str(out),
                         '--jobs', '2']) == 0
    alone = tmp_path / 'alone'
    assert analyze_main([str(fleet / 'plain'), '--out', str(alone)]) == 0
    assert (out / 'plain' / 'stability.csv').read_text() == \
        (alone / 'stability.csv').read_text()
    assert {r['recording'] for r in _csv(out / 'fleet.csv')} == {
        str(fleet / 'plain'), str(fleet / 'arm1_monday')}
    with pytest.raises(SystemExit) as caught:
        analyze_main([str(fleet / 'plain'), '--out', str(out), '--jobs', '2', '--calibrate',
                      str(tmp_path / 'c.yaml')])
    assert caught.value.code == 2
    assert '--jobs analyses each recording on its own: not with --calibrate' in \
        capsys.readouterr().err


def test_python_m_analyze_jobs_starts_its_workers(fleet, tmp_path):
    # Dask's worker processes import the main module again: python -m must not run twice.
    out = tmp_path / 'jobs'
    done = subprocess.run([sys.executable, '-m', 'crb_stability.analyze', str(fleet / 'plain'),
                           str(fleet / 'arm1_monday'), '--out', str(out), '--jobs', '2'],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == [str(out / n) for n in REPORT]
    assert {r['recording'] for r in _csv(out / 'fleet.csv')} == {
        str(fleet / 'plain'), str(fleet / 'arm1_monday')}


def test_recordings_are_paths_and_globs_each_with_its_own_folder(fleet, tmp_path, capsys):
    found = expand_recordings([fleet / '*_monday', fleet / 'plain', fleet / 'arm1_monday'])
    assert found == [fleet / 'arm1_monday', fleet / 'arm2_monday', fleet / 'plain']
    assert output_names([tmp_path / 'a' / 'run', tmp_path / 'b' / 'run', tmp_path / 'x.mcap']) \
        == ['a_run', 'b_run', 'x']
    assert main([str(fleet / 'nothing_*'), '--out', str(tmp_path / 'o')]) == 1
    assert capsys.readouterr().err == \
        f'stability_fleet: {fleet / "nothing_*"}: no recording matches\n'
    # A relative topic is found in the recording's namespace, the motor states beside it.
    assert recording_topics(fleet / 'arm2_monday', 'joint_states', 'motor_states') == (
        '/arm2/joint_states', '/arm2/motor_states')
    assert recording_topics(fleet / 'plain', '/joint_states', 'motor_states') == (
        '/joint_states', '/motor_states')


def test_the_local_cluster_runs_without_the_profiler_and_dasks_malloc_trim(monkeypatch):
    """Both cost a task 10-20 % here, the clocks 5-15 % (doc/performance.md); a user's kept."""
    from distributed import Client
    # Dask's nanny writes its variables into the environment it spawns from (this process).
    monkeypatch.delenv('MALLOC_TRIM_THRESHOLD_', raising=False)
    cluster = local_cluster(1)
    try:
        # Whoever reaches a scheduler runs code on its workers: the local one, its workers
        # and its dashboard listen on 127.0.0.1 only (the dashboard had answered on every
        # interface).
        assert cluster.scheduler_address.startswith('tcp://127.0.0.1:')
        sockets = cluster.scheduler.http_server._sockets.values()
        bound = {sock.getsockname()[0] for sock in sockets}
        assert bound == {'127.0.0.1'}                       # the dashboard's own socket
        assert all(w['host'] == '127.0.0.1'
                   for w in cluster.scheduler_info['workers'].values())
        with Client(cluster) as client:
            seen = client.run(lambda: (os.environ.get('MALLOC_TRIM_THRESHOLD_'),
                                       os.environ.get('OMP_NUM_THREADS'),
                                       *map(__import__('dask').config.get, (
                                           'distributed.worker.profile.enabled',
                                           'distributed.admin.tick.interval'))))
    finally:
        cluster.close()
    assert list(seen.values()) == [(None, '1', False, '1s')]
    monkeypatch.setenv('MALLOC_TRIM_THRESHOLD_', '262144')
    cluster = local_cluster(1)
    try:
        with Client(cluster) as client:
            seen = client.run(lambda: os.environ.get('MALLOC_TRIM_THRESHOLD_'))
    finally:
        cluster.close()
    assert list(seen.values()) == ['262144']


#: A task in a worker of local_cluster, run by a fresh client process (this test process has
#: imported far more than stability_fleet does): the modules the analysis imported.
FORKED_TASK = """
import json, sys
from crb_stability.analyze.fleet import analyze_recording, local_cluster
from distributed import Client

def task(path, out):
    before = set(sys.modules)
    result = analyze_recording(path, out)
    return result['error'], sorted(set(sys.modules) - before)

if __name__ == '__main__':
    cluster = local_cluster(1)
    try:
        with Client(cluster) as client:
            error, imported = client.submit(task, sys.argv[1], sys.argv[2]).result()
    finally:
        cluster.close()
    print(json.dumps({'error': error, 'imported': imported}))
"""


def test_the_local_clusters_workers_are_forked_with_everything_a_task_imports(fleet, tmp_path):
    """Spawned (or forked before those imports), each worker imported them again: 1.4-2 s."""
    script = tmp_path / 'forked_task.py'
    script.write_text(FORKED_TASK, encoding='utf-8')
    done = subprocess.run([sys.executable, str(script), str(fleet / 'plain'),
                           str(tmp_path / 'out')], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout.splitlines()[-1]) == {'error': None, 'imported': []}
    assert (tmp_path / 'out' / 'timeline.png').stat().st_size > 0


def test_the_worker_configuration_in_the_docs_is_the_local_clusters():
    """doc/fleet.md's file for `dask worker` sets what local_cluster sets."""
    import re
    import yaml
    text = (Path(__file__).parents[1] / 'doc' / 'fleet.md').read_text(encoding='utf-8')
    # The file for `dask worker` (the other block is TLS, for a real cluster).
    block, = [b for b in re.findall(r'```yaml\n(.*?)```', text, re.S) if 'tls:' not in b]

    def flat(tree, prefix=''):
        for key, value in tree.items():
            if isinstance(value, dict):
                yield from flat(value, f'{prefix}{key}.')
            else:
                yield f'{prefix}{key}', value

    assert dict(flat(yaml.safe_load(block))) == LOCAL_CLUSTER_CONFIG


def test_bad_parameters_fail_before_any_worker_starts(fleet, tmp_path, capsys):
    assert main([str(fleet / 'plain'), '--out', str(tmp_path / 'o'), '-p',
                 'deflection_sorce:=model']) == 1
    assert "unknown parameter 'deflection_sorce'" in capsys.readouterr().err
    assert not (tmp_path / 'o').exists()
