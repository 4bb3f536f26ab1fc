"""The SOM codec nodes between the bridge and a client: codes out, decoded targets in."""
import subprocess
import sys

import numpy as np
import pytest
from conftest import record_demos
from sensor_msgs.msg import JointState
from std_msgs.msg import Float32MultiArray, String

from icub_sim_bridge.joints import MOTOR_JOINTS
from mtrnn_lang.nodes.graph_client import spin_until
from mtrnn_lang.nodes.launch import Graph
from som_codec import layout
from som_codec.codec import Codec

pytestmark = pytest.mark.graph


def test_encoder_and_decoder_nodes_close_the_loop(ros_env, ros_node, tmp_path):
    data = record_demos(tmp_path / 'demos', '--verbs', 'lift', 'grasp', '--nouns', 'ball', '--locations', '1', '2')
    codec_file = tmp_path / 'codec.npz'
    r = subprocess.run([sys.executable, '-m', 'mtrnn_lang.cli', 'som', 'train', '--data', str(data), '--out',
                        str(codec_file)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    codec = Codec.load(codec_file)
    params = tmp_path / 'graph.yaml'
    params.write_text(f"""
command_parser: {{ros__parameters: {{dictionary: 9x9}}}}
icub_sim_bridge: {{ros__parameters: {{object: ball, location: 1}}}}
som_encoder: {{ros__parameters: {{codec_file: '{codec_file}'}}}}
som_decoder: {{ros__parameters: {{codec_file: '{codec_file}'}}}}
""")
    with Graph(params, env=ros_env, log_dir=tmp_path / 'logs') as graph:
        codes, states = [], []
        ros_node.create_subscription(Float32MultiArray, '/som/code', codes.append, 10)
        ros_node.create_subscription(JointState, '/joint_states', states.append, 10)
        command = ros_node.create_publisher(String, '/command', 10)
        output = ros_node.create_publisher(Float32MultiArray, '/mtrnn/output', 10)
        assert spin_until(ros_node, lambda: states and command.get_subscription_count() >= 1
                          and ros_node.count_subscribers('/semantic_command') >= 1
                          and output.get_subscription_count() > 0, 90), f'see {tmp_path / "logs"}'
        for _ in range(10):  # repeated until the encoder has heard a semantic command (no controller here)
            command.publish(String(data='lift the ball'))
            if spin_until(ros_node, lambda: len(codes) > 2, 2.0):
                break
        assert len(codes) > 2, 'no /som/code'
        code = np.array(codes[-1].data)
        assert code.shape == (codec.io_size,)
        for group in codec.groups.values():
            assert abs(code[group].sum() - 1) < 1e-3
        # A target posture, encoded as the MTRNN would output it, reaches the arm through the decoder.
        q = np.array(states[-1].position)
        goal = q.copy()
        goal[MOTOR_JOINTS.index('r_elbow')] += 0.3
        step = layout.normalise(np.concatenate([[0.8, 0.2], goal]))
        output.publish(Float32MultiArray(data=codec.encode(step).astype(np.float32).tolist()))
        elbow = MOTOR_JOINTS.index('r_elbow')
        assert spin_until(ros_node, lambda: abs(states[-1].position[elbow] - goal[elbow]) < 0.05, 10), \
            (states[-1].position[elbow], goal[elbow])
        assert not graph.dead()
