"""``python -m crb_stability.analyze``: see :mod:`crb_stability.analyze.cli`."""

import sys

from .cli import main

if __name__ == '__main__':          # --jobs' worker processes import this module again
    sys.exit(main())
