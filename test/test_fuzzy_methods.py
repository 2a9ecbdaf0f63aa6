"""Takagi-Sugeno and product-and against independent references, Table 6 and the paper's claims."""

from crb_stability.fuzzy import (AND_METHODS, compare, FuzzyVariable, INPUTS, METHODS, reversals,
                                 StabilityClassifier, table6_matches, TERM_VALUES, TERMS)
from crb_stability.params import ParameterError, read_params_file
import numpy as np
import pytest

from test_fuzzy import _random_inputs, _reference_scores, _skfuzzy_system, SKFUZZY_BOUND

DEFAULTS = read_params_file(None)


def _membership(points, x):
    """Return a trimf/trapmf membership, written out here (shoulders: 1 to the universe end)."""
    points = list(points)
    a, b, c, d = points[:2] + points[1:] if len(points) == 3 else points
    x = np.asarray(x, dtype=float)
    rising = np.where(b > a, (x - a) / np.where(b > a, b - a, 1.0), 1.0)
    falling = np.where(d > c, (d - x) / np.where(d > c, d - c, 1.0), 1.0)
    inside = (x >= a) & (x <= d)
    return np.where(inside, np.clip(np.minimum(rising, falling), 0.0, 1.0), 0.0)


def _sugeno_reference(values, and_method, constants, acc, mi, deflection):
    """Zero-order Takagi-Sugeno, rule by rule: sum w z / sum w."""
    inputs = {}
    for name, x in zip(INPUTS, (acc, mi, deflection)):
        lower, upper = values[f'fuzzy.{name}.universe']
        inputs[name] = np.clip(x, lower, upper)
    numerator = np.zeros(acc.size)
    denominator = np.zeros(acc.size)
    for rule in values['fuzzy.rules']:
        left, right = rule.split('->')
        memberships = [_membership(values[f'fuzzy.{name}.{term}'], inputs[name])
                       for name, term in zip(INPUTS, left.split())]
        strength = (np.minimum.reduce(memberships) if and_method == 'min'
                    else np.prod(memberships, axis=0))
        numerator += strength * constants[TERMS.index(right.strip())]
        denominator += strength
    return numerator / denominator


@pytest.mark.parametrize('and_method', AND_METHODS)
def test_sugeno_is_the_weighted_average_of_the_rules(and_method):
    acc, mi, deflection = _random_inputs(np.random.default_rng(7), 2000)
    classifier = StabilityClassifier.default('sugeno', and_method)
    assert classifier.sugeno_constants == pytest.approx((1 / 6, 1 / 2, 5 / 6), rel=1e-15)
    expected = _sugeno_reference(DEFAULTS, and_method, (1 / 6, 1 / 2, 5 / 6), acc, mi,
                                 deflection)
    np.testing.assert_allclose(classifier.evaluate(acc, mi, deflection).score, expected,
                               rtol=0, atol=1e-12)


def test_sugeno_constants_are_parameters():
    values = dict(DEFAULTS, **{'fuzzy.method': 'sugeno', 'fuzzy.sugeno.low': 0.0,
                               'fuzzy.sugeno.medium': 0.4, 'fuzzy.sugeno.high': 0.9})
    classifier = StabilityClassifier.from_params(values)
    acc, mi, deflection = _random_inputs(np.random.default_rng(8), 500)
    np.testing.assert_allclose(classifier.evaluate(acc, mi, deflection).score,
                               _sugeno_reference(values, 'min', (0.0, 0.4, 0.9), acc, mi,
                                                 deflection), atol=1e-12)
    # At a Table 6 input only its own rule fires: the score is that rule's constant.
    row_13 = [TERM_VALUES[name][1] for name in INPUTS]          # medium medium medium
    assert classifier.evaluate(*row_13).score == pytest.approx(0.4, abs=1e-15)
    del values['fuzzy.sugeno.high']
    with pytest.raises(ParameterError) as caught:
        StabilityClassifier.from_params(values)
    assert str(caught.value) == ("invalid parameter 'fuzzy.sugeno.high': missing; set all three "
                                 'fuzzy.sugeno.<term> constants or none')
    # Unset method and and_method: the paper's, mamdani with min.
    unset = {k: v for k, v in DEFAULTS.items() if k not in ('fuzzy.method', 'fuzzy.and_method')}
    classifier = StabilityClassifier.from_params(unset)
    assert (classifier.method, classifier.and_method) == ('mamdani', 'min')


def test_sugeno_where_no_rule_fires_is_the_least_stable_end():
    values = dict(DEFAULTS, **{'fuzzy.method': 'sugeno',
                               'fuzzy.rules': ['high high high -> high']})
    classifier = StabilityClassifier.from_params(values)
    # Half way up acceleration's "high" (686 -> 1472 m/s^2), the rest fully high: the one
    # rule fires at 0.5 and the weighted average is its constant; nowhere else it fires.
    result = classifier.evaluate([1079.0, 0.0], [57.5, 0.0], [0.0492, 0.0])
    np.testing.assert_allclose(result.score, [5 / 6, 0.0], rtol=0, atol=1e-15)
    assert list(result.grade) == ['high', 'low']


def test_design_values_are_the_parameters_of_the_design():
    # The packaged design as the parameters file spells it (the Takagi-Sugeno constants
    # unset there: the centroids of the output terms).
    expected = {name: value for name, value in DEFAULTS.items() if name.startswith('fuzzy.')
                and not name.endswith('.joint_scale')
                # where a design comes from, not part of it
                and name not in ('fuzzy.fis_file', 'fuzzy.calibrated_from')}
    expected.update({'fuzzy.sugeno.low': 1 / 6, 'fuzzy.sugeno.medium': 0.5,
                     'fuzzy.sugeno.high': 5 / 6})
    values = StabilityClassifier.default().design_values()
    assert sorted(values) == sorted(expected)
    for name, value in expected.items():
        if name in ('fuzzy.method', 'fuzzy.and_method', 'fuzzy.rules'):
            assert values[name] == value, name
        else:
            assert values[name] == pytest.approx(value, rel=1e-15), name
    # Another design survives the round trip through its values.
    custom = dict(DEFAULTS, **{'fuzzy.method': 'sugeno', 'fuzzy.and_method': 'product',
                               'fuzzy.sugeno.low': 0.1, 'fuzzy.sugeno.medium': 0.4,
                               'fuzzy.sugeno.high': 0.7,
                               'fuzzy.rules': DEFAULTS['fuzzy.rules'][:5]})
    values = StabilityClassifier.from_params(custom).design_values()
    assert (values['fuzzy.method'], values['fuzzy.and_method']) == ('sugeno', 'product')
    assert [values[f'fuzzy.sugeno.{t}'] for t in TERMS] == [0.1, 0.4, 0.7]
    assert values['fuzzy.rules'] == DEFAULTS['fuzzy.rules'][:5]
    assert StabilityClassifier.from_params(values).design_values() == values


# Terms with vertical edges inside their universe: membership 0 before such an edge, 1 after.
INTERIOR_EDGES = {'fuzzy.acceleration.medium': [300.0, 300.0, 900.0, 1100.0],
                  'fuzzy.deflection.high': [0.03, 0.03, 0.05, 0.05],
                  'fuzzy.stability.low': [0.0, 0.0, 0.3],
                  'fuzzy.stability.medium': [0.1, 0.4, 0.9],
                  'fuzzy.stability.high': [0.6, 0.6, 1.0, 1.0]}


@pytest.mark.parametrize('and_method', AND_METHODS)
def test_vertical_edges_inside_a_universe_cut_the_membership(and_method):
    values = dict(DEFAULTS, **INTERIOR_EDGES, **{'fuzzy.method': 'sugeno',
                                                 'fuzzy.and_method': and_method})
    classifier = StabilityClassifier.from_params(values)
    # The default constants are the output terms' centroids: a triangle's is its vertices' mean,
    # the trapezoid [0.6, 0.6, 1, 1] is a rectangle.
    assert classifier.sugeno_constants == pytest.approx((0.1, 1.4 / 3, 0.8), rel=1e-12)
    acc, mi, deflection = _random_inputs(np.random.default_rng(9), 3000)
    acc[:300] = np.linspace(0.0, 600.0, 300)            # both sides of the edge at 300 m/s^2
    expected = _sugeno_reference(values, and_method, (0.1, 1.4 / 3, 0.8), acc, mi, deflection)
    result = classifier.evaluate(acc, mi, deflection)
    np.testing.assert_allclose(result.score, expected, rtol=0, atol=1e-12)
    # The grade is the output term strongest at the score, ties to the lower one.
    strongest = np.argmax([_membership(values[f'fuzzy.stability.{t}'], result.score)
                           for t in TERMS], axis=0)
    assert list(result.grade) == [TERMS[k] for k in strongest]
    assert set(result.grade) == set(TERMS)


@pytest.mark.parametrize('output', [
    {t: INTERIOR_EDGES[f'fuzzy.stability.{t}'] for t in TERMS},
    # Rising edges of two terms that cross (at level 1/3): a bend of the aggregated set.
    {'low': [0.0, 0.5, 0.6], 'medium': [0.1, 0.3, 0.9], 'high': [0.6, 0.6, 1.0, 1.0]},
    # Edges across the whole universe (run 1).
    {'low': [0.0, 0.0, 1.0], 'medium': [0.0, 0.5, 1.0], 'high': [0.0, 1.0, 1.0]},
    # Terms that reach beyond the universe (both ends, one end): only the part inside counts.
    {'low': [-0.5, 0.0, 0.5], 'medium': [0.0, 0.5, 1.0], 'high': [0.5, 1.0, 1.5]},
    {'low': [-0.5, 0.0, 0.5], 'medium': [0.0, 0.5, 1.0], 'high': [0.5, 1.0, 1.0]},
    {'low': [0.0, 0.0, 0.5], 'medium': [0.0, 0.5, 1.0], 'high': [0.5, 1.0, 1.5]},
    # Gaps between the terms: there, outside every support, the set is 0 (not negative).
    {'low': [0.0, 0.1, 0.3], 'medium': [0.4, 0.5, 0.6], 'high': [0.7, 0.9, 1.0, 1.0]},
])
def test_the_exact_centroid_of_any_output_design_is_the_integral(output):
    values = dict(DEFAULTS, **{f'fuzzy.stability.{t}': v for t, v in output.items()})
    classifier = StabilityClassifier.from_params(values)
    strengths = np.random.default_rng(10).uniform(0.0, 1.0, (3, 200))
    strengths[:, :3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    # Dense sampling of max_k min(w_k, mu_k(x)): first moment over area.
    x = np.linspace(0.0, 1.0, 400_001)
    terms = [_membership(values[f'fuzzy.stability.{t}'], x) for t in TERMS]
    expected = []
    for w in strengths.T:
        aggregated = np.max([np.minimum(wk, mu) for wk, mu in zip(w, terms)], axis=0)
        expected.append(np.sum(aggregated * x) / np.sum(aggregated))
    np.testing.assert_allclose(classifier.defuzzify(strengths), expected, rtol=0, atol=1e-5)
    # One term fully fired alone: its own centroid (within the universe).
    np.testing.assert_allclose(classifier.defuzzify(strengths[:, :3]),
                               [np.sum(x * mu) / np.sum(mu) for mu in terms], rtol=0,
                               atol=1e-5)


RULE_FORM = ('expected "<acceleration> <moment_of_inertia> <deflection> -> <stability>", e.g. '
             '"low low high -> low"')
POINTS = 'expected 3 (triangle) or 4 (trapezoid) finite, non-decreasing values, not all equal'
UNIVERSE = 'expected [lower, upper] with finite lower < upper, within [-1e+12, 1e+12]'


@pytest.mark.parametrize('name, value, message', [
    ('fuzzy.acceleration.universe', [0.0, 0.0], f'got [0.0, 0.0]; {UNIVERSE}'),
    ('fuzzy.acceleration.universe', [1.0, 0.0], f'got [1.0, 0.0]; {UNIVERSE}'),
    ('fuzzy.acceleration.universe', [0.0, float('inf')], f'got [0.0, inf]; {UNIVERSE}'),
    ('fuzzy.acceleration.universe', 'wide', "got 'wide'; expected a list of numbers"),
    ('fuzzy.acceleration.universe', [[0.0, 1.0]], 'got [[0.0, 1.0]]; expected a list of numbers'),
    ('fuzzy.acceleration.low', ['a', 'b', 'c'], "got ['a', 'b', 'c']; expected a list of numbers"),
    ('fuzzy.acceleration.low', [0.0, 1.0], f'got [0.0, 1.0]; {POINTS}'),
    ('fuzzy.acceleration.low', [3.0, 2.0, 1.0], f'got [3.0, 2.0, 1.0]; {POINTS}'),
    ('fuzzy.acceleration.low', [1.0, 1.0, 1.0], f'got [1.0, 1.0, 1.0]; {POINTS}'),
    ('fuzzy.rules', ['low low -> low'],
     'rule \'low low -> low\': expected 3 terms before "->" and 1 after'),
    ('fuzzy.rules', ['low low low low'], f"rule 'low low low low': {RULE_FORM}"),
    ('fuzzy.rules', ['low low low -> low -> high'],
     f"rule 'low low low -> low -> high': {RULE_FORM}"),
    ('fuzzy.rules', ['low low huge -> low'], "rule 'low low huge -> low': unknown term(s) "
     "['huge']; terms are low, medium, high"),
    ('fuzzy.rules', [], 'empty; expected at least one rule'),
    ('fuzzy.rules', 'low low low -> low', "got 'low low low -> low'; expected a list of "
     'strings'),
    ('fuzzy.rules', 5, 'got 5; expected a list of strings'),
    ('fuzzy.acceleration.medium', None, 'got None; expected a list of numbers'),
])
def test_a_bad_design_is_one_error_naming_the_parameter(name, value, message):
    values = dict(DEFAULTS, **{name: value})
    with pytest.raises(ParameterError) as caught:
        StabilityClassifier.from_params(values)
    assert str(caught.value) == f"invalid parameter '{name}': {message}"


def test_a_missing_design_value_is_named():
    values = dict(DEFAULTS)
    del values['fuzzy.acceleration.medium']
    with pytest.raises(ParameterError) as caught:
        StabilityClassifier.from_params(values)
    assert str(caught.value) == ("invalid parameter 'fuzzy.acceleration.medium': missing; "
                                 'expected a non-empty list of finite numbers')


def test_a_variable_needs_exactly_the_three_terms():
    terms = {'low': [0.0, 0.0, 1.0], 'high': [0.0, 1.0, 1.0]}
    with pytest.raises(ParameterError) as caught:
        FuzzyVariable('deflection', (0.0, 1.0), terms)
    assert str(caught.value) == ("invalid parameter 'fuzzy.deflection': terms ['high', 'low']; "
                                 'expected exactly low, medium, high')
    # The narrowest universe and membership functions are accepted.
    FuzzyVariable('deflection', (0.0, 1e-12), dict(terms, medium=[0.0, 0.0, 1e-12]))


@pytest.mark.parametrize('output', [
    {t: DEFAULTS[f'fuzzy.stability.{t}'] for t in TERMS},
    {t: INTERIOR_EDGES[f'fuzzy.stability.{t}'] for t in TERMS},
    {'low': [0.0, 0.5, 0.6], 'medium': [0.1, 0.3, 0.9], 'high': [0.6, 0.6, 1.0, 1.0]},
    {'low': [-0.5, 0.0, 0.5], 'medium': [0.0, 0.5, 1.0], 'high': [0.5, 1.0, 1.5]},
    # "medium" strongest at the lower end, "low" from just above it.
    {'low': [0.0, 0.05, 0.7], 'medium': [0.0, 0.0, 0.4], 'high': [0.6, 1.0, 1.0]},
])
def test_the_grade_is_the_strongest_output_term_everywhere(output):
    values = dict(DEFAULTS, **{f'fuzzy.stability.{t}': v for t, v in output.items()})
    classifier = StabilityClassifier.from_params(values)
    # A dense grid beyond both ends: outside the universe the grade is that of its nearest end.
    scores = np.linspace(-0.2, 1.2, 2801)
    memberships = [_membership(output[t], np.clip(scores, 0.0, 1.0)) for t in TERMS]
    expected = [TERMS[k] for k in np.argmax(memberships, axis=0)]      # ties: the lower term
    assert list(classifier.grade_of(scores)) == expected


def test_the_classifier_defaults_and_its_argument_errors():
    default = StabilityClassifier.default()
    parts = (default.inputs, default.output, default.rules)
    plain = StabilityClassifier(*parts)
    assert (plain.method, plain.and_method) == ('mamdani', 'min')
    assert plain.sugeno_constants == pytest.approx((1 / 6, 1 / 2, 5 / 6), rel=1e-15)
    cases = [
        ({'method': 'tsk'}, "invalid parameter 'fuzzy.method': got 'tsk'; expected one of "
                            'mamdani, sugeno'),
        ({'and_method': 'max'}, "invalid parameter 'fuzzy.and_method': got 'max'; expected "
                                'one of min, product'),
        ({'sugeno_constants': [0.1, float('nan'), 0.9]},
         "invalid parameter 'fuzzy.sugeno.medium': got nan; expected a finite number in [0, 1] "
         '(a score)'),
        ({'sugeno_constants': [0.1, 0.5, 1e308]},
         "invalid parameter 'fuzzy.sugeno.high': got 1e+308; expected a finite number in [0, 1] "
         '(a score)'),
        ({'sugeno_constants': [0.1, 0.9]}, "invalid parameter 'fuzzy.sugeno': got [0.1, 0.9]; "
                                           'expected one constant per stability term (low, '
                                           'medium, high)'),
    ]
    for keywords, message in cases:
        with pytest.raises(ParameterError) as caught:
            StabilityClassifier(*parts, **keywords)
        assert str(caught.value) == message
    with pytest.raises(ValueError, match="^inputs must be \\('acceleration', "
                                         "'moment_of_inertia', 'deflection'\\)$"):
        StabilityClassifier(default.inputs[::-1], default.output, default.rules)
    twice = [default.rules[0], default.rules[0].replace('-> medium', '-> high')]
    with pytest.raises(ParameterError) as caught:
        StabilityClassifier(default.inputs, default.output, twice)
    assert str(caught.value) == ("invalid parameter 'fuzzy.rules': rules "
                                 "'low low low -> medium' and 'low low low -> high' have the "
                                 'same antecedent')


def test_mamdani_with_terms_no_rule_concludes():
    # One rule, "high" only: half fired, the aggregated set is "high" [0.5, 1, 1] cut at 0.5,
    # whose centroid is (1/24 + 7/64) / (3/16) = 29/36; where it does not fire, the lower end.
    values = dict(DEFAULTS, **{'fuzzy.rules': ['high high high -> high']})
    one = StabilityClassifier.from_params(values)
    result = one.evaluate([1079.0, 0.0], [57.5, 0.0], [0.0492, 0.0])
    np.testing.assert_allclose(result.score, [29 / 36, 0.0], rtol=1e-12, atol=1e-15)
    # Rules concluding low and high only, against scikit-fuzzy, where a rule fires.
    values['fuzzy.rules'] = ['low low low -> low', 'high high high -> high',
                             'medium medium medium -> high']
    two = StabilityClassifier.from_params(values)
    acc, mi, deflection = _random_inputs(np.random.default_rng(12), 300)
    expected = _reference_scores(_skfuzzy_system(values, 2001), acc, mi, deflection)
    fired = np.isfinite(expected)
    assert fired.sum() > 100
    np.testing.assert_allclose(two.evaluate(acc, mi, deflection).score[fired], expected[fired],
                               rtol=0, atol=SKFUZZY_BOUND[2001])


@pytest.mark.parametrize('shift', [-1.0, 1.0])
@pytest.mark.parametrize('method', METHODS)
def test_moving_a_universe_moves_nothing_but_the_values(method, shift):
    # Acceleration's design 2000 m/s^2 lower, or higher, and the output's half of [0, 1] moved
    # to its other half (a score stays in [0, 1]): the same inputs, moved as well, give the
    # same grades and the score moved by the output's shift.
    values = dict(DEFAULTS, **INTERIOR_EDGES, **{'fuzzy.method': method})
    offset = 0.5 if shift < 0 else 0.0
    for term in ('universe',) + TERMS:
        values[f'fuzzy.stability.{term}'] = [0.5 * v + offset
                                             for v in values[f'fuzzy.stability.{term}']]
    constants = [0.5 * c + offset for c in (0.1, 1.4 / 3, 0.8)]
    values.update({f'fuzzy.sugeno.{t}': c for t, c in zip(TERMS, constants)})
    moved = dict(values)
    for term in ('universe',) + TERMS:
        moved[f'fuzzy.acceleration.{term}'] = [v + 2000.0 * shift for v in
                                               values[f'fuzzy.acceleration.{term}']]
        moved[f'fuzzy.stability.{term}'] = [v + 0.5 * shift
                                            for v in values[f'fuzzy.stability.{term}']]
    moved.update({f'fuzzy.sugeno.{t}': c + 0.5 * shift for t, c in zip(TERMS, constants)})
    acc, mi, deflection = _random_inputs(np.random.default_rng(13), 2000)
    before = StabilityClassifier.from_params(values).evaluate(acc, mi, deflection)
    after = StabilityClassifier.from_params(moved).evaluate(acc + 2000.0 * shift, mi, deflection)
    np.testing.assert_allclose(after.score, before.score + 0.5 * shift, rtol=0, atol=1e-9)
    assert list(after.grade) == list(before.grade)


def test_mamdani_with_product_agrees_with_scikit_fuzzy():
    import skfuzzy  # noqa: F401 - the reference must be there
    acc, mi, deflection = _random_inputs(np.random.default_rng(9), 300)
    reference = _skfuzzy_system(DEFAULTS, 201, and_func=np.multiply)
    expected = _reference_scores(reference, acc, mi, deflection)
    result = StabilityClassifier.default('mamdani', 'product').evaluate(acc, mi, deflection)
    np.testing.assert_allclose(result.score, expected, atol=SKFUZZY_BOUND[201])
    # ... and differs from min where two memberships are both partial.
    minimum = StabilityClassifier.default().evaluate(acc, mi, deflection)
    assert np.max(np.abs(minimum.score - result.score)) > 0.01


@pytest.mark.parametrize('method', METHODS)
@pytest.mark.parametrize('and_method', AND_METHODS)
def test_every_method_keeps_all_27_table6_states(method, and_method):
    assert table6_matches(StabilityClassifier.default(method, and_method)) == 27


def test_unknown_methods_are_named():
    with pytest.raises(ParameterError, match="fuzzy.method.*'fuzzy'"):
        StabilityClassifier.from_params(dict(DEFAULTS, **{'fuzzy.method': 'fuzzy'}))
    with pytest.raises(ParameterError, match="fuzzy.and_method.*'max'"):
        StabilityClassifier.from_params(dict(DEFAULTS, **{'fuzzy.and_method': 'max'}))


def test_table6_rule_base_is_monotone_as_the_paper_claims():
    # Consequent rank on the 3 x 3 x 3 grid of terms: rises with acceleration, falls with
    # moment of inertia and deflection (never the other way between neighbouring cells).
    table = np.empty((3, 3, 3))
    for rule in DEFAULTS['fuzzy.rules']:
        left, right = rule.split('->')
        table[tuple(TERMS.index(t) for t in left.split())] = TERMS.index(right.strip())
    assert np.all(np.diff(table, axis=0) >= 0)
    assert np.all(np.diff(table, axis=1) <= 0)
    assert np.all(np.diff(table, axis=2) <= 0)


def test_each_inputs_terms_sum_to_one_over_its_universe():
    # Why Takagi-Sugeno with product is monotone: the memberships are a partition of unity,
    # so the rule strengths sum to 1 and the score interpolates the monotone rule table
    # multilinearly between the term peaks.
    for name in INPUTS:
        x = np.linspace(*DEFAULTS[f'fuzzy.{name}.universe'], 10001)
        total = sum(_membership(DEFAULTS[f'fuzzy.{name}.{t}'], x) for t in TERMS)
        np.testing.assert_allclose(total, 1.0, atol=1e-12)


def test_a_flat_design_has_no_reversal_anywhere():
    # Every rule concludes medium: Takagi-Sugeno gives exactly 1/2 everywhere.
    values = dict(DEFAULTS, **{'fuzzy.method': 'sugeno',
                               'fuzzy.rules': [r.split('->')[0] + '-> medium'
                                               for r in DEFAULTS['fuzzy.rules']]})
    found = reversals(StabilityClassifier.from_params(values), points=9)
    assert all(r == (0.0, None) for r in found.values())


def test_a_reversal_is_reported_where_it_starts_on_the_default_grid():
    classifier = StabilityClassifier.default()
    found = reversals(classifier)                    # 61 points per universe
    axes = [np.linspace(*v.universe, 61) for v in classifier.inputs]
    for axis, name in enumerate(INPUTS):
        where = found[name].where
        k = [int(np.argmin(np.abs(a - w))) for a, w in zip(axes, where)]
        assert all(np.isclose(axes[i][k[i]], where[i], rtol=0, atol=1e-12) for i in range(3))
        step = list(k)
        step[axis] += 1
        here = classifier.evaluate(*[axes[i][k[i]] for i in range(3)]).score
        there = classifier.evaluate(*[axes[i][step[i]] for i in range(3)]).score
        sign = 1 if name == 'acceleration' else -1
        assert sign * (here - there) == pytest.approx(found[name].size, rel=1e-12)


def test_sugeno_with_product_honours_the_claimed_monotonicity_exactly():
    found = reversals(StabilityClassifier.default('sugeno', 'product'), points=61)
    assert max(r.size for r in found.values()) <= 1e-12


@pytest.mark.parametrize('method, and_method, low, high', [
    ('mamdani', 'min', 0.005, 0.012),     # measured 0.0084
    ('sugeno', 'min', 0.02, 0.05),        # measured 0.033
])
def test_the_min_designs_reverse_by_what_the_readme_says(method, and_method, low, high):
    found = reversals(StabilityClassifier.default(method, and_method), points=61)
    largest = max(found.values(), key=lambda r: r.size)
    assert low < largest.size < high
    assert largest.where is not None


def test_comparison_of_mamdani_and_sugeno_on_the_grid():
    mamdani, sugeno = StabilityClassifier.default(), StabilityClassifier.default('sugeno')
    same = compare(mamdani, mamdani, points=20)
    assert same.agreement == 1.0 and same.largest_difference == 0.0
    assert same.points == 20 and same.mean_difference == 0.0
    result = compare(mamdani, sugeno)
    assert result.points == 40
    # The grid: 40 samples of each universe, ends included; the mean over all of it.
    axes = [np.linspace(*v.universe, 40) for v in mamdani.inputs]
    assert all(np.any(np.isclose(axis, w, rtol=0, atol=1e-12)) for axis, w in
               zip(axes, result.where))
    mesh = np.meshgrid(*axes, indexing='ij')
    difference = np.abs(mamdani.evaluate(*mesh).score - sugeno.evaluate(*mesh).score)
    assert result.mean_difference == pytest.approx(difference.mean(), rel=1e-12)
    assert result.largest_difference == difference.max()
    assert 0.80 < result.agreement < 0.90           # measured 0.857
    assert 0.2 < result.largest_difference < 0.3    # measured 0.235
    # The reported place is where the difference is.
    at = mamdani.evaluate(*result.where).score - sugeno.evaluate(*result.where).score
    assert abs(at) == pytest.approx(result.largest_difference, abs=1e-12)


@pytest.mark.parametrize('name', INPUTS)
def test_a_joint_scale_other_than_one_is_not_the_papers_design(name):
    """The paper's design is the packaged terms with every joint scale 1 (or none given)."""
    from crb_stability.fuzzy import design_provenance
    packaged = read_params_file(None)
    assert design_provenance(packaged)['kind'] == 'paper'
    without = {k: v for k, v in packaged.items() if not k.endswith('.joint_scale')}
    assert design_provenance(without)['kind'] == 'paper'
    scaled = dict(packaged, **{f'fuzzy.{name}.joint_scale': [1.0, 1.0, 2.0, 1.0, 1.0, 1.0]})
    assert design_provenance(scaled) == {
        **design_provenance(packaged), 'kind': 'custom',
        'source': "fuzzy.* parameters other than the paper's Table 6"}
