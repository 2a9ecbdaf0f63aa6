"""
stability_report: Table 6 reproduced and the fuzzy surfaces of Figure 5, written to a folder.

``ros2 run crb_stability stability_report OUT_DIR [--params-file FILE ...]`` writes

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

The design is the packaged one with the parameters files' values on top (their ``/**`` and
``monitor_node:`` sections, later files over earlier ones), as monitor_node takes them.
"""

import argparse
from pathlib import Path
import sys

from .figures import write_poles, write_surfaces
from .tables import (METHOD_COLUMNS, method_rows, MODE_COLUMNS, mode_rows, table6_rows,
                     write_rows, write_table)
from ..errors import ParameterError
from ..fuzzy import StabilityClassifier, write_fis
from ..model import analyze_values
from ..monitor import check_declared, MONITOR_PARAMETERS
from ..params import read_params_files, resolve


def main(argv=None):
    """Command line entry point; returns the exit code."""
    parser = argparse.ArgumentParser(prog='stability_report', description=__doc__.split('\n')[1])
    parser.add_argument('out_dir', type=Path, help='folder to write the report into')
    parser.add_argument('--params-file', type=Path, action='append', default=[], metavar='F',
                        help='ROS 2 parameters file over the packaged defaults, as the node '
                        'takes it (repeatable; later files override earlier ones)')
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        # As monitor_node takes them: the file's values over the defaults for its joints.
        check_declared(args.params_file)
        given = read_params_files(args.params_file, 'monitor_node')
        values = resolve(given, MONITOR_PARAMETERS)
        classifier = StabilityClassifier.from_params(values)
    except (ParameterError, OSError) as err:
        print(f'stability_report: {err}', file=sys.stderr)
        return 1
    out = args.out_dir
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:                   # OUT a file (FileExistsError), no permission
        print(f'stability_report: OUT_DIR {out}: {err.strerror or err}', file=sys.stderr)
        return 1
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
