"""
What each executable costs before it does anything: its imports, as a fresh process pays them.

``python -m bench.bench_start [--rounds N]``: per executable module, the wall time of
``python -c "import <module>"`` (best of N fresh processes), against the same for
``import rclpy, numpy, sensor_msgs.msg`` (what any node here needs) in the same run.
"""

import argparse
import subprocess
import sys
import time

from .common import report

MODULES = ('crb_stability.ros.sim_node', 'crb_stability.ros.monitor_node',
           'crb_stability.ros.view', 'crb_stability.analyze.cli')
REFERENCE = 'rclpy, numpy, sensor_msgs.msg'


def _import_s(modules, rounds):
    """Return the best wall time [s] of a fresh interpreter importing ``modules``."""
    best = float('inf')
    for _ in range(rounds):
        started = time.perf_counter()
        subprocess.run([sys.executable, '-c', f'import {modules}'], check=True)
        best = min(best, time.perf_counter() - started)
    return best


def main(argv=None):
    parser = argparse.ArgumentParser(description='import cost of each executable')
    parser.add_argument('--rounds', type=int, default=5, help='fresh processes per module')
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    reference = _import_s(REFERENCE, args.rounds)
    rows = [[f'import {REFERENCE} (reference)', reference, 1.0]]
    for module in MODULES:
        seconds = _import_s(module, args.rounds)
        rows.append([f'import {module}', seconds, seconds / reference])
    report('start', "Process start: a fresh interpreter importing each executable's module "
           f'(best of {args.rounds})', ['what', 'wall [s]', 'x reference'], rows)
    return 0


if __name__ == '__main__':
    sys.exit(main())
