"""``python -m crb_stability.recording``: see :mod:`crb_stability.recording.cli`."""

import sys

from .cli import main

sys.exit(main())
