"""
Validation of fuzzy designs against each other and against the paper's claims (no rclpy).

- :func:`table6_matches`: how many of Table 6's 27 rows a design grades as the paper does.
- :func:`compare`: two designs (e.g. Mamdani and Takagi-Sugeno) on a dense grid over the
  universes: the grade agreement rate, the largest score difference and where it occurs.
- :func:`reversals`: the paper claims stability rises with acceleration and falls with moment
  of inertia and deflection; on the grid, the largest step of each input against that claim.
"""

from typing import NamedTuple

import numpy as np

from .design import INPUTS
from .table6 import TABLE6

#: Direction of the paper's claim per input: +1 stability rises with it, -1 falls.
CLAIMED_DIRECTION = {'acceleration': 1, 'moment_of_inertia': -1, 'deflection': -1}


def universe_grid(classifier, points):
    """
    Return the inputs of a regular grid over the classifier's three universes.

    Returns (axes, mesh): ``axes`` the three 1-D sample arrays (``points`` each, ends
    included), ``mesh`` the three arrays of shape (points, points, points), ``ij`` indexed
    (axis 0 acceleration, 1 moment of inertia, 2 deflection).
    """
    axes = [np.linspace(*variable.universe, points) for variable in classifier.inputs]
    return axes, np.meshgrid(*axes, indexing='ij')


def table6_matches(classifier):
    """Return how many Table 6 rows ``classifier`` gives the paper's state (of 27)."""
    inputs = [np.array([getattr(row, name) for row in TABLE6]) for name in INPUTS]
    grades = classifier.evaluate(*inputs).grade
    return int(sum(grade == row.state for grade, row in zip(grades.tolist(), TABLE6)))


class Comparison(NamedTuple):
    """Two designs on one grid (see :func:`compare`)."""

    points: int                 #: samples per universe
    agreement: float            #: share of grid points with the same grade, in [0, 1]
    largest_difference: float   #: max |score_a - score_b|
    where: tuple                #: (acceleration, moment_of_inertia, deflection) of that maximum
    mean_difference: float      #: mean |score_a - score_b|


def compare(first, second, points=40):
    """
    Compare two designs on a ``points``^3 grid over the first's universes.

    Returns
    -------
    Comparison

    """
    _, mesh = universe_grid(first, points)
    a, b = first.evaluate(*mesh), second.evaluate(*mesh)
    difference = np.abs(a.score - b.score)
    k = np.unravel_index(np.argmax(difference), difference.shape)
    return Comparison(points=points, agreement=float(np.mean(a.grade == b.grade)),
                      largest_difference=float(difference[k]),
                      where=tuple(float(m[k]) for m in mesh),
                      mean_difference=float(difference.mean()))


class Reversal(NamedTuple):
    """The largest step against the claimed direction of one input (see :func:`reversals`)."""

    size: float     #: largest score change against the claim between grid neighbours (>= 0)
    where: tuple    #: (acceleration, moment_of_inertia, deflection) where it starts; None: none


def reversals(classifier, points=61):
    """
    Return, per input, the largest reversal of the claimed monotonicity on a ``points``^3 grid.

    For each input the score change between neighbouring grid points along that input, signed
    so that the claim (:data:`CLAIMED_DIRECTION`) makes it >= 0; a reversal is a negative
    change. Returns ``{input: Reversal}`` (size 0 where the design honours the claim).
    """
    axes, mesh = universe_grid(classifier, points)
    score = classifier.evaluate(*mesh).score
    out = {}
    for axis, name in enumerate(INPUTS):
        against = -CLAIMED_DIRECTION[name] * np.diff(score, axis=axis)
        k = np.unravel_index(np.argmax(against), against.shape)
        size = float(against[k])
        out[name] = (Reversal(size, tuple(float(axes[i][k[i]]) for i in range(len(INPUTS))))
                     if size > 0.0 else Reversal(0.0, None))
    return out
