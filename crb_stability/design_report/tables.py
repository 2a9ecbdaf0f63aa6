"""The design report's tables: Table 6 reproduced, the methods compared, the modes per joint."""

import csv

import numpy as np

from ..fuzzy import (AND_METHODS, compare, INPUTS, METHODS, reversals, StabilityClassifier,
                     TABLE6, table6_matches)
from ..model import analyze_values

COLUMNS = ('acceleration_m_s2', 'moment_of_inertia_kg_m2', 'deflection_m', 'paper_index',
           'index', 'score', 'grade', 'paper_state', 'match')


def table6_rows(classifier):
    """Return Table 6 reproduced: one dict per row, keys :data:`COLUMNS`."""
    acc, mi, deflection = (np.array([getattr(r, name) for r in TABLE6]) for name in INPUTS)
    result = classifier.evaluate(acc, mi, deflection)
    rows = []
    for i, row in enumerate(TABLE6):
        grade = str(result.grade[i])
        cells = (row.acceleration, row.moment_of_inertia, row.deflection, row.index,
                 float(result.index[i]), float(result.score[i]), grade, row.state,
                 grade == row.state)
        rows.append(dict(zip(COLUMNS, cells)))
    return rows


def write_table(rows, out_dir):
    """Write ``table6.csv`` and ``table6.md`` into ``out_dir``; return their paths."""
    csv_path, md_path = out_dir / 'table6.csv', out_dir / 'table6.md'
    with open(csv_path, 'w', newline='', encoding='utf-8') as stream:
        writer = csv.DictWriter(stream, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    matches = sum(row['match'] for row in rows)
    lines = ['# Table 6 of Mustary et al. (2023), reproduced', '',
             f"{matches} of {len(rows)} rows get the paper's stability state.", '',
             '| ' + ' | '.join(COLUMNS) + ' |', '|' + '---|' * len(COLUMNS)]
    for row in rows:
        cells = [f'{row[c]:.6g}' if isinstance(row[c], float) else str(row[c]) for c in COLUMNS]
        lines.append('| ' + ' | '.join(cells) + ' |')
    md_path.write_text('\n'.join(lines) + '\n', encoding='utf-8')
    return csv_path, md_path


METHOD_COLUMNS = ('method', 'and_method', 'table6_matches', 'grade_agreement',
                  'largest_score_difference', 'at_acceleration', 'at_moment_of_inertia',
                  'at_deflection', 'reversal_acceleration', 'reversal_moment_of_inertia',
                  'reversal_deflection')


def method_rows(classifier, compare_points=40, reversal_points=61):
    """
    Return one dict per inference method (keys :data:`METHOD_COLUMNS`), on the design's terms.

    Each is compared with ``classifier`` (the design in force) on a ``compare_points``^3 grid
    and checked for monotonicity on a ``reversal_points``^3 grid.
    """
    values = classifier.design_values()
    rows = []
    for method in METHODS:
        for and_method in AND_METHODS:
            values.update({'fuzzy.method': method, 'fuzzy.and_method': and_method})
            other = StabilityClassifier.from_params(values)
            comparison = compare(classifier, other, compare_points)
            reversal = reversals(other, reversal_points)
            rows.append(dict(zip(METHOD_COLUMNS, (
                method, and_method, table6_matches(other), comparison.agreement,
                comparison.largest_difference, *comparison.where,
                *(reversal[name].size for name in INPUTS)))))
    return rows


MODE_COLUMNS = ('joint', 'payload_attached', 'natural_frequency_rad_s', 'damping_ratio',
                'decay_rate_1_s', 'certified_decay_rate_1_s', 'certified', 'rigid_pole_1_s',
                'lyapunov_residual', 'p_min_eigenvalue')


def mode_rows(values):
    """Return the modal analysis per joint and inertia case (keys :data:`MODE_COLUMNS`)."""
    rows = []
    for payload in (False, True):
        analysis, _ = analyze_values(dict(values, payload_attached=payload))
        for j, name in enumerate(values['joint_names']):
            rows.append(dict(zip(MODE_COLUMNS, (
                name, payload, float(analysis.natural_frequency[j]),
                float(analysis.damping_ratio[j]), float(analysis.decay_rate[j]),
                float(analysis.certified_decay_rate[j]), bool(analysis.certified[j]),
                float(analysis.rigid_pole[j]), float(analysis.residual[j]),
                float(analysis.p_min_eigenvalue[j])))))
    return rows


def write_rows(rows, columns, out_dir, stem, title, intro):
    """Write ``<stem>.csv`` and ``<stem>.md`` (a table under ``title``); return their paths."""
    csv_path, md_path = out_dir / f'{stem}.csv', out_dir / f'{stem}.md'
    with open(csv_path, 'w', newline='', encoding='utf-8') as stream:
        writer = csv.DictWriter(stream, fieldnames=columns)
        writer.writeheader()
        writer.writerows(rows)
    lines = [f'# {title}', '', intro, '', '| ' + ' | '.join(columns) + ' |',
             '|' + '---|' * len(columns)]
    for row in rows:
        lines.append('| ' + ' | '.join(f'{row[c]:.4g}' if isinstance(row[c], float)
                                       else str(row[c]) for c in columns) + ' |')
    md_path.write_text('\n'.join(lines) + '\n', encoding='utf-8')
    return [csv_path, md_path]
