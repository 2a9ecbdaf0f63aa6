"""``python -m crb_stability.analyze``: see :mod:`crb_stability.analyze.cli`."""

import sys

from .cli import main

sys.exit(main())
