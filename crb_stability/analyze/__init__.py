"""
``stability_analyze``: a recording in, a stability report out, by the monitor's own core.

- :mod:`.run`: :func:`analyze`, the chunk loop;
- :mod:`.schedule`: :class:`Schedule`, when monitor_node would publish;
- :mod:`.report`: :class:`Report`, what the analysis accumulates (and ``stability.csv``);
- :mod:`.outputs`: :func:`write_summary`, :func:`warnings`, :func:`write_calibration`;
- :mod:`.timeline`: :func:`timeline_figure`, :func:`write_timeline`;
- :mod:`.progress`: :class:`Progress`; :mod:`.cli`: the command line (also
  ``python -m crb_stability.analyze``).

Usage and outputs: ``doc/analyze.md``. Recordings are read by :mod:`crb_stability.recording`.
"""

from .outputs import overall_grades, warnings, write_calibration, write_summary
from .progress import Progress
from .report import CSV_COLUMNS, Report, TIMELINE_BINS
from .run import analyze, CHUNK
from .schedule import Schedule
from .timeline import timeline_figure, write_timeline
from ..errors import AnalysisError

__all__ = [
    'AnalysisError', 'CHUNK', 'CSV_COLUMNS', 'Progress', 'Report', 'Schedule', 'TIMELINE_BINS',
    'analyze', 'overall_grades', 'timeline_figure', 'warnings', 'write_calibration',
    'write_summary', 'write_timeline',
]
