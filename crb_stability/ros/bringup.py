"""
bringup: sim_node and monitor_node in one process (and, with ``--view``, the live table).

``ros2 run crb_stability bringup [--view] --ros-args --params-file FILE``: the nodes keep their
names, topics and parameters (the file's ``/**`` section reaches both), so this is the same
system as the two executables run separately, in one executor.
"""

import argparse
import sys

from .monitor_node import MonitorNode
from .node_support import non_ros_arguments, run_nodes
from .sim_node import SimNode
from .view import StabilityView


#: Above the live table when the monitor grades with the paper's design: what it means here.
PAPER_DESIGN_BANNER = (
    "Grades by the paper's Table 6 design, made for the CRB 15000's ranges. With the paper's",
    "parameters the simulated joints deflect about as far as Table 6's high deflection (49.2",
    'mm): above it a joint reads low (ERROR), below it medium (WARN). That is what Table 6',
    'says of this motion, not a fault of the monitor (README, "What the grades mean").')


def banner(design):
    """Return the lines above the live table for the monitor's design (its provenance)."""
    if design['kind'] == 'paper':
        return PAPER_DESIGN_BANNER
    return (f'Grades by {design["source"]} ({design["method"]}).',)


def main(args=None):
    """Run the nodes; exits with 1 on invalid parameters."""
    argv = sys.argv if args is None else args
    parser = argparse.ArgumentParser(prog='bringup', description=__doc__.split('\n')[1])
    parser.add_argument('--view', action='store_true', help='print /stability as a live table')
    # Not rclpy's remove_ros_args: it opens the params files (a missing one was a traceback);
    # run_nodes checks them, one line each.
    options = parser.parse_args(non_ros_arguments(argv))
    made = {}

    def monitor():
        made['monitor'] = MonitorNode()
        return made['monitor']

    def view():
        # Made after the monitor: the table says what the grades of its design mean.
        return StabilityView(banner(made['monitor'].design))

    monitor.NODE_NAME, view.NODE_NAME = MonitorNode.NODE_NAME, StabilityView.NODE_NAME
    sys.exit(run_nodes([SimNode, monitor] + ([view] if options.view else []), argv))


if __name__ == '__main__':
    main()
