"""
Soak run: sim_node + monitor_node at 1 kHz for a while; not part of CI.

Reports every ``--every`` seconds the resident memory of both nodes, the /stability arrays
received and the joint states they cover (dropped = the rest), and STALE events (a status
going STALE while the simulator runs). ``python -m bench.soak --minutes 10``
"""

import argparse
import sys
import time

from .common import report
from .harness import collector, isolate, params_file, resident_mb, start, stop


def main(argv=None):
    parser = argparse.ArgumentParser(description='soak run of sim_node + monitor_node')
    parser.add_argument('--minutes', type=float, default=10.0)
    parser.add_argument('--rate-hz', type=float, default=1000.0)
    parser.add_argument('--every', type=float, default=60.0, help='report period [s]')
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    isolate()
    from diagnostic_msgs.msg import DiagnosticArray
    rclpy, node = collector('soak_collector')
    counts = {'arrays': 0, 'stale_events': 0}
    stamps = []
    was_stale = {}

    def on_array(msg):
        counts['arrays'] += 1
        stamps.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)
        for status in msg.status:
            stale = status.level == b'\x03'
            if stale and not was_stale.get(status.name, True):
                counts['stale_events'] += 1
            was_stale[status.name] = stale

    node.create_subscription(DiagnosticArray, 'stability', on_array, 100)
    path = params_file({'rate_hz': args.rate_hz, 'stability_rate_hz': 0.0})
    sim = start('crb_stability.ros.sim_node', '--ros-args', '--params-file', path)
    monitor = start('crb_stability.ros.monitor_node', '--ros-args', '--params-file', path)
    rows = []
    begin = time.monotonic()
    try:
        next_report = begin + args.every
        while time.monotonic() - begin < args.minutes * 60.0:
            rclpy.spin_once(node, timeout_sec=0.05)
            if time.monotonic() >= next_report:
                next_report += args.every
                window = sorted(set(stamps))
                stamps.clear()
                expected = round((window[-1] - window[0]) * args.rate_hz) + 1 if window else 0
                rows.append((round((time.monotonic() - begin) / 60.0, 2),
                             resident_mb(monitor), resident_mb(sim), counts['arrays'],
                             1.0 - len(window) / expected if expected else float('nan'),
                             counts['stale_events']))
                print(rows[-1], flush=True)
    finally:
        stop(sim, monitor)
        node.destroy_node()
        rclpy.try_shutdown()
    growth = rows[-1][1] - rows[0][1] if rows else float('nan')
    headers = ('minute', 'monitor RSS [MB]', 'sim RSS [MB]', 'arrays so far',
               'dropped fraction (period)', 'stale events so far')
    report('soak', f'Soak: sim_node + monitor_node at {args.rate_hz:g} Hz, '
           f'{args.minutes:g} min', headers, rows,
           {'monitor RSS growth from first report [MB]': round(growth, 2)})
    return 0


if __name__ == '__main__':
    sys.exit(main())
