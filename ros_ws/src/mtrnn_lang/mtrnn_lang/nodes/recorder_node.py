"""recorder node: record what runs on the graph into a rosbag2 (MCAP) bag, atomically.

Subscribes to /command, /semantic_command, /command_status, /joint_states,
/tracker/target, /tracker/fixated, /clock and every /objects/<name>/pose, and
writes each message as it arrives, stamped with the time it was received. The
bag appears at ``<out>/<name>`` only when the node stops (Ctrl-C, or after
``duration`` seconds), so a bag is complete or absent. A user records their own
demonstrations this way, e.g. while guiding the simulated arm.
"""
from __future__ import annotations

import time
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PointStamped, PoseStamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float32MultiArray, String

from icub_sim_bridge.names import Topic
from icub_sim_bridge.node_main import spin
from icub_sim_bridge.objects import NAMES

from ..demos.bags import BagWriter

TOPICS = {
    Topic.COMMAND: String, Topic.SEMANTIC_COMMAND: Float32MultiArray, Topic.COMMAND_STATUS: DiagnosticStatus,
    Topic.JOINT_STATES: JointState, Topic.TRACKER_TARGET: PointStamped, Topic.TRACKER_FIXATED: Bool,
    Topic.CLOCK: Clock,
}


class RecorderNode(Node):
    """Writes every message of the recorded topics to one bag."""

    def __init__(self):
        super().__init__('recorder')
        out = Path(self.declare_parameter('out', 'recordings').value)
        name = self.declare_parameter('name', '').value or time.strftime('demo_%Y%m%d_%H%M%S')
        self.duration = self.declare_parameter('duration', 0.0).value  # s; 0 = until stopped
        objects = self.declare_parameter('objects', list(NAMES)).value
        self.writer = BagWriter(out / name, metadata={'recorded_by': 'recorder node'})
        self.count = 0
        topics = dict(TOPICS)
        topics.update({Topic.object_pose(n): PoseStamped for n in objects})
        for topic, msgtype in topics.items():
            self.create_subscription(msgtype, topic, lambda msg, t=topic: self.on_message(t, msg), 50)
        self.started = time.monotonic()
        if self.duration > 0:
            self.create_timer(0.1, self.check_duration)
        self.get_logger().info(f'recording {len(topics)} topics to {out / name}')

    def on_message(self, topic: str, msg) -> None:
        self.writer.write_msg(topic, msg, time.time_ns())
        self.count += 1

    def check_duration(self) -> None:
        if time.monotonic() - self.started >= self.duration:
            raise SystemExit(0)

    def finish(self) -> None:
        """Close the bag: it appears complete under out/name."""
        path = self.writer.close()
        self.get_logger().info(f'wrote {self.count} messages to {path}')


def main(args=None):
    spin(RecorderNode, args, finish=RecorderNode.finish)


if __name__ == '__main__':
    main()
