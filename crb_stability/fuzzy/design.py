"""
A fuzzy design as data: three input variables, the output, the rules and how they combine.

:class:`FuzzyDesign` is what a design is, wherever it comes from (the ``fuzzy.*`` parameters,
:mod:`~crb_stability.fuzzy.parameters`; a MATLAB .fis file, :mod:`~crb_stability.fuzzy.fis`;
a calibration, :mod:`~crb_stability.fuzzy.calibration`), validated once, with errors naming
the parameter; :class:`~crb_stability.fuzzy.classifier.StabilityClassifier` compiles one into
the vectorised inference. Three inputs, each with the terms low / medium / high: link tip
acceleration [m/s^2], moment of inertia [kg m^2] and deflection [m]; one output, stability, with
the same three terms. No rclpy import here.
"""

from dataclasses import dataclass
import math

import numpy as np

from ..errors import excerpt, ParameterError
from ..params.spec import MAGNITUDE_HIGH

TERMS = ('low', 'medium', 'high')
INPUTS = ('acceleration', 'moment_of_inertia', 'deflection')
OUTPUT = 'stability'
METHODS = ('mamdani', 'sugeno')
AND_METHODS = ('min', 'product')
#: The largest |bound| of an input's universe [SI units]: any physical magnitude the package
#: takes (a universe of +-1e308 overflowed the centroid).
UNIVERSE_LIMIT = MAGNITUDE_HIGH
#: The output's universe lies in [0, 1]: the score is documented as such, and it is its
#: centroid (or, Sugeno, a weighted mean of constants that lie in it too).
SCORE_RANGE = (0.0, 1.0)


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
        low, high = SCORE_RANGE if self.name == OUTPUT else (-UNIVERSE_LIMIT, UNIVERSE_LIMIT)
        if (universe.shape != (2,) or not np.isfinite(universe).all()
                or universe[0] >= universe[1] or universe[0] < low or universe[1] > high):
            raise ParameterError(f'fuzzy.{self.name}.universe',
                                 f'got {excerpt(list(self.universe))}; expected [lower, upper] '
                                 f'with finite lower < upper, within [{low:g}, {high:g}]')
        if set(self.breakpoints) != set(TERMS):
            raise ParameterError(f'fuzzy.{self.name}', f'terms {sorted(self.breakpoints)}; '
                                 f'expected exactly {", ".join(TERMS)}')
        for term, points in self.breakpoints.items():
            points = np.asarray(points, dtype=float)
            if (points.ndim != 1 or points.size not in (3, 4) or not np.isfinite(points).all()
                    or np.any(np.diff(points) < 0) or points[0] == points[-1]):
                raise ParameterError(
                    f'fuzzy.{self.name}.{term}', f'got {excerpt(points.tolist())}; expected 3 '
                    '(triangle) or 4 (trapezoid) finite, non-decreasing values, not all equal')

    def trapezoids(self):
        """Return the breakpoints as trapezoids ``[a, b, c, d]``, shape (3, 4), term order."""
        out = []
        for term in TERMS:
            points = list(self.breakpoints[term])
            out.append(points[:2] + points[1:] if len(points) == 3 else points)
        return np.array(out, dtype=float)


def parse_rule(text):
    """
    Parse ``'low medium high -> low'`` into ``((0, 1, 2), 0)`` (term indices).

    The three antecedent terms are those of acceleration, moment of inertia and deflection, in
    that order; the consequent is the stability term.
    """
    if not isinstance(text, str) or text.count('->') != 1:
        raise ParameterError('fuzzy.rules', f'rule {excerpt(text)}: expected "<acceleration> '
                             '<moment_of_inertia> <deflection> -> <stability>", e.g. '
                             '"low low high -> low"')
    left, right = (part.split() for part in text.split('->'))
    if len(left) != len(INPUTS) or len(right) != 1:
        raise ParameterError('fuzzy.rules', f'rule {excerpt(text)}: expected {len(INPUTS)} '
                             'terms before "->" and 1 after')
    unknown = [t for t in left + right if t not in TERMS]
    if unknown:
        raise ParameterError('fuzzy.rules', f'rule {excerpt(text)}: unknown term(s) '
                             f'{excerpt(unknown)}; terms are {", ".join(TERMS)}')
    return tuple(TERMS.index(t) for t in left), TERMS.index(right[0])


def term_centroid(trapezoid):
    """Return the centroid of the trapezoid ``[a, b, c, d]`` (a triangle when b == c)."""
    a, b, c, d = (float(v) for v in trapezoid)
    # Split into the rising triangle, the plateau and the falling triangle.
    parts = ((0.5 * (b - a), (a + 2.0 * b) / 3.0), (c - b, 0.5 * (b + c)),
             (0.5 * (d - c), (2.0 * c + d) / 3.0))
    area = sum(w for w, _ in parts)
    return sum(w * x for w, x in parts) / area


@dataclass(frozen=True)
class FuzzyDesign:
    """
    A validated fuzzy design.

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
        consequent term).
    and_method : {'min', 'product'}
        A rule's firing strength w_r: the min or the product of its antecedent memberships.
    sugeno_constants : sequence of 3 float, optional
        z of the low, medium, high output terms (Takagi-Sugeno); default: the centroids of the
        output terms (1/6, 1/2, 5/6 for the default design).

    Raises
    ------
    ParameterError
        Naming the parameter (``fuzzy.method``, ``fuzzy.rules``, ``fuzzy.sugeno.<term>``, ...).
    ValueError
        Inputs that are not acceleration, moment_of_inertia, deflection, in that order.

    """

    inputs: tuple
    output: FuzzyVariable
    rules: tuple
    method: str = 'mamdani'
    and_method: str = 'min'
    sugeno_constants: tuple = None

    def __post_init__(self):
        """Check the design; resolve the default Sugeno constants."""
        if self.method not in METHODS:
            raise ParameterError('fuzzy.method', f'got {excerpt(self.method)}; expected one of '
                                 f'{", ".join(METHODS)}')
        if self.and_method not in AND_METHODS:
            raise ParameterError('fuzzy.and_method', f'got {excerpt(self.and_method)}; '
                                 f'expected one of {", ".join(AND_METHODS)}')
        object.__setattr__(self, 'inputs', tuple(self.inputs))
        if [v.name for v in self.inputs] != list(INPUTS):
            raise ValueError(f'inputs must be {INPUTS}')
        rules = tuple(self.rules)
        if not rules:
            raise ParameterError('fuzzy.rules', 'empty; expected at least one rule')
        seen = {}
        for text, (antecedent, _) in zip(rules, self.parsed_rules(rules)):
            if antecedent in seen:
                raise ParameterError('fuzzy.rules', f'rules {excerpt(seen[antecedent])} and '
                                     f'{excerpt(text)} have the same antecedent')
            seen[antecedent] = text
        object.__setattr__(self, 'rules', rules)
        constants = self.sugeno_constants
        if constants is None:
            constants = [term_centroid(points) for points in self.output.trapezoids()]
        constants = np.asarray(constants, dtype=float)
        for term, value in zip(TERMS, np.atleast_1d(constants).tolist()):
            if not (math.isfinite(value) and SCORE_RANGE[0] <= value <= SCORE_RANGE[1]):
                raise ParameterError(f'fuzzy.sugeno.{term}', f'got {excerpt(value)}; expected a '
                                     'finite number in [0, 1] (a score)')
        if constants.shape != (len(TERMS),):
            raise ParameterError('fuzzy.sugeno', f'got {excerpt(constants.tolist())}; expected '
                                 'one constant per stability term (low, medium, high)')
        object.__setattr__(self, 'sugeno_constants', tuple(constants.tolist()))

    def parsed_rules(self, rules=None):
        """Return the rules as ``(antecedent term indices, consequent term index)`` pairs."""
        return [parse_rule(rule) for rule in (self.rules if rules is None else rules)]

    def values(self):
        """Return the ``fuzzy.*`` parameters of this design, as a params file holds them."""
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
