"""
Fleets: eight recordings analysed one at a time, and on a Dask local cluster of 1 and 2 workers.

Measured in one run on the same eight recordings (250 Hz, 6 joints, dual encoder, written by
rosbags): the wall time of stability_analyze on each in turn in this process (the reference),
of stability_fleet with one worker process (the cluster's overhead) and with two (the
speed-up on this machine's cores). Every run writes every output (CSV, summaries, figures).

``python -m bench.bench_fleet [--recordings N] [--minutes M] [--rounds R]``: the three
ways in turn, R rounds (default 3), and the median round's speed-ups.
"""

import argparse
import contextlib
import io
import os
from pathlib import Path
import shutil
import statistics
import sys
import tempfile
import time

from crb_stability.analyze.cli import main as analyze_main
from crb_stability.analyze.fleet_cli import main as fleet_main
from crb_stability.model import Stream
from crb_stability.params import read_params_file
from crb_stability.recording import write_stream

from .common import report
from .harness import isolate

RATE_HZ = 250.0


def _timed(function):
    start = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()):
        code = function()
    assert code == 0, code
    return time.perf_counter() - start


def main(argv=None):
    parser = argparse.ArgumentParser(description='fleet benchmark')
    parser.add_argument('--recordings', type=int, default=8)
    parser.add_argument('--minutes', type=float, default=10.0)
    parser.add_argument('--rounds', type=int, default=3)
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    isolate()
    defaults = read_params_file(None)
    names = tuple(defaults['joint_names'])
    directory = Path(tempfile.mkdtemp(prefix='bench_fleet_'))
    print(f'writing {args.recordings} recordings of {args.minutes:g} minutes at {RATE_HZ:g} Hz '
          '...', flush=True)
    recordings = []
    for k in range(args.recordings):
        recordings.append(directory / f'arm{k}')
        write_stream(recordings[-1], 'mcap', Stream(defaults, RATE_HZ, 60.0 * args.minutes,
                                                    seed=k), names)
    paths = [str(p) for p in recordings]

    def one_at_a_time():
        out = directory / 'alone'
        for path in recordings:
            assert analyze_main([str(path), '--out', str(out / path.name)]) == 0
        shutil.rmtree(out)
        return 0

    def fleet(workers):
        out = directory / f'fleet{workers}'
        code = fleet_main(paths + ['--out', str(out), '--workers', str(workers)])
        shutil.rmtree(out)
        return code

    # The three ways in turn, round after round: this machine's speed drifts by 20-30 % within
    # minutes, so each round's ratios compare neighbours, and the median round is reported.
    rounds = []
    for k in range(args.rounds):
        seconds = (_timed(one_at_a_time), _timed(lambda: fleet(1)), _timed(lambda: fleet(2)))
        rounds.append(seconds)
        print(f'round {k + 1}: one at a time {seconds[0]:.2f} s, 1 worker {seconds[1]:.2f} s, '
              f'2 workers {seconds[2]:.2f} s: {seconds[0] / seconds[2]:.2f}x', flush=True)
    rows = [(k + 1, *seconds, seconds[0] / seconds[2], seconds[1] / seconds[2])
            for k, seconds in enumerate(rounds)]
    recorded = args.recordings * args.minutes * 60.0
    report('fleet', f'{args.recordings} recordings of {args.minutes:g} min at {RATE_HZ:g} Hz, '
           f'{os.cpu_count()} cores (wall time [s]; speed-up of 2 workers against one at a '
           'time in this process, and against 1 worker)',
           ('round', 'one at a time', 'stability_fleet --workers 1',
            'stability_fleet --workers 2', '2 workers vs one at a time', 'vs 1 worker'), rows,
           {'recorded_hours': recorded / 3600.0,
            'median_speed_up': statistics.median(row[4] for row in rows),
            'median_speed_up_2_over_1_worker': statistics.median(row[5] for row in rows)})
    shutil.rmtree(directory)
    return 0


if __name__ == '__main__':
    sys.exit(main())
