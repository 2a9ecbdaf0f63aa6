"""
Node benchmarks, real processes over DDS on loopback.

- sim_node timing at rate_hz 100 and 1000: achieved rate and inter-arrival jitter seen by a
  subscriber in another process (this one);
- end to end: sim_node + monitor_node (stability_rate_hz 0) at 100 Hz and 1 kHz, and the
  minimal rclpy relay (bench/relay.py, taking the topics the monitor takes) in the monitor's
  place: fraction of joint states that produce a /stability array, latency from the joint-state
  stamp to the array's arrival, CPU share of each process;
- scale: one sim_node with 96 joints (16 arms x 6) and one monitor_node at 100 Hz.

``python -m bench.bench_nodes [--seconds S]``
"""

import argparse
import sys
import time

from .common import percentile, report
from .harness import collector, CpuMeter, isolate, params_file, start, stop

WARM_UP_S = 4.0
#: The executor each consumer runs on: its own, or rclpy's EventsExecutor (bench/events.py).
EXECUTORS = {('relay', 'own'): 'SingleThreaded', ('monitor_node', 'own'): 'Lean',
             ('relay', 'events'): 'Events', ('monitor_node', 'events'): 'Events'}


def _spin(rclpy, node, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)


def sim_timing(rclpy, node, rate_hz, seconds):
    """Return (achieved rate, jitter p50, p99, max [ms], sim CPU share)."""
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import JointState
    arrivals = []
    subscription = node.create_subscription(JointState, 'joint_states',
                                            lambda _: arrivals.append(time.monotonic()),
                                            qos_profile_sensor_data)
    sim = start('crb_stability.ros.sim_node', '--ros-args', '-p', f'rate_hz:={rate_hz}')
    try:
        _spin(rclpy, node, WARM_UP_S)
        cpu = CpuMeter(sim=sim)
        arrivals.clear()
        _spin(rclpy, node, seconds)
        shares = cpu.shares()
    finally:
        stop(sim)
        node.destroy_subscription(subscription)
    period = 1.0 / rate_hz
    jitter = [abs(b - a - period) * 1e3 for a, b in zip(arrivals, arrivals[1:])]
    rate = (len(arrivals) - 1) / (arrivals[-1] - arrivals[0])
    return rate, percentile(jitter, 50), percentile(jitter, 99), max(jitter), shares['sim']


def _consumer(consumer, executor, *args):
    """Start monitor_node or the relay on its own executor, or on EventsExecutor."""
    if executor == 'events':
        return start('bench.events', consumer, *args)
    return start('crb_stability.ros.monitor_node' if consumer == 'monitor_node' else 'bench.relay',
                 *args)


def end_to_end(rclpy, node, rate_hz, seconds, consumer, n_joints=6, source='dual_encoder',
               vibration=True, executor='own', consumer_args=()):
    """
    Return (kept fraction, latency p50, p99 [ms], sim CPU, consumer CPU, CPU per message).

    The consumer takes the scenario's parameters file, then ``consumer_args`` (``-p`` ones).
    """
    from diagnostic_msgs.msg import DiagnosticArray
    received = []

    def on_array(msg):
        received.append((time.time(), msg.header.stamp.sec, msg.header.stamp.nanosec))

    subscription = node.create_subscription(DiagnosticArray, 'stability', on_array, 100)
    # The scenario's settings go on top of the (tiled) defaults.
    values = _tiled_values(n_joints) if n_joints != 6 else {}
    values.update(rate_hz=float(rate_hz), stability_rate_hz=0.0, deflection_source=source,
                  vibration={'enabled': vibration})
    path = params_file(values)
    sim = start('crb_stability.ros.sim_node', '--ros-args', '--params-file', path)
    other = _consumer(consumer, executor, '--ros-args', '--params-file', path, *consumer_args)
    try:
        _spin(rclpy, node, WARM_UP_S)
        cpu = CpuMeter(sim=sim, consumer=other)
        received.clear()
        _spin(rclpy, node, seconds)
        shares = cpu.shares()
    finally:
        stop(sim, other)
        node.destroy_subscription(subscription)
    stamps = sorted({(sec, nsec) for _, sec, nsec in received})
    first, last = (s[0] + 1e-9 * s[1] for s in (stamps[0], stamps[-1]))
    expected = round((last - first) * rate_hz) + 1
    latency = [(arrival - sec - 1e-9 * nsec) * 1e3 for arrival, sec, nsec in received]
    messages = expected
    per_message_us = shares['consumer'] * seconds / messages * 1e6
    return (len(stamps) / expected, percentile(latency, 50), percentile(latency, 99),
            shares['sim'], shares['consumer'], per_message_us)


def monitor_cpu(rclpy, node, rate_hz, seconds, stability_rate_hz, vibration=True,
                executor='own'):
    """Return (monitor CPU share, sim CPU share) with sim_node at rate_hz, /stability at a rate."""
    path = params_file({'rate_hz': float(rate_hz), 'stability_rate_hz': stability_rate_hz,
                        'vibration': {'enabled': vibration}})
    sim = start('crb_stability.ros.sim_node', '--ros-args', '--params-file', path)
    monitor = _consumer('monitor_node', executor, '--ros-args', '--params-file', path)
    try:
        _spin(rclpy, node, WARM_UP_S)
        cpu = CpuMeter(sim=sim, monitor=monitor)
        _spin(rclpy, node, seconds)
        shares = cpu.shares()
    finally:
        stop(sim, monitor)
    return shares['monitor'], shares['sim']


def _tiled_values(n_joints):
    """Return the default arm repeated to ``n_joints``: arms of six, named armK_joint_J."""
    from crb_stability.params import read_params_file, select_joints
    return select_joints(read_params_file(None), [i % 6 for i in range(n_joints)],
                         [f'arm{i // 6 + 1}_joint_{i % 6 + 1}' for i in range(n_joints)])


def main(argv=None):
    parser = argparse.ArgumentParser(description='node benchmarks')
    parser.add_argument('--seconds', type=float, default=10.0, help='measurement window [s]')
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    isolate()
    rclpy, node = collector('bench_collector')
    try:
        rows = []
        for rate in (100, 1000):
            measured = sim_timing(rclpy, node, rate, args.seconds)
            rows.append((rate, measured[0], 100 * (measured[0] / rate - 1), *measured[1:]))
        report('sim_timing', 'sim_node timing, seen by a subscriber in another process',
               ('rate_hz', 'achieved [Hz]', 'error [%]', 'jitter p50 [ms]', 'jitter p99 [ms]',
                'jitter max [ms]', 'sim CPU [core]'), rows)
        rows = []
        # Each consumer on its own executor (the relay: SingleThreadedExecutor; monitor_node:
        # LeanExecutor) and, for issue 22, on rclpy's EventsExecutor (bench/events.py). A relay
        # takes the topics the monitor takes under the same deflection source (bench/relay.py);
        # "joint_states only" is the relay as it was before 2026-12-22.
        only = 'joint_states only'
        for rate, consumer, joints, source, vibration, executor in (
                (100, 'relay', 6, 'dual_encoder', True, 'own'),
                (100, 'relay', 6, 'dual_encoder', True, 'events'),
                (100, 'monitor_node', 6, 'dual_encoder', True, 'own'),
                (100, 'monitor_node', 6, 'dual_encoder', True, 'events'),
                (1000, 'relay', 6, 'dual_encoder', True, 'own'),
                (1000, 'relay', 6, 'dual_encoder', True, 'events'),
                (1000, 'relay', 6, only, True, 'events'),
                (1000, 'relay', 6, 'torque_sensor', True, 'events'),
                (1000, 'monitor_node', 6, 'torque_sensor', True, 'own'),
                (1000, 'monitor_node', 6, 'torque_sensor', True, 'events'),
                (1000, 'monitor_node', 6, 'dual_encoder', True, 'own'),
                (1000, 'monitor_node', 6, 'dual_encoder', True, 'events'),
                (1000, 'monitor_node', 6, 'dual_encoder', False, 'own'),
                (100, 'monitor_node', 96, 'dual_encoder', True, 'own')):
            measured = end_to_end(rclpy, node, rate, args.seconds, consumer, joints,
                                  'dual_encoder' if source == only else source, vibration,
                                  executor, ('-p', 'inputs:=joint_states') if source == only
                                  else ())
            label = consumer if consumer == 'relay' or vibration else f'{consumer}, vibration off'
            rows.append((rate, joints, label, EXECUTORS[consumer, executor], source, *measured))
        for vibration, executor in ((True, 'own'), (True, 'events'), (False, 'own')):
            label = f'monitor_node, 10 Hz out, vibration {"on" if vibration else "off"}'
            rows.append((1000, 6, label, EXECUTORS['monitor_node', executor], 'dual_encoder',
                         float('nan'), float('nan'), float('nan'),
                         *reversed(monitor_cpu(rclpy, node, 1000, args.seconds, 10.0, vibration,
                                               executor)), float('nan')))
        report('end_to_end', 'End to end: sim_node -> consumer -> /stability (rate 0)',
               ('rate_hz', 'joints', 'consumer', 'executor', 'deflection source', 'kept fraction',
                'latency p50 [ms]',
                'latency p99 [ms]', 'sim CPU [core]', 'consumer CPU [core]',
                'consumer CPU per message [us]'), rows)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
