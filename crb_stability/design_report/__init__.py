"""
``stability_report``: the paper's design reproduced, its methods compared, the model's modes.

- :mod:`.tables`: :func:`table6_rows`, :func:`method_rows`, :func:`mode_rows` and their CSV
  and Markdown files;
- :mod:`.figures`: :func:`surface_figure`, :func:`write_surfaces` (Figure 5), :func:`write_poles`;
- :mod:`.cli`: the command line.
"""

from .figures import surface_figure, write_poles, write_surfaces
from .tables import method_rows, mode_rows, table6_rows, write_rows, write_table

__all__ = ['method_rows', 'mode_rows', 'surface_figure', 'table6_rows', 'write_poles',
           'write_rows', 'write_surfaces', 'write_table']
