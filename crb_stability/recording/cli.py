"""
``python -m crb_stability.recording OUT``: a simulated recording, to try the analyser.

``python -m crb_stability.recording OUT [--seconds S] [--rate-hz R] [--storage mcap|sqlite3|ros1]
[--params-file F] [-p NAME:=VALUE] [--no-velocity] [--no-motor-states]`` simulates the arm of
the parameters file (the packaged CRB 15000 by default) under sim_node's voltage profile and
writes ``/joint_states`` and ``/motor_states`` (sensor_msgs/JointState, the content sim_node
publishes) as ``ros2 bag record`` would (:mod:`.simulated`).
"""

import argparse
from pathlib import Path
import sys

from .simulated import write_stream
from .writer import STORAGES
from ..model import Stream
from ..params import add_parameter_options, read_params_files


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
    parser.add_argument('--applied-voltages', action='store_true',
                        help="also sim_node's applied_voltages (the command, for the cause of "
                        'an oscillation)')
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    values = read_params_files([None] + args.params_file, 'sim_node', args.set)
    stream = Stream(values, args.rate_hz, args.seconds)
    write_stream(args.out, args.storage, stream, stream.robot.joint_names,
                 velocity=not args.no_velocity, motor_states=not args.no_motor_states,
                 applied_voltages=args.applied_voltages)
    print(args.out)
    return 0
