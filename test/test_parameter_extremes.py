"""
Parameters at their extremes: accepted ones keep the arithmetic finite, the rest are refused.

Refused in one bounded line that names the parameter; and no parameter call from the network
kills the node, starves it or reads a file back to the caller.
"""

import math

from crb_stability.analyze.cli import main as analyze_main
from crb_stability.model import Stream
from crb_stability.monitor import MONITOR_PARAMETERS, StabilityMonitor
from crb_stability.params import ParameterError, read_params_file, resolve
from crb_stability.recording import write_stream
import pytest

DEFAULTS = read_params_file(None)
NAMES = list(DEFAULTS['joint_names'])
NUMERIC = [spec for spec in MONITOR_PARAMETERS if spec.kind in ('float', 'int')]
#: Every parameter a rate or a period follows, and the period it gives [s].
PERIODS = {'stability_rate_hz': lambda v: 1.0 / v if v else None,
           'vibration.rate_hz': lambda v: 1.0 / v, 'stale_timeout': lambda v: v,
           'diagnostics_period': lambda v: v, 'frozen_timeout': lambda v: v or None,
           'max_sample_gap': lambda v: v, 'estimation_window': lambda v: v}


def _bounds(spec):
    """Return the extreme values a spec accepts: its bounds and its smallest non-zero."""
    values = [v for v in (spec.low, spec.high, spec.nonzero_low) if v is not None
              and math.isfinite(v)]
    if spec.low_open:
        values = [math.nextafter(spec.low, math.inf) if v == spec.low else v for v in values]
    return [int(v) if spec.kind == 'int' else float(v) for v in values]


@pytest.mark.parametrize('spec', NUMERIC, ids=[spec.name for spec in NUMERIC])
def test_every_accepted_extreme_builds_a_monitor_with_finite_timing(spec):
    # stability_rate_hz 1e-300 was accepted and exited the node (OverflowError); stale_timeout
    # 1e-300 gave a watchdog of period 0.
    for value in _bounds(spec):
        try:
            values = resolve(dict(DEFAULTS, **{spec.name: value}), MONITOR_PARAMETERS)
            StabilityMonitor.from_values(values)      # what the node checks a change with
        except ParameterError as err:                  # a cross-check: said, and named
            assert len(str(err).splitlines()) == 1
            continue
        if spec.name in PERIODS:
            period = PERIODS[spec.name](values[spec.name])
            assert period is None or 1e-4 <= period <= 1e4, (spec.name, value, period)


@pytest.mark.parametrize('value', [1e-300, -1.0, float('nan'), 1e300, 'x' * 100_000, True])
def test_every_numeric_parameter_refuses_nonsense_in_one_bounded_line(value):
    for spec in NUMERIC:
        if (isinstance(value, float) and spec.low <= value <= spec.high and not spec.low_open
                and spec.nonzero_low is None and not (spec.kind == 'int' and value % 1)):
            continue                                   # in its stated range: an offset, a gain
        with pytest.raises(ParameterError) as raised:
            resolve(dict(DEFAULTS, **{spec.name: value}), MONITOR_PARAMETERS)
        assert raised.value.name == spec.name
        assert len(str(raised.value)) < 400 and '\n' not in str(raised.value)


@pytest.fixture(scope='module')
def recording(tmp_path_factory):
    path = tmp_path_factory.mktemp('extremes') / 'sim'
    write_stream(path, 'mcap', Stream(DEFAULTS, 100.0, 2.0, seed=3), NAMES)
    return path


@pytest.mark.parametrize('name, value', [
    ('stability_rate_hz', '1e-300'), ('vibration.rate_hz', '1e-300'), ('stale_timeout', '1e-300'),
    ('fuzzy.fis_file', '/dev/zero'), ('fuzzy.fis_file', '/proc/self/environ')])
def test_the_analyser_refuses_them_in_one_line(recording, tmp_path, capsys, name, value):
    # The same values had given tracebacks and an empty --out.
    assert analyze_main([str(recording), '--out', str(tmp_path / 'out'),
                         '-p', f'{name}:={value}']) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and name in err[0] and 'Traceback' not in err[0]


def _monitor_values(spec):
    """Return the values a caller on the network might set ``spec`` to."""
    text = ['', 'x' * 100_000, '/proc/self/environ', '/dev/zero', '/etc/shadow']
    numbers = [1e-300, -1e-300, 1e300, -1.0, float('nan'), float('inf'), 0.0]
    arrays = [[1e-300] * 6, [1e300] * 6, [float('nan')] * 6, [1.0] * 1000, ['x'] * 6]
    return {'float': numbers + ['x' * 10_000, True, [1.0]], 'int': [-2 ** 62, 2 ** 62, 1.5],
            'bool': ['yes', 1.0], 'string': text + [5.0],
            'string_array': [['a'] * 3, ['x' * 10_000] * 6, [''] * 6],
            'joint_array': arrays, 'float_array': arrays + [[1e308, -1e308]]}[spec.kind]


def _node_specs(node):
    from crb_stability.params import NODE_SPECS, ROBOT_SPECS, SIM_SPECS
    return MONITOR_PARAMETERS if node == 'monitor_node' else ROBOT_SPECS + SIM_SPECS + NODE_SPECS


@pytest.mark.ros
@pytest.mark.parametrize('node, topic', [('monitor_node', 'stability'),
                                         ('sim_node', 'joint_states')])
def test_no_parameter_call_kills_starves_or_answers_with_a_file(
        start_node, listener, monkeypatch, node, topic):
    from diagnostic_msgs.msg import DiagnosticArray
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState
    monkeypatch.setenv('SECRET_TOKEN', 's3cr3t-7f1e')          # the node's environment
    received = listener.subscribe(DiagnosticArray if node == 'monitor_node' else JointState,
                                  topic)
    process = start_node(node)
    assert listener.spin_until(lambda: received, 20.0)
    settable = [s for s in _node_specs(node) if not s.read_only]
    results = {}
    for round_ in range(max(len(_monitor_values(s)) for s in settable)):
        request = SetParameters.Request()
        chosen = [(s.name, _monitor_values(s)[round_]) for s in settable
                  if round_ < len(_monitor_values(s))]
        request.parameters = [Parameter(name, value=value).to_parameter_msg()
                              for name, value in chosen]
        answer = listener.call(SetParameters, f'/{node}/set_parameters', request,
                               timeout=60.0)
        for (name, value), result in zip(chosen, answer.results):
            results[(name, repr(value)[:40])] = result
        assert process.alive(), process.stop() or process.stderr[-2000:]
    for (name, value), result in results.items():
        assert 's3cr3t' not in result.reason and 'root:' not in result.reason, (name, value)
        assert len(result.reason) < 600 and '\n' not in result.reason, (name, value)
    for name in ('stability_rate_hz', 'stale_timeout', 'vibration.rate_hz', 'diagnostics_period',
                 'rate_hz', 'command_timeout'):
        if (name, '1e-300') in results:
            assert not results[(name, '1e-300')].successful, name
    for path in ('/dev/zero', '/proc/self/environ', '/etc/shadow'):
        if ('fuzzy.fis_file', repr(path)) in results:
            refused = results[('fuzzy.fis_file', repr(path))]
            assert not refused.successful and 'fuzzy.fis_file' in refused.reason
    # And it still publishes.
    received.clear()
    assert listener.spin_until(lambda: len(received) >= 5, 10.0)
    assert process.alive()


@pytest.mark.ros
def test_a_yaml_bomb_never_reaches_rcl(start_node, tmp_path):
    # monitor_node had spent 63 s and 2.6 GB on a 510-byte file before rcl saw it.
    laughs = 'a: &a ["x", "x", "x", "x", "x", "x", "x", "x", "x", "x"]\n' + ''.join(
        f'{chr(98 + k)}: &{chr(98 + k)} [' + ', '.join([f'*{chr(97 + k)}'] * 10) + ']\n'
        for k in range(8)) + '/**:\n  ros__parameters:\n    x: *i\n'
    path = tmp_path / 'laughs.yaml'
    path.write_text(laughs)
    code, _, err = start_node('monitor_node', '--ros-args', '--params-file', str(path)).wait(60)
    assert code == 1
    assert 'Traceback' not in err
    errors = [line for line in err.splitlines() if '[ERROR]' in line]
    assert len(errors) == 1 and 'more than 100000 values' in errors[0], err


@pytest.mark.ros
def test_security_asked_of_wheels_without_it_is_one_line(start_node, monkeypatch):
    # ROS_SECURITY_ENABLE=true with Enforce had ended in an RCLError traceback: the PyPI
    # wheels' Fast DDS has no security libraries.
    monkeypatch.setenv('ROS_SECURITY_ENABLE', 'true')
    monkeypatch.setenv('ROS_SECURITY_STRATEGY', 'Enforce')
    code, _, err = start_node('sim_node').wait(60)
    assert code == 1 and 'Traceback' not in err
    errors = [line for line in err.splitlines() if '[ERROR]' in line]
    assert len(errors) == 1 and 'ROS_SECURITY_ENABLE=true' in errors[0]
    assert 'no security libraries' in errors[0] and 'Security' in errors[0]


@pytest.mark.ros
def test_new_values_are_in_force_while_they_are_applied_and_a_failed_apply_restores(
        rclpy_context):
    # The apply's helpers read the node's values (monitor_node's input hold reads the rate):
    # they must see the new ones; an apply that fails leaves the former ones, applied again.
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from crb_stability.params import ParamSpec
    from crb_stability.ros.node_support import ValidatedParameters
    specs = (ParamSpec('rate', 'float', 'Hz', 'a rate', low=1.0, high=100.0),)
    node = Node('validated_parameters_test')
    try:
        seen = []
        holder = {}

        def apply(values):
            seen.append((values['rate'], holder['params'].values['rate']))
            if values['rate'] == 66.0:
                raise RuntimeError('no')
        node.declare_parameter('rate', 10.0)                 # declared first, as the nodes do
        holder['params'] = ValidatedParameters(node, specs, {'rate': 10.0}, apply)
        assert node.set_parameters([Parameter('rate', value=20.0)])[0].successful
        assert seen == [(20.0, 20.0)]
        node.set_parameters([Parameter('rate', value=66.0)])
        assert seen[1:] == [(66.0, 66.0), (20.0, 20.0)]
        assert holder['params'].values['rate'] == 20.0
    finally:
        node.destroy_node()
