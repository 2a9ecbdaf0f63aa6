"""
Run every benchmark in turn; each prints its table and writes bench/results/<name>.json.

The soak run is separate (``python -m bench.soak --minutes 10``): it takes ten minutes.
"""

import sys

from . import bench_fuzzy, bench_nodes, bench_simulation


def main():
    bench_fuzzy.main()
    bench_simulation.main()
    bench_nodes.main([])
    return 0


if __name__ == '__main__':
    sys.exit(main())
