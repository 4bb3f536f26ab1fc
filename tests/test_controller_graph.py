"""A tiny MTRNN trained inside the test drives the simulated arm through the controller node."""
import subprocess
import sys

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from mtrnn_lang.demos.dataset import load
from mtrnn_lang.learning.checkpoint import CHECKPOINT
from mtrnn_lang.learning.recipe import fit, prepare
from mtrnn_lang.nodes.graph_client import spin_until
from mtrnn_lang.nodes.launch import Graph

pytestmark = pytest.mark.graph


@pytest.fixture(scope='module')
def checkpoint(tmp_path_factory):
    root = tmp_path_factory.mktemp('ctrl')
    r = subprocess.run([sys.executable, '-m', 'mtrnn_lang.cli', 'record', '--out', str(root / 'demos'), '--verbs',
                        'lift', 'push', '--nouns', 'ball', '--locations', '1', '--workers', '2'],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    ds = load(root / 'demos')
    run = prepare(root / 'run', ds.steps, network=dict(n_fast=16, n_slow=6),
                  training=dict(epochs=30, lr=0.01, checkpoint_every=30), log=None)
    fit(run, root / 'run', progress=False, log=None)
    return root / 'run' / CHECKPOINT


def test_controller_acts_on_a_command_and_the_arm_follows(ros_env, ros_node, tmp_path, checkpoint):
    params = tmp_path / 'graph.yaml'
    params.write_text(f"""
command_parser: {{ros__parameters: {{dictionary: 9x9}}}}
icub_sim_bridge: {{ros__parameters: {{object: ball, location: 1, snapshot_dir: '{tmp_path / "pictures"}'}}}}
mtrnn_controller: {{ros__parameters: {{checkpoint: '{checkpoint}', fixation_timeout: 8.0}}}}
""")
    with Graph(params, env=ros_env, log_dir=tmp_path / 'logs') as graph:
        node = ros_node
        statuses, trajectories, states = [], [], []
        node.create_subscription(DiagnosticStatus, '/command_status', statuses.append, 50)
        node.create_subscription(JointTrajectory, '/joint_trajectory', trajectories.append, 200)
        node.create_subscription(JointState, '/joint_states', states.append, 50)
        command = node.create_publisher(String, '/command', 10)
        assert spin_until(node, lambda: states and command.get_subscription_count() > 0
                          and node.count_subscribers('/semantic_command') >= 1
                          and node.count_subscribers('/tracker/fixated') >= 1, 90), f'see {tmp_path / "logs"}'
        for _ in range(5):  # discovery can still be settling: resend until the controller acts
            command.publish(String(data='lift the ball'))
            if spin_until(node, lambda: len(trajectories) > 10, 4.0):
                break
        assert len(trajectories) > 10, f'no targets; see {tmp_path / "logs"}'
        command.publish(String(data='push the ball'))  # while acting
        assert spin_until(node, lambda: any(s.name == 'mtrnn_controller' and s.level == DiagnosticStatus.ERROR
                                            and 'busy' in s.message for s in statuses), 5)
        assert spin_until(node, lambda: any(s.name == 'mtrnn_controller' and s.level == DiagnosticStatus.OK
                                            for s in statuses), 40), \
            (f'{len(trajectories)} targets; statuses {[(s.name, s.message) for s in statuses]}; '
             f'see {tmp_path / "logs"}')
        assert 95 <= len(trajectories) <= 100
        last = trajectories[-1]
        spin_until(node, lambda: False, 1.5)  # let the arm settle on the last target
        measured = dict(zip(states[-1].name, states[-1].position))
        errors = np.array([abs(measured[n] - p) for n, p in zip(last.joint_names, last.points[0].positions)])
        # The joints sit on the network's last targets (a few may be held off by contact with the table).
        assert np.median(errors) < 0.03 and np.mean(errors < 0.1) > 0.85, dict(zip(last.joint_names, errors))
        # The simulator judges the action in physics once the object has settled, with pictures.
        assert spin_until(node, lambda: any(s.name == 'icub_sim_bridge' for s in statuses), 10)
        verdict = next(s for s in statuses if s.name == 'icub_sim_bridge')
        values = {kv.key: kv.value for kv in verdict.values}
        assert values['verb_word'] == 'lift' and values['noun_word'] == 'ball'
        assert values['achieved'] in ('true', 'false') and 'raised' in values['effect']
        assert verdict.level == (DiagnosticStatus.OK if values['achieved'] == 'true' else DiagnosticStatus.WARN)
        for key in ('end_picture', 'frames_picture'):
            assert open(values[key], 'rb').read(8) == b'\x89PNG\r\n\x1a\n'
        assert not graph.dead()
