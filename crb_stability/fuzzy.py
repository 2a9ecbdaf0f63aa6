"""
Mamdani fuzzy stability inference of Mustary et al. (2023), section 4 and Table 6.

Three inputs, each with the terms low / medium / high: link tip acceleration [m/s^2], moment of
inertia [kg m^2] and deflection [m]. One output, stability in [0, 1], with the same three terms.
Rules combine one term of each input with ``and`` = min; a rule's consequent is clipped at its
firing strength (min implication), consequents are aggregated with max, and the crisp score is
the centroid of the aggregated set - as in scikit-fuzzy's ``ControlSystemSimulation``, but
computed exactly (the set is piecewise linear; see :meth:`StabilityClassifier.defuzzify`)
instead of on a sampled universe, and vectorised over any number of inferences in one call.
scikit-fuzzy interpolates linearly between its universe samples (and the points where a term
meets its cut level), so it cuts the corners where two clipped terms cross; its score converges
to this one as its universe is refined, the difference shrinking with the square of the sample
spacing (about 3e-5 at 201 samples on [0, 1]; see test_fuzzy.py).

The default design (:meth:`StabilityClassifier.default`, the ``fuzzy:`` section of the packaged
``config/crb15000.yaml``) has Table 6's 27 rows as its rules and places each term's peak on the
value Table 6 uses for it (low/medium/high acceleration 0.16424/686/1472 m/s^2, moment of inertia
0.0061/27/57.5 kg m^2, deflection 0.00139/0.025/0.0492 m), with shoulders to the universe ends.
At a Table 6 input exactly one term of each input has membership 1 and the others 0, so exactly
Table 6's own rule fires, fully, and the score is the centroid of its consequent: every row gets
its stability state. No rclpy import here.
"""

from dataclasses import dataclass
import math
from typing import NamedTuple

import numpy as np

from .params import ParameterError, ParamSpec, read_params_file

TERMS = ('low', 'medium', 'high')
INPUTS = ('acceleration', 'moment_of_inertia', 'deflection')
OUTPUT = 'stability'
#: Where a NaN input is put: at the universe end that is least stable (Table 6: stability
#: rises with acceleration and falls with moment of inertia and deflection).
PESSIMISTIC_END = {'acceleration': 0, 'moment_of_inertia': 1, 'deflection': 1}

#: Parameter specs of the fuzzy design; the values are in the parameters file (``fuzzy:``).
FUZZY_SPECS = tuple(
    [ParamSpec(f'fuzzy.{name}.universe', 'float_array', '', f'Universe [lower, upper] of {name}.')
     for name in INPUTS + (OUTPUT,)]
    + [ParamSpec(f'fuzzy.{name}.{term}', 'float_array', '',
                 f'Membership function of {name} {term}: 3 (triangle) or 4 (trapezoid) '
                 'breakpoints.') for name in INPUTS + (OUTPUT,) for term in TERMS]
    + [ParamSpec('fuzzy.rules', 'string_array', '', 'Rules "<acceleration> <moment_of_inertia> '
                 '<deflection> -> <stability>", e.g. "low low high -> low".')])

METHODS = ('mamdani', 'sugeno')
AND_METHODS = ('min', 'product')
#: How the design is inferred, and where it may come from instead of the parameters above.
FUZZY_METHOD_SPECS = (
    ParamSpec('fuzzy.method', 'string', '', "mamdani: the paper's min implication, max "
              'aggregation and centroid; sugeno: zero-order Takagi-Sugeno, the same rules with '
              'constant consequents (fuzzy.sugeno.<term>) and the weighted average.',
              choices=METHODS),
    ParamSpec('fuzzy.and_method', 'string', '', 'How a rule combines its three antecedents: '
              "min (the paper's MATLAB design) or product.", choices=AND_METHODS),
) + tuple(
    ParamSpec(f'fuzzy.sugeno.{term}', 'float', '', f'Takagi-Sugeno consequent of the {term} '
              'stability term; unset: the centroid of its Mamdani output term.', required=False)
    for term in TERMS) + (
    ParamSpec('fuzzy.fis_file', 'string', '', 'A MATLAB Fuzzy Logic Toolbox .fis file whose '
              'design replaces every other fuzzy.* parameter but the joint scales; empty: '
              'none.'),
)


#: Two-point Gauss-Legendre nodes on a segment [0, 1], as fractions of its length.
_GAUSS_POINTS = (0.5 + np.array([-0.5, 0.5]) / np.sqrt(3.0))[:, None, None]
_TINY = 1e-300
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


@dataclass(frozen=True)
class FuzzyVariable:
    """
    A fuzzy variable with the terms low / medium / high.

    ``universe`` is ``(lower, upper)``; ``breakpoints[term]`` are 3 (triangle) or 4 (trapezoid)
    non-decreasing abscissae, in the variable's unit.
    """

    name: str
    universe: tuple
    breakpoints: dict

    def __post_init__(self):
        """Check the universe and the membership functions."""
        universe = np.asarray(self.universe, dtype=float)
        if universe.shape != (2,) or not np.isfinite(universe).all() or universe[0] >= universe[1]:
            raise ParameterError(f'fuzzy.{self.name}.universe',
                                 f'got {list(self.universe)}; expected [lower, upper] with '
                                 'finite lower < upper')
        if set(self.breakpoints) != set(TERMS):
            raise ParameterError(f'fuzzy.{self.name}', f'terms {sorted(self.breakpoints)}; '
                                 f'expected exactly {", ".join(TERMS)}')
        for term, points in self.breakpoints.items():
            points = np.asarray(points, dtype=float)
            if (points.ndim != 1 or points.size not in (3, 4) or not np.isfinite(points).all()
                    or np.any(np.diff(points) < 0) or points[0] == points[-1]):
                raise ParameterError(
                    f'fuzzy.{self.name}.{term}', f'got {points.tolist()}; expected 3 '
                    '(triangle) or 4 (trapezoid) finite, non-decreasing values, not all equal')

    def trapezoids(self):
        """Return the breakpoints as trapezoids ``[a, b, c, d]``, shape (3, 4), term order."""
        out = []
        for term in TERMS:
            points = list(self.breakpoints[term])
            out.append(points[:2] + points[1:] if len(points) == 3 else points)
        return np.array(out, dtype=float)


class _Trapezoids:
    """
    k trapezoidal membership functions with precomputed edge lines.

    Called on x of shape (k, M) or (1, M), returns the memberships, shape (k, M): terms on the
    first axis, samples on the last, so every operation runs along a long contiguous axis.
    ``[a, b, c, d]`` with ``a == b`` (``c == d``) is a vertical left (right) edge: membership 1
    from ``b`` on (up to ``c``), as scikit-fuzzy's trimf/trapmf. ``domain`` (k, 2) is the range
    the inputs are known to lie in (the universe, after clipping): a vertical edge at the end of
    its domain then needs no support mask.
    """

    def __init__(self, trapezoids, domain):
        a, b, c, d = np.asarray(trapezoids, dtype=float).T
        rising, falling = b > a, d > c
        # Edge lines: rising x * rise + rise_offset, falling x * fall + fall_offset; a vertical
        # edge is the constant 1, cut off by the support mask [a, d].
        rise = np.where(rising, 1.0 / np.where(rising, b - a, 1.0), 0.0)
        fall = np.where(falling, -1.0 / np.where(falling, d - c, 1.0), 0.0)
        column = (lambda v: np.asarray(v, dtype=float)[:, None])
        self.a, self.d = column(a), column(d)
        self.rise, self.rise_offset = column(rise), column(np.where(rising, -a * rise, 1.0))
        self.fall, self.fall_offset = column(fall), column(np.where(falling, -d * fall, 1.0))
        lower, upper = np.asarray(domain, dtype=float).T
        self.needs_mask = bool(np.any((~rising & (a > lower)) | (~falling & (d < upper))))
        self._by_ndim = {}

    def __call__(self, x, out=None, work=None, clip=True):
        """
        Return the memberships at x (k, M), or at x of any shape for each term (k, *x.shape).

        ``out`` and ``work`` are optional arrays of the result's shape to compute in;
        ``clip=False`` leaves values below 0 and above 1 (the caller clips).
        """
        if x.ndim > 1 and x.shape[0] != self.rise.shape[0] and x.shape[0] != 1:
            rise, rise_offset, fall, fall_offset, a, d = self._shaped(x.ndim)
        else:
            rise, rise_offset, fall, fall_offset, a, d = (
                self.rise, self.rise_offset, self.fall, self.fall_offset, self.a, self.d)
        m = np.multiply(x, rise, out=out)
        m += rise_offset
        w = np.multiply(x, fall, out=work)
        w += fall_offset
        np.minimum(m, w, out=m)
        if clip:
            np.minimum(m, 1.0, out=m)
            np.maximum(m, 0.0, out=m)
        if self.needs_mask:
            m *= (x >= a) & (x <= d)
        return m

    def _shaped(self, ndim):
        """Return the coefficients shaped (k, 1, ..., 1) to broadcast over x of ``ndim``."""
        shaped = self._by_ndim.get(ndim)
        if shaped is None:
            shape = (self.rise.shape[0],) + (1,) * ndim
            shaped = self._by_ndim[ndim] = tuple(v.reshape(shape) for v in (
                self.rise, self.rise_offset, self.fall, self.fall_offset, self.a, self.d))
        return shaped


def parse_rule(text):
    """
    Parse ``'low medium high -> low'`` into ``((0, 1, 2), 0)`` (term indices).

    The three antecedent terms are those of acceleration, moment of inertia and deflection, in
    that order; the consequent is the stability term.
    """
    if not isinstance(text, str) or text.count('->') != 1:
        raise ParameterError('fuzzy.rules', f'rule {text!r}: expected "<acceleration> '
                             '<moment_of_inertia> <deflection> -> <stability>", e.g. '
                             '"low low high -> low"')
    left, right = (part.split() for part in text.split('->'))
    if len(left) != len(INPUTS) or len(right) != 1:
        raise ParameterError('fuzzy.rules', f'rule {text!r}: expected {len(INPUTS)} terms '
                             'before "->" and 1 after')
    unknown = [t for t in left + right if t not in TERMS]
    if unknown:
        raise ParameterError('fuzzy.rules', f'rule {text!r}: unknown term(s) {unknown}; '
                             f'terms are {", ".join(TERMS)}')
    return tuple(TERMS.index(t) for t in left), TERMS.index(right[0])


class _Workspace:
    """Arrays for n inferences, reused from call to call (the work is the same)."""

    def __init__(self, classifier, n):
        terms = len(INPUTS) * len(TERMS)
        self.inputs = np.empty((terms, n))
        self.input_work = np.empty((terms, n))
        self.membership = np.empty((terms, n))
        self.grid = np.zeros((28, n))                          # row 27: the sentinel, 0
        self.rules = np.empty((classifier._rule_order.size, n))
        fixed = classifier._fixed_points.shape[0]
        self.points = np.empty((fixed + classifier._edge_starts.shape[0] * len(TERMS), n))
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
        if method not in METHODS:
            raise ParameterError('fuzzy.method', f'got {method!r}; expected one of '
                                 f'{", ".join(METHODS)}')
        if and_method not in AND_METHODS:
            raise ParameterError('fuzzy.and_method', f'got {and_method!r}; expected one of '
                                 f'{", ".join(AND_METHODS)}')
        self.method, self.and_method = method, and_method
        self.inputs = tuple(inputs)
        self.output = output
        if [v.name for v in self.inputs] != list(INPUTS):
            raise ValueError(f'inputs must be {INPUTS}')
        rules = list(rules)
        if not rules:
            raise ParameterError('fuzzy.rules', 'empty; expected at least one rule')
        parsed = [parse_rule(rule) for rule in rules]
        seen = {}
        for text, (antecedent, _) in zip(rules, parsed):
            if antecedent in seen:
                raise ParameterError('fuzzy.rules', f'rules {seen[antecedent]!r} and {text!r} '
                                     'have the same antecedent')
            seen[antecedent] = text
        self.rules = tuple(rules)
        bounds = np.array([v.universe for v in self.inputs], dtype=float)         # (3, 2)
        self._lower, self._upper = bounds[:, :1], bounds[:, 1:]                   # (3, 1)
        self._pessimistic = np.array([[bounds[i, PESSIMISTIC_END[name]]]
                                      for i, name in enumerate(INPUTS)])
        # All 9 input terms at once: input i, term t is row 3 i + t. Rules are sorted by
        # consequent, so that one maximum.reduceat gives every output term its strongest rule
        # (aggregation by max only needs that: max_r min(w_r, mu) = min(max_r w_r, mu)); a
        # term no rule concludes gets a never-firing sentinel rule (row 9, membership 0).
        self._input_terms = _Trapezoids(np.concatenate([v.trapezoids() for v in self.inputs]),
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
        self._output_terms = _Trapezoids(output.trapezoids(), [output.universe] * len(TERMS))
        self._output_bounds = tuple(float(v) for v in output.universe)
        self._prepare_centroid(output.trapezoids())
        self._prepare_grades()
        self._input_rows = np.repeat(np.arange(len(INPUTS)), len(TERMS))
        self._workspaces = {}
        if sugeno_constants is None:
            sugeno_constants = [term_centroid(points) for points in output.trapezoids()]
        constants = np.asarray(sugeno_constants, dtype=float)
        for term, value in zip(TERMS, np.atleast_1d(constants).tolist()):
            if not math.isfinite(value):
                raise ParameterError(f'fuzzy.sugeno.{term}', f'got {value!r}; expected a finite '
                                     'number')
        if constants.shape != (len(TERMS),):
            raise ParameterError('fuzzy.sugeno', f'got {constants.tolist()}; expected one '
                                 'constant per stability term (low, medium, high)')
        self.sugeno_constants = tuple(constants.tolist())
        # The constant of each row of the rule strengths (sentinel rows never fire).
        consequent_of_row = np.repeat(np.arange(len(TERMS)),
                                      np.diff(np.append(self._term_starts, len(columns))))
        self._row_constants = constants[consequent_of_row][:, None]

    def _prepare_centroid(self, trapezoids):
        """
        Precompute where the aggregated output set can bend.

        The aggregated set max_k min(w_k, mu_k(x)) is piecewise linear. It can bend only at
        the universe ends and breakpoints, where two edges of different terms cross (both
        fixed), and where an edge reaches a firing level w_j (moves with w). Between
        consecutive such points it is linear, so its area and first moment are exact sums.
        """
        lower, upper = self._output_bounds
        a, b, c, d = trapezoids.T
        fixed = [lower, upper, *a, *b, *c, *d]
        # Edges as x = start + level * run: rising from (a, 0) to (b, 1), falling (d, 0)-(c, 1).
        starts = np.concatenate([a, d])
        runs = np.concatenate([b - a, c - d])
        term_of_edge = np.concatenate([np.arange(len(a))] * 2)
        for i in range(starts.size):
            for j in range(i + 1, starts.size):
                if term_of_edge[i] != term_of_edge[j] and runs[i] != runs[j]:
                    level = (starts[j] - starts[i]) / (runs[i] - runs[j])
                    if 0.0 < level < 1.0:
                        fixed.append(starts[i] + level * runs[i])
        self._fixed_points = np.clip(np.unique(fixed), lower, upper)[:, None]      # (F, 1)
        sloped = runs != 0.0
        # a <= b <= c <= d: the edges leave the universe exactly when a or d does.
        self._edges_leave_universe = bool(np.any(starts < lower) or np.any(starts > upper))
        self._edge_starts = starts[sloped][:, None, None]                          # (E, 1, 1)
        self._edge_runs = runs[sloped][:, None, None]

    def _prepare_grades(self):
        """
        Tabulate which output term is strongest where.

        The memberships are piecewise linear: which is largest can change only at the fixed
        points of the centroid (breakpoints, edge crossings, universe ends). So the term of the
        largest membership (ties to the lower term) is that at each fixed point, and between
        two, that at their middle.
        """
        points = self._fixed_points[:, 0]
        middles = 0.5 * (points[1:] + points[:-1])
        # For a score s, (points < s).sum() + (points <= s).sum() is 2k + 1 at s = points[k]
        # and 2k + 2 strictly between points[k] and points[k + 1]: one code per place.
        at = np.argmax(self._output_terms(points[None, :]), axis=0)
        between = np.argmax(self._output_terms(middles[None, :]), axis=0)
        table = np.zeros(2 * points.size + 1, dtype=np.intp)
        table[1::2] = at
        table[2:-1:2] = between
        table[0], table[-1] = at[0], at[-1]         # outside the universe: its nearest end
        self._grade_points = points
        self._grade_table = np.asarray(TERMS)[table]

    def _workspace(self, n):
        """Return preallocated arrays for n inferences (kept for a few sizes)."""
        space = self._workspaces.get(n)
        if space is None:
            if len(self._workspaces) >= 8:
                self._workspaces.clear()
            space = self._workspaces[n] = _Workspace(self, n)
        return space

    @classmethod
    def default(cls, method='mamdani', and_method='min'):
        """
        Return the paper's design, as shipped in the packaged parameters file (module doc).

        ``method`` and ``and_method`` as in the class; the default is the paper's Mamdani-min.
        """
        values = read_params_file(None)
        values.update({'fuzzy.method': method, 'fuzzy.and_method': and_method})
        return cls.from_params(values)

    def design_values(self):
        """Return this design as ``fuzzy.*`` parameter values (what :meth:`from_params` takes)."""
        values = {'fuzzy.method': self.method, 'fuzzy.and_method': self.and_method,
                  'fuzzy.rules': list(self.rules)}
        for variable in self.inputs + (self.output,):
            values[f'fuzzy.{variable.name}.universe'] = [float(v) for v in variable.universe]
            for term in TERMS:
                values[f'fuzzy.{variable.name}.{term}'] = [float(v) for v in
                                                           variable.breakpoints[term]]
        for term, value in zip(TERMS, self.sugeno_constants):
            values[f'fuzzy.sugeno.{term}'] = value
        return values

    @classmethod
    def from_params(cls, values):
        """
        Build a classifier from parameter values named as in the ROS parameters file.

        Parameters
        ----------
        values : mapping
            ``fuzzy.<variable>.universe`` ([lower, upper]), ``fuzzy.<variable>.<term>``
            (breakpoints) and ``fuzzy.rules`` (list of rule strings); ``<variable>`` is
            acceleration, moment_of_inertia, deflection or stability. Other names are ignored.

            ``fuzzy.method``, ``fuzzy.and_method`` (default mamdani, min), ``fuzzy.sugeno.<term>``
            (default: the output terms' centroids); a non-empty ``fuzzy.fis_file`` replaces all
            of these by the design in that MATLAB .fis file (:mod:`crb_stability.fis`).

        Raises
        ------
        ParameterError
            Naming the bad parameter: unknown term, wrong number of terms, empty or inverted
            universe, malformed membership function, unknown method; or the .fis file and what
            in it is not supported.

        """
        fis_file = values.get('fuzzy.fis_file') or ''
        if fis_file:
            from .fis import read_fis          # fis builds classifiers: imported when needed
            # A Sugeno file has only constants: the output terms here keep grading its score.
            terms = {t: values.get(f'fuzzy.{OUTPUT}.{t}') for t in TERMS}
            return read_fis(fis_file, None if None in terms.values() else terms)
        for spec in FUZZY_SPECS:
            if spec.name not in values:
                raise ParameterError(spec.name, f'missing; expected {spec.expected()}')
        variables = []
        for name in INPUTS + (OUTPUT,):
            universe = tuple(_floats(values, f'fuzzy.{name}.universe'))
            breakpoints = {t: tuple(_floats(values, f'fuzzy.{name}.{t}')) for t in TERMS}
            variables.append(FuzzyVariable(name, universe, breakpoints))
        rules = values['fuzzy.rules']
        if isinstance(rules, str) or not hasattr(rules, '__iter__'):
            raise ParameterError('fuzzy.rules', f'got {rules!r}; expected a list of strings')
        constants = [values.get(f'fuzzy.sugeno.{term}') for term in TERMS]
        if all(value is None for value in constants):
            constants = None
        elif any(value is None for value in constants):
            term = TERMS[constants.index(None)]
            raise ParameterError(f'fuzzy.sugeno.{term}', 'missing; set all three '
                                 'fuzzy.sugeno.<term> constants or none')
        return cls(variables[:3], variables[3], list(rules),
                   method=values.get('fuzzy.method') or 'mamdani',
                   and_method=values.get('fuzzy.and_method') or 'min',
                   sugeno_constants=constants)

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
        return np.where(fired, weighted / np.where(fired, total, 1.0), self._output_bounds[0])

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
        an input the rules do not cover never reads as healthy.
        """
        n = strengths.shape[1]
        space = self._workspace(n)
        lower, upper = self._output_bounds
        points = space.points
        fixed = self._fixed_points.shape[0]
        points[:fixed] = self._fixed_points                 # the sort below moved them
        moving = points[fixed:].reshape(self._edge_starts.shape[0], strengths.shape[0], n)
        np.multiply(strengths, self._edge_runs, out=moving)
        moving += self._edge_starts
        if self._edges_leave_universe:
            np.minimum(np.maximum(moving, lower, out=moving), upper, out=moving)
        points.sort(axis=0)
        length, samples = space.length, space.samples              # (S, N), (2, S, N)
        np.subtract(points[1:], points[:-1], out=length)
        # The set is linear inside each segment (it may jump at a vertical edge, on a segment
        # end), so two-point Gauss-Legendre quadrature (exact to degree 3) gives its area and
        # first moment exactly, from samples strictly inside the segments. Both are twice the
        # true ones (segment lengths instead of half lengths): the factor cancels.
        np.multiply(length, _GAUSS_POINTS, out=samples)
        samples += points[:-1]
        # Each term clipped at its strength (<= 1, so no clip at 1 is needed), then the
        # largest; below 0 (outside every support) is 0.
        clipped = self._output_terms(samples, out=space.terms, work=space.term_work,
                                     clip=False)
        np.minimum(clipped, strengths[:, None, None, :], out=clipped)
        aggregated = clipped.max(axis=0)
        np.maximum(aggregated, 0.0, out=aggregated)
        aggregated *= length
        area = aggregated.sum(axis=(0, 1))
        aggregated *= samples
        moment = aggregated.sum(axis=(0, 1))
        # Where no rule fires (zero area, zero moment) the score is the lower end: with the
        # area floored at a tiny positive value the quotient is then 0, measured from there.
        if lower != 0.0:
            moment -= lower * area
        np.maximum(area, _TINY, out=area)
        score = np.divide(moment, area, out=moment)
        if lower != 0.0:
            score += lower
        return score

    def grade_of(self, score):
        """Return the output term ('low'/'medium'/'high') with the largest membership at score."""
        score = np.asarray(score, dtype=float)
        points = self._grade_points
        code = np.searchsorted(points, score, side='left')
        code += np.searchsorted(points, score, side='right')
        return self._grade_table[code]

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
        x, shape = self.clip_inputs(acceleration, moment_of_inertia, deflection)
        # Blocks of inferences whose working set stays in cache (the centroid's samples are
        # about 80 values per inference): a big batch is as fast per inference as a mid one.
        if x.shape[1] <= BLOCK:
            score = self._score(x).reshape(shape)
        else:
            score = np.concatenate([self._score(x[:, i:i + BLOCK])
                                    for i in range(0, x.shape[1], BLOCK)]).reshape(shape)
        return StabilityResult(score=score, grade=self.grade_of(score),
                               index=stability_index(acceleration, moment_of_inertia,
                                                     deflection))


def term_centroid(trapezoid):
    """Return the centroid of the trapezoid ``[a, b, c, d]`` (a triangle when b == c)."""
    a, b, c, d = (float(v) for v in trapezoid)
    # Split into the rising triangle, the plateau and the falling triangle.
    parts = ((0.5 * (b - a), (a + 2.0 * b) / 3.0), (c - b, 0.5 * (b + c)),
             (0.5 * (d - c), (2.0 * c + d) / 3.0))
    area = sum(w for w, _ in parts)
    return sum(w * x for w, x in parts) / area


def _floats(values, name):
    value = values[name]
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(name, f'got {value!r}; expected a list of numbers') from None
    if array.ndim != 1:
        raise ParameterError(name, f'got {value!r}; expected a list of numbers')
    return array.tolist()
