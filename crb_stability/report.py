"""
stability_report: Table 6 reproduced and the fuzzy surfaces of Figure 5, written to a folder.

``ros2 run crb_stability stability_report OUT_DIR [--params-file FILE]`` writes

- ``table6.md`` and ``table6.csv``: every Table 6 row with its inputs, the printed and the
  computed index, the fuzzy score and grade, the paper's state and whether they match;
- ``figure5a.png`` (moment of inertia x acceleration), ``figure5b.png`` (deflection x
  acceleration), ``figure5c.png`` (deflection x moment of inertia): the score over the
  universes, the third input held at the value Table 6 calls medium;
- ``design.fis``: the design in force as a MATLAB Fuzzy Logic Toolbox file (:mod:`.fis`);
- ``methods.md`` and ``methods.csv``: Mamdani and Takagi-Sugeno, each with min and product,
  on the design's terms and rules: Table 6 states kept, grade agreement with the design in
  force and largest score difference on a 40^3 grid, the largest monotonicity reversal of
  each input on a 61^3 grid (:mod:`.validation`);
- ``modes.md`` and ``modes.csv``: per joint and inertia case, the flexible mode and the
  Lyapunov certificate (:mod:`.lyapunov`), and ``poles.png``, the poles of every joint; only
  when the parameters hold the model's values (the packaged ones do).

The design is the packaged one with the parameters file's values on top (its ``/**`` and
``monitor_node:`` sections), as monitor_node takes it.
"""

import argparse
import csv
from pathlib import Path
import sys

import numpy as np

from .fis import write_fis
from .fuzzy import AND_METHODS, INPUTS, METHODS, StabilityClassifier
from .lyapunov import analyze_values
from .monitor import MONITOR_PARAMETERS
from .params import ParameterError, read_params_files, resolve
from .table6 import TABLE6, TERM_VALUES
from .validation import compare, reversals, table6_matches

COLUMNS = ('acceleration_m_s2', 'moment_of_inertia_kg_m2', 'deflection_m', 'paper_index',
           'index', 'score', 'grade', 'paper_state', 'match')
#: Figure 5 panels: (file, x input, y input); the third input is held at its Table 6 medium.
SURFACES = (('figure5a.png', 'moment_of_inertia', 'acceleration'),
            ('figure5b.png', 'deflection', 'acceleration'),
            ('figure5c.png', 'deflection', 'moment_of_inertia'))
LABELS = {'acceleration': 'acceleration [m/s$^2$]',
          'moment_of_inertia': 'moment of inertia [kg m$^2$]', 'deflection': 'deflection [m]'}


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


def write_surfaces(classifier, out_dir, points=60):
    """Write the three Figure 5 surfaces as PNG files into ``out_dir``; return their paths."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    universes = {v.name: v.universe for v in classifier.inputs}
    medium = {name: values[1] for name, values in TERM_VALUES.items()}
    paths = []
    for filename, x_name, y_name in SURFACES:
        x, y = np.meshgrid(np.linspace(*universes[x_name], points),
                           np.linspace(*universes[y_name], points))
        held = next(name for name in INPUTS if name not in (x_name, y_name))
        grid = {x_name: x, y_name: y, held: np.full_like(x, medium[held])}
        score = classifier.evaluate(*(grid[name] for name in INPUTS)).score
        figure = plt.figure(figsize=(6.4, 4.8))
        axes = figure.add_subplot(projection='3d')
        # One patch per grid cell: the default sampling makes patches of unequal size, whose
        # padding matplotlib 3.11 projects uninitialised ("overflow encountered in dot",
        # matplotlib/matplotlib#32272).
        axes.plot_surface(x, y, score, cmap='viridis', linewidth=0, rstride=1, cstride=1)
        axes.set_xlabel(LABELS[x_name])
        axes.set_ylabel(LABELS[y_name])
        axes.set_zlabel('stability score')
        axes.set_title(f'{held.replace("_", " ")} = {medium[held]:g}', fontsize=10)
        path = out_dir / filename
        figure.savefig(path, dpi=100)
        plt.close(figure)
        paths.append(path)
    return paths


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


def write_poles(values, out_dir):
    """Write ``poles.png``: every joint's poles of x_r, both inertia cases; return its path."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    figure, panels = plt.subplots(1, 2, figsize=(10, 4.2))
    for payload, axes in zip((False, True), panels):
        analysis, _ = analyze_values(dict(values, payload_attached=payload))
        for j, name in enumerate(values['joint_names']):
            poles = analysis.poles[j]
            # The real pole is far left of the flexible pair: a symmetric log axis shows both.
            axes.plot(poles.real, poles.imag, 'x', markersize=8, label=name)
        axes.set_xscale('symlog', linthresh=1e-3)
        axes.axvline(0.0, color='grey', linewidth=0.8)
        axes.set_xlabel('Re $\\lambda$ [1/s] (symmetric log)')
        axes.set_ylabel('Im $\\lambda$ [rad/s]')
        axes.set_title('at capacity' if payload else 'without payload', fontsize=10)
        axes.grid(True, alpha=0.3)
    panels[1].legend(fontsize=8)
    figure.suptitle('Poles of [beta, gamma_dot, beta_dot] per joint (gamma itself: a pole at 0)',
                    fontsize=10)
    path = out_dir / 'poles.png'
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)
    return path


def main(argv=None):
    """Command line entry point; returns the exit code."""
    parser = argparse.ArgumentParser(prog='stability_report', description=__doc__.split('\n')[1])
    parser.add_argument('out_dir', type=Path, help='folder to write the report into')
    parser.add_argument('--params-file', type=Path, default=None,
                        help='ROS 2 parameters file over the packaged defaults, as the node '
                        'takes it')
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        # As monitor_node takes them: the file's values over the defaults for its joints.
        given = (read_params_files([args.params_file], 'monitor_node')
                 if args.params_file is not None else {})
        values = resolve(given, MONITOR_PARAMETERS)
        classifier = StabilityClassifier.from_params(values)
    except (ParameterError, OSError) as err:
        print(f'stability_report: {err}', file=sys.stderr)
        return 1
    out = args.out_dir
    out.mkdir(parents=True, exist_ok=True)
    rows = table6_rows(classifier)
    written = list(write_table(rows, out)) + write_surfaces(classifier, out)
    written.append(write_fis(classifier, out / 'design.fis'))
    written += write_rows(method_rows(classifier), METHOD_COLUMNS, out, 'methods',
                          'Inference methods on the design in force',
                          f'Design in force: {classifier.method}, and = {classifier.and_method}. '
                          'Agreement and score difference against it on a 40^3 grid over the '
                          'universes; reversals (largest score step against "stability rises '
                          'with acceleration, falls with moment of inertia and deflection") on '
                          'a 61^3 grid.')
    _, missing = analyze_values(values)
    if missing:
        print(f'stability_report: no modal analysis (the parameters lack {", ".join(missing)})',
              file=sys.stderr)
    else:
        written += write_rows(mode_rows(values), MODE_COLUMNS, out, 'modes',
                              'Modes and Lyapunov certificate per joint',
                              'Flexible mode of x_r = [beta, gamma_dot, beta_dot] (gamma is not '
                              'restored: a pole at 0), decay rate -max Re(poles), the rate the '
                              'Lyapunov certificate P guarantees for ||x_r||.')
        written.append(write_poles(values, out))
    for path in written:
        print(path)
    print(f'{sum(r["match"] for r in rows)}/{len(rows)} Table 6 rows match the paper')
    return 0


if __name__ == '__main__':
    sys.exit(main())
