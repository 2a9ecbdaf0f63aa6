"""stability_report: Table 6, Figure 5, design.fis, the methods and the modes of the arm."""

import csv
from pathlib import Path

from crb_stability.design_report.cli import main
from crb_stability.fuzzy import read_fis, StabilityClassifier, TABLE6
from crb_stability.model import analyze
from crb_stability.params import load_robot_params
import numpy as np
import pytest

CONFIG = Path(__file__).resolve().parent.parent / 'config'


def _rows(path):
    with open(path, encoding='utf-8') as stream:
        return list(csv.DictReader(stream))


def test_report_files(tmp_path, capsys):
    assert main([str(tmp_path / 'out')]) == 0
    out = tmp_path / 'out'
    with open(out / 'table6.csv', encoding='utf-8') as stream:
        rows = list(csv.DictReader(stream))
    assert len(rows) == 27
    assert [r['paper_state'] for r in rows] == [row.state for row in TABLE6]
    assert all(r['match'] == 'True' for r in rows)
    assert all(r['grade'] == r['paper_state'] for r in rows)
    assert '27 of 27 rows' in (out / 'table6.md').read_text(encoding='utf-8')
    for name in ('figure5a.png', 'figure5b.png', 'figure5c.png'):
        data = (out / name).read_bytes()
        assert data.startswith(b'\x89PNG') and len(data) > 10000
    assert '27/27' in capsys.readouterr().out


def test_figure5_says_the_units_of_every_axis_and_of_the_value_held():
    from crb_stability.design_report import surface_figure
    from crb_stability.fuzzy import StabilityClassifier
    classifier = StabilityClassifier.default()
    axes, = surface_figure(classifier, 'deflection', 'acceleration', points=8).axes
    assert axes.get_title() == 'moment of inertia held at 27 kg m$^2$ (Table 6 medium)'
    assert (axes.get_xlabel(), axes.get_ylabel(), axes.get_zlabel()) == (
        'deflection [m]', 'acceleration [m/s$^2$]', 'stability score [0, 1]')
    axes, = surface_figure(classifier, 'moment_of_inertia', 'acceleration', points=8).axes
    assert axes.get_title() == 'deflection held at 0.025 m (Table 6 medium)'


def test_report_with_invalid_design_fails_cleanly(tmp_path, capsys):
    # Only the rules are overridden: every other part of the design is the packaged one, so
    # the error is the bad rule's.
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**:\n  ros__parameters:\n    fuzzy:\n      rules: ["low -> low"]\n')
    assert main([str(tmp_path / 'out'), '--params-file', str(bad)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("stability_report: invalid parameter 'fuzzy.rules': rule 'low -> low'")
    assert 'expected 3 terms' in err
    assert not (tmp_path / 'out').exists()


@pytest.mark.filterwarnings('error::RuntimeWarning')     # e.g. an overflow drawing a surface
def test_report_has_the_design_the_methods_and_the_modes(tmp_path, capsys):
    out = tmp_path / 'out'
    assert main([str(out)]) == 0
    # design.fis is the design in force.
    x = np.random.default_rng(4).uniform([0, 0, 0], [1500, 60, 0.05], (500, 3)).T
    exported = StabilityClassifier.from_design(read_fis(out / 'design.fis'))
    np.testing.assert_array_equal(exported.evaluate(*x).score,
                                  StabilityClassifier.default().evaluate(*x).score)
    methods = {(r['method'], r['and_method']): r for r in _rows(out / 'methods.csv')}
    assert set(methods) == {(m, a) for m in ('mamdani', 'sugeno') for a in ('min', 'product')}
    assert all(r['table6_matches'] == '27' for r in methods.values())
    assert float(methods['mamdani', 'min']['grade_agreement']) == 1.0
    exact = methods['sugeno', 'product']
    assert max(float(exact[f'reversal_{n}']) for n in
               ('acceleration', 'moment_of_inertia', 'deflection')) <= 1e-12
    assert float(methods['mamdani', 'min']['reversal_acceleration']) > 1e-3
    modes = _rows(out / 'modes.csv')
    robot = load_robot_params()
    assert len(modes) == 2 * robot.n_joints
    for payload in (False, True):
        expected = analyze(robot, payload_attached=payload)
        rows = [r for r in modes if r['payload_attached'] == str(payload)]
        assert [r['joint'] for r in rows] == list(robot.joint_names)
        np.testing.assert_array_equal([float(r['natural_frequency_rad_s']) for r in rows],
                                      expected.natural_frequency)
        assert all(r['certified'] == 'True' for r in rows)
    assert (out / 'poles.png').read_bytes().startswith(b'\x89PNG')
    printed = capsys.readouterr().out
    assert str(out / 'modes.md') in printed and str(out / 'design.fis') in printed


def test_report_without_the_model_says_so_and_writes_the_rest(tmp_path, capsys):
    out = tmp_path / 'out'
    assert main([str(out), '--params-file', str(CONFIG / 'my_robot.yaml')]) == 0
    assert 'no modal analysis' in capsys.readouterr().err
    assert not (out / 'modes.csv').exists() and (out / 'methods.csv').exists()


def test_several_params_files_stack_as_the_node_stacks_them(tmp_path, capsys):
    """A robot file, then a design file: both count (later over earlier), as --ros-args does."""
    robot, design = tmp_path / 'robot.yaml', tmp_path / 'design.yaml'
    robot.write_text('/**:\n  ros__parameters:\n    fuzzy:\n      and_method: product\n'
                     '      method: sugeno\n')
    design.write_text('monitor_node:\n  ros__parameters:\n    fuzzy:\n      method: mamdani\n')
    out = tmp_path / 'out'
    assert main([str(out), '--params-file', str(robot), '--params-file', str(design)]) == 0
    fis = (out / 'design.fis').read_text()
    assert "Type='mamdani'" in fis and "AndMethod='prod'" in fis
    assert (out / 'figure5a.png').exists()
    typo = tmp_path / 'typo.yaml'
    typo.write_text('/**:\n  ros__parameters:\n    fuzy:\n      method: sugeno\n')
    assert main([str(tmp_path / 'out2'), '--params-file', str(typo)]) == 1
    assert "unknown parameter 'fuzy.method' (did you mean 'fuzzy.method'?)" in \
        capsys.readouterr().err


def test_an_out_dir_that_is_a_file_is_one_line(tmp_path, capsys):
    # It had ended in a FileExistsError traceback.
    taken = tmp_path / 'taken'
    taken.write_text('mine')
    assert main([str(taken)]) == 1
    assert capsys.readouterr().err == f'stability_report: OUT_DIR {taken}: File exists\n'
    assert taken.read_text() == 'mine'
