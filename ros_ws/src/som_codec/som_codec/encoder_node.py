"""som_encoder node: /joint_states + /semantic_command -> /som/code (the MTRNN's IO layer).

Each joint state, with the latest accepted semantic command, becomes one
43-number step, normalised and encoded by the three SOMs; the code is
published as a Float32MultiArray of the codec's IO size (704 by default).
"""

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float32MultiArray

from icub_sim_bridge.joints import MOTOR_JOINTS
from icub_sim_bridge.names import Topic
from icub_sim_bridge.node_main import declare, guarded, spin

from . import layout
from .codec import Codec


def codec_parameter(node) -> Codec:
    """The codec named by the node's ``codec_file`` parameter (declared here), or a clear error."""
    path = declare(node, 'codec_file', '', 'the codec.npz that `mtrnn-lang train` wrote', read_only=True)
    if not path:
        raise ValueError('parameter codec_file is empty: give the codec.npz that `mtrnn-lang train` wrote')
    return Codec.load(path)


class EncoderNode(Node):
    def __init__(self):
        super().__init__('som_encoder')
        self.codec = codec_parameter(self)
        self.command = None
        self.pub = self.create_publisher(Float32MultiArray, Topic.SOM_CODE, 10)
        self.create_subscription(Float32MultiArray, Topic.SEMANTIC_COMMAND, guarded(self, self.on_command), 10)
        self.create_subscription(JointState, Topic.JOINT_STATES, guarded(self, self.on_joints), 10)
        self.get_logger().info(f'encoding steps into {self.codec.io_size} SOM units '
                               f'from {self.get_parameter("codec_file").value}')

    def on_command(self, msg):
        if len(msg.data) == 2:
            self.command = list(msg.data)

    def on_joints(self, msg):
        if self.command is None:
            return
        index = {n: i for i, n in enumerate(msg.name)}
        if any(n not in index for n in MOTOR_JOINTS):
            self.get_logger().warning('joint_states without all 41 iCub joints; skipped', throttle_duration_sec=5)
            return
        step = np.array(self.command + [msg.position[index[n]] for n in MOTOR_JOINTS])
        code = self.codec.encode(layout.normalise(step))
        self.pub.publish(Float32MultiArray(data=code.astype(np.float32).tolist()))


def main(args=None):
    spin(EncoderNode, args)


if __name__ == '__main__':
    main()
