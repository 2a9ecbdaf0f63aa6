"""
The exact centroid of a Mamdani output set, and the grade of a score.

The aggregated output set max_k min(w_k, mu_k(x)) of min implication and max aggregation is
piecewise linear, so its area and first moment are exact sums over the segments between the
points where it can bend: :class:`ExactCentroid` precomputes the fixed ones (universe ends,
breakpoints, crossings of edges of different terms) once per design and adds, per inference,
where each edge reaches its term's firing level. scikit-fuzzy samples the universe instead (the
reference in the tests). No rclpy import here.
"""

import numpy as np

from .design import TERMS
from .trapezoids import Trapezoids

#: Two-point Gauss-Legendre nodes on a segment [0, 1], as fractions of its length.
_GAUSS_POINTS = (0.5 + np.array([-0.5, 0.5]) / np.sqrt(3.0))[:, None, None]
_TINY = 1e-300


class ExactCentroid:
    """
    Centroid defuzzification of one output variable's terms, and grading of its scores.

    Parameters
    ----------
    output : crb_stability.fuzzy.design.FuzzyVariable
        The output variable (stability).

    Attributes
    ----------
    bounds : tuple of 2 float
        The output universe.
    fixed_points : ndarray, shape (F, 1)
        Where the aggregated set can bend whatever the firing levels.
    edge_starts, edge_runs : ndarray, shape (E, 1, 1)
        The sloped edges as x = start + level * run.

    """

    def __init__(self, output):
        self.output_terms = Trapezoids(output.trapezoids(), [output.universe] * len(TERMS))
        self.bounds = tuple(float(v) for v in output.universe)
        self._prepare_centroid(output.trapezoids())
        self._prepare_grades()

    def _prepare_centroid(self, trapezoids):
        """
        Precompute where the aggregated output set can bend.

        The aggregated set max_k min(w_k, mu_k(x)) is piecewise linear. It can bend only at
        the universe ends and breakpoints, where two edges of different terms cross (both
        fixed), and where an edge reaches a firing level w_j (moves with w). Between
        consecutive such points it is linear, so its area and first moment are exact sums.
        """
        lower, upper = self.bounds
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
        self.fixed_points = np.clip(np.unique(fixed), lower, upper)[:, None]      # (F, 1)
        sloped = runs != 0.0
        # a <= b <= c <= d: the edges leave the universe exactly when a or d does.
        self._edges_leave_universe = bool(np.any(starts < lower) or np.any(starts > upper))
        self.edge_starts = starts[sloped][:, None, None]                          # (E, 1, 1)
        self.edge_runs = runs[sloped][:, None, None]

    def _prepare_grades(self):
        """
        Tabulate which output term is strongest where.

        The memberships are piecewise linear: which is largest can change only at the fixed
        points of the centroid (breakpoints, edge crossings, universe ends). So the term of the
        largest membership (ties to the lower term) is that at each fixed point, and between
        two, that at their middle.
        """
        points = self.fixed_points[:, 0]
        middles = 0.5 * (points[1:] + points[:-1])
        # For a score s, (points < s).sum() + (points <= s).sum() is 2k + 1 at s = points[k]
        # and 2k + 2 strictly between points[k] and points[k + 1]: one code per place.
        at = np.argmax(self.output_terms(points[None, :]), axis=0)
        between = np.argmax(self.output_terms(middles[None, :]), axis=0)
        table = np.zeros(2 * points.size + 1, dtype=np.intp)
        table[1::2] = at
        table[2:-1:2] = between
        table[0], table[-1] = at[0], at[-1]         # outside the universe: its nearest end
        self._grade_points = points
        self._grade_table = np.asarray(TERMS)[table]

    def defuzzify(self, strengths, space):
        """
        Return the exact centroid of the aggregated output set, shape (N,).

        ``strengths`` (3, N) are the firing levels of the output terms. Where no rule fires
        (zero area) the score is the lower end of the output universe, the least stable grade:
        an input the rules do not cover never reads as healthy.
        """
        n = strengths.shape[1]
        lower, upper = self.bounds
        points = space.points
        fixed = self.fixed_points.shape[0]
        points[:fixed] = self.fixed_points                 # the sort below moved them
        moving = points[fixed:].reshape(self.edge_starts.shape[0], strengths.shape[0], n)
        np.multiply(strengths, self.edge_runs, out=moving)
        moving += self.edge_starts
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
        clipped = self.output_terms(samples, out=space.terms, work=space.term_work,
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
