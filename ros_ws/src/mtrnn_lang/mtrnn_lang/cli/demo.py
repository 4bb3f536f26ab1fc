"""Bring up the graph headless, send a command and report what the robot did.

Until the MTRNN controller lands this brings up the parser and the simulated
iCub, sends the command and waits for the tracker to fixate the named object.
"""
from __future__ import annotations

import os
import time
from pathlib import Path


def add_arguments(parser):
    parser.add_argument('text', nargs='?', default='lift the ball', help='command (default: "%(default)s")')
    parser.add_argument('--location', type=int, default=None, help='object location 0-5 (default: seeded)')
    parser.add_argument('--out', type=Path, default=Path('out/demo'), help='where pictures and logs go')


def run(args) -> int:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticStatus
    from std_msgs.msg import String

    from ..launch import DEFAULT_PARAMS, Graph, graph_nodes
    from ..ros import private_domain_id, spin_until
    from ..status import TOPIC, status_values

    os.environ.setdefault('ROS_DOMAIN_ID', str(private_domain_id()))
    names = graph_nodes(DEFAULT_PARAMS)
    print(f'bringing up {", ".join(names)} (ROS_DOMAIN_ID={os.environ["ROS_DOMAIN_ID"]}, logs in {args.out})')
    with Graph(DEFAULT_PARAMS, log_dir=args.out / 'logs') as graph:
        rclpy.init()
        node = rclpy.create_node('mtrnn_lang_demo')
        try:
            statuses: list[DiagnosticStatus] = []
            pub = node.create_publisher(String, '/command', 10)
            sub = node.create_subscription(DiagnosticStatus, TOPIC, statuses.append, 10)
            t0 = time.monotonic()
            # Every node is on the graph, and the bridge hears the parser's answers.
            listeners = 2 if 'icub_sim_bridge' in names else 1

            def up():
                return (set(names) <= set(node.get_node_names()) and pub.get_subscription_count() > 0
                        and sub.get_publisher_count() > 0 and node.count_subscribers(TOPIC) >= listeners)

            if not spin_until(node, lambda: up() or graph.dead(), 90.0) or graph.dead():
                print(f'the graph did not come up; see {args.out / "logs"}')
                return 1
            print(f'graph up in {time.monotonic() - t0:.1f} s; sending {args.text!r}')
            pub.publish(String(data=args.text))
            if not spin_until(node, lambda: bool(statuses), 10.0):
                print('no status reply')
                return 1
            reply = statuses[0]
            values = status_values(reply)
            ok = reply.level == DiagnosticStatus.OK
            print(f'{"accepted" if ok else "rejected"}: {reply.message} '
                  + (f'(verb {values["verb"]}, noun {values["noun"]})' if ok else ''))
            if not ok:
                return 1
            if 'icub_sim_bridge' in names:
                from std_msgs.msg import Bool
                fixated = []
                node.create_subscription(Bool, '/tracker/fixated', lambda m: fixated.append(m.data), 10)
                t0 = time.monotonic()
                if not spin_until(node, lambda: bool(fixated) and fixated[-1], 20.0):
                    print(f'the tracker did not fixate the {values["noun_word"]}')
                    return 1
                print(f'the iCub looks at the {values["noun_word"]} ({time.monotonic() - t0:.1f} s); '
                      'the arm motion arrives with the MTRNN controller')
            return 0
        finally:
            node.destroy_node()
            rclpy.try_shutdown()
