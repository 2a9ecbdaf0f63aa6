"""MATLAB .fis files: export, import, round trip, an engine that is not ours, clear refusals."""

import re

from crb_stability.fis import fis_text, parse_fis, read_fis, write_fis
from crb_stability.fuzzy import AND_METHODS, INPUTS, METHODS, StabilityClassifier, TERMS
from crb_stability.params import ParameterError, read_params_file
import numpy as np
import pytest

from test_fuzzy import _random_inputs, _reference_scores, _skfuzzy_system, SKFUZZY_BOUND

DEFAULTS = read_params_file(None)


def _inputs(seed=11, count=3000):
    return _random_inputs(np.random.default_rng(seed), count)


@pytest.mark.parametrize('method', METHODS)
@pytest.mark.parametrize('and_method', AND_METHODS)
def test_export_then_import_gives_identical_scores(method, and_method, tmp_path):
    original = StabilityClassifier.default(method, and_method)
    loaded = read_fis(write_fis(original, tmp_path / 'design.fis'))
    assert (loaded.method, loaded.and_method) == (method, and_method)
    x = _inputs()
    first, second = original.evaluate(*x), loaded.evaluate(*x)
    np.testing.assert_array_equal(first.score, second.score)
    np.testing.assert_array_equal(first.grade, second.grade)


def test_a_changed_design_survives_the_round_trip_exactly():
    values = dict(DEFAULTS)
    values['fuzzy.acceleration.medium'] = [0.1 / 3, 700.1, 1400.7]
    values['fuzzy.stability.medium'] = [0.2, 0.45, 0.55, 0.8]
    values['fuzzy.rules'] = ['low low low -> high', 'medium medium medium -> low',
                             'high high high -> medium']
    original = StabilityClassifier.from_params(values)
    loaded = parse_fis(fis_text(original))
    x = _inputs(12)
    np.testing.assert_array_equal(original.evaluate(*x).score, loaded.evaluate(*x).score)


def _read_fis_independently(text):
    """Parse a .fis file into fuzzy.* values with nothing of ours: regular expressions only."""
    sections = dict(re.findall(r'\[(\w+)\]\n(.*?)(?=\n\[|\Z)', text, re.S))
    values = {}

    def vector(s):
        return [float(v) for v in s.strip('[]').split()]

    names = []
    for section in ('Input1', 'Input2', 'Input3', 'Output1'):
        body = sections[section]
        name = re.search(r"Name='(\w+)'", body).group(1)
        names.append(name)
        values[f'fuzzy.{name}.universe'] = vector(re.search(r'Range=(\[.*\])', body).group(1))
        for term, _, params in re.findall(r"MF\d='(\w+)':'(\w+)',(\[.*\])", body):
            values[f'fuzzy.{name}.{term}'] = vector(params)
    rules = []
    for line in sections['Rules'].strip().splitlines():
        left, right = line.split(',')
        terms = [TERMS[int(i) - 1] for i in left.split()]
        output = TERMS[int(right.split('(')[0]) - 1]
        rules.append(' '.join(terms) + ' -> ' + output)
    values['fuzzy.rules'] = rules
    assert names == list(INPUTS) + ['stability']
    return values


@pytest.mark.parametrize('and_method, and_func', [('min', np.fmin), ('product', np.multiply)])
def test_the_exported_file_run_by_scikit_fuzzy_gives_our_scores(and_method, and_func):
    classifier = StabilityClassifier.default('mamdani', and_method)
    text = fis_text(classifier)
    assert f"AndMethod='{'min' if and_method == 'min' else 'prod'}'" in text
    for line in ("Type='mamdani'", "ImpMethod='min'", "AggMethod='max'",
                 "DefuzzMethod='centroid'", 'NumInputs=3', 'NumRules=27'):
        assert line in text
    values = _read_fis_independently(text)
    acc, mi, deflection = _inputs(13, 400)
    expected = _reference_scores(_skfuzzy_system(values, 201, and_func=and_func), acc, mi,
                                 deflection)
    np.testing.assert_allclose(classifier.evaluate(acc, mi, deflection).score, expected,
                               atol=SKFUZZY_BOUND[201])


def test_a_sugeno_file_has_constant_outputs():
    text = fis_text(StabilityClassifier.default('sugeno', 'product'))
    for line in ("Type='sugeno'", "AndMethod='prod'", "DefuzzMethod='wtaver'",
                 "MF1='low':'constant',[0.16666666666666666]", "MF2='medium':'constant',[0.5]"):
        assert line in text


MATLAB_STYLE = """% written by hand, as MATLAB's writefis lays it out
[System]
Name='gofa'
Type='mamdani'
Version=2.0
NumInputs=3
NumOutputs=1
NumRules=2
AndMethod='min'
OrMethod='max'
ImpMethod='min'
AggMethod='max'
DefuzzMethod='centroid'

[Input1]
Name='Deflection'
Range=[0 0.05]
NumMFs=3
MF1='LOW':'trapmf',[0 0 0.00139 0.025]
MF2='Medium':'trimf',[0.00139 0.025 0.0492]
MF3='High':'trapmf',[0.025 0.0492 0.05 0.05]

[Input2]
Name='Acceleration'
Range=[0 1500]
NumMFs=3
MF1='Low':'trapmf',[0 0 0.16424 686]
MF2='Medium':'trimf',[0.16424 686 1472]
MF3='High':'trapmf',[686 1472 1500 1500]

[Input3]
Name='Moment_Of_Inertia'
Range=[0 60]
NumMFs=3
MF3='Low':'trapmf',[0 0 0.0061 27]
MF2='Medium':'trimf',[0.0061 27 57.5]
MF1='High':'trapmf',[27 57.5 60 60]

[Output1]
Name='Stability'
Range=[0 1]
NumMFs=3
MF1='Low':'trimf',[0 0 0.5]
MF2='Medium':'trimf',[0 0.5 1]
MF3='High':'trimf',[0.5 1 1]

[Rules]
1 2 3, 3 (1) : 1
3 1 1, 1 (1) : 1
"""


def test_names_and_order_are_matched_case_insensitively():
    # Inputs in another order, terms listed in another order: mapped by name.
    loaded = parse_fis(MATLAB_STYLE)
    assert loaded.rules == ('medium low low -> high', 'low high high -> low')
    values = dict(DEFAULTS, **{'fuzzy.rules': list(loaded.rules)})
    ours = StabilityClassifier.from_params(values)
    x = _inputs(14)
    np.testing.assert_array_equal(loaded.evaluate(*x).score, ours.evaluate(*x).score)


@pytest.mark.parametrize('change, message', [
    (("'trimf',[0.16424 686 1472]", "'gaussmf',[100 686]"), "'gaussmf'; supported here: trimf"),
    (('1 2 3, 3 (1) : 1', '1 2 3, 3 (1) : 2'), 'only and-rules'),
    (('1 2 3, 3 (1) : 1', '1 2 3, 3 (0.5) : 1'), 'weight 0.5 is not supported'),
    (('1 2 3, 3 (1) : 1', '0 2 3, 3 (1) : 1'), "no 0 = don't care"),
    (('1 2 3, 3 (1) : 1', '-1 2 3, 3 (1) : 1'), 'no negative = not'),
    (("Name='Deflection'\nRange=[0 0.05]\nNumMFs=3",
      "Name='Deflection'\nRange=[0 0.05]\nNumMFs=4"),
     'Deflection has 4 membership functions; supported: exactly 3'),
    (("Name='Acceleration'", "Name='Jerk'"), "Name='Jerk' is not one of"),
    (("Type='mamdani'", "Type='tsukamoto'"), "Type='tsukamoto' is not supported"),
    (("ImpMethod='min'", "ImpMethod='prod'"), "impmethod='prod' is not supported for mamdani"),
    (("DefuzzMethod='centroid'", "DefuzzMethod='bisector'"), "'bisector' is not supported"),
    (('NumOutputs=1', 'NumOutputs=2'), 'supported: 3 and 1'),
    (("MF1='LOW'", "MF1='tiny'"), "term 'tiny' is not one of low, medium, high"),
    (('[Rules]\n1 2 3, 3 (1) : 1\n3 1 1, 1 (1) : 1\n', '[Rules]\n'), '[Rules] is empty'),
    (('[Output1]', '[Output2]'), 'no [Output1] section'),
])
def test_what_is_not_supported_is_named(change, message):
    old, new = change
    assert old in MATLAB_STYLE
    with pytest.raises(ParameterError) as raised:
        parse_fis(MATLAB_STYLE.replace(old, new), 'gofa.fis')
    assert raised.value.name == 'fuzzy.fis_file'
    assert message in str(raised.value) and 'gofa.fis' in str(raised.value)


def test_an_unreadable_file_is_named(tmp_path):
    with pytest.raises(ParameterError, match=r'fuzzy.fis_file.*cannot read .*missing\.fis'):
        read_fis(tmp_path / 'missing.fis')


def test_fis_file_parameter_replaces_the_fuzzy_parameters(tmp_path):
    path = tmp_path / 'gofa.fis'
    path.write_text(MATLAB_STYLE, encoding='utf-8')
    classifier = StabilityClassifier.from_params(dict(DEFAULTS, **{'fuzzy.fis_file': str(path)}))
    assert classifier.rules == parse_fis(MATLAB_STYLE).rules
    assert StabilityClassifier.from_params(dict(DEFAULTS, **{'fuzzy.fis_file': ''})).rules \
        == StabilityClassifier.default().rules


def test_a_sugeno_fis_file_is_graded_by_the_output_terms_of_the_parameters(tmp_path):
    path = tmp_path / 'sugeno.fis'
    write_fis(StabilityClassifier.default('sugeno'), path)
    # Output terms of the parameters (a Sugeno file has only constants): "high" from 0.6 on.
    terms = {'fuzzy.stability.low': [0.0, 0.0, 0.3], 'fuzzy.stability.medium': [0.1, 0.4, 0.9],
             'fuzzy.stability.high': [0.6, 0.6, 1.0, 1.0]}
    graded = StabilityClassifier.from_params(dict(DEFAULTS, **terms,
                                                  **{'fuzzy.fis_file': str(path)}))
    assert graded.method == 'sugeno'
    assert list(graded.grade_of([0.2, 0.62])) == ['medium', 'high']
    # Without them, the packaged design's terms: thresholds 0.25 and 0.75.
    packaged = StabilityClassifier.from_params(dict(DEFAULTS, **{'fuzzy.fis_file': str(path)}))
    assert list(packaged.grade_of([0.2, 0.62])) == ['low', 'medium']
    alone = StabilityClassifier.from_params({'fuzzy.fis_file': str(path)})
    assert list(alone.grade_of([0.2, 0.62])) == ['low', 'medium']
