"""Run every benchmark in turn; each prints its table and writes bench/results/<name>.json."""

import sys

from . import bench_fuzzy


def main():
    for bench in (bench_fuzzy,):
        bench.main()
    return 0


if __name__ == '__main__':
    sys.exit(main())
