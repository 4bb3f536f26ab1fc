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

    rclpy.init()
    node = rclpy.create_node(f'mtrnn_lang_send_{os.getpid()}')
    try:
        return CommandClient(node).ask(args.text, args.timeout)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


class CommandClient:
    """Publishes commands on /command and prints the parser's /command_status answer to each."""

    def __init__(self, node):
        from diagnostic_msgs.msg import DiagnosticStatus
        from std_msgs.msg import String

        from ..status import TOPIC
        self.node = node
        self.replies: list[DiagnosticStatus] = []
        self.pub = node.create_publisher(String, '/command', 10)
        self.sub = node.create_subscription(DiagnosticStatus, TOPIC, self.replies.append, 10)

    def wait_for_parser(self, timeout: float) -> bool:
        from ..ros import spin_until
        return spin_until(self.node, lambda: self.pub.get_subscription_count() > 0
                          and self.sub.get_publisher_count() > 0, timeout)

    def ask(self, text: str, timeout: float) -> int:
        """0 accepted, 1 rejected, 2 no answer; prints the answer."""
        from diagnostic_msgs.msg import DiagnosticStatus
        from std_msgs.msg import String

        from ..ros import spin_until
        from ..status import status_values

        deadline = time.monotonic() + timeout
        if not self.wait_for_parser(timeout):
            print(f'no command parser answered within {timeout:g} s '
                  f'(is `mtrnn-lang bringup` running with ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")}?)')
            return 2
        self.pub.publish(String(data=text))
        escaped = text.encode('unicode_escape').decode('ascii')

        def reply():
            return next((r for r in self.replies if status_values(r).get('text') == escaped), None)

        if not spin_until(self.node, lambda: reply() is not None, max(deadline - time.monotonic(), 1.0)):
            print(f'the parser did not answer {text!r} within {timeout:g} s')
            return 2
        answer = reply()
        self.replies.remove(answer)
        values = status_values(answer)
        if answer.level == DiagnosticStatus.OK:
            print(f'accepted {text!r}: verb {values["verb"]} ({values["verb_word"]}), '
                  f'noun {values["noun"]} ({values["noun_word"]})')
            return 0
        print(f'rejected {text!r}: {answer.message}')
        return 1
