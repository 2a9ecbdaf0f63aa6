"""The launch file: its arguments and nodes (read statically; run where launch_ros is)."""

import ast
import importlib.util
from pathlib import Path

import pytest

LAUNCH_FILE = Path(__file__).resolve().parent.parent / 'launch' / 'crb_stability.launch.py'


def _calls(name):
    tree = ast.parse(LAUNCH_FILE.read_text(encoding='utf-8'))
    return [node for node in ast.walk(tree) if isinstance(node, ast.Call)
            and getattr(node.func, 'id', getattr(node.func, 'attr', None)) == name]


def test_launch_file_declares_its_arguments_and_passes_them_to_both_nodes():
    # launch and launch_ros are not installable here: the file is checked as source, so a
    # renamed argument or a node without the parameters file fails. It had no use_sim_time
    # (bag replay), always started sim_node, and could not remap joint_states.
    declared = {call.args[0].value: {k.arg: k.value.value for k in call.keywords
                                     if isinstance(k.value, ast.Constant)}
                for call in _calls('DeclareLaunchArgument')}
    assert set(declared) == {'params_file', 'namespace', 'use_sim_time', 'start_sim',
                             'joint_states'}
    assert declared['namespace']['default_value'] == ''
    assert declared['use_sim_time']['default_value'] == 'false'
    # A real arm publishes its own joint states: no second arm from a simulator by default.
    assert declared['start_sim']['default_value'] == 'false'
    assert declared['joint_states']['default_value'] == 'joint_states'
    configurations = {call.args[0].value for call in _calls('LaunchConfiguration')}
    assert configurations == set(declared)
    value = _calls('ParameterValue')[0]
    assert value.args[0].args[0].value == 'use_sim_time'
    assert {k.arg: k.value.id for k in value.keywords} == {'value_type': 'bool'}
    tree = ast.parse(LAUNCH_FILE.read_text(encoding='utf-8'))
    remap, = [node.value.elts[0] for node in ast.walk(tree) if isinstance(node, ast.Assign)
              and node.targets[0].id == 'remappings']
    nodes = [{k.arg: k.value for k in call.keywords} for call in _calls('Node')]
    assert sorted(node['executable'].value for node in nodes) == ['monitor_node', 'sim_node']
    for node in nodes:
        assert node['package'].value == 'crb_stability'
        assert node['namespace'].id == 'namespace'
        first, sim_time = node['parameters'].elts
        assert first.id == 'params_file'
        assert [k.value for k in sim_time.keys] == ['use_sim_time']
        assert [v.id for v in sim_time.values] == ['use_sim_time']
        assert node['remappings'].id == 'remappings'
    sim = next(node for node in nodes if node['executable'].value == 'sim_node')
    condition = sim['condition']
    assert condition.func.id == 'IfCondition' and condition.args[0].args[0].value == 'start_sim'
    assert 'condition' not in next(node for node in nodes
                                   if node['executable'].value == 'monitor_node')
    assert remap.elts[0].value == 'joint_states'
    assert remap.elts[1].func.id == 'LaunchConfiguration'
    assert remap.elts[1].args[0].value == 'joint_states'
    default = next(call for call in _calls('join') if any(
        isinstance(a, ast.Constant) and a.value == 'crb15000.yaml' for a in call.args))
    assert [a.value for a in default.args[1:]] == ['config', 'crb15000.yaml']


def test_launch_file_starts_both_nodes():
    pytest.importorskip('launch_ros')       # launch_ros needs launch; absent from PyPI here
    from launch_ros.actions import Node
    spec = importlib.util.spec_from_file_location('crb_stability_launch', LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    description = module.generate_launch_description()
    nodes = [entity for entity in description.entities if isinstance(entity, Node)]
    assert sorted(node.node_executable for node in nodes) == ['monitor_node', 'sim_node']
