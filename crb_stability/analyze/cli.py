"""
``stability_analyze BAG [BAG ...] --out DIR``: a recording in, a stability report out.

The command line of :func:`~crb_stability.analyze.run.analyze`; usage and outputs:
``doc/analyze.md``. Exit status 0, 1 on bad input or parameters (nothing partial is left
behind), 2 on a usage error.
"""

import argparse
from pathlib import Path
import sys

import numpy as np

from .outputs import (overall_grades, warnings, write_calibration, write_identification,
                      write_summary)
from .run import analyze
from .timeline import write_timeline
from .vibration_figure import write_vibration_figure
from ..errors import AnalysisError, ParameterError
from ..fuzzy import calibrate
from ..model import analyze_values
from ..monitor import MONITOR_PARAMETERS, StabilityMonitor
from ..params import ArmParams, ModelParams, read_params_files, resolve
from ..vibration import identify


def main(argv=None):
    """Command line entry point; returns the exit code."""
    parser = argparse.ArgumentParser(
        prog='stability_analyze', description='Grade the stability of every joint in a '
        'recording (rosbag2 or ROS 1 bag) as monitor_node would, and write a report.')
    parser.add_argument('bags', nargs='+', metavar='BAG',
                        help='rosbag2 directory, .mcap or .db3 file, or ROS 1 .bag files')
    parser.add_argument('--out', required=True, type=Path, metavar='DIR',
                        help='folder for stability.csv, vibration.csv, summary.json/.md, '
                        'timeline.png, vibration.png')
    parser.add_argument('--params-file', action='append', default=[], metavar='F',
                        help='ROS 2 parameters file, as monitor_node takes it (repeatable; later '
                        'files override earlier ones)')
    parser.add_argument('-p', action='append', default=[], metavar='NAME:=VALUE', dest='set',
                        help='override one parameter, as ros2 run ... -p does')
    parser.add_argument('--joint-states', default='/joint_states', metavar='TOPIC',
                        help='JointState topic of the link side (default: %(default)s)')
    parser.add_argument('--motor-states', default='/motor_states', metavar='TOPIC',
                        help='JointState topic of the motor side, read with dual_encoder '
                        '(default: %(default)s)')
    parser.add_argument('--write-bag', type=Path, metavar='OUT',
                        help='also write a rosbag2 (MCAP) with the inputs, /stability and '
                        '/vibration')
    parser.add_argument('--calibrate', type=Path, metavar='OUT.yaml',
                        help='write a fuzzy design fitted to this recording of normal operation')
    parser.add_argument('--identify', type=Path, metavar='OUT.yaml',
                        help="write the model's joint_stiffness and joint_damping identified from "
                        "the recording's ringdowns")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        values = resolve(read_params_files(args.params_file, 'monitor_node', args.set),
                         MONITOR_PARAMETERS)
        StabilityMonitor.from_values(values)          # cross-checks, as the node makes them
        args.out.mkdir(parents=True, exist_ok=True)
        model = None
        if args.identify:
            model = identification_model(values)
        report, _, summary = analyze(args.bags, values, args.joint_states, args.motor_states,
                                     args.out, args.write_bag, keep_values=bool(args.calibrate))
        written = [args.out / 'stability.csv', *write_summary(summary, args.out),
                   write_timeline(report, args.out)]
        if report.vibration is not None:
            modes, _ = analyze_values(values)
            written[1:1] = [args.out / 'vibration.csv']
            written.append(write_vibration_figure(
                report.vibration, args.out,
                None if modes is None else modes.natural_frequency / (2 * np.pi),
                'acceleration (as deflection, eq. 10)'
                if values['deflection_source'] == 'model' else 'deflection'))
        for warning in warnings(summary):
            print(f'stability_analyze: warning: {warning}', file=sys.stderr)
        if args.calibrate:
            acceleration = np.concatenate([v[0] for v in report.values]) if report.values \
                else np.zeros((0, len(values['joint_names'])))
            deflection = np.concatenate([v[1] for v in report.values]) if report.values \
                else acceleration
            design = calibrate(ArmParams.from_values(values), acceleration, deflection)
            calibrated = resolve(dict(values) | design, MONITOR_PARAMETERS)
            _, _, after = analyze(args.bags, calibrated, args.joint_states, args.motor_states,
                                  progress=False)
            write_calibration(args.calibrate, design, args.bags, overall_grades(summary),
                              overall_grades(after))
            written.append(args.calibrate)
        if args.identify:
            identified = identify(model, report.vibration.ringdowns,
                                  report.vibration.settings.min_cycles)
            for name, reason in zip(values['joint_names'], identified.reason):
                if reason:
                    print(f'stability_analyze: {name} not identified: {reason}', file=sys.stderr)
            write_identification(args.identify, identified, model, args.bags)
            written.append(args.identify)
        if args.write_bag:
            written.append(args.write_bag)
    except (AnalysisError, ParameterError, OSError) as err:
        print(f'stability_analyze: {err}', file=sys.stderr)
        return 1
    for path in written:
        print(path)
    return 0


def identification_model(values):
    """Return the ModelParams --identify needs, or raise ParameterError naming what lacks."""
    if not values['vibration.enabled']:
        raise ParameterError('vibration.enabled', 'false; --identify needs the vibration '
                             'estimates (set it true)')
    _, missing = analyze_values(values)
    if missing:
        raise ParameterError(missing[0], "missing; --identify needs the model's parameters: "
                             + ', '.join(missing))
    return ModelParams.from_values(values)
