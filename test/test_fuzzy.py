"""Fuzzy inference against Table 6 of the paper and against scikit-fuzzy."""

from crb_stability.fuzzy import (FUZZY_SPECS, INPUTS, OUTPUT, stability_index, StabilityClassifier,
                                 TABLE6, TERM_VALUES, TERMS)
from crb_stability.params import ParameterError, read_params_file
import numpy as np
import pytest


@pytest.fixture(scope='module')
def classifier():
    return StabilityClassifier.default()


@pytest.mark.parametrize('row', TABLE6, ids=[f'row{i + 1}' for i in range(27)])
def test_table6_row_gets_its_state_and_index(classifier, row):
    acc, mi, deflection, printed_index, state = row
    result = classifier.evaluate(acc, mi, deflection)
    assert result.grade == state
    assert result.index == pytest.approx(printed_index, rel=1e-6)


def test_default_rules_are_table6(classifier):
    rules = set()
    for acc, mi, deflection, _, state in TABLE6:
        terms = [TERMS[TERM_VALUES[name].index(value)]
                 for name, value in zip(INPUTS, (acc, mi, deflection))]
        rules.add(' '.join(terms) + ' -> ' + state)
    assert set(classifier.rules) == rules and len(classifier.rules) == 27


def test_table6_states_are_ordered_by_the_crisp_index():
    # Not a property of the engine but of the paper's data, worth knowing: every low row has a
    # lower index than every medium row, and every medium row lower than every high row.
    by_state = {s: [r[3] for r in TABLE6 if r[4] == s] for s in TERMS}
    assert max(by_state['low']) < min(by_state['medium'])
    assert max(by_state['medium']) < min(by_state['high'])


def _skfuzzy_system(values, output_samples, and_func=np.fmin):
    """Build the same system with scikit-fuzzy's control API (the reference)."""
    import skfuzzy as fuzz
    from skfuzzy import control as ctrl

    def universe_with_breakpoints(name, samples):
        lower, upper = values[f'fuzzy.{name}.universe']
        points = [p for t in TERMS for p in values[f'fuzzy.{name}.{t}']]
        grid = np.union1d(np.linspace(lower, upper, samples), points)
        return grid[(grid >= lower) & (grid <= upper)]

    def add_terms(variable, name):
        for term in TERMS:
            points = values[f'fuzzy.{name}.{term}']
            mf = fuzz.trimf if len(points) == 3 else fuzz.trapmf
            variable[term] = mf(variable.universe, points)

    antecedents = {}
    for name in INPUTS:
        antecedents[name] = ctrl.Antecedent(universe_with_breakpoints(name, 101), name)
        add_terms(antecedents[name], name)
    lower, upper = values[f'fuzzy.{OUTPUT}.universe']
    output = ctrl.Consequent(np.linspace(lower, upper, output_samples), OUTPUT)
    add_terms(output, OUTPUT)
    rules = []
    for text in values['fuzzy.rules']:
        left, right = text.split('->')
        a, m, d = left.split()
        rules.append(ctrl.Rule(antecedents['acceleration'][a]
                               & antecedents['moment_of_inertia'][m]
                               & antecedents['deflection'][d], output[right.strip()],
                               and_func=and_func))
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))


def _random_inputs(rng, count):
    # Log-uniform over and beyond each universe, so every term and the clipping are exercised.
    acc = 10 ** rng.uniform(-3, 3.3, count)
    mi = 10 ** rng.uniform(-4, 2, count)
    deflection = 10 ** rng.uniform(-5, -1, count)
    return acc, mi, deflection


def _reference_scores(reference, acc, mi, deflection):
    scores = np.full(acc.size, np.nan)
    for i in range(acc.size):
        reference.input['acceleration'] = acc[i]
        reference.input['moment_of_inertia'] = mi[i]
        reference.input['deflection'] = deflection[i]
        try:
            reference.compute()
        except (ValueError, AssertionError):
            continue   # scikit-fuzzy refuses an input that fires no rule ...
        scores[i] = reference.output.get(OUTPUT, np.nan)   # ... or leaves the output out
    return scores


# Our centroid is exact; scikit-fuzzy interpolates the aggregated set linearly between its
# universe samples and cut points, missing the corners where two clipped terms cross. The
# difference is O(spacing^2): bounds for 201 samples (its usual size) and for 2001.
SKFUZZY_BOUND = {201: 1e-4, 2001: 1e-6}


@pytest.mark.parametrize('samples, count', [(201, 1000), (2001, 200)])
def test_agrees_with_scikit_fuzzy_on_random_inputs(classifier, samples, count):
    rng = np.random.default_rng(2023)
    acc, mi, deflection = _random_inputs(rng, count)
    expected = _reference_scores(_skfuzzy_system(read_params_file(None), samples), acc, mi,
                                 deflection)
    assert not np.isnan(expected).any()     # the full Table 6 rule base covers every input
    result = classifier.evaluate(acc, mi, deflection)
    assert np.max(np.abs(result.score - expected)) <= SKFUZZY_BOUND[samples]
    assert set(result.grade) == set(TERMS)


def test_scikit_fuzzy_converges_to_the_exact_centroid(classifier):
    rng = np.random.default_rng(11)
    acc, mi, deflection = _random_inputs(rng, 60)
    exact = classifier.evaluate(acc, mi, deflection).score
    errors = [np.max(np.abs(_reference_scores(_skfuzzy_system(read_params_file(None), samples),
                                              acc, mi, deflection) - exact))
              for samples in (51, 201, 801)]
    # Four times the samples, at least ~ten times smaller difference (quadratic: sixteen).
    assert errors[1] < errors[0] / 8 and errors[2] < errors[1] / 8


def test_agrees_with_scikit_fuzzy_on_a_changed_design():
    values = read_params_file(None)
    values['fuzzy.rules'] = ['low low low -> high', 'medium medium medium -> low',
                             'high high high -> medium', 'high low low -> high']
    values['fuzzy.stability.medium'] = [0.2, 0.4, 0.6, 0.8]
    classifier = StabilityClassifier.from_params(values)
    rng = np.random.default_rng(7)
    acc, mi, deflection = _random_inputs(rng, 200)
    expected = _reference_scores(_skfuzzy_system(values, 2001), acc, mi, deflection)
    result = classifier.evaluate(acc, mi, deflection)
    fired = ~np.isnan(expected)
    assert 20 < fired.sum() < fired.size     # both cases occur
    assert np.max(np.abs(result.score[fired] - expected[fired])) <= SKFUZZY_BOUND[2001]
    # Where no rule fires, the score is the least stable end of the output universe.
    np.testing.assert_array_equal(result.score[~fired], 0.0)
    assert set(result.grade[~fired]) == {'low'}


def test_broadcasting_and_shapes(classifier):
    result = classifier.evaluate(np.array([[1.0], [700.0]]), 0.01, np.array([0.001, 0.03, 0.05]))
    assert result.score.shape == result.grade.shape == result.index.shape == (2, 3)
    single = classifier.evaluate(700.0, 0.01, 0.03)
    assert single.score == pytest.approx(result.score[1, 1])


def test_non_finite_zero_and_negative_inputs_never_give_nan(classifier):
    values = np.array([0.0, -1.0, -np.inf, np.inf, np.nan, 1e308, -1e308, 5e-324])
    acc, mi, deflection = np.meshgrid(values, values, values, indexing='ij')
    result = classifier.evaluate(acc, mi, deflection)
    assert np.all(np.isfinite(result.score))
    assert np.all((result.score >= 0.0) & (result.score <= 1.0))
    assert set(np.unique(result.grade)) <= set(TERMS)
    assert np.all(np.isfinite(result.index)) and np.all(result.index >= 0.0)


def _edge_design():
    """Return the default design with high terms past the universe (plateau at its end)."""
    values = read_params_file(None)
    values['fuzzy.acceleration.high'] = [686.0, 1472.0, 1500.0, 1600.0]
    values['fuzzy.moment_of_inertia.high'] = [27.0, 57.5, 60.0, 70.0]
    values['fuzzy.deflection.high'] = [0.025, 0.0492, 0.05, 0.06]
    values['fuzzy.acceleration.low'] = [-10.0, 0.0, 0.16424, 686.0]
    values['fuzzy.moment_of_inertia.low'] = [-1.0, 0.0, 0.0061, 27.0]
    values['fuzzy.deflection.low'] = [-0.01, 0.0, 0.00139, 0.025]
    return StabilityClassifier.from_params(values)


def test_nan_inputs_take_the_least_stable_end():
    # In this design an input beyond the universe has membership 0 in every term, so only
    # putting NaN at the right end of the universe gives the end's score.
    design = _edge_design()
    nan = float('nan')
    cases = [((nan, 0.0061, 0.00139), (0.0, 0.0061, 0.00139), (1500.0, 0.0061, 0.00139)),
             ((1472.0, nan, 0.00139), (1472.0, 60.0, 0.00139), (1472.0, 0.0, 0.00139)),
             ((0.16424, 0.0061, nan), (0.16424, 0.0061, 0.05), (0.16424, 0.0061, 0.0))]
    for with_nan, least_stable, other_end in cases:
        score = design.evaluate(*with_nan).score
        assert score == design.evaluate(*least_stable).score
        assert score != design.evaluate(*other_end).score


def test_inputs_outside_the_universe_are_clipped():
    # Unclipped, 1e6 m/s^2 or 1e9 kg m^2 would fall outside every term (membership 0); clipped
    # to the universe end they are "high" fully.
    design = _edge_design()
    assert design.evaluate(1e6, 0.0061, 0.00139).score == \
        design.evaluate(1500.0, 0.0061, 0.00139).score
    assert design.evaluate(-1e6, 0.0061, 0.00139).score == \
        design.evaluate(0.0, 0.0061, 0.00139).score
    assert design.evaluate(1472.0, 1e9, 1.0).score == design.evaluate(1472.0, 60.0, 0.05).score
    assert design.evaluate(np.inf, -np.inf, np.inf).score == \
        design.evaluate(1500.0, 0.0, 0.05).score


def test_index_guards():
    # Zero MI: the denominator counts as 1e-150, so the index is huge but finite.
    assert stability_index(1.0, 0.0, 0.01) == pytest.approx(1e150)
    assert stability_index(np.inf, 0.0, 0.0) == pytest.approx(1e300)
    assert stability_index(0.0, 0.0, 0.0) == 0.0
    assert stability_index(np.nan, 1.0, 1.0) == 0.0
    assert stability_index(2.0, -4.0, 0.5) == pytest.approx(1.0)   # magnitudes


def _values(**changes):
    values = read_params_file(None)
    values.update(changes)
    return values


@pytest.mark.parametrize('name, value, message', [
    ('fuzzy.rules', ['low low -> low'], 'expected 3 terms'),
    ('fuzzy.rules', ['low low huge -> low'], 'unknown term'),
    ('fuzzy.rules', ['low low low low'], 'expected'),
    ('fuzzy.rules', [], 'empty'),
    ('fuzzy.rules', ['low low low -> low', 'low low low -> high'], 'same antecedent'),
    ('fuzzy.acceleration.universe', [10.0, 0.0], 'lower < upper'),
    ('fuzzy.deflection.universe', [0.0], 'lower < upper'),
    ('fuzzy.moment_of_inertia.universe', [0.0, float('inf')], 'finite'),
    ('fuzzy.stability.low', [0.5, 0.0, 0.2], 'non-decreasing'),
    ('fuzzy.acceleration.medium', [1.0, 2.0], r'3 \(triangle\) or 4'),
    # A score is in [0, 1]: an output universe of +-1e308 had given scores of +-2e292, every
    # joint low; an input's is a physical magnitude, at most 1e12.
    ('fuzzy.stability.universe', [-1e308, 1e308], r'within \[0, 1\]'),
    ('fuzzy.stability.universe', [0.0, 1.5], r'within \[0, 1\]'),
    ('fuzzy.acceleration.universe', [0.0, 1e13], r'within \[-1e\+12, 1e\+12\]'),
])
def test_invalid_designs_raise_naming_the_parameter(name, value, message):
    with pytest.raises(ParameterError, match=message) as caught:
        StabilityClassifier.from_params(_values(**{name: value}))
    assert caught.value.name == name


def test_missing_design_value_is_named():
    values = read_params_file(None)
    del values['fuzzy.deflection.high']
    with pytest.raises(ParameterError, match='fuzzy.deflection.high'):
        StabilityClassifier.from_params(values)


def test_every_design_parameter_is_in_the_shipped_file():
    values = read_params_file(None)
    assert {spec.name for spec in FUZZY_SPECS} <= set(values)


@pytest.mark.parametrize('score, grade', [
    (0.0, 'low'), (0.2499999, 'low'), (0.25, 'low'),          # a tie goes to the lower grade
    (0.2500001, 'medium'), (0.5, 'medium'), (0.75, 'medium'),
    (0.7500001, 'high'), (1.0, 'high'),
    (-0.5, 'low'), (1.5, 'high'),                             # outside: the nearest end
])
def test_grade_thresholds_are_a_quarter_and_three_quarters(classifier, score, grade):
    # The README's rule for the default output terms (triangles peaking at 0, 0.5, 1): the
    # grade is the term with the largest membership, low below 0.25, high above 0.75.
    assert classifier.grade_of(score) == grade
