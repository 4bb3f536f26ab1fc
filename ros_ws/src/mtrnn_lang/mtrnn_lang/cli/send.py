"""Publish a command on /command and print the parser's answer.

Exit status: 0 accepted, 1 rejected, 2 nobody answered within --timeout.
"""
from __future__ import annotations

import os
import time


def add_arguments(parser):
    parser.add_argument('text', help='the command, e.g. "lift the ball"')
    parser.add_argument('--timeout', type=float, default=10.0,
                        help='seconds to wait for the parser (default: %(default)s)')


def run(args) -> int:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticStatus
    from std_msgs.msg import String

    from ..ros import spin_until
    from ..status import TOPIC, status_values

    rclpy.init()
    node = rclpy.create_node(f'mtrnn_lang_send_{os.getpid()}')
    replies: list[DiagnosticStatus] = []
    try:
        pub = node.create_publisher(String, '/command', 10)
        sub = node.create_subscription(DiagnosticStatus, TOPIC, replies.append, 10)
        deadline = time.monotonic() + args.timeout
        if not spin_until(node, lambda: pub.get_subscription_count() > 0 and sub.get_publisher_count() > 0,
                          args.timeout):
            print(f'no command parser answered within {args.timeout:g} s '
                  f'(is `mtrnn-lang bringup` running with ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")}?)')
            return 2
        pub.publish(String(data=args.text))
        text = args.text.encode('unicode_escape').decode('ascii')

        def answered():
            return any(status_values(r).get('text') == text for r in replies)

        if not spin_until(node, answered, max(deadline - time.monotonic(), 1.0)):
            print(f'the parser did not answer {args.text!r} within {args.timeout:g} s')
            return 2
        reply = next(r for r in replies if status_values(r).get('text') == text)
        values = status_values(reply)
        if reply.level == DiagnosticStatus.OK:
            print(f'accepted {args.text!r}: verb {values["verb"]} ({values["verb_word"]}), '
                  f'noun {values["noun"]} ({values["noun_word"]})')
            return 0
        print(f'rejected {args.text!r}: {reply.message}')
        return 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
