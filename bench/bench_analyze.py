"""
Offline analysis: stability_analyze on a 200 Hz, 6-joint, 10-minute recording, against real time.

Measured in one run, on recordings written by rosbags (MCAP and sqlite3):

- the analysis (read, decode, grade, stability.csv, summary.json/.md) and timeline.png apart
  (a fixed cost of matplotlib, whatever the recording's length), as x real time;
- what bounds it: rosbags' own reading of the messages (iterating them, nothing else), and
  for MCAP the analysis' own chunk reader (the batches it takes, nothing else);
- the straightforward way, message by message through rosbags and the live core (a 20 s
  stretch, scaled), and the live node's CPU per message on the same stream (MonitorNode's own
  message handler, in-process, a real rclpy node publishing);
- memory: peak RSS of a 1-minute and a 10-minute analysis (separate processes).

``python -m bench.bench_analyze [--minutes M]``
"""

import argparse
import itertools
from pathlib import Path
import subprocess
import sys
import tempfile
import time

from crb_stability.analyze import analyze, CHUNK, write_summary, write_timeline
from crb_stability.model import Stream
from crb_stability.monitor import Messages, MONITOR_PARAMETERS, StabilityMonitor
from crb_stability.params import read_params_file, resolve
from crb_stability.recording import open_recording, write_stream
from crb_stability.serde import JointStateDecoder
import numpy as np

from .common import report
from .harness import isolate

RATE_HZ = 200.0
BASELINE_S = 20.0


def _values(**changes):
    return resolve(dict(read_params_file(None), **changes), MONITOR_PARAMETERS)


def _read_only(path):
    """Iterate every message with rosbags, doing nothing else; return seconds, count."""
    recording = open_recording([path])
    start = time.perf_counter()
    count = sum(1 for _ in recording.messages(recording.connections))
    seconds = time.perf_counter() - start
    recording.close()
    return seconds, count


def _chunks_read(path, topics):
    """Read the batches the analysis takes from a whole MCAP file; return seconds, count."""
    recording = open_recording([path])
    start = time.perf_counter()
    by_kind = [[c for c in recording.connections if c.topic == topic] for topic in topics]
    count = sum(batch.count for batch in recording.batches(by_kind, CHUNK))
    seconds = time.perf_counter() - start
    recording.close()
    return seconds, count


def _analysis(path, values, out):
    """Return (analysis seconds, timeline seconds, assessments)."""
    start = time.perf_counter()
    report_, _, summary = analyze([path], values, out_dir=out, progress=False)
    write_summary(summary, out)
    middle = time.perf_counter()
    write_timeline(report_, out)
    return middle - start, time.perf_counter() - middle, summary['assessments']


def _message_by_message(path, values, seconds):
    """Run the straightforward loop over the first ``seconds``; return s per recorded s."""
    recording = open_recording([path])
    monitor = StabilityMonitor.from_values(values)
    decoders = {'/joint_states': JointStateDecoder(), '/motor_states': JointStateDecoder()}
    period = round(1e9 / values['stability_rate_hz'])
    start_ns = recording.start_time
    next_tick = start_ns + period
    stop = start_ns + round(seconds * 1e9)
    begin = time.perf_counter()
    for connection, stamp, raw in recording.messages(recording.connections):
        if stamp >= stop:
            break
        while next_tick < stamp:
            monitor.assess(next_tick)
            next_tick += period
        topic = 'joint_states' if connection.topic == '/joint_states' else 'motor_states'
        block = Messages(decoders[connection.topic].decode([raw]), np.array([stamp]))
        monitor.process(now_ns=stamp, **{topic: block})
    elapsed = time.perf_counter() - begin
    recording.close()
    return elapsed / seconds


def _node_cpu_per_message(path, count):
    """CPU per message of monitor_node's own handler on the recording's first messages."""
    import rclpy
    from crb_stability.ros import MonitorNode
    recording = open_recording([path])
    messages = [(c.topic, bytes(raw)) for c, _, raw in itertools.islice(
        recording.messages(recording.connections), count)]
    recording.close()
    rclpy.init()
    node = MonitorNode()
    try:
        # One message per take, as a node spun by an executor without a hold takes them.
        keywords = {'/joint_states': 'joint_states', '/motor_states': 'motor_states'}
        start = time.process_time()
        for topic, raw in messages:
            node._take(**{keywords[topic]: [raw]})
        return (time.process_time() - start) / len(messages)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def _peak_rss_mb(path):
    """Peak RSS [MB] of a separate process analysing ``path``."""
    code = ('import resource, sys, tempfile; from crb_stability.analyze.cli import main; '
            'assert main([sys.argv[1], "--out", tempfile.mkdtemp()]) == 0; '
            'print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)')
    out = subprocess.run([sys.executable, '-c', code, str(path)], capture_output=True,
                         text=True, check=True).stdout.split()
    return int(out[-1]) / 1024.0


def main(argv=None):
    parser = argparse.ArgumentParser(description='offline analysis benchmark')
    parser.add_argument('--minutes', type=float, default=10.0)
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    isolate()
    seconds = args.minutes * 60.0
    defaults = read_params_file(None)
    names = tuple(defaults['joint_names'])
    directory = Path(tempfile.mkdtemp(prefix='bench_analyze_'))
    print(f'writing {args.minutes:g}-minute {RATE_HZ:g} Hz recordings with rosbags ...',
          flush=True)
    stream = Stream(defaults, RATE_HZ, seconds)
    paths = {}
    for storage in ('mcap', 'sqlite3'):
        paths[storage] = directory / f'long_{storage}'
        write_stream(paths[storage], storage, stream, names)
    short = directory / 'short_mcap'
    write_stream(short, 'mcap', Stream(defaults, RATE_HZ, 60.0), names)
    rows = []
    cases = [(storage, source, True) for storage in paths
             for source in ('dual_encoder', 'torque_sensor')] + [('mcap', 'dual_encoder', False)]
    for storage, source, vibration in cases:
        path = paths[storage]
        values = _values(deflection_source=source, **{'vibration.enabled': vibration})
        out = directory / f'out_{storage}_{source}_{vibration}'
        out.mkdir()
        analysis, timeline, assessments = _analysis(path, values, out)
        read, count = _read_only(path)
        messages = count if source == 'dual_encoder' else count // 2
        chunks = '-'
        if storage == 'mcap':
            topics = ('/joint_states', '/motor_states')[:2 if source == 'dual_encoder' else 1]
            chunk_seconds, chunk_count = _chunks_read(path, topics)
            chunks = chunk_seconds / chunk_count * 1e6
        rows.append((storage, source, 'on' if vibration else 'off', messages, assessments,
                     analysis, seconds / analysis,
                     timeline, seconds / (analysis + timeline), read / count * 1e6,
                     seconds / (read * messages / count), chunks))
    report('analyze', f'stability_analyze on a {args.minutes:g}-minute {RATE_HZ:g} Hz 6-joint '
           'recording (x real time)',
           ('storage', 'deflection source', 'vibration', 'messages', 'assessments',
            'analysis [s]',
            'analysis x real time', 'timeline.png [s]', 'with timeline x real time',
            'rosbags read [us/message]', 'rosbags read alone x real time',
            'chunk reader [us/message]'), rows)
    values = _values()
    loop = _message_by_message(paths['mcap'], values, BASELINE_S)
    node = _node_cpu_per_message(paths['mcap'], 8000)
    memory = (_peak_rss_mb(short), _peak_rss_mb(paths['mcap']))
    report('analyze_baselines', 'The same stream message by message, and memory',
           ('what', 'figure'),
           [('message by message through rosbags and the live core [x real time]', 1.0 / loop),
            ('monitor_node handler, CPU per message [us] (dual encoder, 10 Hz out)', node * 1e6),
            ('live node CPU for this stream [core]', node * 2 * RATE_HZ),
            ('peak RSS, 1-minute recording [MB]', memory[0]),
            ('peak RSS, 10-minute recording [MB]', memory[1])])
    return 0


if __name__ == '__main__':
    sys.exit(main())
