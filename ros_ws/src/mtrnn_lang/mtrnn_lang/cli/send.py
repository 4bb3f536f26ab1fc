"""Publish a command on /command and print the parser's answer.

Exit status: 0 accepted, 1 rejected, 2 nobody answered within --timeout.
"""
from __future__ import annotations

import os


def add_arguments(parser):
    parser.add_argument('text', help='the command, e.g. "lift the ball"')
    parser.add_argument('--timeout', type=float, default=10.0,
                        help='seconds to wait for the parser (default: %(default)s)')


def run(args) -> int:
    import rclpy

    from ..nodes.graph_client import CommandClient

    rclpy.init()
    node = rclpy.create_node(f'mtrnn_lang_send_{os.getpid()}')
    try:
        return CommandClient(node).ask(args.text, args.timeout)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
