"""
Run every benchmark in turn; each prints its table and writes bench/results/<name>.json.

``python -m bench.run_all [--soak-minutes M]``: the soak (memory over time at 1 kHz) runs
last, 10 minutes by default; 0 skips it.
"""

import argparse
import sys

from . import (bench_analyze, bench_fleet, bench_fuzzy, bench_nodes, bench_remap,
               bench_simulation, bench_start, bench_urdf, soak)


def main(argv=None):
    parser = argparse.ArgumentParser(description='run every benchmark')
    parser.add_argument('--soak-minutes', type=float, default=10.0,
                        help='length of the soak run (0 skips it)')
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    bench_start.main([])
    bench_fuzzy.main()
    bench_simulation.main()
    bench_remap.main([])
    bench_analyze.main([])
    bench_nodes.main([])
    bench_fleet.main([])
    bench_urdf.main([])
    if args.soak_minutes > 0:
        soak.main(['--minutes', str(args.soak_minutes)])
    return 0


if __name__ == '__main__':
    sys.exit(main())
