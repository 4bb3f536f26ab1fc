"""Publish a command on /command and print the answers: the parser's, then what the robot did.

When a controller is on the graph (the default `mtrnn-lang bringup`), waits for the action: the
controller's done and the simulator's verdict on the verb's effect (--no-wait: the parser's answer
only). Exit status: 0 accepted (and performed), 1 rejected (by the parser, or the controller
refused or failed), 2 nobody answered in time.
"""
from __future__ import annotations

import os


def add_arguments(parser):
    parser.add_argument('text', help='the command, e.g. "lift the ball"')
    parser.add_argument('--timeout', type=float, default=10.0,
                        help='seconds to wait for the parser (default: %(default)s)')
    parser.add_argument('--action-timeout', type=float, default=60.0,
                        help='seconds to wait for the action and its verdict (default: %(default)s)')
    parser.add_argument('--no-wait', action='store_true', help="print the parser's answer only")
    parser.add_argument('--namespace', default='', metavar='NS',
                        help='the graph\'s namespace, as given to `bringup --namespace` (e.g. /icub)')


def run(args) -> int:
    import rclpy

    from ..nodes.graph_client import CommandClient

    rclpy.init()
    node = rclpy.create_node(f'mtrnn_lang_send_{os.getpid()}', namespace=args.namespace or None)
    try:
        return CommandClient(node).ask(args.text, args.timeout, 0.0 if args.no_wait else args.action_timeout)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
