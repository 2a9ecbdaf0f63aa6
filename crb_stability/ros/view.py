"""
stability_view: a live per-joint table of ``stability`` (diagnostic_msgs/DiagnosticArray).

On a terminal the table is redrawn in place; otherwise one table is printed per ``period``.
Beneath the table: why each STALE joint is STALE and what to do, the time since the first
array (and its stamp with ``show_stamp``), and how to stop. Parameters:
``doc/deployment.md``.
"""

import sys

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from .node_support import main_for
from ..errors import excerpt, ParameterError
from ..monitor import stale_action, VIEW_PERIOD, VIEW_SHOW_STAMP

LEVEL_NAMES = {0: 'OK', 1: 'WARN', 2: 'ERROR', 3: 'STALE'}
COLUMNS = ('joint', 'level', 'grade', 'score', 'acceleration', 'deflection',
           'moment_of_inertia', 'index')
UNITS = ('', '', '', '', 'm/s^2', 'm', 'kg m^2', '')
#: The legend under every table (what a grade's level is; where its meaning is written).
LEGEND = ('grades: low = ERROR, medium = WARN, high = OK; what they mean: README, '
          '"What the grades mean"')
STOP = 'Ctrl-C stops'


def _stamp_ns(array):
    return array.header.stamp.sec * 1_000_000_000 + array.header.stamp.nanosec


def terminal_text(text, limit=160):
    """Return ``text`` for a terminal: control characters shown escaped, at most ``limit``."""
    shown = ''.join(c if c.isprintable() else repr(c)[1:-1] for c in str(text))
    return shown if len(shown) <= limit else shown[:limit - 3] + '...'


def format_table(array, first_stamp_ns=None, show_stamp=False, banner=()):
    """
    Return the text of one DiagnosticArray: the banner, the table, then what it means.

    ``first_stamp_ns``: the stamp time counts from (the first array's; None: this one's).
    ``show_stamp``: also print the array's header stamp. ``banner``: lines printed first.
    """
    widths = (10, 6, 7, 7, 13, 11, 18, 12)
    # A space between cells whatever their length (a long joint name ran into its level).
    row = (lambda cells: ' '.join(f'{c:<{w - 1}}' for c, w in zip(cells, widths)))
    header, units = row(COLUMNS), row(UNITS)
    lines = [*banner, *([''] if banner else []), header, units]
    stale, bad = [], []
    for status in array.status:
        # Anyone on the domain may publish /stability: its strings are text for a terminal
        # (an escape sequence had set the window title and cleared the screen), its numbers
        # may be anything (a score "abc" had ended the view with a traceback).
        name = terminal_text(status.name)
        values = {kv.key: kv.value for kv in status.values}
        level = LEVEL_NAMES.get(status.level[0] if isinstance(status.level, bytes)
                                else status.level, '?')
        cells = [name, level, terminal_text(values.get('grade', ''))]
        for key in COLUMNS[3:]:
            try:
                cells.append(f'{float(values[key]):.4g}' if key in values else '-')
            except ValueError:
                cells.append('?')
                bad.append(f'{name}: {key} {terminal_text(repr(values[key]))} is not a number')
        lines.append(row(cells))
        if level == 'STALE':
            stale.append((name, status.message))
    lines += bad
    for name, message in stale:
        action = stale_action(message)
        lines.append(f'{name} STALE: {terminal_text(message)}'
                     + (f' -> {action}' if action else ''))
    stamp_ns = _stamp_ns(array)
    elapsed = (stamp_ns - (stamp_ns if first_stamp_ns is None else first_stamp_ns)) * 1e-9
    when = f't {elapsed:.1f} s since the first array'
    if show_stamp:
        when += f' (stamp {stamp_ns // 1_000_000_000}.{stamp_ns % 1_000_000_000:09d})'
    lines += [LEGEND, f'{when}; {STOP}']
    return '\n'.join(lines)


class StabilityView(Node):
    """
    Prints the newest ``stability`` array as a table, at most every ``period`` seconds.

    ``banner``: lines printed above every table (bringup says there what the design's grades
    mean for the simulated arm).
    """

    NODE_NAME = 'stability_view'

    def __init__(self, banner=()):
        super().__init__(self.NODE_NAME)
        self._period = self.declare_parameter(VIEW_PERIOD, 0.5).value
        if (isinstance(self._period, bool) or not isinstance(self._period, (int, float))
                or not 0.01 <= self._period <= 3600.0):
            raise ParameterError(VIEW_PERIOD, f'got {excerpt(self._period)}; expected a finite '
                                 'number [s], >= 0.01 and <= 3600')
        self._show_stamp = self.declare_parameter(VIEW_SHOW_STAMP, False).value
        self._banner = tuple(banner)
        self._latest = None
        self._shown = None
        self._first_stamp_ns = None
        # Raw: rclpy converts a taken message to Python inside take_message, and a Ctrl-C that
        # lands there is lost in a pybind11 error (seen at shutdown); bytes are converted here.
        self.create_subscription(DiagnosticArray, 'stability', self._on_array, 10, raw=True)
        self.create_timer(self._period, self._show)
        self._tty = sys.stdout.isatty()
        if self._tty:
            sys.stdout.write(f'waiting for /stability ... ({STOP})\n')
            sys.stdout.flush()

    def _on_array(self, raw):
        self._latest = raw

    def _show(self):
        if self._latest is None or self._latest is self._shown:
            return
        array = deserialize_message(self._latest, DiagnosticArray)
        if self._first_stamp_ns is None:
            self._first_stamp_ns = _stamp_ns(array)
        text = format_table(array, self._first_stamp_ns, self._show_stamp, self._banner)
        # Redraw in place on a terminal: cursor home, clear screen.
        sys.stdout.write(('\x1b[H\x1b[2J' if self._tty else '\n') + text + '\n')
        sys.stdout.flush()
        self._shown = self._latest


main = main_for(StabilityView)

if __name__ == '__main__':
    main()
