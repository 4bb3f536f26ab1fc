"""mtrnn_controller node: an accepted /semantic_command becomes 100 steps of arm and torso targets.

A command is two finite numbers within the dictionary's verb and noun values;
anything else gets an ERROR status saying why and starts nothing. On a command
it waits until the tracker follows the command's object (/tracker/object) and
has fixated it since (/tracker/fixated; ERROR with action=failed after
``fixation_timeout`` s of the node's clock, simulated time with
``use_sim_time``), takes the next joint state as the first step, then runs one
network step per joint state (per 50 ms of simulated time) and publishes the
decoded torso and arm targets on /joint_trajectory, each point due at the end
of the simulator's next tick (the head stays with the tracker). A command that arrives while it acts is rejected as
busy; an OK status with action=done says when it is done (the bridge then
judges the verb's effect). ``checkpoint`` '' is the network shipped with the
package.
"""
from __future__ import annotations

import collections
import math
import os

# One network step is one row: threads gain nothing on it, and OpenMP threads that spin while they wait
# make it many times slower when another process (a training, the simulator) holds a core.
os.environ.setdefault('OMP_WAIT_POLICY', 'PASSIVE')

import numpy as np
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float32MultiArray, String
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from icub_sim_bridge.joints import MOTOR_JOINTS
from icub_sim_bridge.names import ACTION_DONE, ACTION_FAILED, STEP_SECONDS, STEPS, Key, Topic
from icub_sim_bridge.names import Node as Names
from icub_sim_bridge.node_main import declare, guarded, log, spin
from icub_sim_bridge.status import make_status
from som_codec import layout

from .. import SHIPPED_CHECKPOINT as SHIPPED
from ..control.controller import MTRNNController
from ..language import dictionary


class ControllerNode(Node):
    def __init__(self):
        super().__init__(Names.CONTROLLER)
        checkpoint = declare(self, 'checkpoint', '', "RUN/checkpoint.pt from `mtrnn-lang train`; '' = the "
                                                     'network shipped with the package', read_only=True)
        self.timeout = declare(self, 'fixation_timeout', 5.0, 'seconds (of /clock) to wait for the tracker to '
                                                             'fixate the object', read_only=True, low=0.0)
        feedback = declare(self, 'feedback_joint_states', False, 'feed the measured joints back into the network '
                                                                 'at each step (the paper does not)', read_only=True)
        name = declare(self, 'dictionary', '9x9', 'dictionary of the commands (9x9 or 3x3)', read_only=True)
        path = declare(self, 'dictionary_file', '', "'' = the bundled dictionary; or your own YAML",
                       read_only=True)
        self.dictionary = dictionary.load(name, path or None)
        self.controller = MTRNNController(checkpoint or SHIPPED, feedback=feedback)
        self.state = 'idle'
        self.command = None
        self.waited = 0.0
        self.joints = None
        self.joints_stamp = 0
        self.start = 0                 # ns: the simulator's time of the joint state the action started from
        self.tracking = ''
        self.fixation = None               # simulated time (ns) of the latest fixation of /tracker/object's object
        self.recent = collections.deque(maxlen=4)   # (stamp ns, joints) of the latest joint states
        self.step_ns = int(round(STEP_SECONDS * 1e9))
        self.target_stamp = None           # simulated time (ns) of the tracker's latest update that saw the object
        self.period = STEP_SECONDS
        self.traj_pub = self.create_publisher(JointTrajectory, Topic.JOINT_TRAJECTORY, 10)
        self.status_pub = self.create_publisher(DiagnosticStatus, Topic.COMMAND_STATUS, 10)
        report = self.report_error
        # Created in the order the simulator publishes them within a tick, so that messages ready at once are
        # taken in that order (rclpy takes ready subscriptions in the order they were created).
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.create_subscription(String, Topic.TRACKER_OBJECT, guarded(self, self.on_tracking, report), latched)
        self.create_subscription(PointStamped, Topic.TRACKER_TARGET, guarded(self, self.on_target, report), 10)
        self.create_subscription(Bool, Topic.TRACKER_FIXATED, guarded(self, self.on_fixated, report), 10)
        self.create_subscription(JointState, Topic.JOINT_STATES, guarded(self, self.on_joints, report), 10)
        self.create_subscription(Float32MultiArray, Topic.SEMANTIC_COMMAND, guarded(self, self.on_command, report), 10)
        # The node's clock: simulated time (/clock) with use_sim_time, one network step per 50 ms of it.
        self.create_timer(self.period, guarded(self, self.tick, self.fail))
        self.get_logger().info(f'MTRNN controller ready ({checkpoint or SHIPPED}, feedback {feedback})')

    # -- status ----------------------------------------------------------------------------------
    def report(self, ok: bool, message: str) -> None:
        """OK with action=done when the action ends, ERROR with action=failed when it cannot start or go on."""
        verb, noun = self.command if self.command is not None else (math.nan, math.nan)
        self.status_pub.publish(make_status(self.get_name(), ok, message, **{
            Key.VERB: f'{verb:.1f}', Key.NOUN: f'{noun:.1f}', Key.ACTION: ACTION_DONE if ok else ACTION_FAILED}))
        log(self, ok, message)

    def reject(self, message: str, data) -> None:
        """An ERROR for a command that starts nothing."""
        self.status_pub.publish(make_status(self.get_name(), False, message,
                                            **{Key.VERB: _show(data, 0), Key.NOUN: _show(data, 1)}))
        self.get_logger().warning(message)

    def report_error(self, message: str) -> None:
        self.status_pub.publish(make_status(self.get_name(), False, message))

    def fail(self, message: str) -> None:
        """The step itself failed: the action ends as failed, the node waits for the next command."""
        if self.state != 'idle':
            self.state = 'idle'
            self.report(False, message)
        else:
            self.report_error(message)

    # -- inputs ----------------------------------------------------------------------------------
    def on_command(self, msg: Float32MultiArray) -> None:
        data = list(msg.data)
        why = self.invalid(data)
        if why:
            self.reject(f'semantic command {data}: {why}; nothing started', data)
            return
        if self.state != 'idle':
            self.reject(f'busy: still performing verb {self.command[0]:.1f} noun {self.command[1]:.1f}; '
                        'command rejected', data)
            return
        self.command = (float(data[0]), float(data[1]))
        self.waited = 0.0
        self.state = 'fixating'
        self.maybe_start()

    def invalid(self, data) -> str:
        """Why ``data`` is not a [verb, noun] of the dictionary ('' if it is one)."""
        if len(data) != 2:
            return f'expected 2 numbers [verb, noun], got {len(data)}'
        for kind, x, table in (('verb', data[0], self.dictionary.verbs), ('noun', data[1], self.dictionary.nouns)):
            if not math.isfinite(x):
                return f'the {kind} {x} is not a finite number'
            lo, hi = min(table.values()), max(table.values())
            if not lo - 1e-6 <= x <= hi + 1e-6:
                return f'the {kind} {x:g} is outside the {self.dictionary.name} dictionary\'s {kind}s, {lo:g}-{hi:g}'
        return ''

    def on_joints(self, msg: JointState) -> None:
        index = {n: i for i, n in enumerate(msg.name)}
        if all(n in index for n in MOTOR_JOINTS):
            self.joints = np.array([msg.position[index[n]] for n in MOTOR_JOINTS])
            self.joints_stamp = msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec
            self.recent.append((self.joints_stamp, self.joints))
            if not self.maybe_start() and self.state == 'acting':
                self.act()              # one network step per joint state: per 50 ms of simulated time

    def on_tracking(self, msg: String) -> None:
        self.tracking = msg.data
        self.fixation = None

    def on_target(self, msg: PointStamped) -> None:
        self.target_stamp = msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec

    def on_fixated(self, msg: Bool) -> None:
        # The simulator publishes the tracker's target, stamped with the update's time, just before whether
        # it fixated: that stamp is the time of the fixation.
        self.fixation = self.target_stamp if msg.data and self.tracking else None
        self.maybe_start()

    def maybe_start(self) -> bool:
        """Start from the joint state of the tick after the tracker fixated the command's object: the same
        state at any speed and load of the simulation, in whatever order the messages come, and whether
        the command came before the fixation or just after it (the simulator holds for the first point)."""
        if self.state != 'fixating' or self.fixation is None \
                or self.tracking != self.dictionary.noun_word(self.command[1]):
            return False
        state = next((q for t, q in self.recent if abs(t - (self.fixation + self.step_ns)) < 5_000_000), None)
        if state is None:
            return False
        self.controller.start(np.concatenate([self.command, state]))
        self.start = self.fixation + self.step_ns
        self.state = 'acting'
        self.get_logger().info(f'acting from the joint state of t = {self.start / 1e9:.2f} s (fixated at '
                               f'{self.fixation / 1e9:.2f} s; latest joint state {self.joints_stamp / 1e9:.2f} s)')
        self.act(state)
        # Joint states that came after the start state already (the simulator went on while the fixation was
        # on its way): their steps now, so that the next point is due at the end of the simulator's next tick
        # and it does not wait a lockstep timeout for each point.
        for stamp, joints in list(self.recent):
            if stamp > self.start + self.step_ns // 2 and self.state == 'acting':
                self.act(joints)
        return True

    # -- loop ------------------------------------------------------------------------------------
    def tick(self) -> None:
        """The fixation timeout, on the node's clock (simulated time with use_sim_time)."""
        if self.state == 'fixating':
            self.waited += self.period
            if self.waited > self.timeout:
                self.state = 'idle'
                noun = self.dictionary.noun_word(self.command[1])
                self.report(False, f'the tracker did not fixate the {noun} within {self.timeout:g} s')

    def act(self, joints: np.ndarray | None = None) -> None:
        """One network step (on ``joints``, the latest joint state by default), published as a trajectory point
        on the simulator's time line.

        The header's stamp is the time of the joint state the action started from (t0); step k, made on
        the joint state of t0 + (k - 1) x 50 ms, is due at t0 + k x 50 ms: the end of the simulator's next
        tick, which at real_time_factor 0 waits for it.
        """
        targets = self.controller.step(self.joints if joints is None else joints)
        due = self.controller.t * self.period
        msg = JointTrajectory(joint_names=list(layout.MOTOR), points=[JointTrajectoryPoint(
            positions=targets.tolist(), time_from_start=Duration(sec=int(due), nanosec=int(round(due % 1 * 1e9))))])
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(self.start, 10 ** 9)
        self.traj_pub.publish(msg)
        if self.controller.t >= STEPS - 1:
            self.state = 'idle'
            self.report(True, f'done: {STEPS} steps generated')


def _show(data, i: int) -> str:
    return f'{data[i]:.1f}' if len(data) > i and math.isfinite(data[i]) else str(data[i]) if len(data) > i else ''


def main(args=None):
    import torch
    torch.set_num_threads(1)
    spin(ControllerNode, args)


if __name__ == '__main__':
    main()
