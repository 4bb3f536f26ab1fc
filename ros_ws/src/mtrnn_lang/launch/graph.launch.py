"""The graph of `mtrnn-lang bringup` for a full ROS 2 install: `ros2 launch mtrnn_lang graph.launch.py`.

It reads the same graph file (default: the package's config/graph.yaml) and starts each of its nodes with
launch_ros, respawning those whose entry says `respawn: true`, as `mtrnn-lang bringup` does.

Arguments:
  params:=FILE         another graph file
  use_sim_time:=false  the nodes on wall time instead of the simulator's /clock (default true)
  namespace:=/icub     the whole graph under a namespace (/clock stays global)
"""
import tempfile
from importlib.metadata import entry_points
from pathlib import Path

import yaml
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

from mtrnn_lang.nodes.launch import read_graph


def _nodes(context):
    params = Path(LaunchConfiguration('params').perform(context))
    specs, ros_params = read_graph(params)
    # The nodes read the file without the launcher's keys (rcl refuses any but ros__parameters).
    cleaned = Path(tempfile.mkdtemp(prefix='mtrnn_lang_launch_')) / 'ros_params.yaml'
    cleaned.write_text(yaml.safe_dump(ros_params, sort_keys=False))
    use_sim_time = LaunchConfiguration('use_sim_time').perform(context).lower() in ('true', '1', 'yes')
    modules = {ep.name: ep.value for ep in entry_points(group='mtrnn_lang.nodes')}
    return [Node(package=modules[spec.name].split('.')[0], executable=spec.name, name=spec.name,
                 namespace=LaunchConfiguration('namespace'), output='screen',
                 parameters=[str(cleaned), {'use_sim_time': use_sim_time}],
                 respawn=spec.respawn, respawn_delay=float(spec.respawn_delay), respawn_max_retries=spec.respawn_max)
            for spec in specs]


def generate_launch_description():
    default = FindPackageShare('mtrnn_lang').find('mtrnn_lang') + '/config/graph.yaml'
    return LaunchDescription([
        DeclareLaunchArgument('params', default_value=default, description='graph file (a ROS 2 params YAML)'),
        DeclareLaunchArgument('use_sim_time', default_value='true',
                              description="run the nodes on the simulator's /clock"),
        DeclareLaunchArgument('namespace', default_value='', description='namespace of the whole graph'),
        OpaqueFunction(function=_nodes),
    ])
