"""
bringup: sim_node and monitor_node in one process (and, with ``--view``, the live table).

``ros2 run crb_stability bringup [--view] --ros-args --params-file FILE``: the nodes keep their
names, topics and parameters (the file's ``/**`` section reaches both), so this is the same
system as the two executables run separately, in one executor.
"""

import argparse
import sys

from rclpy.utilities import remove_ros_args

from .monitor_node import MonitorNode
from .node_support import run_nodes
from .sim_node import SimNode
from .view import StabilityView


def main(args=None):
    """Run the nodes; exits with 1 on invalid parameters."""
    argv = sys.argv if args is None else args
    parser = argparse.ArgumentParser(prog='bringup', description=__doc__.split('\n')[1])
    parser.add_argument('--view', action='store_true', help='print /stability as a live table')
    options = parser.parse_args(remove_ros_args(argv)[1:])
    nodes = [SimNode, MonitorNode] + ([StabilityView] if options.view else [])
    sys.exit(run_nodes(nodes, argv))


if __name__ == '__main__':
    main()
