"""Benchmark figures measured over a running graph (real DDS, rclpy)."""
from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

from . import Figure


def parser_figures(n_commands: int = 500, window: int = 8) -> list[Figure]:
    """parser.commands_per_second: commands parsed and answered over real DDS.

    The parser runs in its own process on a private ROS domain; this process keeps
    ``window`` commands in flight and counts /command_status replies.
    """
    import rclpy
    from diagnostic_msgs.msg import DiagnosticStatus
    from rclpy.context import Context
    from std_msgs.msg import String

    from icub_sim_bridge.names import Node, Topic

    from ..nodes.graph_client import localhost_only, private_domain_id, spin_until
    from ..nodes.launch import DEFAULT_PARAMS, Graph

    domain = private_domain_id()
    env = localhost_only(dict(os.environ, ROS_DOMAIN_ID=str(domain)))
    with tempfile.TemporaryDirectory() as logs:
        graph = Graph(DEFAULT_PARAMS, env=env, log_dir=Path(logs)).start([Node.PARSER])
        context = Context()
        rclpy.init(context=context, domain_id=domain)
        node = rclpy.create_node('bench_parser_client', context=context)
        try:
            replies = []
            pub = node.create_publisher(String, Topic.COMMAND, 100)
            sub = node.create_subscription(DiagnosticStatus, Topic.COMMAND_STATUS, replies.append, 100)
            if not spin_until(node, lambda: pub.get_subscription_count() and sub.get_publisher_count(),
                               60.0):
                raise RuntimeError('command_parser did not come up for the benchmark')
            commands = ['lift the ball', 'please push the red car', 'slide left the tractor', 'fly kite']
            sent = 0
            start = time.perf_counter()
            while len(replies) < n_commands:
                while sent < n_commands and sent - len(replies) < window:
                    pub.publish(String(data=commands[sent % len(commands)]))
                    sent += 1
                if not spin_until(node, lambda s=len(replies): len(replies) > s, 10.0):  # noqa: B008 - binds now
                    raise RuntimeError(f'parser stopped answering after {len(replies)} commands')
            elapsed = time.perf_counter() - start
        finally:
            node.destroy_node()
            rclpy.try_shutdown(context=context)
            graph.stop()
    return [Figure('parser.commands_per_second', n_commands / elapsed, 'commands/s', '>= 100',
                   f'{n_commands} commands, {window} in flight, parser in its own process')]
