"""
Fuzzy inference: the package's engine vs scikit-fuzzy ControlSystemSimulation, same run.

Prints time per inference, throughput at batch sizes 1, 6, 600 and 60 000, and agreement
(max |score difference|) with scikit-fuzzy on the inputs it was timed on; then every inference
method (Mamdani / Takagi-Sugeno, and = min / product) at batches 6 and 600, each against the
same scikit-fuzzy time (scikit-fuzzy has no Takagi-Sugeno: the reference is its Mamdani-min);
then the default engine with fresh arrays every call instead of its reused workspace (what the
workspace saves: doc/mutation.md lists the mutants that drop a buffer as equivalent).
"""

import sys
import time

from crb_stability.fuzzy import AND_METHODS, INPUTS, METHODS, OUTPUT, StabilityClassifier, TERMS
from crb_stability.fuzzy.classifier import Workspace
from crb_stability.params import read_params_file
import numpy as np

from .common import best_time, report

BATCHES = (1, 6, 600, 60000)


def skfuzzy_simulation(values):
    """Build the default design with scikit-fuzzy's control API (201-sample output universe)."""
    import skfuzzy as fuzz
    from skfuzzy import control as ctrl

    def variable(kind, name, samples):
        lower, upper = values[f'fuzzy.{name}.universe']
        points = [p for t in TERMS for p in values[f'fuzzy.{name}.{t}']]
        grid = np.union1d(np.linspace(lower, upper, samples), points)
        var = kind(grid[(grid >= lower) & (grid <= upper)], name)
        for term in TERMS:
            p = values[f'fuzzy.{name}.{term}']
            var[term] = (fuzz.trimf if len(p) == 3 else fuzz.trapmf)(var.universe, p)
        return var

    inputs = {name: variable(ctrl.Antecedent, name, 101) for name in INPUTS}
    output = variable(ctrl.Consequent, OUTPUT, 201)
    rules = []
    for text in values['fuzzy.rules']:
        left, right = text.split('->')
        a, m, d = left.split()
        rules.append(ctrl.Rule(inputs['acceleration'][a] & inputs['moment_of_inertia'][m]
                               & inputs['deflection'][d], output[right.strip()]))
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))


def random_inputs(rng, count):
    """Log-uniform inputs over and beyond the universes."""
    return (10 ** rng.uniform(-3, 3.3, count), 10 ** rng.uniform(-4, 2, count),
            10 ** rng.uniform(-5, -1, count))


def main():
    import warnings
    warnings.simplefilter('ignore', DeprecationWarning)   # scikit-fuzzy on numpy 2
    values = read_params_file(None)
    classifier = StabilityClassifier.from_params(values)
    reference = skfuzzy_simulation(values)
    rng = np.random.default_rng(0)
    acc, mi, deflection = random_inputs(rng, 200)
    reference_scores = []

    def run_reference():
        reference_scores.clear()
        for i in range(acc.size):
            reference.input['acceleration'] = acc[i]
            reference.input['moment_of_inertia'] = mi[i]
            reference.input['deflection'] = deflection[i]
            reference.compute()
            reference_scores.append(reference.output[OUTPUT])

    # One pass over distinct inputs: a repeated input would hit scikit-fuzzy's input cache
    # (a monitor never sees the same reading twice).
    start = time.perf_counter()
    run_reference()
    reference_s = (time.perf_counter() - start) / acc.size
    agreement = float(np.max(np.abs(classifier.evaluate(acc, mi, deflection).score
                                    - np.array(reference_scores))))
    rows = [('scikit-fuzzy ControlSystemSimulation (cache on, distinct inputs)', 1,
             reference_s * 1e6, 1.0 / reference_s, 1.0, agreement)]
    for batch in BATCHES:
        a, m, d = random_inputs(rng, batch)
        seconds = best_time(lambda: classifier.evaluate(a, m, d))
        per_inference = seconds / batch
        rows.append(('crb_stability StabilityClassifier', batch, per_inference * 1e6,
                     1.0 / per_inference, reference_s / per_inference, agreement))
    for method in METHODS:
        for and_method in AND_METHODS:
            other = StabilityClassifier.default(method, and_method)
            for batch in (6, 600):
                a, m, d = random_inputs(rng, batch)
                per_inference = best_time(lambda: other.evaluate(a, m, d)) / batch
                rows.append((f'{method}, and = {and_method}', batch, per_inference * 1e6,
                             1.0 / per_inference, reference_s / per_inference,
                             agreement if (method, and_method) == ('mamdani', 'min') else ''))
    # The same engine without its workspace: a fresh set of arrays for every call.
    fresh = StabilityClassifier.from_params(values)
    fresh._workspace = lambda n: Workspace(fresh, n)
    workspace_saves = {}
    for batch in (6, 600, 60000):
        a, m, d = random_inputs(rng, batch)
        kept_s = best_time(lambda: classifier.evaluate(a, m, d))
        fresh_s = best_time(lambda: fresh.evaluate(a, m, d))
        rows.append(('default, fresh arrays every call (no workspace)', batch,
                     fresh_s / batch * 1e6, batch / fresh_s, reference_s * batch / fresh_s, ''))
        workspace_saves[batch] = round(fresh_s / kept_s, 2)
    six = next(r for r in rows[1:] if r[1] == 6)
    report('fuzzy', 'Fuzzy inference: time per inference and throughput',
           ('engine', 'batch', 'us/inference', 'inferences/s', 'speed-up vs skfuzzy',
            'max |d score| vs skfuzzy'), rows,
           {'one 6-joint evaluation [us]': round(six[2] * 6, 2),
            'agreement inputs': f'{acc.size} random (log-uniform over and beyond the universes)',
            'agreement bound': '1e-4 (exact centroid vs 201-sample skfuzzy, see README)',
            'fresh arrays / workspace, time per call, by batch': workspace_saves})
    return 0


if __name__ == '__main__':
    sys.exit(main())
