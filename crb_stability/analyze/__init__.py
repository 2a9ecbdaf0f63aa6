"""
``stability_analyze``: a recording in, a stability report out, by the monitor's own core.

- :mod:`.run`: :func:`analyze`, the chunk loop;
- :mod:`.schedule`: :class:`Schedule`, when monitor_node would publish;
- :mod:`.report`: :class:`Report`, what the analysis accumulates (and ``stability.csv``);
- :mod:`.findings`: :func:`find_warnings`, what the user is told (:data:`WARNING_CODES`);
- :mod:`.outputs`: :func:`write_summary`, :func:`write_calibration`; :mod:`.ownership`: which
  outputs are its own, every output claimed before the analysis (:func:`claim_analysis`);
- :mod:`.timeline`: :func:`timeline_figure`, :func:`write_timeline`;
- :mod:`.progress`: :class:`Progress`; :mod:`.cli`: the command line (also
  ``python -m crb_stability.analyze``);
- :mod:`.fleet`: many recordings on a Dask cluster (:func:`run_fleet`, one
  :func:`analyze_recording` each; :func:`local_cluster`), :mod:`.fleet_report`:
  ``fleet.csv`` / ``.md`` / ``.png``, :mod:`.fleet_cli`: ``stability_fleet`` (usage:
  ``doc/fleet.md``).

Usage and outputs: ``doc/analyze.md``. Recordings are read by :mod:`crb_stability.recording`.
"""

from .findings import find_warnings, WARNING_CODES
from .fleet import (analyze_recording, expand_recordings, local_cluster, LOCAL_CLUSTER_CONFIG,
                    output_names, recording_topics, run_fleet)
from .fleet_report import FLEET_COLUMNS, write_fleet_report
from .outputs import overall_grades, write_calibration, write_outputs, write_summary
from .ownership import claim_analysis, claim_fleet, is_own_report, REPORT_FILES
from .progress import Progress
from .report import CSV_COLUMNS, Report, TIME_BASE, TIMELINE_BINS
from .run import analyze, CHUNK
from .schedule import Schedule
from .timeline import timeline_figure, write_timeline
from ..errors import AnalysisError

__all__ = [
    'AnalysisError', 'CHUNK', 'CSV_COLUMNS', 'FLEET_COLUMNS', 'LOCAL_CLUSTER_CONFIG', 'Progress',
    'REPORT_FILES', 'Report', 'Schedule', 'TIMELINE_BINS', 'TIME_BASE', 'WARNING_CODES',
    'analyze', 'analyze_recording', 'claim_analysis', 'claim_fleet', 'expand_recordings',
    'find_warnings', 'is_own_report', 'local_cluster', 'output_names', 'overall_grades',
    'recording_topics', 'run_fleet', 'timeline_figure', 'write_calibration',
    'write_fleet_report', 'write_outputs', 'write_summary', 'write_timeline',
]
