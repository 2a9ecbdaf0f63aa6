"""
A CSV output of the analysis: written aside, renamed to its name only when kept.

Aside: under a fresh name beside it (:class:`~crb_stability.targets.ReplacingFile`).

Rows are written as text for speed, so fields that the csv module would quote (a joint name
with a comma) are quoted once, the way it does, by :func:`csv_fields`.
"""

import csv
import io

from ..targets import ReplacingFile


def csv_fields(texts):
    """Return each text as the csv module writes it as one field."""
    out = []
    for text in texts:
        line = io.StringIO()
        csv.writer(line).writerow([text])
        out.append(line.getvalue().rstrip('\r\n'))
    return out


def ns_text(stamp_ns):
    """Return an integer-nanosecond stamp as exact decimal seconds."""
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    return f'{sec}.{nsec:09d}'


class PartialCsv:
    """``out_dir / name`` with ``columns`` as its header, written aside until kept."""

    def __init__(self, out_dir, name, columns):
        self._file = ReplacingFile(out_dir / name)
        self.write = self._file.stream.write
        csv.writer(self._file.stream).writerow(columns)

    #: Append rows already formatted (CRLF line ends, as the csv module writes).
    write = None

    def close(self, keep):
        """Close; rename to the final name if ``keep``, else remove."""
        if self._file is None:
            return
        if keep:
            self._file.commit()
        else:
            self._file.discard()
        self._file = None
