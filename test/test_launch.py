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
    # renamed argument or a node without the parameters file fails.
    declared = {call.args[0].value: {k.arg: k.value.value for k in call.keywords
                                     if isinstance(k.value, ast.Constant)}
                for call in _calls('DeclareLaunchArgument')}
    assert set(declared) == {'params_file', 'namespace'}
    assert declared['namespace']['default_value'] == ''
    configurations = {call.args[0].value for call in _calls('LaunchConfiguration')}
    assert configurations == {'params_file', 'namespace'}
    nodes = [{k.arg: k.value for k in call.keywords} for call in _calls('Node')]
    assert sorted(node['executable'].value for node in nodes) == ['monitor_node', 'sim_node']
    for node in nodes:
        assert node['package'].value == 'crb_stability'
        assert node['namespace'].id == 'namespace'
        assert [element.id for element in node['parameters'].elts] == ['params_file']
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
