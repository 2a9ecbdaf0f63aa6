"""
``python -m crb_stability.recording OUT``: a simulated recording, to try the analyser.

``python -m crb_stability.recording OUT [--seconds S] [--rate-hz R] [--storage mcap|sqlite3|ros1]
[--params-file F] [-p NAME:=VALUE] [--no-velocity] [--no-motor-states]`` simulates the arm of
the parameters file (the packaged CRB 15000 by default) under sim_node's voltage profile and
writes ``/joint_states`` and ``/motor_states`` (sensor_msgs/JointState, the content sim_node
publishes) as ``ros2 bag record`` would (:mod:`.simulated`).

An existing OUT is replaced only when this tool wrote it (rosbag2: the mark in its metadata;
a ROS 1 bag carries none), or with ``--force``; the bag is written aside and moved in when
whole (:mod:`crb_stability.targets`). Exit status 0; 1 when OUT may not be written.
"""

import argparse
from pathlib import Path
import sys

from .simulated import write_stream
from .writer import is_marked_bag, STORAGES
from ..errors import OutputError, ParameterError
from ..model import Stream
from ..params import add_parameter_options, read_params_files
from ..targets import BagTarget, check_apart

#: The mark of a bag this tool writes (:data:`~crb_stability.recording.writer.MARK_KEY`).
RECORDING_MARK = 'crb_stability.recording'
#: The longest recording [s], the highest rate [Hz] (sim_node's) and the most joint states
#: simulated (about 1 GB of arrays at 6 joints; 1e9 s at 1e9 Hz had asked numpy for 6.94 EiB).
MAX_SECONDS, MAX_RATE_HZ, MAX_SAMPLES = 1e6, 1e4, 2e7


def _wrong_length(seconds, rate_hz):
    """Return what is wrong with ``--seconds`` and ``--rate-hz``, in one line, or ''."""
    for option, value, high in (('--seconds', seconds, MAX_SECONDS),
                                ('--rate-hz', rate_hz, MAX_RATE_HZ)):
        if not 0 < value <= high:            # NaN too: the comparisons are False
            return f'{option} must be > 0 and <= {high:g}, got {value:g}'
    if seconds * rate_hz > MAX_SAMPLES:
        return (f'--seconds x --rate-hz must be at most {MAX_SAMPLES:g} joint states (got '
                f'{seconds * rate_hz:g})')
    return ''


def main(argv=None):
    """Command line entry point; returns the exit code."""
    parser = argparse.ArgumentParser(prog='crb_stability.recording',
                                     description=__doc__.split('\n')[1])
    parser.add_argument('out', type=Path, metavar='OUT_BAG',
                        help='the recording to write: a folder for rosbag2 (mcap, sqlite3), a '
                        '.bag file for ros1')
    parser.add_argument('--seconds', type=float, default=60.0,
                        help='simulated time [s] (default: %(default)g)')
    parser.add_argument('--rate-hz', type=float, default=100.0,
                        help="sim_node's rate_hz: joint states per second [Hz] (default: "
                        '%(default)g)')
    parser.add_argument('--storage', choices=STORAGES, default='mcap',
                        help='storage (default: %(default)s)')
    add_parameter_options(parser, 'ROS 2 parameters file on top of the packaged CRB 15000 '
                          '(repeatable; later files override earlier ones)')
    parser.add_argument('--no-velocity', action='store_true',
                        help='empty velocity arrays, as a position-only driver sends')
    parser.add_argument('--no-motor-states', action='store_true',
                        help='no /motor_states (an arm without motor-side encoders)')
    parser.add_argument('--force', action='store_true',
                        help='replace an OUT_BAG this tool did not write (default: refuse it, '
                        'and replace only a recording of its own)')
    parser.add_argument('--applied-voltages', action='store_true',
                        help="also sim_node's applied_voltages (the command, for the cause of "
                        'an oscillation)')
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    wrong = _wrong_length(args.seconds, args.rate_hz)
    if wrong:
        print(f'crb_stability.recording: {wrong}', file=sys.stderr)
        return 1
    folder = args.storage != 'ros1'
    try:
        check_apart([('the parameters file', p) for p in args.params_file],
                    [('OUT_BAG', args.out, folder)])
        target = BagTarget('OUT_BAG', args.out, lambda p: is_marked_bag(p, RECORDING_MARK),
                           args.force, folder, 'crb_stability.recording')
    except OutputError as err:
        print(f'crb_stability.recording: {err}', file=sys.stderr)
        return 1
    try:
        values = read_params_files([None] + args.params_file, 'sim_node', args.set)
        stream = Stream(values, args.rate_hz, args.seconds)
    except (ParameterError, OSError) as err:
        target.discard()
        print(f'crb_stability.recording: {err}', file=sys.stderr)
        return 1
    try:
        write_stream(target.temporary, args.storage, stream, stream.robot.joint_names,
                     velocity=not args.no_velocity, motor_states=not args.no_motor_states,
                     applied_voltages=args.applied_voltages,
                     mark=RECORDING_MARK if folder else None)
        target.commit()
    finally:
        target.discard()
    print(args.out)
    return 0
