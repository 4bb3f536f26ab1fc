"""The default graph under load and abuse: a soak of mixed commands, respawn after SIGKILL, simulated time at any
real-time factor, recording from the live graph for training, a namespace, and parameter descriptors."""
import json
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import default_graph, mtrnn_lang
from diagnostic_msgs.msg import DiagnosticStatus
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from std_msgs.msg import Float32MultiArray, String
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from icub_sim_bridge.status import status_values
from mtrnn_lang.nodes.graph_client import spin_until
from mtrnn_lang.nodes.launch import Graph

pytestmark = pytest.mark.graph
NODES = ('command_parser', 'icub_sim_bridge', 'mtrnn_controller')


class Client:
    """Commands in, /command_status out, on the test's own node (relative names: in its namespace)."""

    def __init__(self, node):
        self.node = node
        self.statuses: list[DiagnosticStatus] = []
        self.trajectories: list[JointTrajectory] = []
        self.tracking: list[str] = []
        node.create_subscription(DiagnosticStatus, 'command_status', self.statuses.append, 100)
        node.create_subscription(JointTrajectory, 'joint_trajectory', self.trajectories.append, 300)
        from rclpy.qos import DurabilityPolicy, QoSProfile
        node.create_subscription(String, 'tracker/object', lambda m: self.tracking.append(m.data),
                                 QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.command = node.create_publisher(String, 'command', 10)
        self.semantic = node.create_publisher(Float32MultiArray, 'semantic_command', 10)
        self.trajectory = node.create_publisher(JointTrajectory, 'joint_trajectory', 10)
        from std_srvs.srv import SetBool, Trigger
        self.resetter = node.create_client(Trigger, 'icub_sim_bridge/reset')
        self.pauser = node.create_client(SetBool, 'icub_sim_bridge/pause')

    def pause(self, paused: bool):
        from std_srvs.srv import SetBool
        assert self.pauser.wait_for_service(10)
        future = self.pauser.call_async(SetBool.Request(data=paused))
        assert spin_until(self.node, future.done, 10) and future.result().success

    def reset(self):
        """The scene as the bridge's parameters say, the arm back home (~/reset)."""
        from std_srvs.srv import Trigger
        assert self.resetter.wait_for_service(10)
        future = self.resetter.call_async(Trigger.Request())
        assert spin_until(self.node, future.done, 10) and future.result().success

    def up(self, timeout=90.0, listeners=1) -> bool:
        """Every node is on the graph, and the parser reaches the controller (a new node can take a few
        seconds to be discovered by the others): asked with a command it rejects, it says so."""
        n = self.node
        deadline = time.monotonic() + timeout
        if not spin_until(n, lambda: self.command.get_subscription_count() > 0
                          and n.count_subscribers('semantic_command') >= 1
                          and n.count_publishers('tracker/fixated') >= 1
                          and n.count_subscribers('tracker/object') >= 1 and bool(self.tracking), timeout):
            return False
        while time.monotonic() < deadline:
            since = len(self.statuses)
            self.command.publish(String(data='hello'))
            probe = self.wait(since, lambda s: s.name == 'command_parser', 5)
            if probe is not None and int(status_values(probe).get('listeners', 0)) >= listeners:
                spin_until(n, lambda: False, 1.0)   # and the other links of the graph, discovered at the same time
                return True
            spin_until(n, lambda: False, 0.5)
        return False

    def wait(self, since, predicate, timeout):
        """The first status from ``since`` on that ``predicate`` accepts, or None after ``timeout`` s."""
        def found():
            return next((s for s in self.statuses[since:] if predicate(s)), None)
        spin_until(self.node, lambda: found() is not None, timeout)
        return found()

    def act(self, text, timeout=60.0):
        """Send ``text``; returns ('rejected', parser status) or ('failed' | verdict, controller, bridge)."""
        since = len(self.statuses)
        self.command.publish(String(data=text))
        parsed = self.wait(since, lambda s: s.name == 'command_parser', 10)
        assert parsed is not None, f'the parser did not answer {text!r}'
        if parsed.level != DiagnosticStatus.OK:
            return 'rejected', parsed
        ended = self.wait(since, lambda s: s.name == 'mtrnn_controller' and 'action' in status_values(s), timeout)
        assert ended is not None, f'the controller did not finish {text!r}'
        if status_values(ended)['action'] != 'done':
            return 'failed', ended
        verdict = self.wait(since, lambda s: s.name == 'icub_sim_bridge' and 'achieved' in status_values(s), 20)
        assert verdict is not None, f'no verdict on {text!r}'
        return ('achieved' if status_values(verdict)['achieved'] == 'true' else 'not achieved'), verdict

    def reject_array(self, data):
        since = len(self.statuses)
        self.semantic.publish(Float32MultiArray(data=data))
        return self.wait(since, lambda s: s.name == 'mtrnn_controller', 10)


def test_soak_of_mixed_commands_every_one_answered_and_every_node_alive(ros_env, ros_node, tmp_path):
    params = default_graph(tmp_path / 'graph.yaml', NODES, icub_sim_bridge={'real_time_factor': 2.0, 'location': 4},
                           mtrnn_controller={'fixation_timeout': 3.0})
    outcomes = []
    with Graph(params, env=ros_env, log_dir=tmp_path / 'logs') as graph:
        client = Client(ros_node)
        assert client.up(), f'see {tmp_path / "logs"}'
        valid = ['lift the ball', 'push the ball', 'touch the ball', 'point at the ball', 'grasp the ball',
                 'slide left the ball', 'pull the ball', 'slide right the ball']
        unknown = ['fly kite', '', 'lift', 'ball', 'lift push ball', 'dance the ball', 'lift\x00ball', 'make coffee',
                   'lift the ball the cup', 'please']
        arrays = [[math.nan, 0.2], [5.0, 7.0], [0.8, 0.2, 0.3], [], [0.8], [math.inf, 0.1], [-1.0, 0.2], [1e30, 0.2]]
        for i, text in enumerate(valid):
            if i == 2:   # a command while the robot is busy: refused, and the eyes stay on the ball
                client.reset()
                client.trajectories.clear()
                since = len(client.statuses)
                client.command.publish(String(data='lift the ball'))
                assert client.wait(since, lambda s: s.name == 'command_parser', 10).level == DiagnosticStatus.OK
                assert spin_until(ros_node, lambda: len(client.trajectories) > 5, 30)
                client.command.publish(String(data='lift the cup'))
                busy = client.wait(since, lambda s: s.name == 'mtrnn_controller' and 'busy' in s.message, 10)
                assert busy is not None and busy.level == DiagnosticStatus.ERROR
                outcomes.append(('busy', busy))
                verdict = client.wait(since, lambda s: s.name == 'icub_sim_bridge' and 'achieved' in status_values(s),
                                      60)
                assert verdict is not None
                outcomes.append(('achieved' if status_values(verdict)['achieved'] == 'true' else 'not achieved',
                                 verdict))
                assert client.tracking[-1] == 'ball', client.tracking
            client.reset()
            client.trajectories.clear()
            outcomes.append(client.act(text))
            outcomes.append(client.act(unknown[i]))
            outcomes.append(('array', client.reject_array(arrays[i])))
        outcomes.append(client.act('lift the cup'))         # not on the table: the tracker never fixates it
        outcomes += [client.act(text) for text in unknown[len(valid):]]
        # A trajectory with a non-finite target is refused by the bridge, with the reason.
        since = len(client.statuses)
        client.trajectory.publish(JointTrajectory(joint_names=['r_elbow'], points=[
            JointTrajectoryPoint(positions=[math.nan])]))
        bad = client.wait(since, lambda s: s.name == 'icub_sim_bridge', 10)
        assert bad is not None and bad.level == DiagnosticStatus.ERROR and 'not a finite number' in bad.message
        outcomes.append(('trajectory', bad))
        client.reset()
        outcomes.append(client.act('lift the ball'))   # and everything still works
        assert outcomes[-1][0] in ('achieved', 'not achieved')
        assert not graph.dead(), [n.name for n in graph.dead()]
    kinds = [o[0] for o in outcomes]
    assert len(outcomes) >= 30
    assert kinds.count('rejected') == len(unknown)
    assert all(o[1].level == DiagnosticStatus.ERROR and o[1].message for o in outcomes
               if o[0] in ('rejected', 'array', 'busy', 'failed', 'trajectory'))
    assert all('nothing started' in o[1].message for o in outcomes if o[0] == 'array')
    # Every valid command ends with the bridge's verdict or a controller failure (the cup, not on the table).
    # Whether some verdict says 'not achieved' is the network's doing, not the graph's: the shipped network
    # achieves all eight verbs on the ball at location 4 (test_controller_graph asserts the WARN level of a
    # verdict that says so).
    assert sum(k in ('achieved', 'not achieved', 'failed') for k in kinds) == len(valid) + 3
    assert 'failed' in kinds and 'achieved' in kinds
    print('soak:', {k: kinds.count(k) for k in sorted(set(kinds))})


def _pid_of(fragment: str, marker: str) -> int:
    for pid in os.listdir('/proc'):
        if pid.isdigit():
            try:
                cmd = open(f'/proc/{pid}/cmdline', 'rb').read().decode(errors='replace')
            except OSError:
                continue
            if fragment in cmd and marker in cmd:
                return int(pid)
    raise AssertionError(f'no process with {fragment!r} and {marker!r}')


def test_bringup_respawns_a_killed_bridge_and_the_next_command_is_judged(ros_env, ros_node, tmp_path):
    params = default_graph(tmp_path / 'graph.yaml', NODES, icub_sim_bridge={'real_time_factor': 2.0, 'location': 4})
    logs = tmp_path / 'logs'
    proc = subprocess.Popen([sys.executable, '-m', 'mtrnn_lang.cli', 'bringup', '--params', str(params), '--log-dir',
                             str(logs)], env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        client = Client(ros_node)
        assert client.up(), f'see {logs}'
        client.command.publish(String(data='lift the ball'))
        assert spin_until(ros_node, lambda: len(client.trajectories) > 10, 30)
        os.kill(_pid_of('icub_sim_bridge.bridge_node', str(logs)), signal.SIGKILL)   # mid-action
        client.tracking.clear()
        assert spin_until(ros_node, lambda: bool(client.tracking), 60), 'the bridge did not come back'
        done = client.wait(0, lambda s: s.name == 'mtrnn_controller' and 'action' in status_values(s), 30)
        assert done is not None                              # the controller finished the action it had begun
        # The new bridge process is discovered by the others within a few seconds; a command given before the
        # parser's status reaches it finds no fixation, and the controller says so: the user sends it again.
        for _ in range(3):
            outcome, verdict = client.act('lift the ball')
            if outcome != 'failed':
                break
            assert 'did not fixate' in verdict.message, verdict.message
        assert outcome in ('achieved', 'not achieved'), verdict.message
    finally:
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=60)
    assert 'node icub_sim_bridge died (exit code -9); respawning it' in out, out
    assert 'respawned icub_sim_bridge' in out and 'stopping the rest' not in out, out


def _lift(ros_env, ros_node, tmp_path, rtf, record=None):
    """The shipped network lifting the ball at location 4 at real-time factor ``rtf``: (verdict, targets)."""
    nodes = NODES + (('recorder',) if record else ())
    params = default_graph(tmp_path / f'graph_{rtf}.yaml', NODES, icub_sim_bridge={
        'real_time_factor': rtf, 'location': 4, 'lockstep_timeout': 10.0})   # lockstep, however busy CI is
    if record:   # the recorder is not in the default graph
        params.write_text(params.read_text() + f"recorder:\n  ros__parameters: {{out: '{record}', name: lift}}\n")
    with Graph(params, env=ros_env, log_dir=tmp_path / f'logs_{rtf}') as graph:
        client = Client(ros_node)
        assert client.up(listeners=2 if record else 1), f'see {tmp_path}'   # the recorder listens too
        # The same start at every speed: the scene reset and the command given while the simulation is paused
        # (a ball left on the table settles on for a while, so how long it ran before would matter).
        client.pause(True)
        client.reset()
        client.trajectories.clear()
        since = len(client.statuses)
        client.command.publish(String(data='lift the ball'))
        assert client.wait(since, lambda s: s.name == 'command_parser', 10).level == DiagnosticStatus.OK
        spin_until(ros_node, lambda: False, 1.0)      # the controller and the bridge have it
        client.pause(False)
        ended = client.wait(since, lambda s: s.name == 'mtrnn_controller' and 'action' in status_values(s), 120)
        assert ended is not None and status_values(ended)['action'] == 'done', ended
        verdict = client.wait(since, lambda s: s.name == 'icub_sim_bridge' and 'achieved' in status_values(s), 30)
        assert verdict is not None
        outcome = 'achieved' if status_values(verdict)['achieved'] == 'true' else 'not achieved'
        assert not graph.dead() and len(graph.nodes) == len(nodes)
    targets = np.array([t.points[0].positions for t in client.trajectories])
    return outcome, status_values(verdict)['effect'], targets


def test_real_time_factor_does_not_change_the_action_and_a_recording_trains(ros_env, ros_node, tmp_path):
    results = {}
    for rtf in (1.0, 0.0, 2.0, 0.5):
        results[rtf] = _lift(ros_env, ros_node, tmp_path, rtf, record=tmp_path / 'recorded' if rtf == 1.0 else None)
    reference = results[1.0]
    for rtf, (outcome, effect, targets) in results.items():
        print(f'real_time_factor {rtf:g}: {outcome}, {effect}, {len(targets)} targets, '
              f'max difference to 1.0: {np.abs(targets - reference[2]).max():.4f} rad')
        assert outcome == reference[0] and effect == reference[1] and len(targets) == 99
        assert np.abs(targets - reference[2]).max() < 0.05
    # The recorder's bag is training data.
    info = mtrnn_lang('dataset', 'info', str(tmp_path / 'recorded'), env=ros_env)
    assert info.returncode == 0 and '1 usable demonstrations' in info.stdout, info.stdout + info.stderr
    run = mtrnn_lang('train', '--data', str(tmp_path / 'recorded'), '--out', str(tmp_path / 'run'), '--epochs', '2',
                     '--keep', 'last', env=ros_env, timeout=300)
    assert run.returncode == 0 and 'final loss' in run.stdout, run.stdout + run.stderr
    kept = tmp_path / 'run' / 'checkpoint.pt'                                   # make train's --keep last
    assert f'{kept} is the network evaluate and --ship use (--keep last)' in run.stdout, run.stdout
    assert json.loads((tmp_path / 'run' / 'run.json').read_text())['keep'] == 'last'


def test_the_graph_under_a_namespace_and_parameters_that_say_no(ros_env, tmp_path):
    import rclpy
    from rclpy.context import Context
    params = default_graph(tmp_path / 'graph.yaml', NODES)
    context = Context()
    rclpy.init(context=context, domain_id=int(ros_env['ROS_DOMAIN_ID']))
    node = rclpy.create_node('test_ns_client', namespace='/icub', context=context)
    proc = subprocess.Popen([sys.executable, '-m', 'mtrnn_lang.cli', 'bringup', '--params', str(params), '--namespace',
                             '/icub', '--log-dir', str(tmp_path / 'logs')], env=ros_env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        client = Client(node)   # relative names: /icub/command, /icub/command_status, ...
        assert client.up(), f'see {tmp_path / "logs"}'
        topics = {name for name, _ in node.get_topic_names_and_types()}
        assert {'/icub/command', '/icub/joint_states', '/icub/tracker/fixated', '/clock'} <= topics
        assert '/joint_states' not in topics and '/command' not in topics
        outcome, verdict = client.act('lift the ball', timeout=90)
        assert outcome in ('achieved', 'not achieved'), verdict.message
        setter = node.create_client(SetParameters, '/icub/icub_sim_bridge/set_parameters')
        assert setter.wait_for_service(10)

        def set_param(name, value):
            kind = ParameterType.PARAMETER_BOOL if isinstance(value, bool) else ParameterType.PARAMETER_INTEGER
            field = 'bool_value' if isinstance(value, bool) else 'integer_value'
            future = setter.call_async(SetParameters.Request(parameters=[Parameter(
                name=name, value=ParameterValue(type=kind, **{field: value}))]))
            assert spin_until(node, future.done, 10)
            return future.result().results[0]
        gui = set_param('gui', True)                     # read at start only: refused, with the reason
        assert not gui.successful and 'read-only' in gui.reason.lower(), gui.reason
        far = set_param('location', 9)                   # out of its range 0-5
        assert not far.successful and far.reason, far.reason
        assert set_param('location', 3).successful        # applied at the next ~/reset
        assert proc.poll() is None
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=60)
    assert 'under /icub' in out and 'stopped: command_parser (0), icub_sim_bridge (0), mtrnn_controller (0)' in out, out
