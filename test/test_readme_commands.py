"""
The README's offline commands, run exactly as written, from a directory outside the clone.

Only the installed package is used: the executables on the virtualenv's PATH (``make`` installs
the package into it), no PYTHONPATH, another working directory (``config/`` linked there for the
commands that name the package's example files).
"""

import os
from pathlib import Path
import re
import subprocess
import sys

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / 'README.md').read_text(encoding='utf-8')
OFFLINE = ('python -m crb_stability.', 'stability_analyze ', 'stability_report ')


def _offline_blocks():
    """Return the README's bash blocks made only of offline commands, in order."""
    blocks = []
    for block in re.findall(r'```bash\n(.*?)```', README, flags=re.DOTALL):
        lines = [line for line in block.splitlines() if line.strip()]
        if lines and all(line.startswith(OFFLINE) for line in lines):
            blocks.append(lines)
    return blocks


def _env():
    env = {k: v for k, v in os.environ.items() if k != 'PYTHONPATH'}
    env['PATH'] = os.path.dirname(sys.executable) + os.pathsep + env.get('PATH', '')
    return env


def _grade_rows(markdown):
    """Return {joint: (low, medium, high)} of a summary.md's grade table, in %."""
    rows = {}
    for line in markdown.splitlines():
        cells = [c.strip() for c in line.strip('|').split('|')]
        if len(cells) > 4 and re.fullmatch(r'joint_\d', cells[0]) and cells[1].endswith('%'):
            rows.setdefault(cells[0], tuple(float(c.rstrip(' %')) for c in cells[1:4]))
    return rows


@pytest.fixture(scope='module')
def ran(tmp_path_factory):
    """Run every offline block of the README in one directory outside the clone."""
    where = tmp_path_factory.mktemp('readme_user')
    (where / 'config').symlink_to(ROOT / 'config')
    done = []
    for lines in _offline_blocks():
        for line in lines:
            result = subprocess.run(line, shell=True, cwd=where, env=_env(),
                                    capture_output=True, text=True, timeout=600)
            assert result.returncode == 0, (line, result.stderr[-2000:])
            done.append(line)
    return where, done


def test_the_readme_commands_run_from_anywhere_with_the_installed_package(ran):
    where, done = ran
    assert any(line.startswith('stability_analyze sim_run --out report ') for line in done)
    assert any('--identify identified.yaml' in line for line in done)
    for output in ('report/stability.csv', 'report/summary.md', 'report_fitted/summary.md',
                   'fitted.yaml', 'stiff_report/vibration.csv', 'identified.yaml'):
        assert (where / output).is_file(), output


def test_the_readme_grade_table_is_what_the_commands_give(ran):
    where, _ = ran
    paper = _grade_rows((where / 'report' / 'summary.md').read_text())
    fitted = _grade_rows((where / 'report_fitted' / 'summary.md').read_text())
    table = README.split('grade fractions:', 1)[1].split('![', 1)[0]
    rows = re.findall(r'^\| (joint_\d) \| (.+?) \| (.+?) \|$', table, flags=re.MULTILINE)
    assert len(rows) == 6

    def numbers(cell):
        return tuple(float(x.strip().rstrip(' %')) for x in cell.split('/'))

    for joint, paper_cell, fitted_cell in rows:
        assert numbers(paper_cell) == pytest.approx(paper[joint], abs=0.05)
        assert numbers(fitted_cell) == pytest.approx(fitted[joint], abs=0.05)
