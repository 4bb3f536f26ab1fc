"""A graph client: what CLI verbs, benchmarks and tests use to talk to a running graph (rclpy).

``spin_until`` waits on a node with a deadline instead of sleeping; ``CommandClient``
publishes commands on /command and reads the parser's answer on /command_status.
"""
from __future__ import annotations

import os
import random
import time
from typing import Callable

from icub_sim_bridge.names import ACTION_DONE, Key, Node, Topic
from icub_sim_bridge.node_main import localhost_only  # noqa: F401 - one place, re-exported


def private_domain_id() -> int:
    """A ROS_DOMAIN_ID for a test or benchmark graph that should not cross others.

    Chosen at random in 10..100 (the range every DDS port mapping allows).
    """
    return random.SystemRandom().randint(10, 100)


def spin_until(node, predicate: Callable[[], bool], timeout: float, step: float = 0.05) -> bool:
    """Spin ``node`` (in whatever context it lives) until ``predicate()`` holds or ``timeout`` passes."""
    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    deadline = time.monotonic() + timeout
    try:
        while not predicate():
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return False
            executor.spin_once(timeout_sec=min(step, remaining))
        return True
    finally:
        executor.remove_node(node)
        executor.shutdown()


class CommandClient:
    """Publishes commands on /command and prints the answers on /command_status: the parser's, and the
    controller's and the bridge's when it waits for the action."""

    def __init__(self, node):
        from diagnostic_msgs.msg import DiagnosticStatus
        from std_msgs.msg import String

        self.node = node
        self.replies: list[DiagnosticStatus] = []
        self.pub = node.create_publisher(String, Topic.COMMAND, 10)
        self.sub = node.create_subscription(DiagnosticStatus, Topic.COMMAND_STATUS, self.replies.append, 50)

    def wait_for_parser(self, timeout: float) -> bool:
        return spin_until(self.node, lambda: self.pub.get_subscription_count() > 0
                          and self.sub.get_publisher_count() > 0, timeout)

    def command(self, text: str, timeout: float, resend: int = 0):
        """Publish ``text`` on /command and return the parser's answer (None: none within ``timeout`` s).

        With ``resend``, a command the parser accepted but that reached no node (``listeners`` 0: on a graph
        just started, the parser may not yet have discovered the controller) is given again, at most
        ``resend`` times, a second apart; the last answer is returned either way.
        """
        from diagnostic_msgs.msg import DiagnosticStatus
        from std_msgs.msg import String

        from icub_sim_bridge.status import status_values

        escaped = text.encode('unicode_escape').decode('ascii')

        def parsed():
            return next((r for r in self.replies if r.name == Node.PARSER
                         and status_values(r).get(Key.TEXT) == escaped), None)

        for attempt in range(resend + 1):
            self.replies.clear()
            self.pub.publish(String(data=text))
            if not spin_until(self.node, lambda: parsed() is not None, timeout):
                return None
            answer = parsed()
            if answer.level != DiagnosticStatus.OK or int(status_values(answer).get(Key.LISTENERS, '1')) > 0 \
                    or attempt == resend:
                return answer
            print('the command reached no controller yet (discovery); sending it again', flush=True)
            spin_until(self.node, lambda: False, 1.0)

    def first(self, source: str, key: str | None = None):
        """The first status since the last command from node ``source`` (that carries ``key``), or None."""
        from icub_sim_bridge.status import status_values
        return next((r for r in self.replies if r.name == source and (key is None or key in status_values(r))),
                    None)

    def ask(self, text: str, timeout: float, action_timeout: float = 0.0) -> int:
        """0 accepted, 1 rejected, 2 no answer; prints the answer.

        With ``action_timeout`` > 0 and a controller on the graph, also waits that long for the action:
        the controller's done (or why it failed or refused) and the bridge's verdict, and prints them.
        """
        from diagnostic_msgs.msg import DiagnosticStatus

        from icub_sim_bridge.status import status_values

        deadline = time.monotonic() + timeout
        if not self.wait_for_parser(timeout):
            print(f'no command parser answered within {timeout:g} s '
                  f'(is `mtrnn-lang bringup` running with ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")}?)')
            return 2
        follow = action_timeout > 0 and spin_until(
            self.node, lambda: Node.CONTROLLER in self.node.get_node_names(), 3.0)
        answer = self.command(text, max(deadline - time.monotonic(), 1.0), resend=5 if follow else 0)
        if answer is None:
            print(f'the parser did not answer {text!r} within {timeout:g} s')
            return 2
        values = status_values(answer)
        if answer.level != DiagnosticStatus.OK:
            print(f'rejected {text!r}: {answer.message}')
            return 1
        print(f'accepted {text!r}: verb {values[Key.VERB]} ({values[Key.VERB_WORD]}), '
              f'noun {values[Key.NOUN]} ({values[Key.NOUN_WORD]})', flush=True)
        if not follow:
            return 0
        if int(values.get(Key.LISTENERS, '0')) == 0:
            print('no controller received the command')
            return 2
        return self._follow(action_timeout)

    def _follow(self, timeout: float) -> int:
        """Print the controller's and the bridge's answers to the command just accepted."""
        from diagnostic_msgs.msg import DiagnosticStatus

        from icub_sim_bridge.status import status_values

        first = self.first
        deadline = time.monotonic() + timeout
        if not spin_until(self.node, lambda: first(Node.CONTROLLER, None) is not None, timeout):
            print(f'the controller did not finish within {timeout:g} s')
            return 2
        done = first(Node.CONTROLLER, None)
        if done.level != DiagnosticStatus.OK or status_values(done).get(Key.ACTION) != ACTION_DONE:
            print(f'the controller: {done.message}')
            return 1
        print(f'the controller: {done.message}', flush=True)
        if not spin_until(self.node, lambda: first(Node.BRIDGE, Key.ACHIEVED) is not None,
                          max(deadline - time.monotonic(), 1.0)):
            print('the simulator gave no verdict')
            return 2
        print(f'result: {first(Node.BRIDGE, Key.ACHIEVED).message}')
        return 0
