"""Takagi-Sugeno and product-and against independent references, Table 6 and the paper's claims."""

from crb_stability.fuzzy import AND_METHODS, INPUTS, METHODS, StabilityClassifier, TERMS
from crb_stability.params import ParameterError, read_params_file
from crb_stability.table6 import TERM_VALUES
from crb_stability.validation import compare, reversals, table6_matches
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
    with pytest.raises(ParameterError, match='fuzzy.sugeno.high'):
        StabilityClassifier.from_params(values)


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
