"""Start the graph's nodes, each in its own process, from one graph file (a ROS 2 params YAML).

By default the whole graph acts: the parser, the simulated iCub and the MTRNN
controller with the network shipped with the package, all on the simulator's
/clock; then `mtrnn-lang send "lift the ball"` makes the robot act, and the
bridge's verdict arrives on /command_status. Prints each node as it comes up;
Ctrl-C stops them all. A node that dies is restarted when its entry says
`respawn: true` (at most `respawn_max` times, a log line each); if a node dies
for good, says which and stops the rest (exit status 1). --namespace puts the
whole graph under a namespace (/icub/command, /icub/joint_states, ...; /clock
stays global).
"""
from __future__ import annotations

import os
import signal
import time
from pathlib import Path


def add_arguments(parser):
    from ..nodes.launch import DEFAULT_PARAMS
    parser.add_argument('--params', type=Path, default=DEFAULT_PARAMS,
                        help='graph file: a ROS 2 params YAML whose top-level keys are the nodes to start '
                             '(default: the packaged config/graph.yaml)')
    parser.add_argument('--namespace', default='', metavar='NS',
                        help='run every node under this namespace, e.g. /icub (passes -r __ns:=NS to each)')
    parser.add_argument('--up-timeout', type=float, default=60.0,
                        help='seconds for every node to appear on the graph (default: %(default)s)')
    parser.add_argument('--log-dir', type=Path, default=None,
                        help="write each node's output to DIR/NAME.log instead of this terminal")


def run(args) -> int:
    from ..nodes.launch import Graph, graph_nodes
    try:
        names = graph_nodes(args.params)
    except ValueError as exc:
        print(f'error: {exc}')
        return 2
    namespace = args.namespace.rstrip('/')
    if namespace and not namespace.startswith('/'):
        namespace = '/' + namespace
    graph = Graph(args.params.resolve(), log_dir=args.log_dir, namespace=namespace)
    stopping = []
    # Also when started in the background of a script, where SIGINT comes in ignored.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, lambda *_: stopping.append(True))
    where = f' under {namespace}' if namespace else ''
    print(f'starting {", ".join(names)}{where} (ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")})', flush=True)
    graph.start(names)
    try:
        code = _supervise(graph, names, args.up_timeout, stopping)
    except KeyboardInterrupt:
        code = 0
    print('stopping ...', flush=True)
    codes = graph.stop()
    print('stopped: ' + ', '.join(f'{n} ({c})' for n, c in codes.items()), flush=True)
    return code


def _supervise(graph, names, up_timeout, stopping) -> int:
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    # Ctrl-C must reach this loop as KeyboardInterrupt, so that it stops the nodes.
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    watcher = rclpy.create_node(f'mtrnn_lang_bringup_{os.getpid()}')
    try:
        up: set[str] = set()
        deadline = time.monotonic() + up_timeout
        while not stopping:
            gone = graph.respawn(log=lambda line: print(line, flush=True))
            if gone:
                for n in gone:
                    print(f'node {n.name} died (exit code {n.returncode}); stopping the rest', flush=True)
                return 1
            if len(up) < len(names):
                seen = set(watcher.get_node_names())
                for name in names:
                    if name in seen and name not in up:
                        up.add(name)
                        print(f'up: {name}', flush=True)
                if len(up) == len(names):
                    print(f'graph up: {len(names)} node(s); Ctrl-C to stop', flush=True)
                elif time.monotonic() > deadline:
                    print(f'not up after {up_timeout:g} s: {sorted(set(names) - up)}; stopping', flush=True)
                    return 1
            rclpy.spin_once(watcher, timeout_sec=0.2)
        return 0
    finally:
        watcher.destroy_node()
        rclpy.try_shutdown()
