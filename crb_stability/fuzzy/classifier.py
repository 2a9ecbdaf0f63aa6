"""
Vectorised fuzzy stability inference of Mustary et al. (2023), section 4 and Table 6.

Rules combine one term of each input with ``and`` = min (or product); for Mamdani a rule's
consequent is clipped at its firing strength (min implication), consequents are aggregated with
max, and the crisp score is the centroid of the aggregated set - as in scikit-fuzzy's
``ControlSystemSimulation``, but computed exactly (the set is piecewise linear, see
:mod:`~crb_stability.fuzzy.centroid`) instead of on a sampled universe, and vectorised over any
number of inferences in one call. scikit-fuzzy interpolates linearly between its universe
samples, so it cuts the corners where two clipped terms cross; its score converges to this one
as its universe is refined, the difference shrinking with the square of the sample spacing
(about 3e-5 at 201 samples on [0, 1]; see test_fuzzy.py). Zero-order Takagi-Sugeno uses the
same rules with constant consequents and the weighted average.

The default design is the paper's (:func:`~crb_stability.fuzzy.parameters.paper_design`).
No rclpy import here.
"""

from typing import NamedTuple

import numpy as np

from .centroid import ExactCentroid
from .design import FuzzyDesign, INPUTS, TERMS
from .parameters import design_from_params, paper_design
from .trapezoids import Trapezoids

#: Where a NaN input is put: at the universe end that is least stable (Table 6: stability
#: rises with acceleration and falls with moment of inertia and deflection).
PESSIMISTIC_END = {'acceleration': 0, 'moment_of_inertia': 1, 'deflection': 1}
#: Inferences computed together at most.
BLOCK = 1024
_BIG, _SMALL = 1e150, 1e-150


def stability_index(acceleration, moment_of_inertia, deflection):
    """
    Return the paper's crisp index Acc / (MI x deflection) (section 3), guarded.

    Parameters
    ----------
    acceleration : array_like
        Link tip acceleration magnitude [m/s^2].
    moment_of_inertia : array_like
        [kg m^2].
    deflection : array_like
        Link tip deflection magnitude [m].

    Returns
    -------
    ndarray
        Broadcast shape of the inputs, [1/(kg m s^2)]. Magnitudes are used, each at most 1e150
        (so +/-inf counts as 1e150); a denominator below 1e-150 (zero) counts as 1e-150; a NaN
        input gives 0, the least stable value. The result is finite, in [0, 1e300].

    """
    # Magnitudes clamped to [0, 1e150] and a denominator floored at 1e-150 keep every step
    # finite (no overflow, no inf/inf); NaN passes through silently and becomes 0.
    acc = np.minimum(np.abs(acceleration), _BIG)
    denominator = np.maximum(np.minimum(np.abs(moment_of_inertia), _BIG)
                             * np.minimum(np.abs(deflection), _BIG), _SMALL)
    index = acc / denominator
    return np.where(np.isnan(index), 0.0, index)


class Workspace:
    """Arrays for n inferences, reused from call to call (the work is the same)."""

    def __init__(self, classifier, n):
        terms = len(INPUTS) * len(TERMS)
        self.inputs = np.empty((terms, n))
        self.input_work = np.empty((terms, n))
        self.membership = np.empty((terms, n))
        self.grid = np.zeros((28, n))                          # row 27: the sentinel, 0
        self.rules = np.empty((classifier._rule_order.size, n))
        centroid = classifier.centroid
        fixed = centroid.fixed_points.shape[0]
        self.points = np.empty((fixed + centroid.edge_starts.shape[0] * len(TERMS), n))
        segments = self.points.shape[0] - 1
        self.length = np.empty((segments, n))
        self.samples = np.empty((2, segments, n))
        self.terms = np.empty((len(TERMS), 2, segments, n))
        self.term_work = np.empty((len(TERMS), 2, segments, n))


class StabilityResult(NamedTuple):
    """Result of :meth:`StabilityClassifier.evaluate`, each of the broadcast input shape."""

    score: np.ndarray   #: defuzzified stability in the output universe ([0, 1] by default)
    grade: np.ndarray   #: 'low', 'medium' or 'high': the output term strongest at ``score``
    index: np.ndarray   #: the paper's crisp index Acc / (MI x deflection)


class StabilityClassifier:
    """
    Vectorised Mamdani inference: (acceleration, moment of inertia, deflection) -> stability.

    The constructor takes the fields of a :class:`~crb_stability.fuzzy.design.FuzzyDesign`
    (validated there); :meth:`from_design`, :meth:`from_params` and :meth:`default` build one
    from a design, from parameter values, and the paper's.

    Parameters
    ----------
    inputs : sequence of 3 FuzzyVariable
        Acceleration [m/s^2], moment of inertia [kg m^2], deflection [m], in that order.
    output : FuzzyVariable
        Stability.
    rules : sequence of str
        Rules as ``'low low high -> low'`` (see :func:`parse_rule`); an antecedent may appear
        only once.
    method : {'mamdani', 'sugeno'}
        Mamdani (min implication, max aggregation, exact centroid) or zero-order Takagi-Sugeno
        (score = sum_r w_r z_r / sum_r w_r over the rules, z_r the constant of the rule's
        consequent term). Where no rule fires, either gives the lower end of the output universe.
    and_method : {'min', 'product'}
        A rule's firing strength w_r: the min or the product of its antecedent memberships.
    sugeno_constants : sequence of 3 float, optional
        z of the low, medium, high output terms (Takagi-Sugeno); default: the centroids of the
        output terms (1/6, 1/2, 5/6 for the default design).

    """

    def __init__(self, inputs, output, rules, method='mamdani', and_method='min',
                 sugeno_constants=None):
        self.design = design = FuzzyDesign(inputs, output, rules, method, and_method,
                                           sugeno_constants)
        (self.inputs, self.output, self.rules, self.method, self.and_method,
         self.sugeno_constants) = (design.inputs, design.output, design.rules, design.method,
                                   design.and_method, design.sugeno_constants)
        parsed = design.parsed_rules()
        bounds = np.array([v.universe for v in self.inputs], dtype=float)         # (3, 2)
        self._lower, self._upper = bounds[:, :1], bounds[:, 1:]                   # (3, 1)
        self._pessimistic = np.array([[bounds[i, PESSIMISTIC_END[name]]]
                                      for i, name in enumerate(INPUTS)])
        # All 9 input terms at once: input i, term t is row 3 i + t. Rules are sorted by
        # consequent, so that one maximum.reduceat gives every output term its strongest rule
        # (aggregation by max only needs that: max_r min(w_r, mu) = min(max_r w_r, mu)); a
        # term no rule concludes gets a never-firing sentinel rule (row 9, membership 0).
        self._input_terms = Trapezoids(np.concatenate([v.trapezoids() for v in self.inputs]),
                                       np.repeat(bounds, len(TERMS), axis=0))
        sentinel = len(INPUTS) * len(TERMS)
        columns, starts = [], []
        for k in range(len(TERMS)):
            starts.append(len(columns))
            group = [[3 * i + t for i, t in enumerate(antecedent)]
                     for antecedent, consequent in parsed if consequent == k]
            columns += group or [[sentinel] * len(INPUTS)]
        self._term_starts = np.array(starts)
        # The same rules as cells of the 3 x 3 x 3 grid of term combinations (27: sentinel).
        self._rule_order = np.array([9 * c[0] + 3 * (c[1] - 3) + (c[2] - 6) if c[0] != sentinel
                                     else 27 for c in columns])
        #: the output's exact centroid and grade table
        self.centroid = ExactCentroid(output)
        self._input_rows = np.repeat(np.arange(len(INPUTS)), len(TERMS))
        self._workspaces = {}
        # The constant of each row of the rule strengths (sentinel rows never fire).
        consequent_of_row = np.repeat(np.arange(len(TERMS)),
                                      np.diff(np.append(self._term_starts, len(columns))))
        self._row_constants = np.asarray(self.sugeno_constants)[consequent_of_row][:, None]

    def _workspace(self, n):
        """Return preallocated arrays for n inferences (kept for a few sizes)."""
        space = self._workspaces.get(n)
        if space is None:
            if len(self._workspaces) >= 8:
                self._workspaces.clear()
            space = self._workspaces[n] = Workspace(self, n)
        return space

    @classmethod
    def from_design(cls, design):
        """Compile a :class:`~crb_stability.fuzzy.design.FuzzyDesign` (or a .fis file's)."""
        return cls(design.inputs, design.output, design.rules, design.method, design.and_method,
                   design.sugeno_constants)

    @classmethod
    def default(cls, method='mamdani', and_method='min'):
        """Return the paper's design (:func:`~crb_stability.fuzzy.parameters.paper_design`)."""
        return cls.from_design(paper_design(method, and_method))

    def design_values(self):
        """Return this design as ``fuzzy.*`` parameter values (what :meth:`from_params` takes)."""
        return self.design.values()

    @classmethod
    def from_params(cls, values):
        """
        Build a classifier from parameter values named as in the ROS parameters file.

        See :func:`~crb_stability.fuzzy.parameters.design_from_params`, which reads them
        (raising ParameterError naming the bad parameter, or the .fis file).
        """
        return cls.from_design(design_from_params(values))

    def clip_inputs(self, acceleration, moment_of_inertia, deflection):
        """
        Broadcast the inputs, flatten them and put them inside their universes.

        Returns an array of shape (3, N), one row per input, and the broadcast shape. NaN goes
        to the least stable end of its universe (low acceleration, high moment of inertia,
        high deflection); everything else, +/-inf included, is clipped to the universe.
        """
        values = [np.asarray(v, dtype=float)
                  for v in (acceleration, moment_of_inertia, deflection)]
        shape = values[0].shape
        if not shape == values[1].shape == values[2].shape:
            values = np.broadcast_arrays(*values)
            shape = values[0].shape
        x = np.array(values, dtype=float).reshape(len(INPUTS), -1)
        np.copyto(x, self._pessimistic, where=np.isnan(x))
        np.maximum(x, self._lower, out=x)
        return np.minimum(x, self._upper, out=x), shape

    def rule_strengths(self, x):
        """
        Return the firing strength of every rule.

        Parameters
        ----------
        x : ndarray, shape (3, N)
            Clipped inputs (see :meth:`clip_inputs`).

        Returns
        -------
        ndarray, shape (R', N)
            One row per rule, sorted by consequent term, plus a never-firing 0 row for a term
            no rule concludes: the min (or product, ``and_method``) of its memberships.

        """
        space = self._workspace(x.shape[1])
        membership = self._input_terms(np.take(x, self._input_rows, axis=0, out=space.inputs),
                                       out=space.membership, work=space.input_work)
        # Every combination of one term per input at once (three broadcast rows), then the
        # rules' cells of it.
        combine = np.minimum if self.and_method == 'min' else np.multiply
        acceleration, inertia, deflection = membership[0:3], membership[3:6], membership[6:9]
        grid = space.grid[:27].reshape(3, 3, 3, -1)
        combine(acceleration[:, None, None], inertia[None, :, None], out=grid)
        combine(grid, deflection[None, None, :], out=grid)
        return np.take(space.grid, self._rule_order, axis=0, out=space.rules)

    def firing_strengths(self, x):
        """
        Return the strongest firing of each output term, shape (3, N) (Mamdani aggregation).

        ``x`` (3, N) clipped inputs; for each output term (low, medium, high) the largest
        strength of its rules (:meth:`rule_strengths`).
        """
        return np.maximum.reduceat(self.rule_strengths(x), self._term_starts, axis=0)

    def weighted_average(self, strengths):
        """
        Return the zero-order Takagi-Sugeno score, shape (N,), of rule ``strengths`` (R', N).

        sum_r w_r z_r / sum_r w_r; where no rule fires, the lower end of the output universe.
        """
        total = strengths.sum(axis=0)
        weighted = (strengths * self._row_constants).sum(axis=0)
        fired = total > 0.0
        return np.where(fired, weighted / np.where(fired, total, 1.0), self.centroid.bounds[0])

    def _score(self, x):
        """Return the crisp score of clipped inputs x (3, N) by the design's method."""
        if self.method == 'sugeno':
            return self.weighted_average(self.rule_strengths(x))
        return self.defuzzify(self.firing_strengths(x))

    def defuzzify(self, strengths):
        """
        Return the exact centroid of the aggregated output set, shape (N,).

        ``strengths`` (3, N) are the firing levels of the output terms. Where no rule fires
        (zero area) the score is the lower end of the output universe, the least stable grade:
        an input the rules do not cover never reads as healthy (:class:`ExactCentroid`).
        """
        return self.centroid.defuzzify(strengths, self._workspace(strengths.shape[1]))

    def grade_of(self, score):
        """Return the output term ('low'/'medium'/'high') with the largest membership at score."""
        return self.centroid.grade_of(score)

    def evaluate(self, acceleration, moment_of_inertia, deflection):
        """
        Grade stability for any number of inputs in one vectorised call.

        Parameters
        ----------
        acceleration : array_like
            Link tip acceleration magnitude [m/s^2].
        moment_of_inertia : array_like
            [kg m^2].
        deflection : array_like
            Link tip deflection magnitude [m].
            The three broadcast together; any values are accepted (see :meth:`clip_inputs`).

        Returns
        -------
        StabilityResult
            ``score``, ``grade`` and ``index``, each of the broadcast shape.

        """
        score, grade = self.score_and_grade(acceleration, moment_of_inertia, deflection)
        return StabilityResult(score=score, grade=grade,
                               index=stability_index(acceleration, moment_of_inertia,
                                                     deflection))

    def score_and_grade(self, acceleration, moment_of_inertia, deflection):
        """
        Return the ``score`` and ``grade`` of :meth:`evaluate`, without the index.

        For a caller whose index is of other inputs (the monitor's, unscaled).
        """
        x, shape = self.clip_inputs(acceleration, moment_of_inertia, deflection)
        # Blocks of inferences whose working set stays in cache (the centroid's samples are
        # about 80 values per inference): a big batch is as fast per inference as a mid one.
        if x.shape[1] <= BLOCK:
            score = self._score(x).reshape(shape)
        else:
            score = np.concatenate([self._score(x[:, i:i + BLOCK])
                                    for i in range(0, x.shape[1], BLOCK)]).reshape(shape)
        return score, self.grade_of(score)
