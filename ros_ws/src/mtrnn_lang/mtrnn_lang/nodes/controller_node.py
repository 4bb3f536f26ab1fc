"""mtrnn_controller node: an accepted /semantic_command becomes 100 steps of arm and torso targets.

On a command it waits for the tracker to fixate the object (/tracker/fixated;
ERROR status after ``fixation_timeout`` s), takes the current joint state as the
first step, then generates one step per 50 ms with the MTRNN and publishes the
decoded torso and arm targets on /joint_trajectory (the head stays with the
tracker). A command that arrives while it acts is rejected; an OK status with
action=done says when it is done (the bridge then judges the verb's effect).
"""
from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float32MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from icub_sim_bridge.joints import MOTOR_JOINTS
from icub_sim_bridge.names import ACTION_DONE, ACTION_FAILED, STEPS, Key, Topic
from icub_sim_bridge.names import Node as Names
from icub_sim_bridge.node_main import spin
from icub_sim_bridge.status import make_status
from som_codec import layout

from ..control.controller import MTRNNController


class ControllerNode(Node):
    def __init__(self):
        super().__init__(Names.CONTROLLER)
        checkpoint = self.declare_parameter('checkpoint', '').value
        if not checkpoint:
            raise ValueError('parameter checkpoint is empty: give RUN/checkpoint.pt from `mtrnn-lang train`')
        self.timeout = self.declare_parameter('fixation_timeout', 5.0).value
        rate = self.declare_parameter('rate_hz', 20.0).value
        feedback = self.declare_parameter('feedback_joint_states', False).value
        self.controller = MTRNNController(checkpoint, feedback=feedback)
        self.state = 'idle'
        self.command = None
        self.waited = 0.0
        self.joints = None
        self.fixated = False
        self.period = 1.0 / rate
        self.traj_pub = self.create_publisher(JointTrajectory, Topic.JOINT_TRAJECTORY, 10)
        self.status_pub = self.create_publisher(DiagnosticStatus, Topic.COMMAND_STATUS, 10)
        self.create_subscription(Float32MultiArray, Topic.SEMANTIC_COMMAND, self.on_command, 10)
        self.create_subscription(JointState, Topic.JOINT_STATES, self.on_joints, 10)
        self.create_subscription(Bool, Topic.TRACKER_FIXATED, self.on_fixated, 10)
        self.create_timer(self.period, self.tick)
        self.get_logger().info(f'MTRNN controller ready ({checkpoint}, feedback {feedback})')

    def report(self, ok: bool, message: str) -> None:
        """OK with action=done when the action ends, ERROR with action=failed when it cannot start."""
        verb, noun = self.command if self.command is not None else ('', '')
        self.status_pub.publish(make_status(self.get_name(), ok, message, **{
            Key.VERB: f'{verb:.1f}', Key.NOUN: f'{noun:.1f}', Key.ACTION: ACTION_DONE if ok else ACTION_FAILED}))
        (self.get_logger().info if ok else self.get_logger().warning)(message)

    def on_command(self, msg: Float32MultiArray) -> None:
        if len(msg.data) != 2:
            return
        if self.state != 'idle':
            verb, noun = msg.data
            self.status_pub.publish(make_status(
                self.get_name(), False, f'busy: still performing verb {self.command[0]:.1f} noun '
                                        f'{self.command[1]:.1f}; command rejected',
                **{Key.VERB: f'{verb:.1f}', Key.NOUN: f'{noun:.1f}'}))
            return
        self.command = (float(msg.data[0]), float(msg.data[1]))
        self.fixated = False
        self.waited = 0.0
        self.state = 'fixating'

    def on_joints(self, msg: JointState) -> None:
        index = {n: i for i, n in enumerate(msg.name)}
        if all(n in index for n in MOTOR_JOINTS):
            self.joints = np.array([msg.position[index[n]] for n in MOTOR_JOINTS])

    def on_fixated(self, msg: Bool) -> None:
        self.fixated = msg.data

    def tick(self) -> None:
        if self.state == 'fixating':
            self.waited += self.period
            if self.fixated and self.joints is not None:
                self.controller.start(np.concatenate([self.command, self.joints]))
                self.state = 'acting'
            elif self.waited > self.timeout:
                self.state = 'idle'
                self.report(False, f'the tracker did not fixate the object within {self.timeout:g} s')
        elif self.state == 'acting':
            targets = self.controller.step(self.joints)
            self.traj_pub.publish(JointTrajectory(joint_names=list(layout.MOTOR), points=[JointTrajectoryPoint(
                positions=targets.tolist(), time_from_start=Duration())]))
            if self.controller.t >= STEPS - 1:
                self.state = 'idle'
                self.report(True, f'done: {STEPS} steps generated')


def main(args=None):
    spin(ControllerNode, args)


if __name__ == '__main__':
    main()
