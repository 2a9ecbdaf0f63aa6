"""
A CSV output of the analysis: written as ``NAME.partial``, renamed to NAME only when kept.

Rows are written as text for speed, so fields that the csv module would quote (a joint name
with a comma) are quoted once, the way it does, by :func:`csv_fields`.
"""

import csv
import io
import os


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
    """``out_dir / name`` with ``columns`` as its header, written as ``name.partial``."""

    def __init__(self, out_dir, name, columns):
        self.path = out_dir / f'{name}.partial'
        self._stream = open(self.path, 'w', newline='', encoding='utf-8')
        csv.writer(self._stream).writerow(columns)

    def write(self, text):
        """Append rows already formatted (CRLF line ends, as the csv module writes)."""
        self._stream.write(text)

    def close(self, keep):
        """Close; rename to the final name if ``keep``, else remove."""
        if self._stream is None:
            return
        self._stream.close()
        self._stream = None
        if keep:
            os.replace(self.path, self.path.with_suffix(''))
        else:
            self.path.unlink(missing_ok=True)
