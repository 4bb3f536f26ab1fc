"""som_decoder node: an MTRNN output distribution on /mtrnn/output -> /joint_trajectory targets.

Decodes the motor group (torso and both arms, 35 joints) of each IO-layer
distribution through the motor SOM, back to radians, and publishes it as a
one-point JointTrajectory by joint name. The head is left to the tracker.
"""

import numpy as np
from builtin_interfaces.msg import Duration
from rclpy.node import Node
from std_msgs.msg import Float32MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from icub_sim_bridge.names import Topic
from icub_sim_bridge.node_main import guarded, spin

from . import layout
from .encoder_node import codec_parameter


class DecoderNode(Node):
    def __init__(self):
        super().__init__('som_decoder')
        self.codec = codec_parameter(self)
        lo, hi = layout.limits()
        self.lo, self.hi = lo[layout.MODALITIES['motor']], hi[layout.MODALITIES['motor']]
        self.pub = self.create_publisher(JointTrajectory, Topic.JOINT_TRAJECTORY, 10)
        self.create_subscription(Float32MultiArray, Topic.MTRNN_OUTPUT, guarded(self, self.on_output), 10)

    def on_output(self, msg):
        if len(msg.data) != self.codec.io_size:
            self.get_logger().warning(
                f'{Topic.MTRNN_OUTPUT} has {len(msg.data)} values, the codec {self.codec.io_size}')
            return
        motor = self.codec.decode_modality(np.asarray(msg.data), 'motor')
        radians = np.clip(motor, 0.0, 1.0) * (self.hi - self.lo) + self.lo
        self.pub.publish(JointTrajectory(joint_names=list(layout.MOTOR), points=[JointTrajectoryPoint(
            positions=radians.tolist(), time_from_start=Duration())]))


def main(args=None):
    spin(DecoderNode, args)


if __name__ == '__main__':
    main()
