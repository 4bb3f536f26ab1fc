"""icub_sim_bridge node: the simulated iCub on the ROS 2 graph.

Publishes /joint_states (41 iCub motor joints, radians), /clock (simulation
time), /objects/<name>/pose, /tracker/target, /tracker/fixated and
/tracker/object (latched: the object the eyes follow); optionally
/camera/image_raw. Takes /joint_trajectory position targets by joint name, as
joint_trajectory_controller does (``trajectory.py``): each point is reached by
its header.stamp + time_from_start. Follows the noun of the latest accepted
command on /command_status with its object tracker, unless an action is still
being judged. Services: ~/reset (scene from the object, location and seed
parameters), ~/pause (SetBool) and ~/step (one control tick while paused).

It steps on a steady clock, ``real_time_factor`` simulated seconds per wall
second (0: as fast as possible), and publishes /clock: the other nodes run on
that simulated time (``use_sim_time``). With ``lockstep`` (the default), while
an action is performed it waits for each next trajectory point before it steps
past that point's time (not for a controller whose points are overdue already),
and once the tracker has fixated the action's object for the first point (at
most ``lockstep_timeout`` wall seconds each time): so a
controller that steps on the simulator's time gives the same action at any
speed and however busy the machine is.

It also judges actions in physics: from an accepted command (the parser's OK
status, with verb_word and noun_word) until a node reports the action done (an
OK status with the value action=done) it traces the object and the hand, then,
after the object has settled, scores the verb's success criterion
(effects.achieved) and says so on /command_status (OK: achieved, WARN: not),
with pictures of the motion and the end state when ``snapshot_dir`` is set.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Point, PointStamped, Pose, PoseStamped, Quaternion
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Image, JointState
from std_msgs.msg import Bool, Header, String
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import JointTrajectory

from . import objects
from .effects import VERBS, Trace, acting_side, judge, observe
from .joints import INDEX, MOTOR_JOINTS
from .names import ACTION_DONE, ACTION_FAILED, Key, Topic
from .names import Node as Names
from .node_main import declare, guarded, log, spin
from .pictures import frame_strip, write_png
from .simulator import ICubSim, SimConfig
from .status import make_level_status, make_status, status_values
from .tracker import ObjectTracker
from .trajectory import TrajectoryFollower, first_bad_position

FRAME = 'world'
VIEW = dict(yaw=120.0, pitch=-30.0, distance=1.05, target=(0.15, 0.0, 0.05))   # pictures of judged actions


@dataclass
class Action:
    """An action being judged: what was asked, the trace so far, and pictures."""

    verb: str
    noun: str
    side: str
    trace: Trace
    started: float                     # simulation time
    frames: list = field(default_factory=list)
    judge_at: float | None = None      # simulation time of the verdict, once the action is done
    moving: bool = False               # a trajectory arrived since the command
    awaited: bool = False              # at real_time_factor 0: the first point was waited for
    warned: bool = False               # a lockstep wait timed out and the log said so (once per action)


class BridgeNode(Node):
    """Steps the simulation one control tick per timer callback and publishes what it sees."""

    def __init__(self):
        super().__init__(Names.BRIDGE)
        p = self._param
        gui = p('gui', False, 'open the pybullet window', read_only=True)
        self.rtf = p('real_time_factor', 1.0, 'simulated seconds per wall second; 0 = as fast as possible',
                     read_only=True, low=0.0)
        self.object = p('object', 'ball', f'object on the table at ~/reset: {", ".join(objects.NAMES)}')
        self.location = p('location', 0, 'object location at ~/reset: 0-2 on the right, 3-5 on the left', low=0,
                          high=len(objects.LOCATIONS) - 1)
        self.seed = p('seed', 0, 'seed of the object placement jitter at ~/reset', low=0)
        self.track = p('track', '', "object to track at ~/reset; '' = the noun of the latest accepted command")
        tracker_hz = p('tracker_rate_hz', 10.0, 'object tracker updates per simulated second; 0 = off',
                       read_only=True, low=0.0)
        camera_hz = p('camera_rate_hz', 0.0, '/camera/image_raw images per simulated second; 0 = off',
                      read_only=True, low=0.0)
        visual = p('visual', 'box', "'box' (fast) or 'mesh' (the iCub's meshes)", read_only=True,
                   choices=('box', 'mesh'))
        self.snapshot_dir = p('snapshot_dir', '', "folder for a frame strip and an end-state picture of each "
                                                  "judged action; '' = none", read_only=True)
        self.frame_every = p('frame_every', 10, 'control ticks between frames of the strip', read_only=True, low=1)
        self.settle_ticks = p('settle_ticks', 10, 'control ticks the object settles before judging',
                              read_only=True, low=0)
        self.action_timeout = p('action_timeout', 30.0, 'simulated seconds after which an action that no node '
                                                        'reported done is dropped unjudged', read_only=True,
                                low=0.0)
        self.lockstep = p('lockstep', True, "while an action is performed, wait for the trajectory's next point "
                                            'before stepping past its time', read_only=True)
        self.lockstep_timeout = p('lockstep_timeout', 1.0, "wall seconds to wait for a trajectory's next point",
                                  read_only=True, low=0.0)
        self.action: Action | None = None
        self._validate()
        self.sim = ICubSim(SimConfig(gui=gui, visual=visual))
        self.tracker = ObjectTracker(self.sim)
        hz = self.sim.config.control_hz
        self.dt = 1.0 / hz
        self.tracker_every = max(1, round(hz / tracker_hz)) if tracker_hz > 0 else 0
        self.camera_every = max(1, round(hz / camera_hz)) if camera_hz > 0 else 0
        self.paused = False
        self.follower = TrajectoryFollower()
        self._waiting_since: float | None = None   # wall time the lockstep started waiting

        self.status_pub = self.create_publisher(DiagnosticStatus, Topic.COMMAND_STATUS, 10)
        self.joint_pub = self.create_publisher(JointState, Topic.JOINT_STATES, 10)
        self.clock_pub = self.create_publisher(Clock, Topic.CLOCK, 10)
        self.target_pub = self.create_publisher(PointStamped, Topic.TRACKER_TARGET, 10)
        self.fixated_pub = self.create_publisher(Bool, Topic.TRACKER_FIXATED, 10)
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.object_pub = self.create_publisher(String, Topic.TRACKER_OBJECT, latched)
        self.image_pub = self.create_publisher(Image, Topic.CAMERA, 2) if self.camera_every else None
        self.pose_pubs = {n: self.create_publisher(PoseStamped, Topic.object_pose(n), 10) for n in objects.NAMES}
        self.create_subscription(JointTrajectory, Topic.JOINT_TRAJECTORY,
                                 guarded(self, self.on_trajectory, self.report_error), 10)
        self.create_subscription(DiagnosticStatus, Topic.COMMAND_STATUS,
                                 guarded(self, self.on_status, self.report_error), 10)
        self.create_service(Trigger, '~/reset', self.on_reset)
        self.create_service(SetBool, '~/pause', self.on_pause)
        self.create_service(Trigger, '~/step', self.on_step)
        self.reset_scene()
        period = self.dt / self.rtf if self.rtf > 0 else 0.0
        # A steady clock: the bridge makes simulated time, it does not follow it.
        self.timer = self.create_timer(period, guarded(self, self.tick, self.report_error),
                                       clock=RosClock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f'iCub at the table with the {self.object} at location {self.location}; '
                               f'{hz:g} Hz control, real-time factor {self.rtf or "max"}')

    def _param(self, name, default, description, **kw):
        return declare(self, name, default, description, **kw)

    def report_error(self, message: str) -> None:
        """An ERROR on /command_status: a message this node could not use, and why."""
        self.status_pub.publish(make_status(self.get_name(), False, message))

    def _validate(self) -> None:
        if self.object not in objects.OBJECTS:
            raise ValueError(f'parameter object={self.object!r}: choose one of {", ".join(objects.NAMES)}')
        if not 0 <= self.location < len(objects.LOCATIONS):
            raise ValueError(f'parameter location={self.location}: must be 0-{len(objects.LOCATIONS) - 1}')
        if self.track and self.track not in objects.OBJECTS:
            raise ValueError(f'parameter track={self.track!r}: choose one of {", ".join(objects.NAMES)} or ""')

    # -- scene ---------------------------------------------------------------------------------
    def reset_scene(self) -> None:
        self.sim.reset(self.object, self.location, self.seed)
        self.set_tracker_target(self.track or None)
        self.follower.clear()
        self.action = None

    def set_tracker_target(self, name: str | None) -> None:
        """Point the tracker at ``name`` and say so on tracker/object ('' for none)."""
        self.tracker.set_target(name)
        self.object_pub.publish(String(data=name or ''))

    def on_reset(self, request, response):
        self.object = self.get_parameter('object').value
        self.location = self.get_parameter('location').value
        self.seed = self.get_parameter('seed').value
        self.track = self.get_parameter('track').value
        try:
            self._validate()
            self.reset_scene()
        except ValueError as exc:
            response.success, response.message = False, str(exc)
            return response
        response.success = True
        response.message = f'{self.object} at location {self.location} (seed {self.seed})'
        self.publish_state()
        return response

    def on_pause(self, request, response):
        self.paused = request.data
        response.success, response.message = True, 'paused' if self.paused else 'running'
        return response

    def on_step(self, request, response):
        if not self.paused:
            response.success, response.message = False, 'not paused; call ~/pause with data: true first'
            return response
        self.advance()
        response.success, response.message = True, f't = {self.sim.time:.2f} s'
        return response

    # -- inputs --------------------------------------------------------------------------------
    def on_trajectory(self, msg: JointTrajectory) -> None:
        unknown = [n for n in msg.joint_names if n not in INDEX]
        if unknown:
            self.reject_trajectory(f'unknown joint(s) {unknown}; joints are the 41 iCub motor names, e.g. r_elbow')
            return
        if not msg.points:
            return
        bad = [i for i, pt in enumerate(msg.points) if len(pt.positions) != len(msg.joint_names)]
        if bad:
            self.reject_trajectory(f'point(s) {bad} do not have one position per joint name '
                                   f'({len(msg.joint_names)})')
            return
        for i, pt in enumerate(msg.points):
            j = first_bad_position(pt.positions)
            if j is not None:
                self.reject_trajectory(f'point {i}: {msg.joint_names[j]} = {pt.positions[j]} is not a finite number')
                return
        now = self.sim.time
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        start = stamp if stamp > 0 else now     # a zero stamp means now, as joint_trajectory_controller reads it
        points = [(start + pt.time_from_start.sec + pt.time_from_start.nanosec * 1e-9,
                   dict(zip(msg.joint_names, pt.positions))) for pt in msg.points]
        current = self.sim.targets
        # A new trajectory replaces the rest of the old one, as ros2_control's controllers do.
        self.follower.replace(points, now, {n: float(current[INDEX[n]]) for n in msg.joint_names})
        if self.action is not None:
            self.action.moving = True

    def reject_trajectory(self, why: str) -> None:
        self.get_logger().warning(f'rejected {self.resolve_topic_name(Topic.JOINT_TRAJECTORY)}: {why}')
        self.report_error(f'trajectory rejected: {why}')

    def on_status(self, msg: DiagnosticStatus) -> None:
        if msg.name == self.get_name():
            return
        values = status_values(msg)
        if msg.level == DiagnosticStatus.OK and values.get(Key.ACTION) == ACTION_DONE:
            if self.action is not None and self.action.judge_at is None:
                # settle_ticks after the trajectory's last point: the same time, whenever this status came
                end = max(self.follower.last_due, self.action.started)
                self.action.judge_at = end + self.settle_ticks * self.dt
            return
        if values.get(Key.ACTION) == ACTION_FAILED:
            self.action = None
            return
        noun = values.get(Key.NOUN_WORD)
        if msg.level != DiagnosticStatus.OK or not noun:
            return
        if self.action is not None:
            # Still performing (and judging) the last command: the controller rejects this one as busy,
            # so the eyes stay on the object being acted on.
            return
        if not self.track:
            if noun not in self.sim.objects:
                self.get_logger().warning(f'asked to look at the {noun}, but the table has {list(self.sim.objects)}')
            self.set_tracker_target(noun if noun in objects.OBJECTS else None)
        verb = values.get(Key.VERB_WORD)
        if verb in VERBS and noun in self.sim.objects:
            pos, _ = self.sim.object_pose(noun)
            self.action = Action(verb, noun, acting_side(pos[1]), Trace(object_start=pos), self.sim.time)

    def follow_action(self) -> None:
        """One tick of the action being judged: trace, picture, and the verdict once it has settled."""
        act = self.action
        observe(self.sim, act.trace, act.noun, act.side)
        if self.snapshot_dir and self.sim.ticks % self.frame_every == 0:
            act.frames.append(self.sim.snapshot(320, 240, **VIEW))
        if act.judge_at is None:
            if self.sim.time - act.started > self.action_timeout:
                self.get_logger().info(f'{act.verb} {act.noun}: no node reported the action done within '
                                       f'{self.action_timeout:g} s; not judged')
                self.action = None
            return
        if self.sim.time < act.judge_at - 1e-9:
            return
        self.action = None
        ok, why = judge(self.sim, act.verb, act.noun, act.side, act.trace)
        values = {Key.VERB_WORD: act.verb, Key.NOUN_WORD: act.noun, Key.ACHIEVED: str(ok).lower(), Key.EFFECT: why}
        if self.snapshot_dir:
            stem = Path(self.snapshot_dir) / f'{act.verb.replace(" ", "_")}_{act.noun}'
            end = self.sim.snapshot(**VIEW)
            values[Key.END_PICTURE] = str(write_png(f'{stem}_end.png', end))
            strip = frame_strip(act.frames + [self.sim.snapshot(320, 240, **VIEW)])
            values[Key.FRAMES_PICTURE] = str(write_png(f'{stem}_frames.png', strip))
        message = f'{act.verb} the {act.noun}: {"achieved" if ok else "not achieved"} ({why})'
        self.status_pub.publish(make_level_status(
            self.get_name(), DiagnosticStatus.OK if ok else DiagnosticStatus.WARN, message, **values))
        log(self, ok, message)

    # -- loop ----------------------------------------------------------------------------------
    def tick(self) -> None:
        if self.paused or self.waiting_for_trajectory():
            return
        self.advance()

    def waiting_for_trajectory(self) -> bool:
        """Lockstep: hold the step while an action's trajectory has no point due by the end of it but its
        latest point is due now (its controller has not sent the next one yet), and once the tracker has
        fixated the action's object, for its first point; at most lockstep_timeout wall seconds each time.
        Never for a trajectory whose latest point is overdue: its controller lags, waiting cannot help."""
        act = self.action
        if not self.lockstep or act is None or act.judge_at is not None:
            return self._stop_waiting()
        if act.moving:
            # Wait only for the point made on the latest joint state: due at the end of this tick. A point
            # due already (the controller's time line lags the simulation's, e.g. its first point came after
            # the wait for it timed out) will not be followed by one due now, however long we wait.
            due = self.follower.last_due
            if due >= self.sim.time + self.dt - 1e-9 or due < self.sim.time - 1e-9:
                return self._stop_waiting()
        elif act.awaited or not (self.tracker.last.fixated and self.tracker.target == act.noun):
            return self._stop_waiting()
        now = time.monotonic()
        if self._waiting_since is None:
            self._waiting_since = now
        if now - self._waiting_since < self.lockstep_timeout:
            return True
        if not act.warned:   # once per action
            act.warned = True
            self.get_logger().warning(
                f'lockstep: no {"next" if act.moving else "first"} trajectory point within '
                f'{self.lockstep_timeout:g} s (wall) at t = {self.sim.time:.2f} s; stepping on without it, so the '
                'action may differ from one at another speed (no controller? a busy machine? raise '
                'lockstep_timeout)')
        act.awaited = True     # nothing came: no controller is acting on it, go on at full speed
        return self._stop_waiting()

    def _stop_waiting(self) -> bool:
        self._waiting_since = None
        return False

    def advance(self) -> None:
        targets = self.follower.targets_at(self.sim.time + self.dt)
        if targets:
            self.sim.set_targets(targets)
        if self.tracker_every and self.sim.ticks % self.tracker_every == 0:
            result = self.tracker.update()
            stamp = self.stamp()
            if result.seen and result.target is not None:
                self.target_pub.publish(PointStamped(header=Header(stamp=stamp, frame_id=FRAME),
                                                     point=Point(x=float(result.target[0]), y=float(result.target[1]),
                                                                 z=float(result.target[2]))))
            self.fixated_pub.publish(Bool(data=bool(result.fixated)))
        self.sim.step(1)
        self.publish_state()
        if self.action is not None:
            self.follow_action()
        if self.image_pub and self.sim.ticks % self.camera_every == 0:
            rgb = self.sim.camera_image()
            h, w, _ = rgb.shape
            self.image_pub.publish(Image(header=Header(stamp=self.stamp(), frame_id='l_eye'), height=h, width=w,
                                         encoding='rgb8', step=w * 3, data=rgb.tobytes()))

    def stamp(self) -> Time:
        t = self.sim.time
        return Time(sec=int(t), nanosec=int(round((t - int(t)) * 1e9)) % 1_000_000_000)

    def publish_state(self) -> None:
        """Joint states and object poses at the current time, then /clock: a node whose timer fires on the
        new time already has the state of that time."""
        stamp = self.stamp()
        q, qd = self.sim.joint_state()
        self.joint_pub.publish(JointState(header=Header(stamp=stamp), name=list(MOTOR_JOINTS),
                                          position=q.tolist(), velocity=qd.tolist()))
        for name in self.sim.objects:
            pos, orn = self.sim.object_pose(name)
            self.pose_pubs[name].publish(PoseStamped(
                header=Header(stamp=stamp, frame_id=FRAME),
                pose=Pose(position=Point(x=float(pos[0]), y=float(pos[1]), z=float(pos[2])),
                          orientation=Quaternion(x=float(orn[0]), y=float(orn[1]), z=float(orn[2]),
                                                 w=float(orn[3])))))
        self.clock_pub.publish(Clock(clock=stamp))

    def destroy_node(self):
        self.sim.close()
        return super().destroy_node()



def main(args=None):
    spin(BridgeNode, args)


if __name__ == '__main__':
    main()
