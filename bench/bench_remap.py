"""
The cost of joint states whose names come in another order than ``joint_names``.

``python -m bench.bench_remap``. joint_state_broadcaster publishes its joints in its own order
(often alphabetical), with a gripper's joints among them; the monitor maps each layout of names
onto its joints once (:class:`crb_stability.monitor.Layouts`) and scatters every message through
it. CPU per second of a 500 Hz stream [% of a core], from the serialized messages (CDR decode
included) to /stability's assessments at 10 Hz, in blocks as monitor_node takes them (one
message each; 10, as its input hold makes them at 500 Hz); the reference is the same stream in
the configured order, measured in the same run (best of 3). Vibration monitoring off.
"""

import sys
import time

from crb_stability.monitor import Messages, MONITOR_PARAMETERS, StabilityMonitor
from crb_stability.params import read_params_file, resolve
from crb_stability.recording import serializer
from crb_stability.serde import JointStateDecoder
import numpy as np

from .common import report

RATE_HZ, SECONDS, ASSESS_HZ = 500.0, 10.0, 10.0


def _values():
    return resolve(dict(read_params_file(None), deflection_source='torque_sensor',
                        **{'vibration.enabled': False}), MONITOR_PARAMETERS)


def _stream(names, order, extra):
    """Return the serialized messages and their stamps [ns] of a stream published in ``order``."""
    _, serialize = serializer('mcap')
    rng = np.random.default_rng(0)
    n = int(SECONDS * RATE_HZ)
    columns = [names.index(name) for name in order]
    fields = rng.normal(size=(3, n, len(names)))[:, :, columns]
    padded = np.concatenate([fields, np.zeros((3, n, len(extra)))], axis=2)
    published = list(order) + list(extra)
    stamps = 1_700_000_000_000_000_000 + np.arange(n, dtype=np.int64) * int(1e9 / RATE_HZ)
    return [serialize(int(s), published, *(np.ascontiguousarray(f) for f in padded[:, i]))
            for i, s in enumerate(stamps)], stamps


def _cpu(values, raw, stamps, block):
    """Return the CPU [s] per second of stream of the monitor fed ``raw`` in blocks."""
    monitor = StabilityMonitor.from_values(values)
    decoder = JointStateDecoder(False)
    period = int(1e9 / ASSESS_HZ)
    next_tick = int(stamps[0]) + period
    started = time.process_time()
    for a in range(0, len(raw), block):
        arrival = stamps[a:a + block] + 100_000
        now = int(arrival[-1])
        ticks = []
        while next_tick <= now:
            ticks.append(next_tick)
            next_tick += period
        monitor.process(joint_states=Messages(decoder.decode(raw[a:a + block]), arrival),
                        now_ns=now, assess_at=ticks)
    return (time.process_time() - started) / SECONDS


def main(argv=None):
    values = _values()
    names = list(values['joint_names'])
    orders = (('configured (reference)', names, ()),
              ('reversed', names[::-1], ()),
              ('shuffled, a gripper joint among them', [names[i] for i in (3, 0, 5, 1, 4, 2)],
               ('gripper_finger_joint',)))
    streams = [(label, *_stream(names, order, extra)) for label, order, extra in orders]
    rows = []
    for block in (1, 10):
        reference = None
        for label, raw, stamps in streams:
            cpu = min(_cpu(values, raw, stamps, block) for _ in range(3))
            reference = cpu if reference is None else reference
            rows.append([block, label, 100 * cpu, cpu / reference])
    report('remap', f'Joint states in another order: CPU at {RATE_HZ:g} Hz, 6 joints, '
           f'/stability at {ASSESS_HZ:g} Hz (decode and core, in process, best of 3)',
           ['messages a block', 'names as published', 'CPU [% of a core]',
            'x configured order'], rows)
    return 0


if __name__ == '__main__':
    sys.exit(main())
