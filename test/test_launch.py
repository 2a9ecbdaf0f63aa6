"""The launch file describes sim_node and monitor_node (skipped where launch is not installed)."""

import importlib.util
from pathlib import Path

import pytest

LAUNCH_FILE = Path(__file__).resolve().parent.parent / 'launch' / 'crb_stability.launch.py'


def test_launch_file_starts_both_nodes():
    pytest.importorskip('launch_ros')       # launch_ros needs launch
    from launch_ros.actions import Node
    spec = importlib.util.spec_from_file_location('crb_stability_launch', LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    description = module.generate_launch_description()
    nodes = [entity for entity in description.entities if isinstance(entity, Node)]
    assert len(nodes) == 2
