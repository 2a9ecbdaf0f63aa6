"""The timeline figure: per joint the score on the grade bands, the kinematics beneath."""

import numpy as np

from .report import TIME_BASE, TIMELINE_BINS
from ..targets import save_figure


def timeline_figure(report):
    """
    Return the timeline (a matplotlib Figure, no pyplot state): per joint two rows.

    Per time bin of the report: above, the lowest score (line) to the highest (band) on the
    grade bands, grey where a joint was STALE; beneath, the highest acceleration (red, left axis)
    and deflection (green, right axis). Axes: the 2 n rows in joint order, then the n twins.
    """
    from matplotlib.figure import Figure
    from matplotlib.ticker import FuncFormatter

    # Every tick carries its own exponent: no offset text floating between the rows.
    ticks = FuncFormatter(lambda value, _: f'{value:.3g}')

    n = len(report.names)
    bins = report.bins
    width = (report.end - report.start) / TIMELINE_BINS * 1e-9         # of a bin [s]
    t = (np.arange(TIMELINE_BINS) + 0.5) * width
    figure = Figure(figsize=(10, 2.3 * n + 0.6))
    axes = figure.subplots(2 * n, 1, sharex=True, gridspec_kw={'height_ratios': [2, 1] * n},
                           squeeze=False)[:, 0]
    for j, name in enumerate(report.names):
        score_axes, kin_axes = axes[2 * j], axes[2 * j + 1]
        # Bins that hold an assessment; NaN where only stale ones: lines break there.
        stale = bins['stale'][:, j]
        held = stale | ~np.isnan(bins['score_min'][:, j])
        x = t[held]
        low_score, high_score = bins['score_min'][held, j], bins['score_max'][held, j]
        for low, high, colour in ((0.0, 0.25, '#f4c7c3'), (0.25, 0.75, '#fce8b2'),
                                  (0.75, 1.0, '#b7e1cd')):
            score_axes.axhspan(low, high, color=colour, lw=0)
        score_axes.fill_between(x, low_score, high_score, color='#1a73e8', alpha=0.35, lw=0)
        score_axes.plot(x, low_score, color='#1a73e8', lw=0.9)
        if stale.any():
            # One grey bar per run of STALE bins, whole bins wide: a lone stale bin shows too.
            edges = np.flatnonzero(np.diff(np.concatenate([[0], stale.astype(np.int8), [0]])))
            first, after = edges[::2], edges[1::2]               # bins [first, after)
            score_axes.broken_barh(np.column_stack([first, after - first]) * width, (0, 1),
                                   color='0.35', alpha=0.4, lw=0)
        score_axes.set_ylim(0, 1)
        score_axes.set_ylabel(f'{name}\nscore', fontsize=8)
        for y, term in ((0.04, 'low'), (0.44, 'medium'), (0.80, 'high')):
            score_axes.text(0.005, y, term, transform=score_axes.transAxes, fontsize=6)
        kin_axes.plot(x, bins['acceleration'][held, j], color='#d93025', lw=0.8)
        kin_axes.set_ylabel('acc.\n[m/s²]', fontsize=7, color='#d93025')
        twin = kin_axes.twinx()
        twin.plot(x, bins['deflection'][held, j], color='#188038', lw=0.8)
        twin.set_ylabel('defl.\n[m]', fontsize=7, color='#188038')
        for ax in (score_axes, kin_axes, twin):
            ax.tick_params(labelsize=7)
        for ax in (kin_axes, twin):
            ax.yaxis.set_major_formatter(ticks)
    axes[-1].set_xlabel(f'time [{TIME_BASE}]', fontsize=7)
    figure.suptitle('Stability per joint: score (line: lowest per time bin; band: to the '
                    'highest) on the grade bands, grey = stale;\nacceleration (red) and '
                    'deflection (green) beneath, highest per bin', fontsize=9)
    figure.tight_layout()
    return figure


def write_timeline(report, out_dir):
    """Write timeline.png (:func:`timeline_figure`); return its path."""
    path = out_dir / 'timeline.png'
    save_figure(timeline_figure(report), path)
    return path
