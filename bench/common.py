"""Shared helpers of the benchmarks: timing, the machine line, printing and JSON results."""

import json
import os
from pathlib import Path
import platform
import time

RESULTS = Path(__file__).resolve().parent / 'results'


def best_time(function, repeat=5, number=None, budget_s=0.2):
    """
    Return the best time per call [s] of ``function()`` over ``repeat`` rounds.

    Each round calls it ``number`` times (chosen so a round takes about ``budget_s``).
    """
    if number is None:
        start = time.perf_counter()
        function()
        once = max(time.perf_counter() - start, 1e-7)
        number = max(1, int(budget_s / once))
    rounds = []
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(number):
            function()
        rounds.append((time.perf_counter() - start) / number)
    return min(rounds)


def percentile(values, q):
    """Return the percentile ``q`` (0 to 100) of ``values``, nearest rank."""
    ordered = sorted(values)
    if not ordered:
        return float('nan')
    k = min(len(ordered) - 1, max(0, round(q / 100 * (len(ordered) - 1))))
    return ordered[k]


def machine():
    """Describe this machine in one line."""
    cpu = platform.processor() or platform.machine()
    try:
        with open('/proc/cpuinfo', encoding='utf-8') as stream:
            for line in stream:
                if line.startswith('model name'):
                    cpu = line.split(':', 1)[1].strip()
                    break
    except OSError:
        pass
    return f'{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}'


def report(name, title, headers, rows, extra=None):
    """Print a table and write it with the machine line to bench/results/<name>.json."""
    widths = [max(len(str(h)), *(len(_cell(r[i])) for r in rows)) for i, h in enumerate(headers)]
    print(f'\n## {title}\n')
    print('| ' + ' | '.join(str(h).ljust(w) for h, w in zip(headers, widths)) + ' |')
    print('|' + '|'.join('-' * (w + 2) for w in widths) + '|')
    for row in rows:
        print('| ' + ' | '.join(_cell(c).ljust(w) for c, w in zip(row, widths)) + ' |')
    for key, value in (extra or {}).items():
        print(f'{key}: {value}')
    RESULTS.mkdir(exist_ok=True)
    document = {'title': title, 'machine': machine(), 'headers': list(headers),
                'rows': [list(r) for r in rows], **(extra or {})}
    (RESULTS / f'{name}.json').write_text(json.dumps(document, indent=2, default=_plain) + '\n')


def _plain(value):
    # numpy scalars (a count from np.sum, a float64) are written as the Python number.
    return value.item()


def _cell(value):
    if isinstance(value, float):
        return f'{value:.4g}'
    return str(value)
