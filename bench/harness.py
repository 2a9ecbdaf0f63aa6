"""Processes and measurements for the node benchmarks: an isolated DDS domain, CPU shares."""

import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time

import yaml

ROOT = Path(__file__).resolve().parent.parent
CLOCK_TICKS = os.sysconf('SC_CLK_TCK')


def isolate():
    """Give this benchmark run its own DDS domain on loopback (inherited by its processes)."""
    os.environ['ROS_DOMAIN_ID'] = str(101 + os.getpid() % 100)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ['PYTHONPATH'] = os.pathsep.join(
        [str(ROOT)] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p])


def collector(name):
    """Initialise rclpy in this process and return ``(rclpy, node)`` for measuring."""
    import rclpy
    from rclpy.node import Node
    rclpy.init()
    return rclpy, Node(name)


def params_file(values, node_sections=None):
    """Write a parameters file: ``values`` for every node, plus per-node sections."""
    document = {'/**': {'ros__parameters': values}}
    for node, section in (node_sections or {}).items():
        document[node] = {'ros__parameters': section}
    handle = tempfile.NamedTemporaryFile('w', suffix='.yaml', delete=False)
    yaml.safe_dump(document, handle)
    handle.close()
    return handle.name


def start(module, *args):
    """Start ``python -m <module> args`` (quiet); return the Popen."""
    return subprocess.Popen([sys.executable, '-m', module, *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)


def stop(*processes):
    """Stop processes with SIGINT, kill those that hang."""
    for process in processes:
        if process.poll() is None:
            process.send_signal(2)
    for process in processes:
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def cpu_seconds(process):
    """Return user + system CPU time [s] of a running process."""
    with open(f'/proc/{process.pid}/stat', encoding='utf-8') as stream:
        fields = stream.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS


def resident_mb(process):
    """Return the resident set size [MB] of a running process."""
    with open(f'/proc/{process.pid}/status', encoding='utf-8') as stream:
        for line in stream:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024.0
    return float('nan')


class CpuMeter:
    """CPU share of processes over a measurement window (1.0 = one full core)."""

    def __init__(self, **processes):
        self.processes = processes
        self.start()

    def start(self):
        """Start (or restart) the window."""
        self._wall = time.monotonic()
        self._cpu = {name: cpu_seconds(p) for name, p in self.processes.items()}

    def shares(self):
        """Return ``{name: share}`` since the window started."""
        wall = time.monotonic() - self._wall
        return {name: (cpu_seconds(p) - self._cpu[name]) / wall
                for name, p in self.processes.items()}
