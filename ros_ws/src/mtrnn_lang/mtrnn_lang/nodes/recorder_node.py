"""recorder node: record what runs on the graph into a rosbag2 (MCAP) bag, atomically.

Subscribes to /command, /semantic_command, /command_status, /joint_states,
/joint_trajectory, /tracker/target, /tracker/fixated, /tracker/object, /clock
and every /objects/<name>/pose (under the node's namespace), and writes each
message as it arrives, stamped with the node's clock (simulated time with
``use_sim_time``). The bag appears at ``<out>/<name>`` only when the node stops
(Ctrl-C, or ``duration`` wall seconds after its first message: a graph that is slow
to start still gives that much), so a bag is complete or absent.

Such a bag is training data: `mtrnn-lang dataset info DIR` and `mtrnn-lang
train --data DIR` read a folder of them, each command in a bag one sequence
(verb and noun from its /semantic_command, the 100 steps from the first
/joint_trajectory after it). So a user records demonstrations from the live
graph from any source of /joint_trajectory: a teleoperation node, the teacher,
the network itself.
"""
from __future__ import annotations

import time
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PointStamped, PoseStamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float32MultiArray, String
from trajectory_msgs.msg import JointTrajectory

from icub_sim_bridge.names import Topic
from icub_sim_bridge.node_main import declare, guarded, spin
from icub_sim_bridge.objects import NAMES

from ..demos.bags import BagWriter

TOPICS = {
    Topic.COMMAND: String, Topic.SEMANTIC_COMMAND: Float32MultiArray, Topic.COMMAND_STATUS: DiagnosticStatus,
    Topic.JOINT_STATES: JointState, Topic.JOINT_TRAJECTORY: JointTrajectory, Topic.TRACKER_TARGET: PointStamped,
    Topic.TRACKER_FIXATED: Bool, Topic.CLOCK: Clock,
}


class RecorderNode(Node):
    """Writes every message of the recorded topics to one bag."""

    def __init__(self):
        super().__init__('recorder')
        out = Path(declare(self, 'out', 'recordings', 'folder the bag goes to', read_only=True))
        name = declare(self, 'name', '', "the bag's name; '' = demo_DATE_TIME", read_only=True) \
            or time.strftime('demo_%Y%m%d_%H%M%S')
        self.duration = declare(self, 'duration', 0.0, 'wall seconds to record from the first message; '
                                '0 = until stopped', read_only=True, low=0.0)
        objects = declare(self, 'objects', list(NAMES), 'objects whose poses are recorded', read_only=True)
        self.writer = BagWriter(out / name, metadata={'recorded_by': 'recorder node'})
        self.count = 0
        topics = dict(TOPICS)
        topics.update({Topic.object_pose(n): PoseStamped for n in objects})
        for topic, msgtype in topics.items():
            resolved = self.resolve_topic_name(topic)
            self.create_subscription(msgtype, topic, guarded(self, lambda msg, t=resolved: self.on_message(t, msg)),
                                     50)
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        tracking = self.resolve_topic_name(Topic.TRACKER_OBJECT)
        self.create_subscription(String, Topic.TRACKER_OBJECT,
                                 guarded(self, lambda msg: self.on_message(tracking, msg)), latched)
        self.started: float | None = None     # time.monotonic() of the first message
        if self.duration > 0:
            self.create_timer(0.1, self.check_duration)
        self.get_logger().info(f'recording {len(topics) + 1} topics to {out / name}')

    def on_message(self, topic: str, msg) -> None:
        if self.started is None:
            self.started = time.monotonic()
        self.writer.write_msg(topic, msg, self.get_clock().now().nanoseconds)
        self.count += 1

    def check_duration(self) -> None:
        if self.started is not None and time.monotonic() - self.started >= self.duration:
            raise SystemExit(0)

    def finish(self) -> None:
        """Close the bag: it appears complete under out/name."""
        path = self.writer.close()
        self.get_logger().info(f'wrote {self.count} messages to {path}')


def main(args=None):
    spin(RecorderNode, args, finish=RecorderNode.finish)


if __name__ == '__main__':
    main()
