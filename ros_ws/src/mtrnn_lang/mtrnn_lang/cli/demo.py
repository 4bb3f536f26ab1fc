"""Bring up the whole graph headless, send one command and report what the robot did.

Starts the parser, the simulated iCub (with the command's object at --location)
and the MTRNN controller with a trained checkpoint (by default the small one
shipped with the package, which `make train` reproduces), sends the command,
waits while the tracker fixates the object and the network moves the arm, and
prints the simulator's verdict on the verb's success criterion. Pictures of the
motion (a frame strip) and of the end state go to --out. Exit status 0 when the
action was performed and judged (1 with --require-success if the effect was
not achieved), 1 when something failed.
"""
from __future__ import annotations

import os
import time
from pathlib import Path

from .. import SHIPPED_CHECKPOINT as SHIPPED

# Where the demo's ball lies: the shipped network (set 1 held out) lifts the ball, a trained combination, at
# locations 0, 1, 3 and 4 of 6 in physics (`evaluate --physics all`: 8.6, 10.7, 5.2 and 8.7 cm; 5 cm needed).
DEMO_LOCATION = 4


def add_arguments(parser):
    parser.add_argument('text', nargs='?', default='lift the ball', help='command (default: "%(default)s")')
    parser.add_argument('--location', type=int, default=DEMO_LOCATION,
                        help='object location 0-5, 0-2 on the right, 3-5 on the left (default: %(default)s, '
                             'where the shipped network lifts the ball; see the README for the others)')
    parser.add_argument('--checkpoint', type=Path, default=SHIPPED,
                        help='RUN/checkpoint.pt from `mtrnn-lang train` (default: the shipped demo checkpoint)')
    parser.add_argument('--out', type=Path, default=Path('out/demo'), help='pictures, logs and the graph params')
    parser.add_argument('--gui', action='store_true', help='open the pybullet window')
    parser.add_argument('--require-success', action='store_true',
                        help="exit 1 when the verb's effect was not achieved (for scripts)")


def run(args) -> int:
    import rclpy
    import yaml
    from diagnostic_msgs.msg import DiagnosticStatus

    from icub_sim_bridge.names import Key, Node, Topic
    from icub_sim_bridge.status import status_values

    from ..language import dictionary
    from ..language.command_parser import CommandParser
    from ..nodes.graph_client import CommandClient, private_domain_id, spin_until
    from ..nodes.launch import DEFAULT_PARAMS, Graph, graph_nodes

    parsed = CommandParser(dictionary.load('9x9')).parse(args.text)
    if not parsed.accepted:
        print(f'rejected {args.text!r}: {parsed.message}')
        return 1
    if not args.checkpoint.exists():
        print(f'error: no checkpoint at {args.checkpoint}; train one with `make train` or give --checkpoint')
        return 1
    params = yaml.safe_load(DEFAULT_PARAMS.read_text())
    params[Node.BRIDGE]['ros__parameters'].update(
        object=parsed.noun_word, location=args.location, gui=args.gui, snapshot_dir=str(args.out.resolve()))
    params[Node.CONTROLLER]['ros__parameters']['checkpoint'] = str(args.checkpoint.resolve())
    args.out.mkdir(parents=True, exist_ok=True)
    params_file = args.out / 'graph.yaml'
    params_file.write_text(yaml.safe_dump(params, sort_keys=False))
    os.environ.setdefault('ROS_DOMAIN_ID', str(private_domain_id()))
    names = graph_nodes(params_file)
    print(f'bringing up {", ".join(names)} (ROS_DOMAIN_ID={os.environ["ROS_DOMAIN_ID"]}, logs in {args.out})')
    start = time.monotonic()
    with Graph(params_file, log_dir=args.out / 'logs') as graph:
        rclpy.init()
        node = rclpy.create_node('mtrnn_lang_demo')
        try:
            client = CommandClient(node)
            pub, first = client.pub, client.first

            def up():   # every node is on the graph, and the controller hears the parser and the tracker
                return (set(names) <= set(node.get_node_names()) and pub.get_subscription_count() > 0
                        and node.count_subscribers(Topic.COMMAND_STATUS) >= 2
                        and node.count_publishers(Topic.COMMAND_STATUS) >= 3
                        and node.count_subscribers(Topic.SEMANTIC_COMMAND) >= 1
                        and node.count_subscribers(Topic.TRACKER_FIXATED) >= 1)

            if not spin_until(node, lambda: up() or graph.dead(), 120.0) or graph.dead():
                print(f'the graph did not come up; see {args.out / "logs"}')
                return 1
            spin_until(node, lambda: False, 1.0)   # let discovery between the other nodes settle too
            print(f'graph up in {time.monotonic() - start:.1f} s; sending {args.text!r}')
            reply = client.command(args.text, 10.0, resend=10)   # again while it reaches no controller yet
            if reply is None:
                print('the parser did not answer')
                return 1
            values = status_values(reply)
            if reply.level != DiagnosticStatus.OK:
                print(f'rejected: {reply.message}')
                return 1
            print(f'accepted: verb {values[Key.VERB]} ({values[Key.VERB_WORD]}), noun {values[Key.NOUN]} '
                  f'({values[Key.NOUN_WORD]}); the iCub looks at the {values[Key.NOUN_WORD]} and acts')
            t0 = time.monotonic()
            if not spin_until(node, lambda: first(Node.CONTROLLER, Key.ACTION) is not None, 40.0):
                print('the controller did not finish within 40 s')
                return 1
            done = first(Node.CONTROLLER, Key.ACTION)
            if done.level != DiagnosticStatus.OK:
                print(f'the controller failed: {done.message}')
                return 1
            print(f'controller: {done.message} ({time.monotonic() - t0:.1f} s)')
            if not spin_until(node, lambda: first(Node.BRIDGE, Key.ACHIEVED) is not None, 20.0):
                print('the simulator gave no verdict')
                return 1
            verdict = first(Node.BRIDGE, Key.ACHIEVED)
            result = status_values(verdict)
            print(f'result: {verdict.message}')
            for key in (Key.FRAMES_PICTURE, Key.END_PICTURE):
                if key in result:
                    print(f'  {key.replace("_", " ")}: {result[key]}')
            print(f'demo took {time.monotonic() - start:.1f} s')
            return 1 if args.require_success and result.get(Key.ACHIEVED) != 'true' else 0
        finally:
            node.destroy_node()
            rclpy.try_shutdown()
