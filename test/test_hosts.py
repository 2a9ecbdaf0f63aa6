"""
The nodes on separate network hosts over DDS: network namespaces on one Ethernet segment.

Each host is a network namespace with one veth into a bridge (the "switch", a namespace of its
own), an address from 198.18.0.0/15 (RFC 2544 benchmarking, never a real network's) and a route
for multicast, so DDS discovers over the link as on a LAN (``ROS_AUTOMATIC_DISCOVERY_RANGE=
SUBNET``). ``FASTDDS_BUILTIN_TRANSPORTS=UDPv4``: the namespaces share /dev/shm, and Fast DDS's
shared memory would bypass the link. Loss is an nftables ``numgen random`` drop rule on a host's
input; a partition is its link down. Every namespace, link and rule is removed afterwards, also
when a test fails; without root, ``ip netns`` or ``nft`` the tests skip and say why.
"""

import json
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import threading
import time

from crb_stability.monitor import batch_of, Messages, MONITOR_PARAMETERS, StabilityMonitor
from crb_stability.params import read_params_file, resolve
import numpy as np
import pytest

pytestmark = pytest.mark.ros

HERE = Path(__file__).resolve().parent
PACKAGE_ROOT = HERE.parent
DEFAULTS = read_params_file(None)
STALE = 3
STARTUP_TIMEOUT_S = 60.0


def _run(*command):
    return subprocess.run(command, capture_output=True, text=True, check=False)


def _why_no_hosts():
    """Return why network namespaces cannot be made here, or None."""
    if os.geteuid() != 0:
        return 'needs root for ip netns'
    for tool in ('ip', 'nft'):
        if shutil.which(tool) is None:
            return f'needs {tool} (iproute2, nftables: .ci/run installs them)'
    name = f'crbprobe{os.getpid()}'
    made = _run('ip', 'netns', 'add', name)
    _run('ip', 'netns', 'delete', name)
    return None if made.returncode == 0 else f'ip netns add failed: {made.stderr.strip()}'


WHY_NOT = _why_no_hosts()
needs_hosts = pytest.mark.skipif(WHY_NOT is not None, reason=f'no test hosts: {WHY_NOT}')


class Process:
    """A program run on a host; a probe's JSON lines are collected as they come."""

    def __init__(self, namespace, args, env, log_path, probe=False):
        command = ['ip', 'netns', 'exec', namespace, sys.executable, *args]
        self.records = []
        self.log_path = log_path
        self.log = open(log_path, 'w', encoding='utf-8')
        self.process = subprocess.Popen(command, env=env, text=True, stderr=self.log,
                                        stdout=subprocess.PIPE if probe else self.log)
        if probe:
            self.reader = threading.Thread(target=self._read, daemon=True)
            self.reader.start()

    def _read(self):
        for line in self.process.stdout:
            self.records.append(json.loads(line))

    def of(self, topic):
        """Return the records of ``topic`` so far."""
        return [r for r in list(self.records) if r['topic'] == topic]

    def stop(self):
        """SIGINT, then kill; return the exit code."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
            try:
                self.process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        if getattr(self, 'reader', None) is not None:
            self.reader.join(timeout=5)
        self.log.close()
        return self.process.returncode


class Lan:
    """Hosts on one Ethernet segment: a bridge in a switch namespace, one veth per host."""

    def __init__(self, hosts, tmp_path):
        tag = f'{os.getpid() % 100000}'
        self.tmp_path = tmp_path
        self.switch = f'crb{tag}sw'
        self.namespaces = {}
        self.ports = {}
        self.processes = []
        self.env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET',
                        FASTDDS_BUILTIN_TRANSPORTS='UDPv4', PYTHONUNBUFFERED='1',
                        PYTHONPATH=str(PACKAGE_ROOT))
        self.env.pop('ROS_STATIC_PEERS', None)
        self._made = []
        try:
            self._sh('ip', 'netns', 'add', self.switch)
            self._made.append(self.switch)
            self._sh('ip', '-n', self.switch, 'link', 'add', 'br0', 'type', 'bridge',
                     'mcast_snooping', '0')
            self._sh('ip', '-n', self.switch, 'link', 'set', 'br0', 'up')
            for i, host in enumerate(hosts):
                namespace = f'crb{tag}{host}'
                self._sh('ip', 'netns', 'add', namespace)
                self._made.append(namespace)
                port = f'c{tag}p{i}'
                self._sh('ip', 'link', 'add', port, 'type', 'veth', 'peer', 'name', 'eth0',
                         'netns', namespace)
                self._sh('ip', 'link', 'set', port, 'netns', self.switch)
                self._sh('ip', '-n', self.switch, 'link', 'set', port, 'master', 'br0', 'up')
                self._sh('ip', '-n', namespace, 'addr', 'add', f'198.18.0.{i + 1}/24',
                         'dev', 'eth0')
                self._sh('ip', '-n', namespace, 'link', 'set', 'lo', 'up')
                self._sh('ip', '-n', namespace, 'link', 'set', 'eth0', 'up')
                self._sh('ip', '-n', namespace, 'route', 'add', '224.0.0.0/4', 'dev', 'eth0')
                self.namespaces[host] = namespace
                self.ports[host] = port
        except Exception:
            self.close()
            raise

    def _sh(self, *command):
        result = _run(*command)
        if result.returncode != 0:
            raise RuntimeError(f'{" ".join(command)}: {result.stderr.strip()}')

    def start(self, host, *args, probe=False):
        """Run ``python args`` on ``host``; a probe (``host_probe.py``) collects records."""
        log = self.tmp_path / f'{host}-{len(self.processes)}.log'
        process = Process(self.namespaces[host], args, self.env, log, probe)
        self.processes.append(process)
        return process

    def node(self, host, module, *ros_args):
        """Run ``crb_stability.<module>`` on ``host``."""
        return self.start(host, '-m', f'crb_stability.ros.{module}', '--ros-args', *ros_args)

    def probe(self, host, *topics):
        """Run a listener on ``host`` for ``topics`` (``name:kind``); wait until it runs."""
        probe = self.start(host, str(HERE / 'host_probe.py'), *topics, probe=True)
        end = time.monotonic() + 30.0
        while not probe.records and time.monotonic() < end:
            time.sleep(0.05)
        assert probe.records, probe.log_path.read_text()
        return probe

    def lose(self, host, percent):
        """Drop ``percent`` % of the UDP packets arriving on ``host``'s link, at random."""
        namespace = self.namespaces[host]
        self._sh('ip', 'netns', 'exec', namespace, 'nft', 'add', 'table', 'inet', 'crbloss')
        self._sh('ip', 'netns', 'exec', namespace, 'nft', 'add', 'chain', 'inet', 'crbloss',
                 'input', '{ type filter hook input priority 0 ; }')
        self._sh('ip', 'netns', 'exec', namespace, 'nft', 'add', 'rule', 'inet', 'crbloss',
                 'input', 'iifname', 'eth0', 'meta', 'l4proto', 'udp', 'numgen', 'random',
                 'mod', '100', '<', str(percent), 'drop')

    def link(self, host, up):
        """Connect or cut ``host`` from the segment (its switch port up or down)."""
        self._sh('ip', '-n', self.switch, 'link', 'set', self.ports[host],
                 'up' if up else 'down')

    def close(self):
        """Stop every process; delete every namespace (their links and rules go with them)."""
        for process in self.processes:
            process.stop()
        for namespace in reversed(self._made):
            _run('ip', 'netns', 'delete', namespace)
        self._made = []


@pytest.fixture
def lan(tmp_path):
    made = []

    def build(*hosts):
        made.append(Lan(hosts, tmp_path))
        return made[-1]

    try:
        yield build
    finally:
        for network in made:
            network.close()
        leftovers = [n for n in _run('ip', 'netns', 'list').stdout.split()
                     if n.startswith(f'crb{os.getpid() % 100000}')]
        assert not leftovers, leftovers


def _wait(condition, timeout, what):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return
        time.sleep(0.05)
    raise AssertionError(f'timed out waiting for {what}')


def _graded(record):
    return all(level != STALE for level in record['level'])


def _core_reference(joint_states, motor_states, values=None):
    """Return the live core's grading of a recorded stream (motor state first, as sim_node)."""
    values = resolve(dict(DEFAULTS, stability_rate_hz=0.0, **(values or {})),
                     MONITOR_PARAMETERS)
    monitor = StabilityMonitor.from_values(values)
    motors = {m['stamp']: m for m in motor_states}
    out = {}
    for joint in joint_states:
        stamp = joint['stamp']
        now = stamp
        if stamp in motors:
            motor = motors[stamp]
            monitor.process(motor_states=Messages(batch_of([(
                stamp, motor['name'], motor['position'], motor['velocity'], motor['effort'])]),
                np.array([now], dtype=np.int64)), now_ns=now)
        result = monitor.process(joint_states=Messages(batch_of([(
            stamp, joint['name'], joint['position'], joint['velocity'], joint['effort'])]),
            np.array([now], dtype=np.int64)), now_ns=now, assess_each=True)
        for k in range(len(result)):
            if result.valid[k].all():
                out[int(result.stamp_ns[k])] = (result.score[k].copy(),
                                                result.acceleration[k].copy(),
                                                result.deflection[k].copy())
    return out


def _live(record):
    values = record['values']
    return tuple(np.array([float(v[key]) for v in values])
                 for key in ('score', 'acceleration', 'deflection'))


@needs_hosts
def test_a_monitor_on_another_host_grades_as_the_core_does(lan):
    net = lan('a', 'b')
    probe_a = net.probe('a', 'joint_states:joint_state', 'motor_states:joint_state')
    probe_b = net.probe('b', 'stability:stability')
    net.node('a', 'sim_node')
    # A motor state may wait up to 0.5 s for its exact partner: on a loaded machine the pairing
    # stays exact, so the result depends on the stream alone. And the inputs are taken reliable
    # (a QoS override): best effort, a burst across the link could drop a sample the
    # reference has, and the fits around it then differ (seen: 4e-5 of a score).
    net.node('b', 'monitor_node', '-p', 'stability_rate_hz:=0.0',
             '-p', 'motor_state_max_age:=0.5',
             '-p', 'qos_overrides./joint_states.subscription.reliability:=reliable',
             '-p', 'qos_overrides./motor_states.subscription.reliability:=reliable')
    # Each probe matches the simulator at its own time: compare from 0.6 s (the fit window
    # and the pairing age) after the first joint state probe a heard, when the monitor's
    # windows hold only samples the reference has too.
    _wait(lambda: len(_heard_since(probe_a, probe_b, 0.6)) >= 300, STARTUP_TIMEOUT_S,
          '300 graded arrays on host b of the stream host a heard')
    reference = _core_reference(probe_a.of('joint_states'), probe_a.of('motor_states'),
                                {'motor_state_max_age': 0.5})
    compared = 0
    for record in _heard_since(probe_a, probe_b, 0.6):
        if record['stamp'] in reference:
            for live, core in zip(_live(record), reference[record['stamp']]):
                np.testing.assert_allclose(live, core, rtol=1e-9, atol=1e-12)
            compared += 1
    assert compared >= 250


def _heard_since(probe_a, probe_b, seconds):
    """
    Return the graded arrays on b stamped ``seconds`` or more after both began.

    Both: the first joint state a heard, and the first b graded (sim_node starts in 0.6 s,
    monitor_node in 1.6 s: the simulator may publish a second before the monitor listens,
    and the monitor's first windows then lack samples the reference has).
    """
    stamps = [r['stamp'] for r in probe_a.of('joint_states')]
    graded = [r for r in probe_b.of('stability') if _graded(r)]
    if not stamps or not graded:
        return []
    start = max(min(stamps), min(r['stamp'] for r in graded)) + round(seconds * 1e9)
    return [r for r in graded if r['stamp'] >= start]


def _relative_rms(live, reference):
    """RMS of (live - reference) over RMS of the reference, per joint."""
    live, reference = np.array(live), np.array(reference)
    return np.sqrt(np.mean((live - reference) ** 2, axis=0) / np.mean(reference ** 2, axis=0))


@needs_hosts
@pytest.mark.parametrize('percent', [5, 20])
def test_random_loss_costs_samples_not_grades(lan, percent):
    net = lan('a', 'b')
    net.lose('b', percent)
    probe_a = net.probe('a', 'joint_states:joint_state', 'motor_states:joint_state')
    probe_b = net.probe('b', 'stability:stability')
    net.node('a', 'sim_node')
    net.node('b', 'monitor_node', '-p', 'stability_rate_hz:=0.0')
    _wait(lambda: len(_heard_since(probe_a, probe_b, 0.6)) >= 500, STARTUP_TIMEOUT_S,
          '500 graded arrays on host b of the stream host a heard')
    arrays = probe_b.of('stability')
    first = next(i for i, r in enumerate(arrays) if _graded(r))
    # Random loss at 100 Hz never leaves a joint a whole stale_timeout without data.
    assert all(_graded(r) for r in arrays[first:])
    # Every graded status comes from data younger than stale_timeout when it arrives.
    assert max(r['t'] - r['stamp'] * 1e-9 for r in arrays[first:]) < DEFAULTS['stale_timeout']
    # The acceleration against the monitor fed everything (host a heard the whole stream).
    reference = _core_reference(probe_a.of('joint_states'), probe_a.of('motor_states'))
    pairs = [(_live(r)[1], reference[r['stamp']][1]) for r in _heard_since(probe_a, probe_b, 0.6)
             if r['stamp'] in reference]
    assert len(pairs) >= 400
    error = _relative_rms(*zip(*pairs))
    print(f'\n{percent} % loss: acceleration RMS error {100 * error.max():.2f} % (worst joint) '
          f'against the loss-free stream, {len(pairs)} arrays')
    assert np.all(error < 0.05)


@needs_hosts
def test_a_partition_makes_every_joint_stale_and_the_link_back_grades_again(lan):
    net = lan('a', 'b')
    probe_b = net.probe('b', 'stability:stability')
    net.node('a', 'sim_node')
    net.node('b', 'monitor_node')                          # 10 Hz, stale_timeout 1 s
    _wait(lambda: sum(map(_graded, probe_b.of('stability'))) >= 20, STARTUP_TIMEOUT_S,
          'graded arrays on host b')
    stale_timeout = DEFAULTS['stale_timeout']
    cut = time.time()
    net.link('a', up=False)
    time.sleep(3.0)
    joined = time.time()
    net.link('a', up=True)
    _wait(lambda: any(_graded(r) and r['t'] > joined for r in probe_b.of('stability')), 60.0,
          'graded arrays after the partition')
    arrays = probe_b.of('stability')
    stale_at = next(r['t'] for r in arrays if r['t'] > cut and not any(
        level != STALE for level in r['level']))
    back_at = next(r['t'] for r in arrays if r['t'] > joined and _graded(r))
    print(f'\npartition: every joint STALE {stale_at - cut:.2f} s after the cut; graded again '
          f'{back_at - joined:.2f} s after the link came back')
    assert stale_at - cut <= stale_timeout + 0.5
    # At no time is a status graded from data older than stale_timeout (its stamp says which
    # data; 0.1 s for the array's delivery on the host).
    for record in arrays:
        for level in record['level']:
            if level != STALE:
                assert record['t'] - record['stamp'] * 1e-9 <= stale_timeout + 0.1
    assert all(not _graded(r) for r in arrays if cut + stale_timeout + 0.5 < r['t'] < joined)


@needs_hosts
def test_a_fleet_of_three_arms_each_monitored_from_one_host(lan):
    net = lan('arm1', 'arm2', 'arm3', 'monitor')
    topics = [f'/arm{i}/{t}:{k}' for i in (1, 2, 3)
              for t, k in (('stability', 'stability'), ('joint_states', 'joint_state'))]
    probe = net.probe('monitor', *topics)
    # Different motions: a 0.5 V sine, the default 6 V sine, a 20 V chirp.
    profiles = {1: ('sine', 0.5), 2: ('sine', 6.0), 3: ('chirp', 20.0)}
    for i, (profile, volts) in profiles.items():
        net.node(f'arm{i}', 'sim_node', '-r', f'__ns:=/arm{i}', '-p',
                 f'voltage_profile:={profile}', '-p', f'voltage_amplitude:={[volts] * 6}',
                 '-p', 'sensor_noise_std:=0.0')
        net.node('monitor', 'monitor_node', '-r', f'__ns:=/arm{i}')

    def heard(i):
        # Each arm's graded arrays stamped within the joint states the probe heard too (it
        # may match a simulator later than the monitor does).
        stamps = [r['stamp'] for r in probe.of(f'/arm{i}/joint_states')]
        return [r for r in probe.of(f'/arm{i}/stability') if _graded(r) and stamps
                and min(stamps) <= r['stamp'] <= max(stamps)]
    _wait(lambda: all(len(heard(i)) >= 20 for i in (1, 2, 3)), STARTUP_TIMEOUT_S,
          'every arm graded')
    # The probe keeps hearing while the test reads, so a later array can carry a joint state
    # newer than a set read before. Each simulator stamps start + k * 10 ms (100 Hz): a stamp
    # is one of arm i's joint states when it lies on arm i's lattice; a stamp of another arm
    # (another start) or of no joint state still fails.
    first = {i: min(r['stamp'] for r in probe.of(f'/arm{i}/joint_states')) for i in (1, 2, 3)}

    def of_arm(j, stamp):
        return (stamp - first[j]) % 10_000_000 == 0

    assert len({stamp % 10_000_000 for stamp in first.values()}) == 3      # three lattices
    medians = {}
    for i in (1, 2, 3):
        graded = [r for r in probe.of(f'/arm{i}/stability') if _graded(r)]
        # ... stamped with its own joint states, never another arm's.
        assert len(graded) >= 20 and all(of_arm(i, r['stamp']) for r in graded)
        assert not any(of_arm(j, r['stamp']) for r in graded for j in (1, 2, 3) if j != i)
        medians[i] = np.median([_live(r)[1] for r in graded])
    # ... and its grades reflect its own motion: the larger the voltage, the larger the
    # acceleration.
    assert 0.0 < medians[1] < medians[2] < medians[3]


@needs_hosts
def test_reliable_stability_loses_nothing_across_a_lossy_link(lan):
    net = lan('a', 'b')
    for host in ('a', 'b'):
        net.lose(host, 5)
    near = net.probe('b', 'stability:stability')
    far = net.probe('a', 'stability:stability')
    net.node('a', 'sim_node')
    monitor = net.node('b', 'monitor_node', '-p', 'stability_rate_hz:=50.0')

    def since_both_heard():
        # Both probes are reliable subscribers, matched to the monitor at their own times
        # (discovery over the lossy link takes a while, on either host), and a reader may miss
        # a sample written while it was being matched: compare from 1 s after the first array
        # both heard.
        near_arrays = [(r['stamp'], tuple(r['level'])) for r in near.of('stability')]
        far_arrays = [(r['stamp'], tuple(r['level'])) for r in far.of('stability')]
        if not near_arrays or not far_arrays:
            return [], []
        first = max(near_arrays[0][0], far_arrays[0][0]) + 10 ** 9
        return ([a for a in near_arrays if a[0] >= first],
                [a for a in far_arrays if a[0] >= first])

    _wait(lambda: len(since_both_heard()[1]) >= 300, STARTUP_TIMEOUT_S,
          '300 arrays on host a since both probes heard the monitor')
    # Compared up to the 300th array host a heard (host b's own probe may not have it yet).
    last = since_both_heard()[1][299][0]
    # A lost sample is sent again only while its writer lives: keep the monitor running 3.5 s
    # more (beyond Fast DDS's 3 s heartbeat period), and compare up to `last`.
    _wait(lambda: since_both_heard()[0][-1][0] >= last + 3.5e9, STARTUP_TIMEOUT_S,
          'the monitor publishing 3.5 s more')
    assert monitor.stop() == 0
    near_arrays, far_arrays = (
        [a for a in arrays if a[0] <= last] for arrays in since_both_heard())
    # Every array the monitor published (its own host hears them over loopback) arrived across
    # the link, in order.
    assert len(far_arrays) >= 300
    assert far_arrays == near_arrays
    print(f'\nreliable /stability across 5 % loss: {len(far_arrays)} of '
          f'{len(near_arrays)} arrays arrived')
