"""The design report's figures: the Figure 5 surfaces and the poles of every joint."""

import numpy as np

from ..fuzzy import INPUTS, TERM_VALUES
from ..model import analyze_values

#: Figure 5 panels: (file, x input, y input); the third input is held at its Table 6 medium.
SURFACES = (('figure5a.png', 'moment_of_inertia', 'acceleration'),
            ('figure5b.png', 'deflection', 'acceleration'),
            ('figure5c.png', 'deflection', 'moment_of_inertia'))


#: The inputs' units, for axes and titles.
UNITS = {'acceleration': 'm/s$^2$', 'moment_of_inertia': 'kg m$^2$', 'deflection': 'm'}
LABELS = {name: f'{name.replace("_", " ")} [{unit}]' for name, unit in UNITS.items()}


def surface_figure(classifier, x_name, y_name, points=60):
    """
    Return one Figure 5 surface (a matplotlib Figure, no pyplot state).

    The score over inputs ``x_name`` and ``y_name`` across their universes, the third input
    held at its Table 6 medium value (said with its unit in the title).
    """
    from matplotlib.figure import Figure

    universes = {v.name: v.universe for v in classifier.inputs}
    medium = {name: values[1] for name, values in TERM_VALUES.items()}
    x, y = np.meshgrid(np.linspace(*universes[x_name], points),
                       np.linspace(*universes[y_name], points))
    held = next(name for name in INPUTS if name not in (x_name, y_name))
    grid = {x_name: x, y_name: y, held: np.full_like(x, medium[held])}
    score = classifier.evaluate(*(grid[name] for name in INPUTS)).score
    figure = Figure(figsize=(6.4, 4.8))
    axes = figure.add_subplot(projection='3d')
    # One patch per grid cell: the default sampling makes patches of unequal size, whose
    # padding matplotlib 3.11 projects uninitialised ("overflow encountered in dot",
    # matplotlib/matplotlib#32272).
    axes.plot_surface(x, y, score, cmap='viridis', linewidth=0, rstride=1, cstride=1)
    axes.set_xlabel(LABELS[x_name])
    axes.set_ylabel(LABELS[y_name])
    axes.set_zlabel('stability score [0, 1]')
    axes.set_title(f'{held.replace("_", " ")} held at {medium[held]:g} {UNITS[held]} '
                   '(Table 6 medium)', fontsize=10)
    return figure


def write_surfaces(classifier, out_dir, points=60):
    """Write the three Figure 5 surfaces as PNG files into ``out_dir``; return their paths."""
    paths = []
    for filename, x_name, y_name in SURFACES:
        path = out_dir / filename
        surface_figure(classifier, x_name, y_name, points).savefig(path, dpi=100)
        paths.append(path)
    return paths


def write_poles(values, out_dir):
    """Write ``poles.png``: every joint's poles of x_r, both inertia cases; return its path."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    figure, panels = plt.subplots(1, 2, figsize=(10, 4.2))
    for payload, axes in zip((False, True), panels):
        analysis, _ = analyze_values(dict(values, payload_attached=payload))
        for j, name in enumerate(values['joint_names']):
            poles = analysis.poles[j]
            # The real pole is far left of the flexible pair: a symmetric log axis shows both.
            axes.plot(poles.real, poles.imag, 'x', markersize=8, label=name)
        axes.set_xscale('symlog', linthresh=1e-3)
        axes.axvline(0.0, color='grey', linewidth=0.8)
        axes.set_xlabel('Re $\\lambda$ [1/s] (symmetric log)')
        axes.set_ylabel('Im $\\lambda$ [rad/s]')
        axes.set_title('at capacity' if payload else 'without payload', fontsize=10)
        axes.grid(True, alpha=0.3)
    panels[1].legend(fontsize=8)
    figure.suptitle('Poles of [beta, gamma_dot, beta_dot] per joint (gamma itself: a pole at 0)',
                    fontsize=10)
    path = out_dir / 'poles.png'
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)
    return path
