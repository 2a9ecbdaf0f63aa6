"""The analysis written out: every output file, summary.json and .md, a calibrated design."""

import json
import math

import numpy as np

from .ownership import CALIBRATION_MARK, IDENTIFICATION_MARK
from .timeline import write_timeline
from .vibration_figure import write_vibration_figure
from ..fuzzy import grade_meaning, TERMS
from ..model import analyze_values
from ..targets import write_text


def write_outputs(report, summary, values, out_dir):
    """
    Write everything an analysis gives into ``out_dir``; return the paths, as printed.

    ``stability.csv`` and ``vibration.csv`` (already written by the report as it ran),
    ``summary.json`` and ``summary.md``, ``timeline.png`` and, with vibration monitoring,
    ``vibration.png``.
    """
    written = [out_dir / 'stability.csv', *write_summary(summary, out_dir),
               write_timeline(report, out_dir)]
    if report.vibration is not None:
        modes, _ = analyze_values(values)
        written[1:1] = [out_dir / 'vibration.csv']
        written.append(write_vibration_figure(
            report.vibration, out_dir,
            None if modes is None else modes.natural_frequency / (2 * np.pi),
            'acceleration (as deflection, eq. 10)'
            if values['deflection_source'] == 'model' else 'deflection'))
    return written


def write_summary(summary, out_dir):
    """Write summary.json and summary.md; return their paths."""
    json_path, md_path = out_dir / 'summary.json', out_dir / 'summary.md'
    write_text(json_path, json.dumps(summary, indent=2) + '\n')
    lines = ['# Stability analysis', '',
             f'Recording: {", ".join(summary["bags"])} ({summary["duration_s"]:.1f} s, stamps '
             f'{summary["first_stamp"]:.3f} to {summary["last_stamp"]:.3f} s), '
             f'{summary["assessments"]} assessments '
             + (f'at {summary["stability_rate_hz"]:g} Hz' if summary['stability_rate_hz'] > 0
                else 'after every joint state used')
             + f', deflection from {summary["deflection_source"]}.', '',
             *provenance_lines(summary), '']
    if summary['warnings']:
        lines += ['## Warnings', '']
        lines += [f'- **{w["code"]}**: {w["message"]}.' for w in summary['warnings']]
        lines.append('')
    lines += ['## What the grades mean', '', *grade_meaning(summary['design']), '',
              '## Joints', '', f'Times in {summary["time_base"]}.', '']
    lines += ['| joint | low | medium | high | stale | min score | at [s] | '
              'max acceleration [m/s²] | max deflection [m] |', '|---' * 9 + '|']

    def cell(value, form):
        return '–' if value is None else format(value, form)

    for name, entry in summary['joints'].items():
        lines.append(
            f'| {name} | ' + ' | '.join(f'{100 * entry[t]:.1f} %' for t in TERMS + ('stale',))
            + f' | {cell(entry["min_score"], ".3f")} | {cell(entry["min_score_time"], ".3f")}'
            f' | {cell(entry["max_acceleration"], ".4g")} | '
            f'{cell(entry["max_deflection"], ".4g")} |')
    if 'vibration' in summary:
        lines += vibration_lines(summary, cell)
    # The counters that are not zero (summary.json has them all).
    lines += ['', '## Messages', '', '| counter | messages |', '|---|---|']
    lines += [f'| {key} | {value} |' for key, value in summary['messages'].items() if value]
    write_text(md_path, '\n'.join(lines) + '\n')
    return json_path, md_path


def provenance_lines(summary):
    """Return the Markdown lines that say what the analysis was computed with."""
    design = summary['design']
    files = ', '.join(summary['params_files']) or 'none (the packaged config/crb15000.yaml)'
    overrides = ', '.join(f'`{o}`' for o in summary['overrides']) or 'none'
    return [f'Computed by crb_stability {summary["version"]} for robot_model '
            f'{summary["robot_model"]}; design: {design["source"]} ({design["method"]}, '
            f'and: {design["and_method"]}); parameters files: {files}; overrides: '
            f'{overrides}.']


def vibration_lines(summary, cell):
    """Return the Markdown lines of summary.md's vibration section."""
    vibration = summary['vibration']
    command = vibration['command_topic'] or 'none (cause unknown)'
    lines = ['', '## Vibration', '',
             f'Estimated at {vibration["rate_hz"]:g} Hz; command: {command}; '
             f'{vibration["restarts"]} window restarts (gaps). Times in '
             f'{summary["time_base"]}.', '',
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
    header = [IDENTIFICATION_MARK,
              f'# from the ringdowns of {", ".join(map(str, paths))}.',
              '# joint_stiffness and joint_damping give the model, with the configured inertias',
              "# (with a URDF: M_ii at each ringdown's pose) and motor, the flexible mode",
              '# measured (natural frequency, damping ratio, 90 % intervals; see',
              '# crb_stability.vibration.identification). Per joint:']
    for j, name in enumerate(model.joint_names):
        if identified.reason[j]:
            header.append(f'#   {name}: not identified ({identified.reason[j]}); the configured '
                          'values are kept')
        elif identified.poses[j]:
            # Modes of several poses: their range (a mean of them would be no pose's mode).
            header.append(
                f'#   {name}: {identified.poses[j]} ringdown(s) at their poses, modes '
                f'{identified.pose_frequency[j, 0]:.4g} to {identified.pose_frequency[j, 1]:.4g} '
                f'Hz, damping ratios {identified.pose_damping_ratio[j, 0]:.3g} to '
                f'{identified.pose_damping_ratio[j, 1]:.3g}, the longest '
                f'{identified.cycles[j]:.1f} cycles')
            header.append(_identified_model_line(identified, model, j))
        else:
            header.append(
                f'#   {name}: {identified.frequency[j]:.4g} +/- '
                f'{identified.frequency_half[j]:.2g} Hz, damping ratio '
                f'{identified.damping_ratio[j]:.4g} +/- {identified.damping_half[j]:.2g}, from '
                f'{identified.ringdowns[j]} ringdown(s), the longest {identified.cycles[j]:.1f} '
                'cycles')
            header.append(_identified_model_line(identified, model, j))
    header.append('# Use: --params-file <robot>.yaml --params-file <this file> (later files '
                  'override).')
    body = yaml.safe_dump({'/**': {'ros__parameters': {
        'joint_stiffness': [float(v) for v in stiffness],
        'joint_damping': [float(v) for v in damping]}}}, default_flow_style=None,
        sort_keys=False, width=math.inf)
    write_text(path, '\n'.join(header) + '\n' + body)


def _identified_model_line(identified, model, j):
    """Return the comment of joint j's S and Ct: their 90 % intervals and the inertia used."""
    if identified.poses[j]:
        inertia = (f'each ringdown at its own pose, I_arm {identified.inertia_low[j]:.4g} to '
                   f'{identified.inertia_high[j]:.4g} kg m^2')
    else:
        inertia = f'at the configured I_arm {model.arm_inertia[j]:.4g} kg m^2'
    return (f'#     joint_stiffness {identified.joint_stiffness[j]:.5g} +/- '
            f'{identified.joint_stiffness_half[j]:.2g} N m/rad, joint_damping '
            f'{identified.joint_damping[j]:.4g} +/- {identified.joint_damping_half[j]:.2g} '
            f'N m s/rad (90 %), {inertia}')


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
        CALIBRATION_MARK,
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
    write_text(path, '\n'.join(header) + '\n' + body)


def overall_grades(summary):
    """Return the grade fractions of a summary, averaged over its joints."""
    joints = summary['joints'].values()
    return {t: float(np.mean([j[t] for j in joints])) for t in TERMS + ('stale',)}
