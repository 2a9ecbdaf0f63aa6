"""
The fleet report of many recordings' analyses.

``fleet.csv`` (one row per recording and joint), ``fleet.md`` (the worst joints ranked, the
robots grouped), ``fleet.png`` (time low per recording and joint).

Robots are grouped by ``robot_model`` and by the namespace of the recording's joint states
topic. A failed recording is a row with its error. No rclpy import here.
"""

import csv
import math

import numpy as np

from .ownership import FLEET_MARK
from ..targets import ReplacingFile, save_figure, write_text

#: The columns of fleet.csv.
FLEET_COLUMNS = ('recording', 'robot_model', 'namespace', 'joint', 'low', 'medium', 'high',
                 'stale', 'min_score', 'min_score_time', 'time_low_s', 'max_acceleration',
                 'max_deflection', 'vibration_episodes', 'warn_s', 'error_s', 'error')
#: Rows of each ranking in fleet.md.
RANKED = 10


def fleet_rows(results):
    """Return the fleet.csv rows (dicts keyed by :data:`FLEET_COLUMNS`) of the results."""
    rows = []
    for result in results:
        summary = result['summary']
        base = {'recording': result['recording'], 'namespace': result['namespace']}
        if summary is None:
            rows.append({**dict.fromkeys(FLEET_COLUMNS), **base, 'robot_model': None,
                         'joint': None, 'error': result['error']})
            continue
        for joint, entry in summary['joints'].items():
            vibration = entry.get('vibration') or {}
            rows.append({
                **base, 'robot_model': summary['robot_model'], 'joint': joint,
                **{key: entry[key] for key in ('low', 'medium', 'high', 'stale', 'min_score',
                                               'min_score_time', 'max_acceleration',
                                               'max_deflection')},
                'time_low_s': entry['low'] * summary['duration_s'],
                'vibration_episodes': vibration.get('episodes'),
                'warn_s': vibration.get('warn_s'), 'error_s': vibration.get('error_s'),
                'error': None})
    return rows


def write_fleet_csv(rows, path):
    """Write fleet.csv (numbers as ``repr``, empty where there is none)."""
    with ReplacingFile(path) as stream:
        writer = csv.writer(stream)
        writer.writerow(FLEET_COLUMNS)
        for row in rows:
            writer.writerow(['' if row[c] is None else repr(row[c]) if isinstance(row[c], float)
                             else row[c] for c in FLEET_COLUMNS])


def _cell(value, form):
    return '–' if value is None or (isinstance(value, float) and math.isnan(value)) \
        else format(value, form)


def fleet_markdown(rows, results, params_files=(), overrides=()):
    """Return fleet.md's text: the failures, the worst joints ranked, the robots grouped."""
    graded = [r for r in rows if r['error'] is None]
    failed = [r for r in results if r['error'] is not None]
    lines = [FLEET_MARK, '',
             f'{len(results)} recordings, {len(failed)} failed; parameters files: '
             f'{", ".join(map(str, params_files)) or "none (the packaged config/crb15000.yaml)"}'
             f'; overrides: {", ".join(f"`{o}`" for o in overrides) or "none"}. Each '
             "recording's own report is in its folder; times in s since its first message.", '']
    if failed:
        lines += ['## Failed', '', '| recording | error |', '|---|---|']
        lines += [f'| {r["recording"]} | {r["error"]} |' for r in failed]
        lines.append('')
    head = '| robot_model | namespace | recording | joint |'

    def ranking(title, key, columns, keep=lambda r: True, reverse=False):
        chosen = sorted((r for r in graded if keep(r) and r[key] is not None),
                        key=lambda r: r[key], reverse=reverse)[:RANKED]
        if not chosen:
            return [f'## {title}', '', 'None.', '']
        out = [f'## {title}', '', head + ''.join(f' {c} |' for c, _, _ in columns),
               '|---' * (4 + len(columns)) + '|']
        out += [f'| {r["robot_model"]} | {r["namespace"]} | {r["recording"]} | {r["joint"]} |'
                + ''.join(f' {_cell(r[k], form)} |' for _, k, form in columns) for r in chosen]
        return out + ['']

    lines += ranking('Lowest score', 'min_score', (('min score', 'min_score', '.3f'),
                                                   ('at [s]', 'min_score_time', '.1f')))
    lines += ranking('Longest time low', 'time_low_s', (('time low [s]', 'time_low_s', '.1f'),
                                                        ('low', 'low', '.1%')),
                     keep=lambda r: r['time_low_s'] > 0, reverse=True)
    if any(r['vibration_episodes'] is not None for r in graded):
        lines += ranking('Most vibration episodes', 'vibration_episodes', (
            ('episodes', 'vibration_episodes', 'd'), ('WARN [s]', 'warn_s', '.1f'),
            ('ERROR [s]', 'error_s', '.1f')), keep=lambda r: (r['vibration_episodes'] or 0) > 0,
            reverse=True)
    lines += ['## Robots', '', '| robot_model | namespace | recordings | joints | low (mean) | '
              'stale (mean) | lowest score |', '|---|---|---|---|---|---|---|']
    for (model, namespace), group in sorted(_groups(graded).items()):
        scores = [r['min_score'] for r in group if r['min_score'] is not None]
        lines.append(f'| {model} | {namespace} | {len({r["recording"] for r in group})} | '
                     f'{len({r["joint"] for r in group})} | '
                     f'{np.mean([r["low"] for r in group]):.1%} | '
                     f'{np.mean([r["stale"] for r in group]):.1%} | '
                     f'{_cell(min(scores) if scores else None, ".3f")} |')
    return '\n'.join(lines) + '\n'


def _groups(rows):
    groups = {}
    for row in rows:
        groups.setdefault((row['robot_model'], row['namespace']), []).append(row)
    return groups


def fleet_figure(rows):
    """
    Return fleet.png's figure (matplotlib Figure, no pyplot state).

    Per recording (rows, grouped by robot model and namespace) and joint (columns), the
    fraction of the time graded low; grey where a recording has no such joint or failed.
    """
    from matplotlib.figure import Figure
    recordings = list(dict.fromkeys(r['recording'] for r in sorted(
        rows, key=lambda r: (str(r['robot_model']), r['namespace'] or '', r['recording']))))
    joints = list(dict.fromkeys(r['joint'] for r in rows if r['joint'] is not None))
    low = np.full((len(recordings), max(len(joints), 1)), np.nan)
    for r in rows:
        if r['joint'] is not None:
            low[recordings.index(r['recording']), joints.index(r['joint'])] = r['low']
    figure = Figure(figsize=(2 + 0.9 * max(len(joints), 1), 1.2 + 0.3 * len(recordings)))
    axes = figure.subplots()
    axes.set_facecolor('0.8')
    image = axes.imshow(low, vmin=0.0, vmax=1.0, cmap='Reds', aspect='auto')
    axes.set_xticks(range(len(joints)), joints, fontsize=7, rotation=45, ha='right')
    axes.set_yticks(range(len(recordings)), [_short(r) for r in recordings], fontsize=7)
    colourbar = figure.colorbar(image, ax=axes)
    colourbar.set_label('time graded low [fraction]', fontsize=7)
    axes.set_title('Fleet: time graded low per recording and joint (grey: none, or failed)',
                   fontsize=9)
    figure.tight_layout()
    return figure


def _short(recording):
    return recording if len(recording) <= 40 else '…' + recording[-39:]


def write_fleet_report(results, out_dir, params_files=(), overrides=()):
    """Write fleet.csv, fleet.md and fleet.png into ``out_dir``; return their paths."""
    rows = fleet_rows(results)
    paths = out_dir / 'fleet.csv', out_dir / 'fleet.md', out_dir / 'fleet.png'
    write_fleet_csv(rows, paths[0])
    write_text(paths[1], fleet_markdown(rows, results, params_files, overrides))
    save_figure(fleet_figure(rows), paths[2])
    return list(paths)
