"""The vibration figure: per joint the spectrogram of its deflection, the mode and the episodes."""

import numpy as np

from .report import TIME_BASE
from ..serde import ERROR
from ..targets import save_figure

#: Shades of the WARN and ERROR episodes.
EPISODE_COLOURS = {1: '#f9ab00', ERROR: '#d93025'}


def vibration_figure(vibration_report, model_frequency=None, signal='deflection'):
    """
    Return the vibration figure (a matplotlib Figure, no pyplot state): one panel per joint.

    Each panel: the spectrogram (power of the tip displacement, dB, over time and frequency),
    the model's flexible mode as a dashed line where it is configured and inside the band, and
    the WARN (amber) and ERROR (red) episodes shaded along the top.
    """
    from matplotlib.figure import Figure

    report = vibration_report
    names = report.names
    times, freqs, power = report.spectrogram()
    n = len(names)
    figure = Figure(figsize=(10, 1.9 * n + 0.9))
    axes = figure.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
    with np.errstate(divide='ignore', invalid='ignore'):
        decibels = 10.0 * np.log10(power)
    finite = decibels[np.isfinite(decibels)]
    low, high = (np.percentile(finite, [5, 99.9]) if finite.size else (-100.0, 0.0))
    for j, (ax, name) in enumerate(zip(axes, names)):
        image = ax.pcolormesh(times, freqs, decibels[:, :, j].T, shading='flat',
                              vmin=low, vmax=high, cmap='magma')
        if model_frequency is not None and np.isfinite(model_frequency[j]) and \
                model_frequency[j] <= freqs[-1]:
            ax.axhline(model_frequency[j], color='#8ab4f8', lw=1.0, ls='--')
            ax.text(times[-1], model_frequency[j], ' model', color='#8ab4f8',
                    fontsize=6, va='center', ha='left', clip_on=False)
        top = freqs[-1]
        for start, end, level in report.episodes[j]:
            ax.axvspan(report.time(start), report.time(end), ymin=0.92, ymax=1.0,
                       color=EPISODE_COLOURS[level], lw=0)
        ax.set_ylim(0.0, top)
        ax.set_ylabel(f'{name}\n[Hz]', fontsize=8)
        ax.tick_params(labelsize=7)
        colourbar = figure.colorbar(image, ax=ax, pad=0.01, fraction=0.03)
        colourbar.ax.tick_params(labelsize=6)
        colourbar.set_label('dB', fontsize=6)
    axes[-1].set_xlabel(f'time [{TIME_BASE}]', fontsize=7)
    figure.suptitle(f'Vibration per joint: spectrogram of the tip {signal} (power, dB re 1 '
                    "m²/Hz); dashed: the model's mode;\nshaded on top: WARN (amber) and "
                    'ERROR (red) episodes', fontsize=9)
    figure.tight_layout()
    return figure


def write_vibration_figure(vibration_report, out_dir, model_frequency=None, signal='deflection'):
    """Write vibration.png (:func:`vibration_figure`); return its path."""
    path = out_dir / 'vibration.png'
    save_figure(vibration_figure(vibration_report, model_frequency, signal), path)
    return path
