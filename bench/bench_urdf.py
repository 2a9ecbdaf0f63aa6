"""
The arm from its URDF: what robot_description costs the monitor and the analyser.

Measured in one run, with and without ``config/crb15000.urdf`` (M_ii(q) and g(q) by Pinocchio
at every assessment), on the same simulated 6-joint stream (torque sensor):

- the monitor's core at 1 kHz with ``stability_rate_hz`` 0 (an assessment per joint state,
  the URDF's worst case), in blocks of 20 messages (monitor_node's 20 ms input hold), vibration
  monitoring on (the default) and off: CPU per joint state, and the ratio;
- ``stability_analyze`` as a user runs it (a process, its imports, figures and outputs) on a
  1-minute 1 kHz recording written by rosbags, with and without ``--robot-description``: wall
  time, and the speed ratio.

``python -m bench.bench_urdf``
"""

from pathlib import Path
import subprocess
import sys
import tempfile
import time

from crb_stability.model import Stream
from crb_stability.monitor import batch_of, Messages, MONITOR_PARAMETERS, StabilityMonitor
from crb_stability.params import read_params_file, resolve
from crb_stability.recording import write_stream

from .common import report
from .harness import isolate

URDF = Path(__file__).resolve().parents[1] / 'config' / 'crb15000.urdf'
RATE_HZ, CORE_S, ANALYSIS_S, BLOCK = 1000.0, 10.0, 60.0, 20


def _core_us(values, stream, repeat=3):
    """Return the best CPU per joint state [us] of the core over the stream, in blocks."""
    names = tuple(values['joint_names'])
    position, velocity, effort = stream.joint_states()
    stamps = stream.stamps_ns
    blocks = []
    for start in range(0, stamps.size, BLOCK):
        part = slice(start, start + BLOCK)
        messages = list(zip(stamps[part].tolist(), [names] * BLOCK, position[part].tolist(),
                            velocity[part].tolist(), effort[part].tolist()))
        blocks.append((Messages(batch_of(messages), stamps[part]), int(stamps[part][-1])))
    best = []
    for _ in range(repeat):
        monitor = StabilityMonitor.from_values(values)
        begin = time.process_time()
        for block, now in blocks:
            monitor.process(joint_states=block, now_ns=now, assess_each=True)
        best.append(time.process_time() - begin)
    return min(best) / stamps.size * 1e6


def _analyze_s(bag, out, params, urdf=None):
    """Return the wall time [s] of a stability_analyze process on ``bag``."""
    command = [sys.executable, '-m', 'crb_stability.analyze', str(bag), '--out', str(out),
               '--params-file', str(params)]
    if urdf is not None:
        command += ['--robot-description', str(urdf)]
    begin = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True)
    return time.perf_counter() - begin


def main(argv=None):
    isolate()
    defaults = read_params_file(None)
    given = dict(defaults, deflection_source='torque_sensor', stability_rate_hz=0.0)
    urdf = URDF.read_text()
    stream = Stream(defaults, RATE_HZ, CORE_S, seed=1)
    rows = []
    for vibration in (True, False):
        plain = resolve(dict(given, **{'vibration.enabled': vibration}), MONITOR_PARAMETERS)
        described = resolve(dict(plain, robot_description=urdf), MONITOR_PARAMETERS)
        without, with_urdf = _core_us(plain, stream), _core_us(described, stream)
        rows.append(('on' if vibration else 'off', without, with_urdf, with_urdf / without))
    report('urdf_core', f'The monitor at {RATE_HZ:g} Hz, stability_rate_hz 0, blocks of '
           f'{BLOCK}, torque sensor: CPU per joint state with robot_description',
           ('vibration', 'without [us]', 'with the URDF [us]', 'ratio'), rows)
    directory = Path(tempfile.mkdtemp(prefix='bench_urdf_'))
    bag = directory / 'run'
    write_stream(bag, 'mcap', Stream(defaults, RATE_HZ, ANALYSIS_S, seed=2),
                 tuple(defaults['joint_names']))
    params = directory / 'torque.yaml'
    params.write_text('/**:\n  ros__parameters:\n    deflection_source: torque_sensor\n')
    times = {}
    for label, path in (('without', None), ('with', URDF)):
        times[label] = min(_analyze_s(bag, directory / f'out_{label}_{k}', params, path)
                           for k in range(2))
    report('urdf_analyze', f'stability_analyze (a process, figures and outputs) on a '
           f'{ANALYSIS_S:g}-s {RATE_HZ:g} Hz recording, with --robot-description',
           ('without [s]', 'with the URDF [s]', 'speed ratio (without / with)'),
           [(times['without'], times['with'], times['without'] / times['with'])])
    return 0


if __name__ == '__main__':
    sys.exit(main())
