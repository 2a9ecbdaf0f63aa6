"""The house: no rclpy in the core, imports one way without circles, rooms of a sane size."""

import ast
from pathlib import Path
import re
import subprocess
import sys

import crb_stability
import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / 'crb_stability'
#: Each subpackage (or top-level module) imports only from layers before its own.
LAYERS = (('errors', 'lazy'), ('bounded_yaml',), ('params', 'targets'),
          ('model', 'fuzzy', 'serde'), ('vibration',), ('monitor', 'recording'),
          ('analyze', 'design_report'), ('ros',))
LAYER_OF = {name: k for k, names in enumerate(LAYERS) for name in names}
#: Where a class or a module asks to be split (the developers' guide).
LARGEST_CLASS, LARGEST_MODULE = 300, 500


def _modules():
    """Return {dotted name: path} of every module of the package (no __main__)."""
    out = {}
    for path in sorted(PACKAGE.rglob('*.py')):
        if path.name == '__main__.py':
            continue
        parts = path.relative_to(ROOT).with_suffix('').parts
        name = '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)
        out[name] = path
    return out


def _imports(name, path):
    """Return the package modules ``name`` imports at its top level or in functions."""
    tree = ast.parse(path.read_text(encoding='utf-8'))
    package = name if path.name == '__init__.py' else name.rpartition('.')[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            base = node.module or ''
            if node.level:
                parts = package.split('.')[:len(package.split('.')) - (node.level - 1)]
                base = '.'.join(parts + ([base] if base else []))
            found.add(base)
            found |= {f'{base}.{alias.name}' for alias in node.names}
        elif isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
    return {m for m in found if m.startswith('crb_stability')}


def test_the_core_imports_no_rclpy():
    # A fresh interpreter imports every module outside crb_stability.ros, then looks.
    core = [name for name in _modules() if not name.startswith('crb_stability.ros')]
    assert len(core) > 40
    code = ('import sys\n' + ''.join(f'import {name}\n' for name in core)
            + "print(sorted(m for m in sys.modules if m == 'rclpy' or m.startswith('rclpy.')))")
    result = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                            cwd=ROOT, check=True)
    assert result.stdout.strip() == '[]'


def test_the_ros_shell_does_import_rclpy():
    # The test above can fail: the same probe sees rclpy when a ROS module is imported.
    code = "import sys, crb_stability.ros.view; print('rclpy' in sys.modules)"
    result = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                            cwd=ROOT, check=True)
    assert result.stdout.strip() == 'True'


def test_imports_go_one_way_through_the_layers():
    modules = _modules()
    wrong = []
    for name, path in modules.items():
        if name == 'crb_stability':
            continue
        own = name.split('.')[1]
        for target in _imports(name, path):
            if target not in modules or target == 'crb_stability':
                continue
            other = target.split('.')[1]
            if other != own and LAYER_OF[other] >= LAYER_OF[own]:
                wrong.append(f'{name} imports {target}')
    assert not wrong
    assert set(LAYER_OF) == {name.split('.')[1] for name in modules if name != 'crb_stability'}


def test_no_import_circle():
    modules = _modules()
    edges = {}
    for name, path in modules.items():
        edges[name] = {t for t in _imports(name, path) if t in modules and t != name
                       # a package re-exporting its own modules is not a circle
                       and not (path.name == '__init__.py' and t.startswith(name + '.'))}
    circles = []
    for start in edges:
        stack, seen = [start], set()
        while stack:
            node = stack.pop()
            for nxt in edges[node]:
                if nxt == start:
                    circles.append(start)
                elif nxt not in seen:
                    seen.add(nxt)
                    stack.append(nxt)
    assert not circles


def test_no_room_is_too_big():
    too_big = []
    for path in PACKAGE.rglob('*.py'):
        source = path.read_text(encoding='utf-8')
        if len(source.splitlines()) > LARGEST_MODULE:
            too_big.append(f'{path.name}: {len(source.splitlines())} lines')
        for node in ast.walk(ast.parse(source)):
            if isinstance(node, ast.ClassDef):
                size = node.end_lineno - node.lineno + 1
                if size > LARGEST_CLASS:
                    too_big.append(f'{path.name}:{node.name}: {size} lines')
    assert not too_big


@pytest.mark.parametrize('package', sorted(n for n, p in _modules().items()
                                           if p.name == '__init__.py'))
def test_every_subpackage_declares_its_api(package):
    import importlib
    module = importlib.import_module(package)
    for name in module.__all__:
        assert hasattr(module, name), f'{package}.__all__ names {name}, which it lacks'
    defined = {n for n, v in vars(module).items()
               if not n.startswith('_') and getattr(v, '__module__', '').startswith(package)}
    assert defined <= set(module.__all__), defined - set(module.__all__)


def test_the_version_is_the_one_of_setup_and_package_xml():
    setup = (ROOT / 'setup.py').read_text(encoding='utf-8')
    package_xml = (ROOT / 'package.xml').read_text(encoding='utf-8')
    assert re.search(r"version='([^']+)'", setup).group(1) == crb_stability.__version__
    assert re.search(r'<version>([^<]+)</version>', package_xml).group(1) == \
        crb_stability.__version__


#: The rosdep key of each third-party module imported (the rest are pip-only: package.xml's
#: "pip-exec:" and "pip-test:" lists).
ROSDEP_KEY = {'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'yaml': 'python3-yaml',
              'matplotlib': 'python3-matplotlib', 'pytest': 'python3-pytest',
              'hypothesis': 'python3-hypothesis'}


def _third_party(*roots):
    """Return the top-level third-party modules imported by the .py files under ``roots``."""
    local = {'crb_stability', 'bench', 'conftest'} | {p.stem for p in (ROOT / 'test').glob('*.py')}
    found = set()
    for root in roots:
        for path in (ROOT / root).rglob('*.py'):
            for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
                if isinstance(node, ast.Import):
                    found |= {alias.name for alias in node.names}
                elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
                    found.add(node.module)
                    if node.module == 'backports':          # a namespace: its modules count
                        found |= {f'backports.{alias.name}' for alias in node.names}
    tops = {name.split('.')[0] for name in found} | {name for name in found
                                                     if name.startswith('backports.')}
    return {m for m in tops - local - {'backports'}
            if m not in sys.stdlib_module_names and m != 'compression'}


def test_package_xml_declares_every_dependency_the_code_imports():
    # package.xml had no launch/launch_ros (the installed launch file imports them), nothing
    # for dask/distributed (stability_fleet died with a traceback), and lacked hypothesis,
    # std_srvs, rosgraph_msgs and launch_ros that the tests import.
    import xml.etree.ElementTree as ElementTree
    text = (ROOT / 'package.xml').read_text(encoding='utf-8')
    tree = ElementTree.fromstring(text)
    exec_keys = {e.text for e in tree.findall('exec_depend')}
    test_keys = {e.text for e in tree.findall('test_depend')} | exec_keys
    pip = {kind: set(re.search(rf'<!-- pip-{kind}: ([^>]*) -->', text).group(1).split())
           for kind in ('exec', 'test')}

    def missing(modules, keys, pip_only):
        return sorted(m for m in modules
                      if ROSDEP_KEY.get(m, m) not in keys and m not in pip_only)
    runtime = _third_party('crb_stability', 'launch')
    assert {'dask', 'distributed', 'launch', 'launch_ros', 'rosbags'} <= runtime
    assert missing(runtime, exec_keys, pip['exec']) == []
    assert missing(_third_party('test'), test_keys, pip['exec'] | pip['test']) == []
    # And nothing declared that no code imports (ament_* are the linters' test entry points).
    used = {ROSDEP_KEY.get(m, m) for m in _third_party('crb_stability', 'launch', 'test')}
    assert sorted(exec_keys - used) == [] and sorted(pip['exec'] - runtime) == []
    # Every pip-only one is pinned where CI installs from.
    pinned = (ROOT / 'requirements.txt').read_text() + (ROOT / 'constraints.txt').read_text()
    names = {'skfuzzy': 'scikit-fuzzy', 'distributed': 'dask[distributed]'}
    for module in pip['exec'] | pip['test']:
        assert re.search(rf'^{re.escape(names.get(module, module))}==', pinned, re.M), module


@pytest.mark.parametrize('module, absent', [
    ('crb_stability.ros.sim_node', ('crb_stability.monitor.core', 'crb_stability.vibration.bands',
                                    'scipy.signal', 'scipy.stats', 'matplotlib')),
    ('crb_stability.ros.view', ('crb_stability.monitor.core', 'scipy.signal', 'matplotlib')),
    ('crb_stability.ros.monitor_node', ('matplotlib', 'rosbags', 'dask')),
])
def test_each_executable_imports_what_it_runs(module, absent):
    # crb_stability.ros's __init__ imported monitor_node, so sim_node paid for the monitor,
    # the vibration estimator and scipy.signal (1.1 s of its 1.1 s start here), and
    # "python -m crb_stability.ros.sim_node" warned that the module was already imported.
    code = (f'import sys, warnings; warnings.simplefilter("error"); import {module}; '
            f'print(sorted(m for m in {absent!r} if m in sys.modules))')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         cwd=ROOT, check=True)
    assert out.stdout.strip() == '[]', out.stdout
