"""
A fleet of recordings analysed on a Dask cluster, one task per recording.

:func:`expand_recordings` turns paths and globs into recordings, :func:`output_names` gives
each its folder.

Each task is :func:`analyze_recording`: the single analysis of ``stability_analyze``, the same
code, into the recording's own folder. A recording that fails is a result with its error (the
others go on); an exception a task did not expect (a bug, a worker lost) is caught at the
client and reported the same way. No rclpy import here.
"""

import glob
import importlib
import logging
from pathlib import Path
import sys
import time

from .outputs import write_outputs
from .ownership import is_own_report, remove_stale
from .run import analyze, monitor_values
from ..errors import AnalysisError, ParameterError
from ..recording import JOINT_STATE, open_recording


#: File suffixes of recordings (a folder is a rosbag2 recording).
RECORDING_SUFFIXES = ('.mcap', '.db3', '.bag')


def expand_recordings(patterns):
    """
    Return the recordings that paths and globs name, in the order given, each once.

    A pattern with ``*``, ``?`` or ``[`` is a glob (``**`` reaches into subfolders), sorted by
    name; anything else is a path, kept even when it does not exist (its analysis then fails
    with the reason). Raises AnalysisError for a glob that matches nothing.
    """
    out = []
    for pattern in patterns:
        text = str(pattern)
        if any(c in text for c in '*?['):
            matches = sorted(glob.glob(text, recursive=True))
            if not matches:
                raise AnalysisError(f'{text}: no recording matches')
            out += [Path(m) for m in matches]
        else:
            out.append(Path(text))
    seen = set()
    return [p for p in out if not (p.resolve() in seen or seen.add(p.resolve()))]


def output_names(paths):
    """
    Return one folder name per recording, unique: its name, led by its parent's if it clashes.

    ``run.mcap`` → ``run``; ``site/arm1/run`` and ``site/arm2/run`` → ``arm1_run``, ``arm2_run``;
    what still clashes gets its position (``run_3``).
    """
    def stem(path):
        return path.stem if path.suffix in RECORDING_SUFFIXES else path.name

    names = [stem(p) for p in paths]
    names = [f'{Path(p).resolve().parent.name}_{n}' if names.count(n) > 1 else n
             for p, n in zip(paths, names)]
    return [f'{n}_{k}' if names.count(n) > 1 else n for k, n in enumerate(names)]


def topic_namespace(topic):
    """Return the namespace of a topic name (``/arm3/joint_states`` → ``/arm3``; ``/``)."""
    head = '/' + topic.strip('/').rpartition('/')[0]
    return head if head != '/' else '/'


def recording_topics(path, joint_topic, motor_topic):
    """
    Return the absolute (joint states, motor states) topics to read in one recording.

    An absolute name is taken as it is. A relative one (``joint_states``) is looked up in the
    recording's namespace, as a node in that namespace would resolve it: the one JointState
    topic that is ``/joint_states`` or ends with ``/joint_states``; the motor states then are
    at the same namespace. Raises AnalysisError when none or several match.
    """
    if joint_topic.startswith('/'):
        return joint_topic, motor_topic if motor_topic.startswith('/') else '/' + motor_topic
    reader = open_recording([path])
    try:
        found = sorted(topic for topic, info in reader.topics.items()
                       if info.msgtype == JOINT_STATE
                       and (topic == '/' + joint_topic or topic.endswith('/' + joint_topic)))
    finally:
        reader.close()
    if len(found) != 1:
        raise AnalysisError(f'{path}: {"no" if not found else "several"} JointState topic '
                            f'named {joint_topic} in any namespace' + (
                                f' ({", ".join(found)}; name one with --joint-states)'
                                if found else ''))
    namespace = topic_namespace(found[0])
    motor = motor_topic if motor_topic.startswith('/') else \
        namespace.rstrip('/') + '/' + motor_topic
    return found[0], motor


def analyze_recording(path, out_dir, params_files=(), overrides=(),
                      joint_topic='joint_states', motor_topic='motor_states'):
    """
    Analyse one recording into ``out_dir`` as ``stability_analyze PATH --out OUT_DIR`` does.

    Topics as :func:`recording_topics` finds them (relative: in the recording's namespace).

    Returns
    -------
    dict
        ``recording`` (the path), ``out`` (the folder), ``namespace`` (of the joint states
        topic), ``error`` (None, or what failed, in words) and ``summary`` (``summary.json``'s
        content; None after an error). A failure leaves no folder the task made.

    """
    path, out_dir = Path(path), Path(out_dir)
    result = {'recording': str(path), 'out': str(out_dir), 'namespace': None, 'error': None,
              'summary': None}
    made = not out_dir.exists()
    try:
        joint_topic, motor_topic = recording_topics(path, joint_topic, motor_topic)
        result['namespace'] = topic_namespace(joint_topic)
        values = monitor_values(params_files, overrides, recording=[path])
        own = is_own_report(out_dir)         # claimed by the client: own, free or forced
        out_dir.mkdir(parents=True, exist_ok=True)
        report, _, summary = analyze([path], values, joint_topic, motor_topic, out_dir,
                                     progress=False, origin={'params_files': list(params_files),
                                                             'overrides': list(overrides)})
        written = write_outputs(report, summary, values, out_dir)
        if own:
            remove_stale(out_dir, written)
        result['summary'] = summary
    except (AnalysisError, ParameterError, OSError) as err:
        result['error'] = str(err)
        if made:
            try:
                out_dir.rmdir()
            except OSError:
                pass                           # not empty: something else wrote there
    return result


#: Dask settings of the local cluster :func:`local_cluster` starts, each measured here on the
#: analysis (``doc/performance.md``, fleets): Dask's sampling profiler (every 10 ms, holding the
#: GIL) cost 10-20 % of a task; Dask's ``MALLOC_TRIM_THRESHOLD_`` for its workers (set, it also
#: stops glibc from raising its mmap threshold, so every numpy array over 128 KiB is mapped
#: afresh and faults its pages in) cost 15-20 %. The analysis' memory is bounded (a few hundred
#: MB), so returning it to the system at once buys nothing. A value the user set is kept. With
#: two workers busy on two cores, the event loops' own clocks (a tick every 20 ms, the system
#: monitor every 0.5 s, the memory monitor every 0.1 s) took 5-15 % of a fleet's time: they run
#: at 1 s, 5 s and 1 s here (a task's memory does not change that fast).
LOCAL_CLUSTER_CONFIG = {
    'distributed.worker.profile.enabled': False,
    'distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_': None,
    'distributed.admin.tick.interval': '1s',
    'distributed.admin.system-monitor.interval': '5s',
    'distributed.worker.memory.monitor-interval': '1s',
}


#: How :func:`local_cluster` starts its worker processes: forked from this one, after it has
#: imported what a task imports (:data:`TASK_IMPORTS`). Spawned (Dask's default), each worker
#: imported numpy, scipy, matplotlib, rosbags and Dask again: 1.4-2 s of both cores at every
#: start (measured, ``doc/performance.md``, fleets). The workers are forked while the cluster
#: starts, before this process does anything else; a worker that dies is forked again.
LOCAL_START_METHOD = 'fork'

#: What an analysis imports only when it first needs it (the figures, rosbags' readers, the
#: chunk reader's lz4, the packaged parameters' lookup): imported by :func:`local_cluster`
#: before it forks, so that no worker imports them again (tested).
TASK_IMPORTS = ('matplotlib.figure', 'matplotlib.ticker', 'matplotlib.backends.backend_agg',
                'PIL.BmpImagePlugin', 'PIL.GifImagePlugin', 'PIL.JpegImagePlugin',
                'PIL.PngImagePlugin', 'PIL.PpmImagePlugin', 'rosbags.highlevel',
                'rosbags.rosbag2', 'lz4.frame', 'ament_index_python.packages', 'yaml')


def local_cluster(workers):
    """
    Start a ``distributed.LocalCluster`` of ``workers`` processes of one thread each.

    Its workers run with :data:`LOCAL_CLUSTER_CONFIG`, forked from this process
    (:data:`LOCAL_START_METHOD`). The scheduler, the workers and the dashboard listen on
    127.0.0.1 only: a scheduler runs the code sent to it (the dashboard had answered on every
    interface).
    """
    import dask.config
    from distributed import LocalCluster
    for name in TASK_IMPORTS:
        importlib.import_module(name)
    with dask.config.set({**LOCAL_CLUSTER_CONFIG,
                          'distributed.worker.multiprocessing-method': LOCAL_START_METHOD}):
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                            host='127.0.0.1', dashboard_address='127.0.0.1:0',
                            silence_logs=logging.ERROR)


def run_fleet(client, paths, out_dir, names, progress=True, **options):
    """
    Analyse ``paths`` on ``client`` (a ``distributed.Client``), each into ``out_dir/<name>``.

    ``options`` go to :func:`analyze_recording`. Returns the results in the order of
    ``paths``; progress (recordings done / total, failures) goes to stderr on a terminal.
    """
    futures = [client.submit(analyze_recording, str(path), str(Path(out_dir) / name),
                             key=f'crb_stability-{name}-{k}', pure=False, **options)
               for k, (path, name) in enumerate(zip(paths, names))]
    from distributed import as_completed
    index = {future.key: k for k, future in enumerate(futures)}
    results = [None] * len(futures)
    shown = progress and sys.stderr.isatty()
    started, failed = time.monotonic(), 0
    for future in as_completed(futures):
        k = index[future.key]
        try:
            results[k] = future.result()
        except Exception as err:          # the task itself broke: a bug or a lost worker
            results[k] = {'recording': str(paths[k]), 'out': str(Path(out_dir) / names[k]),
                          'namespace': None, 'error': f'{type(err).__name__}: {err}',
                          'summary': None}
        failed += results[k]['error'] is not None
        if shown:
            done = sum(r is not None for r in results)
            sys.stderr.write(f'\rstability_fleet: {done}/{len(futures)} recordings, {failed} '
                             f'failed, {time.monotonic() - started:.0f} s')
            sys.stderr.flush()
    if shown:
        sys.stderr.write('\n')
    return results
