"""
``stability_analyze BAG [BAG ...] --out DIR``: a recording in, a stability report out.

The command line of :func:`~crb_stability.analyze.run.analyze`; usage and outputs:
``doc/analyze.md``. Exit status 0, 1 on bad input or parameters, or an output it may not
write (nothing partial is left behind, nothing it did not write is replaced), or, with
``--strict``, on any warning; 2 on a usage error.
"""

import argparse
from pathlib import Path
import sys

import numpy as np

from .fleet_cli import analyze_fleet
from .outputs import overall_grades, write_calibration, write_identification, write_outputs
from .ownership import claim_analysis, remove_stale
from .run import analyze, monitor_values
from ..errors import AnalysisError, OutputError, ParameterError
from ..fuzzy import calibrate
from ..model import analyze_values
from ..monitor import MONITOR_PARAMETERS
from ..params import add_parameter_options, ArmParams, ModelParams, resolve
from ..vibration import identify


def main(argv=None):
    """Command line entry point; returns the exit code."""
    parser = _parser()
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    if args.jobs is not None:
        return _fleet(parser, args)
    args.joint_states = args.joint_states or '/joint_states'
    args.motor_states = args.motor_states or '/motor_states'
    # The folders this run makes for --out: removed again when it fails (if still empty).
    made = [p for p in (args.out, *args.out.parents) if not p.exists()]
    try:
        written, summary = _run(args)
    except (AnalysisError, OutputError, ParameterError, OSError) as err:
        print(f'stability_analyze: {err}', file=sys.stderr)
        for folder in made:                       # deepest first
            try:
                folder.rmdir()
            except OSError:
                break                             # not empty (or not ours): kept
        return 1
    for path in written:
        print(path)
    if args.strict and summary['warnings']:
        print(f'stability_analyze: --strict: {len(summary["warnings"])} warning(s)',
              file=sys.stderr)
        return 1
    return 0


def _parser():
    """Return the argument parser of stability_analyze."""
    parser = argparse.ArgumentParser(
        prog='stability_analyze', description='Grade the stability of every joint in a '
        'recording (rosbag2 or ROS 1 bag) as monitor_node would, and write a report.')
    parser.add_argument('bags', nargs='+', metavar='BAG',
                        help='rosbag2 directory, .mcap or .db3 file, or ROS 1 .bag files')
    parser.add_argument('--out', required=True, type=Path, metavar='DIR',
                        help='folder for stability.csv, vibration.csv, summary.json/.md, '
                        'timeline.png, vibration.png')
    add_parameter_options(parser, 'ROS 2 parameters file, as monitor_node takes it '
                          '(repeatable; later files override earlier ones)')
    parser.add_argument('--robot-description', type=Path, metavar='FILE.urdf',
                        help="the arm's URDF (as robot_state_publisher takes it): each joint's "
                        'moment of inertia M_ii(q) at its pose and the deflection less '
                        'gravity (parameter robot_description; doc/model.md)')
    parser.add_argument('--joint-states', metavar='TOPIC',
                        help='JointState topic of the link side (default: /joint_states; with '
                        "--jobs: joint_states in each recording's namespace)")
    parser.add_argument('--motor-states', metavar='TOPIC',
                        help='JointState topic of the motor side, read with dual_encoder '
                        '(default: /motor_states; with --jobs: beside the joint states)')
    parser.add_argument('--write-bag', type=Path, metavar='OUT',
                        help='also write a rosbag2 (MCAP) with the inputs, /stability and '
                        '/vibration')
    parser.add_argument('--calibrate', type=Path, metavar='OUT.yaml',
                        help='write a fuzzy design fitted to this recording of normal operation')
    parser.add_argument('--identify', type=Path, metavar='OUT.yaml',
                        help="write the model's joint_stiffness and joint_damping identified from "
                        "the recording's ringdowns")
    parser.add_argument('--force', action='store_true',
                        help='replace outputs this tool did not write (only the files it '
                        'writes; default: refuse them, and replace only its own earlier '
                        'outputs)')
    parser.add_argument('--strict', action='store_true',
                        help='exit 1 when the analysis has any warning (the outputs are written '
                        'all the same)')
    parser.add_argument('--jobs', type=int, metavar='N',
                        help='analyse each BAG as a recording of its own, N at a time on local '
                        'processes: DIR/<recording>/ each, and the fleet report (as '
                        'stability_fleet --workers N)')
    return parser


def _fleet(parser, args):
    """Analyse each recording on its own (``--jobs``); return the exit code."""
    if args.jobs < 1:
        parser.error('--jobs must be at least 1')
    taken = [option for option, value in (('--write-bag', args.write_bag),
                                          ('--calibrate', args.calibrate),
                                          ('--identify', args.identify),
                                          ('--strict', args.strict),
                                          ('--robot-description', args.robot_description))
             if value]
    if taken:
        parser.error(f'--jobs analyses each recording on its own: not with {taken[0]}')
    return analyze_fleet(args.bags, args.out, args.params_file, args.set, None, args.jobs,
                         args.joint_states or 'joint_states',
                         args.motor_states or 'motor_states', prog='stability_analyze',
                         force=args.force)


def _run(args):
    """Analyse, write every output asked for; return (the paths written, the summary)."""
    values = monitor_values(args.params_file, args.set, _robot_description(args), args.bags)
    own, bag = claim_analysis(args.bags, args.params_file, args.out, args.write_bag,
                              args.calibrate, args.identify, args.force)
    args.out.mkdir(parents=True, exist_ok=True)
    model = identification_model(values) if args.identify else None
    report, _, summary = analyze(args.bags, values, args.joint_states, args.motor_states,
                                 args.out, bag, keep_values=bool(args.calibrate),
                                 origin={'params_files': args.params_file,
                                         'overrides': args.set})
    written = write_outputs(report, summary, values, args.out)
    if own:
        remove_stale(args.out, written)
    for warning in summary['warnings']:
        print(f'stability_analyze: warning: {warning["message"]}', file=sys.stderr)
    if args.calibrate:
        _calibrate(args, values, report, summary)
        written.append(args.calibrate)
    if args.identify:
        _identify(args, values, report, model)
        written.append(args.identify)
    if args.write_bag:
        written.append(args.write_bag)
    return written, summary


def _robot_description(args):
    """Return the text of ``--robot-description``, None without it (AnalysisError: unread)."""
    path = args.robot_description
    if path is None:
        return None
    try:
        return path.read_text(encoding='utf-8')
    except (OSError, UnicodeDecodeError) as error:
        raise AnalysisError(f'--robot-description {path}: cannot read it '
                            f'({type(error).__name__}: {error})') from None


def _calibrate(args, values, report, summary):
    """Fit a design to the recording and write it with the grades before and after."""
    acceleration = np.concatenate([v[0] for v in report.values]) if report.values \
        else np.zeros((0, len(values['joint_names'])))
    deflection = np.concatenate([v[1] for v in report.values]) if report.values \
        else acceleration
    design = calibrate(ArmParams.from_values(values), acceleration, deflection)
    design['fuzzy.calibrated_from'] = ', '.join(map(str, args.bags))
    calibrated = resolve(dict(values) | design, MONITOR_PARAMETERS)
    _, _, after = analyze(args.bags, calibrated, args.joint_states, args.motor_states,
                          progress=False)
    write_calibration(args.calibrate, design, args.bags, overall_grades(summary),
                      overall_grades(after))


def _identify(args, values, report, model):
    """Identify the model's stiffness and damping from the ringdowns and write them."""
    identified = identify(model, report.vibration.ringdowns,
                          report.vibration.settings.min_cycles)
    for name, reason in zip(values['joint_names'], identified.reason):
        if reason:
            print(f'stability_analyze: {name} not identified: {reason}', file=sys.stderr)
    write_identification(args.identify, identified, model, args.bags)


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
