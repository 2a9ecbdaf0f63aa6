"""colcon builds the package as ament_python; its executables resolve the way ros2 run does."""

import os
from pathlib import Path
import shutil
import subprocess
import sys

import pytest

ROOT = Path(__file__).resolve().parent.parent
# What a source checkout of the package holds (no virtualenv, no build outputs).
PACKAGE_ENTRIES = ('package.xml', 'setup.py', 'setup.cfg', 'resource', 'config', 'launch',
                   'crb_stability', 'README.md')
EXECUTABLES = ('sim_node', 'monitor_node', 'bringup', 'stability_view', 'stability_report',
               'stability_analyze', 'stability_fleet')

pytestmark = pytest.mark.ros


@pytest.fixture(scope='module')
def workspace(tmp_path_factory):
    """Build a colcon workspace with this package in src/; return its path."""
    ws = tmp_path_factory.mktemp('ws')
    src = ws / 'src' / 'crb_stability'
    src.mkdir(parents=True)
    for entry in PACKAGE_ENTRIES:
        source = ROOT / entry
        if source.is_dir():
            shutil.copytree(source, src / entry,
                            ignore=shutil.ignore_patterns('__pycache__', '*.pyc'))
        elif source.exists():
            shutil.copy2(source, src / entry)
    colcon = Path(sys.executable).parent / 'colcon'
    listed = subprocess.run([str(colcon), 'list'], cwd=ws, capture_output=True, text=True,
                            timeout=120)
    assert listed.returncode == 0, listed.stderr
    # catkin_pkg must accept package.xml: otherwise colcon silently falls back to plain Python.
    assert '(ros.ament_python)' in listed.stdout, listed.stdout
    built = subprocess.run([str(colcon), 'build', '--event-handlers', 'console_direct-'],
                           cwd=ws, capture_output=True, text=True, timeout=600)
    assert built.returncode == 0, built.stdout + built.stderr
    return ws


def _installed_env(ws):
    """Environment of ``source install/setup.bash``."""
    script = f'source {ws}/install/setup.bash >/dev/null && env -0'
    out = subprocess.run(['bash', '-c', script], capture_output=True, check=True,
                         env=dict(os.environ, AMENT_PREFIX_PATH='')).stdout
    return dict(item.split('=', 1) for item in out.decode().split('\0') if '=' in item)


def test_install_layout(workspace):
    share = workspace / 'install' / 'crb_stability' / 'share' / 'crb_stability'
    assert (share / 'package.xml').is_file()
    assert (share / 'config' / 'crb15000.yaml').is_file()
    assert (share / 'config' / 'my_robot.yaml').is_file()
    assert (share / 'config' / 'crb15000.urdf').is_file()
    index = workspace / 'install' / 'crb_stability' / 'share' / 'ament_index'
    assert (index / 'resource_index' / 'packages' / 'crb_stability').is_file()


@pytest.mark.parametrize('executable', EXECUTABLES)
def test_executables_resolve_like_ros2_run(workspace, executable):
    env = _installed_env(workspace)
    # ros2run: get_package_prefix(package) + lib/<package>/<executable>
    code = ('from ament_index_python.packages import get_package_prefix; '
            'print(get_package_prefix("crb_stability"))')
    prefix = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True,
                            text=True, check=True).stdout.strip()
    assert Path(prefix) == workspace / 'install' / 'crb_stability'
    path = Path(prefix) / 'lib' / 'crb_stability' / executable
    assert path.is_file() and os.access(path, os.X_OK)


def test_installed_sim_node_runs_and_publishes(workspace, listener):
    from sensor_msgs.msg import JointState
    env = _installed_env(workspace)
    exe = workspace / 'install' / 'crb_stability' / 'lib' / 'crb_stability' / 'sim_node'
    joints = listener.subscribe(JointState, 'joint_states')
    # Run from the workspace, away from the source tree, with the installed PYTHONPATH only.
    env['PYTHONPATH'] = os.pathsep.join(p for p in env.get('PYTHONPATH', '').split(os.pathsep)
                                        if p and Path(p).resolve() != ROOT)
    process = subprocess.Popen([str(exe)], cwd=workspace, env=env, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    try:
        assert listener.spin_until(lambda: len(joints) > 5, 20.0), process.stderr
        assert len(joints[-1][1].name) == 6
    finally:
        process.send_signal(2)
        out, err = process.communicate(timeout=10)
    # The defaults came from the installed share directory, found through the ament index.
    installed = workspace / 'install' / 'crb_stability' / 'share' / 'crb_stability'
    assert str(installed / 'config' / 'crb15000.yaml') in err, err
