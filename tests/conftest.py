"""Fixtures for graph tests: each test gets its own ROS_DOMAIN_ID and rclpy context."""
import os
import subprocess
import sys

import pytest

from mtrnn_lang.nodes.graph_client import localhost_only, private_domain_id


@pytest.fixture
def ros_env(monkeypatch):
    """Environment of a private graph: its own ROS_DOMAIN_ID, discovery on loopback only."""
    monkeypatch.setenv('ROS_DOMAIN_ID', str(private_domain_id()))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    return localhost_only(dict(os.environ))


@pytest.fixture
def ros_node(ros_env):
    """An rclpy node in its own context on the test's domain."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context, domain_id=int(ros_env['ROS_DOMAIN_ID']))
    node = rclpy.create_node(f'test_client_{os.getpid()}', context=context)
    yield node
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def default_graph(path, nodes, **params):
    """The packaged default graph with only ``nodes`` (and its `/**` entry), each node's parameters updated
    from ``params[node]``, written to ``path``; returns ``path``."""
    import yaml

    from mtrnn_lang.nodes.launch import DEFAULT_PARAMS
    doc = yaml.safe_load(DEFAULT_PARAMS.read_text())
    doc = {k: v for k, v in doc.items() if '*' in k or k in nodes}
    for node, values in params.items():
        doc[node]['ros__parameters'].update(values)
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def mtrnn_lang(*args, env, timeout=60, **kw):
    """Run the console script as a user would; returns the CompletedProcess."""
    return subprocess.run([sys.executable, '-m', 'mtrnn_lang.cli', *args], env=env, timeout=timeout,
                          capture_output=True, text=True, **kw)


def record(out, *args, timeout=600):
    """`mtrnn-lang record --out OUT ARGS`; returns the CompletedProcess."""
    return subprocess.run([sys.executable, '-m', 'mtrnn_lang.cli', 'record', '--out', str(out), *args],
                          capture_output=True, text=True, timeout=timeout)


def record_demos(out, *args, timeout=300):
    """`mtrnn-lang record --out OUT ARGS --workers 2` (a few demonstrations, seconds); fails the test if it fails."""
    r = record(out, *args, '--workers', '2', timeout=timeout)
    assert r.returncode == 0, r.stdout + r.stderr
    return out
