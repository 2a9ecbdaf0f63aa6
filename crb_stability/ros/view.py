"""
stability_view: a live per-joint table of ``stability`` (diagnostic_msgs/DiagnosticArray).

On a terminal the table is redrawn in place; otherwise one table is printed per ``period``.
"""

import sys

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from .node_support import main_for

LEVEL_NAMES = {0: 'OK', 1: 'WARN', 2: 'ERROR', 3: 'STALE'}
COLUMNS = ('joint', 'level', 'grade', 'score', 'acceleration', 'deflection',
           'moment_of_inertia', 'index')
UNITS = ('', '', '', '', 'm/s^2', 'm', 'kg m^2', '')


def format_table(array):
    """Return the text table of one DiagnosticArray."""
    widths = (10, 6, 7, 7, 13, 11, 18, 12)
    header = ''.join(f'{c:<{w}}' for c, w in zip(COLUMNS, widths))
    units = ''.join(f'{u:<{w}}' for u, w in zip(UNITS, widths))
    lines = [header, units]
    for status in array.status:
        values = {kv.key: kv.value for kv in status.values}
        level = LEVEL_NAMES.get(status.level[0] if isinstance(status.level, bytes)
                                else status.level, '?')
        cells = [status.name, level, values.get('grade', '')]
        for key in COLUMNS[3:]:
            cells.append(f'{float(values[key]):.4g}' if key in values else '-')
        lines.append(''.join(f'{c:<{w}}' for c, w in zip(cells, widths)))
    stamp = array.header.stamp
    lines.append(f'stamp {stamp.sec}.{stamp.nanosec:09d}')
    return '\n'.join(lines)


class StabilityView(Node):
    """Prints the newest ``stability`` array as a table, at most every ``period`` seconds."""

    NODE_NAME = 'stability_view'

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self._period = self.declare_parameter('period', 0.5).value
        self._latest = None
        self._shown = None
        # Raw: rclpy converts a taken message to Python inside take_message, and a Ctrl-C that
        # lands there is lost in a pybind11 error (seen at shutdown); bytes are converted here.
        self.create_subscription(DiagnosticArray, 'stability', self._on_array, 10, raw=True)
        self.create_timer(self._period, self._show)
        self._tty = sys.stdout.isatty()

    def _on_array(self, raw):
        self._latest = raw

    def _show(self):
        if self._latest is None or self._latest is self._shown:
            return
        text = format_table(deserialize_message(self._latest, DiagnosticArray))
        # Redraw in place on a terminal: cursor home, clear screen.
        sys.stdout.write(('\x1b[H\x1b[2J' if self._tty else '\n') + text + '\n')
        sys.stdout.flush()
        self._shown = self._latest


main = main_for(StabilityView)

if __name__ == '__main__':
    main()
