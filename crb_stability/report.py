"""
stability_report: Table 6 reproduced and the fuzzy surfaces of Figure 5, written to a folder.

``ros2 run crb_stability stability_report OUT_DIR [--params-file FILE]`` writes

- ``table6.md`` and ``table6.csv``: every Table 6 row with its inputs, the printed and the
  computed index, the fuzzy score and grade, the paper's state and whether they match;
- ``figure5a.png`` (moment of inertia x acceleration), ``figure5b.png`` (deflection x
  acceleration), ``figure5c.png`` (deflection x moment of inertia): the score over the
  universes, the third input held at the value Table 6 calls medium.

The fuzzy design is that of the parameters file (the packaged defaults unless given).
"""

import argparse
import csv
from pathlib import Path
import sys

import numpy as np

from .fuzzy import INPUTS, StabilityClassifier
from .params import ParameterError, read_params_file
from .table6 import TABLE6, TERM_VALUES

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
        axes.plot_surface(x, y, score, cmap='viridis', linewidth=0)
        axes.set_xlabel(LABELS[x_name])
        axes.set_ylabel(LABELS[y_name])
        axes.set_zlabel('stability score')
        axes.set_title(f'{held.replace("_", " ")} = {medium[held]:g}', fontsize=10)
        path = out_dir / filename
        figure.savefig(path, dpi=100)
        plt.close(figure)
        paths.append(path)
    return paths


def main(argv=None):
    """Command line entry point; returns the exit code."""
    parser = argparse.ArgumentParser(prog='stability_report', description=__doc__.split('\n')[1])
    parser.add_argument('out_dir', type=Path, help='folder to write the report into')
    parser.add_argument('--params-file', type=Path, default=None,
                        help='ROS 2 parameters file with the fuzzy design (default: packaged)')
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        classifier = StabilityClassifier.from_params(read_params_file(args.params_file))
    except (ParameterError, OSError) as err:
        print(f'stability_report: {err}', file=sys.stderr)
        return 1
    args.out_dir.mkdir(parents=True, exist_ok=True)
    rows = table6_rows(classifier)
    written = list(write_table(rows, args.out_dir)) + write_surfaces(classifier, args.out_dir)
    for path in written:
        print(path)
    print(f'{sum(r["match"] for r in rows)}/{len(rows)} Table 6 rows match the paper')
    return 0


if __name__ == '__main__':
    sys.exit(main())
