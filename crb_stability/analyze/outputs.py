"""The analysis written out: summary.json and summary.md, warnings, a calibrated design's file."""

import json
import math
from pathlib import Path

import numpy as np

from ..fuzzy import TERMS


def warnings(summary):
    """Return what the user should be told about the analysis (said on stderr and in the md)."""
    out = []
    if summary['window_advice']:
        out.append(summary['window_advice'])
    if summary['messages_unread']:
        out.append(f'{summary["messages_unread"]} of the {summary["messages_listed"]} messages '
                   'the recording lists on the topics read could not be read (a damaged file?)')
    return out


def write_summary(summary, out_dir):
    """Write summary.json and summary.md; return their paths."""
    json_path, md_path = out_dir / 'summary.json', out_dir / 'summary.md'
    json_path.write_text(json.dumps(summary, indent=2) + '\n', encoding='utf-8')
    lines = ['# Stability analysis', '',
             f'Recording: {", ".join(summary["bags"])} ({summary["duration_s"]:.1f} s), '
             f'{summary["assessments"]} assessments at '
             f'{summary["stability_rate_hz"]:g} Hz (0 = per joint state), deflection from '
             f'{summary["deflection_source"]}.', '']
    for warning in warnings(summary):
        lines += [f'**Warning:** {warning}.', '']
    lines += ['| joint | low | medium | high | stale | min score | at stamp [s] | '
              'max acceleration [m/s²] | max deflection [m] |', '|---' * 9 + '|']

    def cell(value, form):
        return '–' if value is None else format(value, form)

    for name, entry in summary['joints'].items():
        lines.append(
            f'| {name} | ' + ' | '.join(f'{100 * entry[t]:.1f} %' for t in TERMS + ('stale',))
            + f' | {cell(entry["min_score"], ".3f")} | {cell(entry["min_score_stamp"], ".3f")}'
            f' | {cell(entry["max_acceleration"], ".4g")} | '
            f'{cell(entry["max_deflection"], ".4g")} |')
    if 'vibration' in summary:
        lines += vibration_lines(summary, cell)
    lines += ['', '## Messages', '', '| count | value |', '|---|---|']
    lines += [f'| {key} | {value} |' for key, value in summary['messages'].items()]
    md_path.write_text('\n'.join(lines) + '\n', encoding='utf-8')
    return json_path, md_path


def vibration_lines(summary, cell):
    """Return the Markdown lines of summary.md's vibration section."""
    vibration = summary['vibration']
    command = vibration['command_topic'] or 'none (cause unknown)'
    lines = ['', '## Vibration', '',
             f'Estimated at {vibration["rate_hz"]:g} Hz; command: {command}; '
             f'{vibration["restarts"]} window restarts (gaps). Times in s since the first '
             'joint state.', '',
             '| joint | dominant frequency [Hz] | lowest damping ratio | at [s] | WARN [s] | '
             'ERROR [s] | worst episode |', '|---' * 7 + '|']
    for name, entry in summary['joints'].items():
        v = entry['vibration']
        worst = v['worst_episode']
        episode = '–' if worst is None else (
            f'{worst["level"].upper()} {worst["start_time"]:.1f}–{worst["end_time"]:.1f} s, '
            f'{1e3 * worst["peak_amplitude"]:.3g} mm')
        lines.append(f'| {name} | {cell(v["dominant_frequency"], ".4g")} | '
                     f'{cell(v["lowest_damping_ratio"], ".3g")} | '
                     f'{cell(v["lowest_damping_time"], ".1f")} | {v["warn_s"]:.1f} | '
                     f'{v["error_s"]:.1f} | {episode} |')
    return lines


def write_identification(path, identified, model, paths):
    """
    Write the identified stiffness and damping as a ROS 2 parameters file, with provenance.

    Joints that were not identified keep their configured values (a per-joint array needs
    every joint), and the comments say why.
    """
    import yaml
    stiffness = np.where(np.isfinite(identified.joint_stiffness), identified.joint_stiffness,
                         model.joint_stiffness)
    damping = np.where(np.isfinite(identified.joint_damping), identified.joint_damping,
                       model.joint_damping)
    header = ['# crb_stability: the flexible-joint model identified by stability_analyze '
              '--identify',
              f'# from the ringdowns of {", ".join(map(str, paths))}.',
              '# joint_stiffness and joint_damping give the model, with the configured inertias',
              '# and motor, the flexible mode measured (natural frequency, damping ratio, 90 %',
              '# intervals; see crb_stability.vibration.identification). Per joint:']
    for j, name in enumerate(model.joint_names):
        if identified.reason[j]:
            header.append(f'#   {name}: not identified ({identified.reason[j]}); the configured '
                          'values are kept')
        else:
            header.append(
                f'#   {name}: {identified.frequency[j]:.4g} +/- '
                f'{identified.frequency_half[j]:.2g} Hz, damping ratio '
                f'{identified.damping_ratio[j]:.4g} +/- {identified.damping_half[j]:.2g}, from '
                f'{identified.ringdowns[j]} ringdown(s), the longest {identified.cycles[j]:.1f} '
                'cycles')
    header.append('# Use: --params-file <robot>.yaml --params-file <this file> (later files '
                  'override).')
    body = yaml.safe_dump({'/**': {'ros__parameters': {
        'joint_stiffness': [float(v) for v in stiffness],
        'joint_damping': [float(v) for v in damping]}}}, default_flow_style=None,
        sort_keys=False, width=math.inf)
    Path(path).write_text('\n'.join(header) + '\n' + body, encoding='utf-8')


def write_calibration(path, design, paths, before, after):
    """Write the calibrated design as a ROS 2 parameters file with its provenance."""
    import yaml
    nested = {}
    for name, value in design.items():
        node = nested
        parts = name.split('.')
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = value
    header = [
        '# crb_stability: a fuzzy design calibrated by stability_analyze --calibrate',
        f'# from {", ".join(map(str, paths))}.',
        '# Table 6 rule base and output terms kept; input terms from the recording: per joint,',
        '# acceleration and deflection scaled by their median, terms peaking at the 10th / 50th',
        '# / 90th percentile of the scaled values; moment of inertia scaled by',
        '# inertia_at_capacity (see crb_stability.calibration).',
        '# Grades on that recording (fractions of assessments, all joints): before '
        + ', '.join(f'{t} {before[t]:.2f}' for t in TERMS + ('stale',)),
        '# after ' + ', '.join(f'{t} {after[t]:.2f}' for t in TERMS + ('stale',)),
        '# Use: --params-file <robot>.yaml --params-file <this file> (later files override).']
    # Lists in flow style and never wrapped: one line per parameter, so that a diff of two
    # calibrations shows the parameters that changed.
    body = yaml.safe_dump({'/**': {'ros__parameters': nested}}, default_flow_style=None,
                          sort_keys=False, width=math.inf)
    Path(path).write_text('\n'.join(header) + '\n' + body, encoding='utf-8')


def overall_grades(summary):
    """Return the grade fractions of a summary, averaged over its joints."""
    joints = summary['joints'].values()
    return {t: float(np.mean([j[t] for j in joints])) for t in TERMS + ('stale',)}
