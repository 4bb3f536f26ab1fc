"""launch/graph.launch.py turns the graph file into launch_ros Nodes as `mtrnn-lang bringup` starts them.

launch and launch_ros have no PyPI wheels, so this runs the file against small stand-ins for the few names
it uses (they record what they are given); on a full ROS install `ros2 launch mtrnn_lang graph.launch.py`
runs it for real.
"""
import importlib.util
import sys
import types
from pathlib import Path

import yaml

from mtrnn_lang.nodes.launch import DEFAULT_PARAMS, graph_nodes

LAUNCH_FILE = Path(__file__).resolve().parents[1] / 'launch' / 'graph.launch.py'


class _Recorded:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class _Configuration(_Recorded):
    def perform(self, context):
        return context[self.args[0]]


def _load(monkeypatch):
    modules = {
        'launch': dict(LaunchDescription=_Recorded),
        'launch.actions': dict(DeclareLaunchArgument=_Recorded, OpaqueFunction=_Recorded),
        'launch.substitutions': dict(LaunchConfiguration=_Configuration),
        'launch_ros': {},
        'launch_ros.actions': dict(Node=_Recorded),
        'launch_ros.substitutions': dict(FindPackageShare=lambda pkg: types.SimpleNamespace(
            find=lambda _: str(DEFAULT_PARAMS.parent.parent))),
    }
    for name, attrs in modules.items():
        monkeypatch.setitem(sys.modules, name, types.SimpleNamespace(**attrs))
    spec = importlib.util.spec_from_file_location('graph_launch', LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_launch_file_starts_every_node_of_the_graph_file(monkeypatch):
    module = _load(monkeypatch)
    description = module.generate_launch_description()
    declared = {a.args[0]: a.kwargs['default_value'] for a in description.args[0] if 'default_value' in a.kwargs}
    assert declared['use_sim_time'] == 'true' and declared['params'].endswith('config/graph.yaml')
    nodes = module._nodes({'params': str(DEFAULT_PARAMS), 'use_sim_time': 'true', 'namespace': ''})
    assert [n.kwargs['executable'] for n in nodes] == graph_nodes(DEFAULT_PARAMS)
    packages = {n.kwargs['name']: n.kwargs['package'] for n in nodes}
    assert packages == {'command_parser': 'mtrnn_lang', 'icub_sim_bridge': 'icub_sim_bridge',
                        'mtrnn_controller': 'mtrnn_lang'}
    for n in nodes:
        params_file, overrides = n.kwargs['parameters']
        assert overrides == {'use_sim_time': True} and n.kwargs['respawn'] is True
        ros = yaml.safe_load(Path(params_file).read_text())   # what rcl reads: ros__parameters only
        assert all(set(entry) == {'ros__parameters'} for entry in ros.values())
        assert f'/**/{n.kwargs["name"]}' in ros and '/**' in ros
