"""MATLAB .fis files: export, import, round trip, an engine that is not ours, clear refusals."""

import re

from crb_stability.fuzzy import (AND_METHODS, fis_text, INPUTS, METHODS, parse_fis, read_fis,
                                 StabilityClassifier, TERMS, write_fis)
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
    design = read_fis(write_fis(original, tmp_path / 'design.fis'))
    loaded = StabilityClassifier.from_design(design)
    assert (loaded.method, loaded.and_method) == (method, and_method)
    x = _inputs()
    first, second = original.evaluate(*x), loaded.evaluate(*x)
    np.testing.assert_array_equal(first.score, second.score)
    np.testing.assert_array_equal(first.grade, second.grade)
    assert fis_text(loaded) == fis_text(original)     # names, ranges, terms, rules, methods


def test_a_changed_design_survives_the_round_trip_exactly():
    values = dict(DEFAULTS)
    values['fuzzy.acceleration.medium'] = [0.1 / 3, 700.1, 1400.7]
    values['fuzzy.stability.medium'] = [0.2, 0.45, 0.55, 0.8]
    values['fuzzy.rules'] = ['low low low -> high', 'medium medium medium -> low',
                             'high high high -> medium']
    original = StabilityClassifier.from_params(values)
    loaded = StabilityClassifier.from_design(parse_fis(fis_text(original)))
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


def test_the_exported_file_is_laid_out_as_matlab_writes_it(tmp_path):
    """Sections, keys, numbers as the shortest exact text, rules as MATLAB's index lists."""
    text = fis_text(StabilityClassifier.default(), name='gofa')
    sections = text.split('\n\n')
    assert sections[0] == (
        "[System]\nName='gofa'\nType='mamdani'\nVersion=2.0\nNumInputs=3\nNumOutputs=1\n"
        "NumRules=27\nAndMethod='min'\nOrMethod='max'\nImpMethod='min'\nAggMethod='max'\n"
        "DefuzzMethod='centroid'")
    assert sections[1] == (
        "[Input1]\nName='acceleration'\nRange=[0 1500]\nNumMFs=3\n"
        "MF1='low':'trapmf',[0 0 0.16424 686]\nMF2='medium':'trimf',[0.16424 686 1472]\n"
        "MF3='high':'trapmf',[686 1472 1500 1500]")
    assert [section.split('\n')[:2] for section in sections[2:4]] == [
        ['[Input2]', "Name='moment_of_inertia'"], ['[Input3]', "Name='deflection'"]]
    assert sections[4] == (
        "[Output1]\nName='stability'\nRange=[0 1]\nNumMFs=3\nMF1='low':'trimf',[0 0 0.5]\n"
        "MF2='medium':'trimf',[0 0.5 1]\nMF3='high':'trimf',[0.5 1 1]")
    rules = sections[5].split('\n')
    assert rules[:4] == ['[Rules]', '1 1 1, 2 (1) : 1', '1 1 2, 2 (1) : 1', '1 1 3, 1 (1) : 1']
    assert rules[-2:] == ['3 3 3, 1 (1) : 1', ''] and len(rules) == 1 + 27 + 1   # Table 6 row 27
    assert write_fis(StabilityClassifier.default(), tmp_path / 'a.fis', name='gofa') == \
        tmp_path / 'a.fis'
    assert (tmp_path / 'a.fis').read_text(encoding='utf-8') == text
    assert fis_text(StabilityClassifier.default()).split('\n')[1] == "Name='crb_stability'"
    assert write_fis(StabilityClassifier.default(), tmp_path / 'b.fis').read_text(
        encoding='utf-8').split('\n')[1] == "Name='crb_stability'"


def test_a_sugeno_file_has_constant_outputs():
    text = fis_text(StabilityClassifier.default('sugeno', 'product'))
    sections = text.split('\n\n')
    assert sections[0].split('\n')[2:] == [
        "Type='sugeno'", 'Version=2.0', 'NumInputs=3', 'NumOutputs=1', 'NumRules=27',
        "AndMethod='prod'", "OrMethod='max'", "ImpMethod='prod'", "AggMethod='sum'",
        "DefuzzMethod='wtaver'"]
    assert sections[4].split('\n')[4:] == [
        "MF1='low':'constant',[0.16666666666666666]", "MF2='medium':'constant',[0.5]",
        "MF3='high':'constant',[0.8333333333333334]"]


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
    loaded = StabilityClassifier.from_design(parse_fis(MATLAB_STYLE))
    assert loaded.rules == ('medium low low -> high', 'low high high -> low')
    values = dict(DEFAULTS, **{'fuzzy.rules': list(loaded.rules)})
    ours = StabilityClassifier.from_params(values)
    x = _inputs(14)
    np.testing.assert_array_equal(loaded.evaluate(*x).score, ours.evaluate(*x).score)


@pytest.mark.parametrize('change, message', [
    (("'trimf',[0.16424 686 1472]", "'gaussmf',[100 686]"),
     ':28: acceleration medium: its type is not supported here (trimf, trapmf)'),
    (('1 2 3, 3 (1) : 1', '1 2 3, 3 (1) : 2'),
     ':48: rule: only and-rules (connection 1) are supported, not or (2)'),
    (('1 2 3, 3 (1) : 1', '1 2 3, 3 (0.5) : 1'),
     ':48: rule: a weight other than 1 is not supported'),
    (('1 2 3, 3 (1) : 1', '0 2 3, 3 (1) : 1'),
     ":48: rule: every input and the output need a term 1..3 (no 0 = don't care, no negative "
     '= not)'),
    (('1 2 3, 3 (1) : 1', '-1 2 3, 3 (1) : 1'),
     ":48: rule: every input and the output need a term 1..3 (no 0 = don't care, no negative "
     '= not)'),
    (("Name='Deflection'\nRange=[0 0.05]\nNumMFs=3",
      "Name='Deflection'\nRange=[0 0.05]\nNumMFs=4"),
     ': [Input1] deflection has 4 membership functions; supported: exactly 3 (low, medium, '
     'high)'),
    (("Name='Acceleration'", "Name='Jerk'"),
     ': [Input2] Name is not one of acceleration, moment_of_inertia (case-insensitive)'),
    (("Type='mamdani'", "Type='tsukamoto'"),
     ': [System] Type is not supported (mamdani or sugeno)'),
    (("ImpMethod='min'", "ImpMethod='prod'"),
     ': [System] ImpMethod is not supported for mamdani (supported: min)'),
    (("DefuzzMethod='centroid'", "DefuzzMethod='bisector'"),
     ': [System] DefuzzMethod is not supported for mamdani (supported: centroid)'),
    (('NumOutputs=1', 'NumOutputs=2'),
     ': 3 inputs and 2 outputs; supported: 3 and 1'),
    (("MF1='LOW'", "MF1='tiny'"),
     ':19: deflection MF1 term is not one of low, medium, high'),
    (('[Rules]\n1 2 3, 3 (1) : 1\n3 1 1, 1 (1) : 1\n', '[Rules]\n'),
     ': [Rules] is empty'),
    (('[Output1]', '[Output2]'),
     ': no [Output1] section'),
    (('[Rules]\n', '[Rules]\n[Rules]\n'),
     ':48: section [Rules] appears twice'),
    (("% written by hand, as MATLAB's writefis lays it out\n", 'Name=x\n'),
     ':1: text before any [section] (a .fis file starts with [System])'),
    (('NumInputs=3\n', 'NumInputs 3\n'),
     ':6: [System] line is not key=value'),
    (("Name='gofa'\nType='mamdani'\n", "Name='gofa'\n"),
     ': [System] has no Type'),
    (("Name='Deflection'\n", ''),
     ': [Input1] has no Name'),
    (('Range=[0 0.05]\n', ''),
     ': [Input1] has no Range'),
    (('Range=[0 0.05]', 'Range=[0 a]'),
     ':17: Range: not a list of numbers'),
    (("MF3='High':'trapmf',[0.025 0.0492 0.05 0.05]\n", ''),
     ': [Input1] has no MF3'),
    (("MF3='High':'trapmf',[0.025 0.0492 0.05 0.05]", "MF3='High' 'trapmf' [0.025]"),
     ":21: MF3 is not 'name':'type',[params]"),
    (("MF3='High':'trapmf',[0.025 0.0492 0.05 0.05]",
      "MF3='low':'trapmf',[0.025 0.0492 0.05 0.05]"),
     ":21: deflection term 'low' appears twice"),
    (("MF3='High':'trapmf',[0.025 0.0492 0.05 0.05]", "MF3='High':'trapmf',[0.025 0.0492 0.05]"),
     ':21: trapmf deflection high has 3 parameters, expected 4'),
    (("MF3='High':'trapmf',[0.025 0.0492 0.05 0.05]", "MF3='High':'trapmf',[0.025 0.0492 0.05 x]"),
     ':21: MF3 parameters: not a list of numbers'),
    (('[Rules]\n', '[Input4]\nName=x\n\n[Rules]\n'),
     ': 1 section(s) other than System, Input1, Input2, Input3, Output1, Rules are not '
     'supported (this package takes 3 inputs and 1 output)'),
    (('NumInputs=3', 'NumInputs=2'),
     ': 2 inputs and 1 outputs; supported: 3 and 1'),
    (("AndMethod='min'", "AndMethod='max'"),
     ': [System] AndMethod is not supported for mamdani (supported: min, prod)'),
    (('1 2 3, 3 (1) : 1', '1 2 3 3 (1) : 1'),
     ':48: rule is not "i1 i2 i3, o (weight) : connection"'),
    (('1 2 3, 3 (1) : 1', '1 2, 3 (1) : 1'),
     ':48: rule needs 3 input terms and 1 output term'),
    (('1 2 3, 3 (1) : 1', '1 2 3, 3 (x) : 1'),
     ':48: rule: a weight other than 1 is not supported'),
    (('1 2 3, 3 (1) : 1', '1 2 3, 4 (1) : 1'),
     ":48: rule: every input and the output need a term 1..3 (no 0 = don't care, no negative "
     '= not)'),
    (("MF1='Low':'trimf',[0 0 0.5]", "MF1='Low':'constant',[0]"),
     ':43: stability low: its type is not supported here (trimf, trapmf)'),
    (("AggMethod='max'", "AggMethod='sum'"),
     ': [System] AggMethod is not supported for mamdani (supported: max)'),
    (("Name='Stability'", "Name='Safety'"),
     ': [Output1] Name is not one of stability (case-insensitive)'),
    (("Name='Acceleration'", "Name='Deflection'"),
     ': [Input2] Name is not one of acceleration, moment_of_inertia (case-insensitive)'),
    (("Type='mamdani'", "Type='sugeno'"),       # Sugeno: its own methods and constant outputs
     ': [System] DefuzzMethod is not supported for sugeno (supported: wtaver)'),
    (("Type='mamdani'", "Type='sugeno'", "DefuzzMethod='centroid'", "DefuzzMethod='wtaver'"),
     ':43: stability low: its type is not supported here (constant)'),
    (("Type='mamdani'", "Type='sugeno'", "ImpMethod='min'", "ImpMethod='max'"),
     ': [System] ImpMethod is not supported for sugeno (supported: prod, min)'),
    (('NumInputs=3', 'NumInputs=three'),
     ':6: [System] NumInputs is not a whole number'),
    (('NumOutputs=1', 'NumOutputs=nan'),
     ':7: [System] NumOutputs is not a whole number'),
    (('Range=[0 0.05]\nNumMFs=3', 'Range=[0 0.05]\nNumMFs=3.5'),
     ':18: [Input1] NumMFs is not a whole number'),
    (('Range=[0 0.05]\nNumMFs=3\n', 'Range=[0 0.05]\n'),
     ': [Input1] has no NumMFs'),
    (('NumRules=2', 'NumRules=3'),           # a file cut short loses rules: said, not guessed
     ': NumRules=3 but [Rules] has 2 rules'),
    (('1 2 3, 3 (1) : 1', '1-1 2 3, 3 (1) : 1'),
     ':48: rule is not "i1 i2 i3, o (weight) : connection"'),
    (('NumInputs=3\n', 'NumInputs=3\nXbad\n'),    # only % and # start a comment
     ':7: [System] line is not key=value'),
    (('Range=[0 0.05]\n', 'Range=[0 0.05]\nbad line\n'),
     ':18: [Input1] line is not key=value'),
    (('[Output1]\n', '[Output1]\nbad line\n'),
     ':40: [Output1] line is not key=value'),
    (("Name='Acceleration'", "Name='a=b'"),     # split at the first =
     ': [Input2] Name is not one of acceleration, moment_of_inertia (case-insensitive)'),
    (("Name='Acceleration'", "Name='AccelerationX'"),  # only quotes are stripped
     ': [Input2] Name is not one of acceleration, moment_of_inertia (case-insensitive)'),
    (('Range=[0 0.05]', 'Range=[0 0.05X]'),
     ':17: Range: not a list of numbers'),
    (('Range=[0 0.05]', 'Range=[0]'),
     ': [Input1] fuzzy.deflection.universe: got [0.0]; expected [lower, upper] with finite '
     'lower < upper, within [-1e+12, 1e+12]'),
    (('[0 0 0.00139 0.025]', '[0 0 0.03 0.025]'),
     ': [Input1] fuzzy.deflection.low: got [0.0, 0.0, 0.03, 0.025]; expected 3 (triangle) or 4 '
     '(trapezoid) finite, non-decreasing values, not all equal'),
    (("MF3='High':'trimf',[0.5 1 1]", "MF3='High':'trimf',[0.5 1 0.9]"),
     ': [Output1] fuzzy.stability.high: got [0.5, 1.0, 0.9]; expected 3 (triangle) or 4 '
     '(trapezoid) finite, non-decreasing values, not all equal'),
    (("Type='mamdani'", "Type='sugeno'", "DefuzzMethod='centroid'", "DefuzzMethod='wtaver'",
      "MF1='Low':'trimf',[0 0 0.5]", "MF1='Low':'constant',[nan]",
      "MF2='Medium':'trimf',[0 0.5 1]", "MF2='Medium':'constant',[0.5]",
      "MF3='High':'trimf',[0.5 1 1]", "MF3='High':'constant',[1]"),
     ': fuzzy.sugeno.low: got nan; expected a finite number in [0, 1] (a score)'),
])
def test_what_is_not_supported_is_named(change, message):
    text = MATLAB_STYLE
    for old, new in zip(change[::2], change[1::2]):
        assert old in text
        text = text.replace(old, new, 1)
    with pytest.raises(ParameterError) as raised:
        parse_fis(text, 'gofa.fis')
    assert raised.value.name == 'fuzzy.fis_file'
    assert str(raised.value) == "invalid parameter 'fuzzy.fis_file': gofa.fis" + message


def test_comments_and_blank_lines_are_skipped_and_keys_match_in_any_case():
    text = MATLAB_STYLE.replace('[System]\n', '[System]\n# a comment\n\n   \n% another\n')
    text = text.replace('NumInputs=3', 'numinputs = 3')
    text = text.replace("Type='mamdani'", "TYPE = 'Mamdani'")
    assert parse_fis(text).rules == parse_fis(MATLAB_STYLE).rules


def test_what_a_file_may_leave_out_takes_the_defaults_of_its_type():
    """The counts, AndMethod (min) and the methods of a Mamdani or Sugeno file may be absent."""
    optional = ('NumInputs', 'NumOutputs', 'NumRules', 'AndMethod', 'ImpMethod', 'AggMethod',
                'DefuzzMethod')
    x = _inputs(15, 500)
    for method in METHODS:
        original = StabilityClassifier.default(method)
        text = fis_text(original)
        bare = '\n'.join(line for line in text.split('\n') if line.split('=')[0] not in optional)
        assert bare.count('\n') == text.count('\n') - len(optional)
        loaded = StabilityClassifier.from_design(parse_fis(bare))
        assert (loaded.method, loaded.and_method) == (method, 'min')
        np.testing.assert_array_equal(loaded.evaluate(*x).score, original.evaluate(*x).score)


def test_numbers_may_be_separated_by_commas():
    text = MATLAB_STYLE.replace('Range=[0 0.05]', 'Range=[0,0.05]')
    text = text.replace('[0 0 0.00139 0.025]', '[0, 0, 0.00139, 0.025]')
    assert text.count(',') == MATLAB_STYLE.count(',') + 4
    x = _inputs(16, 500)
    with_commas, with_blanks = (StabilityClassifier.from_design(parse_fis(t))
                                for t in (text, MATLAB_STYLE))
    np.testing.assert_array_equal(with_commas.evaluate(*x).score,
                                  with_blanks.evaluate(*x).score)


def test_a_sugeno_file_is_graded_with_its_own_constants():
    text = fis_text(StabilityClassifier.default('sugeno'))
    for old, new in (('0.16666666666666666', '0.1'), ('0.5', '0.4'),
                     ('0.8333333333333334', '0.9')):
        assert f"'constant',[{old}]" in text
        text = text.replace(f"'constant',[{old}]", f"'constant',[{new}]")
    loaded = StabilityClassifier.from_design(parse_fis(text))
    assert loaded.sugeno_constants == (0.1, 0.4, 0.9)
    ours = StabilityClassifier.from_params(dict(DEFAULTS, **{
        'fuzzy.method': 'sugeno', 'fuzzy.sugeno.low': 0.1, 'fuzzy.sugeno.medium': 0.4,
        'fuzzy.sugeno.high': 0.9}))
    x = _inputs(17, 500)
    scores = loaded.evaluate(*x).score
    np.testing.assert_array_equal(scores, ours.evaluate(*x).score)
    assert not np.array_equal(scores, StabilityClassifier.default('sugeno').evaluate(*x).score)


def test_errors_name_the_file_or_fis_when_there_is_none(tmp_path):
    bad = MATLAB_STYLE.replace("Type='mamdani'\n", '')
    with pytest.raises(ParameterError) as raised:
        parse_fis(bad)
    assert str(raised.value) == "invalid parameter 'fuzzy.fis_file': <fis>: [System] has no Type"
    path = tmp_path / 'gofa.fis'
    path.write_text(bad, encoding='utf-8')
    with pytest.raises(ParameterError) as raised:
        read_fis(path)
    assert str(raised.value) == f"invalid parameter 'fuzzy.fis_file': {path}: [System] has no Type"


def test_files_are_utf8_whatever_the_locale(tmp_path, c_locale):
    """A non-ASCII comment or name survives a C locale (ASCII encoding outside UTF-8 mode)."""
    path = tmp_path / 'gofa.fis'
    path.write_text('% Gelenkstabilität der GoFa\n' + MATLAB_STYLE, encoding='utf-8')
    with c_locale():
        loaded = read_fis(path)
        written = write_fis(loaded, tmp_path / 'out.fis', name='Stabilität')
    assert loaded.rules == parse_fis(MATLAB_STYLE).rules
    assert written.read_text(encoding='utf-8').split('\n')[1] == "Name='Stabilität'"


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


def _refusal(path):
    with pytest.raises(ParameterError) as raised:
        read_fis(path)
    assert raised.value.name == 'fuzzy.fis_file'
    return str(raised.value)


def test_a_file_that_is_not_a_fis_file_is_refused_without_a_word_of_its_content(tmp_path):
    # /proc/self/environ came back whole in the refusal (a planted SECRET_TOKEN with it), and
    # /etc/shadow gave its first line: the reason goes to whoever set the parameter.
    secrets = {'environ': 'SECRET_TOKEN=s3cr3t-7f1e\0HOME=/root\0',
               'shadow': 'root:$y$j9T$s3cr3t-7f1e:19000:0:99999:7:::\n',
               'ini': '[default]\naws_secret=s3cr3t-7f1e\n',
               'fis-shaped': MATLAB_STYLE.replace("Type='mamdani'", "Type='s3cr3t-7f1e'")
               .replace('NumInputs=3', 'NumInputs=s3cr3t-7f1e')}
    for name, text in secrets.items():
        path = tmp_path / name
        path.write_text(text, encoding='utf-8')
        message = _refusal(path)
        assert 's3cr3t' not in message and 'root:' not in message, message
        assert str(path) in message
    assert 'SECRET' not in _refusal('/proc/self/environ')


def test_only_a_regular_file_of_at_most_a_megabyte_is_read(tmp_path):
    # /dev/zero was read without end: 1.5 GB in 3 s, then MemoryError.
    import os
    assert 'is not a regular file' in _refusal('/dev/zero')
    assert 'is not a regular file' in _refusal(tmp_path)
    fifo = tmp_path / 'fifo'
    os.mkfifo(fifo)
    assert 'is not a regular file' in _refusal(fifo)           # and it did not wait
    big = tmp_path / 'big.fis'
    big.write_text(MATLAB_STYLE + '%' + 'x' * (1 << 20) + '\n', encoding='utf-8')
    assert f'is larger than {1 << 20} bytes' in _refusal(big)
    padded = tmp_path / 'padded.fis'                           # a comment under the cap: read
    padded.write_text(MATLAB_STYLE + '%' + 'x' * 100_000 + '\n', encoding='utf-8')
    assert read_fis(padded).rules == parse_fis(MATLAB_STYLE).rules
    latin = tmp_path / 'latin.fis'
    latin.write_bytes(b'\xff\xfe' + b'x' * 10)
    assert 'is not UTF-8 text' in _refusal(latin)
