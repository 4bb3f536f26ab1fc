"""The simulated iCub at its table: pybullet physics behind a small typed API.

No rclpy here; the bridge node is a thin adapter. Each ICubSim owns its own
BulletClient, so several simulations live in one process. Joints are addressed
by their iCub motor names (joints.MOTOR_JOINTS), in radians.

How it is made fast (see model.py for the URDF side): the robot sits with its
root fixed and no legs, collides through one box per link, keeps one URDF joint
per hand motor, and steps physics at ``physics_hz`` (100 Hz, five substeps per
20 Hz control tick) with ``solver_iterations`` solver passes. Objects are
primitive shapes. None of this changes what the hands can do to objects: palms
and fingers still push, slide and pull them, and close on them.

Grasp assist: pybullet's friction alone holds toys in the fingers unreliably at
this step rate, so an object is held by a constraint once it is really pinched:
the thumb and at least one opposing finger touch it from opposite sides (their
contact normals more than ``PINCH_ANGLE`` apart) while the hand's *measured*
closure is at least ``GRASP_CLOSURE``. The constraint keeps the object at its
relative pose to the hand with a force capped at ``HOLD_FORCE_WEIGHTS`` times the
object's weight; it lets go when the hand opens (closure below
``GRASP_RELEASE``) or when the object slips ``SLIP`` metres from where it is
held (the cap was exceeded). A palm, a fist or a hook never holds anything.
``SimConfig(grasp_assist=False)`` turns it off: then only friction holds.
"""
from __future__ import annotations

import math
import os
import sys
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
import pybullet as pb
from pybullet_utils import bullet_client

from . import objects as obj
from .joints import INDEX, MOTOR_JOINTS
from .joints import TORSO as TORSO_JOINTS
from .model import seated_urdf
from .motors import motor_map

#: Posture at reset: head towards the table, arms out to the sides with open hands 13 cm
#: above the table and out of the eyes' line of sight to every location.
HOME = {
    'l_shoulder_pitch': -0.3, 'l_shoulder_roll': 1.0, 'l_shoulder_yaw': 0.0, 'l_elbow': 1.2,
    'r_shoulder_pitch': -0.3, 'r_shoulder_roll': 1.0, 'r_shoulder_yaw': 0.0, 'r_elbow': 1.2,
    'l_thumb_oppose': 0.4, 'r_thumb_oppose': 0.4, 'eyes_vergence': 0.1, 'neck_pitch': -0.5,
}
#: Measured mean of (thumb_proximal, index_proximal, middle_proximal) above which a pinching hand holds.
GRASP_CLOSURE = 0.55
GRASP_RELEASE = 0.35
#: Thumb and finger contact normals at least this far apart (degrees) pinch an object.
PINCH_ANGLE = 90.0
#: The hold's force cap, in multiples of the object's weight; how far it may slip (m) before it lets go.
HOLD_FORCE_WEIGHTS = 4.0
SLIP = 0.02
#: On release, a hand link collides with the object again once they overlap by less than this (m).
REGAIN_DEPTH = 0.002
#: Links that pinch against the thumb, without the side prefix.
THUMB_LINKS = ('hand_thumb_1', 'hand_thumb_2')
FINGER_LINKS = ('hand_index_1', 'hand_index_2', 'hand_middle_1', 'hand_middle_2', 'hand_ring_1', 'hand_little_1')


@dataclass
class SimConfig:
    """Simulation settings; the defaults are what the bench measures."""

    physics_hz: float = 100.0      # physics steps per simulated second
    control_hz: float = 20.0       # control ticks per second (joint states, targets)
    solver_iterations: int = 10    # constraint solver passes per physics step
    visual: str = 'box'            # 'box' (fast camera) or 'mesh' (the iCub's own meshes)
    gui: bool = False              # open the pybullet window
    camera_width: int = 80         # eye camera image, pixels (the tracker's centroid is sub-pixel)
    camera_height: int = 60
    camera_fov: float = 50.0       # vertical field of view, degrees
    max_velocity: float = 2.0      # rad/s, body joints (targets are rate-limited to it)
    max_hand_velocity: float = 4.0  # rad/s, hand motors
    distractors: bool = False      # also place the other eight objects, away from the locations
    grasp_assist: bool = True      # hold a grasped object with a constraint (see module doc)


@contextmanager
def _quiet_stdout():
    """Silence what pybullet's C code prints while merging links (it writes to fd 1)."""
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


def placement(seed: int) -> tuple[float, float, float]:
    """Scene ``seed``'s jitter of the object from its location: dx, dy (m, +-5 mm) and heading (rad, +-10 deg)."""
    rng = np.random.default_rng(seed)
    dx, dy = rng.uniform(-0.005, 0.005, 2)
    return float(dx), float(dy), float(rng.uniform(-0.17, 0.17))


class ICubSim:
    """The iCub, a table and the dictionary's objects in one pybullet world."""

    motor_names = MOTOR_JOINTS

    def __init__(self, config: SimConfig | None = None):
        self.config = cfg = config or SimConfig()
        if cfg.physics_hz % cfg.control_hz:
            raise ValueError('physics_hz must be a multiple of control_hz')
        self.substeps = int(cfg.physics_hz // cfg.control_hz)
        with _quiet_stdout():
            self.client = bullet_client.BulletClient(pb.GUI if cfg.gui else pb.DIRECT)
        c = self.client
        c.setTimeStep(1.0 / cfg.physics_hz)
        c.setPhysicsEngineParameter(numSolverIterations=cfg.solver_iterations, deterministicOverlappingPairs=1)
        c.setGravity(0, 0, -9.81)
        with self.no_rendering(), _quiet_stdout():
            # Facing +x: the URDF's root link looks along -x. Merging the links that fixed
            # joints hold together (sensor frames, coupled phalanges) shortens the chain the
            # solver walks for every constraint row: +35% speed.
            self.robot = c.loadURDF(str(seated_urdf(cfg.visual)), baseOrientation=(0, 0, 1, 0),
                                    useFixedBase=True,
                                    flags=pb.URDF_USE_INERTIA_FROM_FILE | pb.URDF_MERGE_FIXED_LINKS)
            self._joint_index = {}
            self._link_index = {}
            for i in range(c.getNumJoints(self.robot)):
                info = c.getJointInfo(self.robot, i)
                self._joint_index[info[1].decode()] = i
                self._link_index[info[12].decode()] = i
            self.map = motor_map()
            self._urdf_idx = [self._joint_index[j] for j in self.map.urdf_joints]
            self._forces = [_force(j) for j in self.map.urdf_joints]
            self._names_by_index = {i: n for n, i in self._link_index.items()}
            self._hand_links = {side: [i for n, i in self._link_index.items() if n.startswith(f'{side}_hand')]
                                for side in 'lr'}
            self._movable = [i for i in range(c.getNumJoints(self.robot))
                             if c.getJointInfo(self.robot, i)[2] == pb.JOINT_REVOLUTE]
            self.ik_error = 0.0
            self._hand_motor = np.array([m[2:] in _HAND_MOTORS for m in MOTOR_JOINTS])
            self._table = self._make_table()
            self.objects: dict[str, int] = {}
        self._targets = np.zeros(len(MOTOR_JOINTS))
        self._commanded = np.zeros(len(MOTOR_JOINTS))
        self._grasps: dict[str, tuple] = {}  # side -> (constraint id, object, its pose in the hand frame)
        self._unfiltered: set[tuple] = set()  # (side, hand link, object) whose collisions come back
        self.ticks = 0
        self.tracked: str | None = None
        self.location = 0
        self.reset()

    # -- world ---------------------------------------------------------------------------------
    @contextmanager
    def no_rendering(self):
        """Suspend GUI rendering while building the scene (no-op headless)."""
        if self.config.gui:
            self.client.configureDebugVisualizer(pb.COV_ENABLE_RENDERING, 0)
        try:
            yield
        finally:
            if self.config.gui:
                self.client.configureDebugVisualizer(pb.COV_ENABLE_RENDERING, 1)

    def _make_table(self) -> int:
        c = self.client
        half = obj.TABLE_HALF
        pos = (*obj.TABLE_CENTRE, obj.TABLE_TOP_Z - half[2])
        return c.createMultiBody(0, c.createCollisionShape(pb.GEOM_BOX, halfExtents=half),
                                 c.createVisualShape(pb.GEOM_BOX, halfExtents=half, rgbaColor=obj.TABLE_RGBA),
                                 basePosition=pos)

    def _make_object(self, spec: obj.ObjectSpec, xy, yaw: float) -> int:
        c = self.client
        kinds = {'box': pb.GEOM_BOX, 'sphere': pb.GEOM_SPHERE, 'cylinder': pb.GEOM_CYLINDER}
        col, vis = [], []
        for part in spec.parts:
            if part.shape == 'box':
                kw = dict(halfExtents=part.size)
            elif part.shape == 'sphere':
                kw = dict(radius=part.size[0])
            else:
                kw = dict(radius=part.size[0], length=part.size[1])
            orn = c.getQuaternionFromEuler((math.pi / 2, 0, 0)) if part.along_y else (0, 0, 0, 1)
            col.append((kinds[part.shape], kw, part.offset, orn))
            vis.append((kinds[part.shape], kw, part.offset, orn, part.rgba or spec.rgba))
        cid = c.createCollisionShapeArray(
            shapeTypes=[k for k, *_ in col], halfExtents=[kw.get('halfExtents', (0, 0, 0)) for _, kw, *_ in col],
            radii=[kw.get('radius', 0) for _, kw, *_ in col], lengths=[kw.get('length', 0) for _, kw, *_ in col],
            collisionFramePositions=[o for *_, o, _ in col], collisionFrameOrientations=[q for *_, q in col])
        vid = c.createVisualShapeArray(
            shapeTypes=[k for k, *_ in vis], halfExtents=[kw.get('halfExtents', (0, 0, 0)) for _, kw, *_ in vis],
            radii=[kw.get('radius', 0) for _, kw, *_ in vis], lengths=[kw.get('length', 0) for _, kw, *_ in vis],
            visualFramePositions=[v[2] for v in vis], visualFrameOrientations=[v[3] for v in vis],
            rgbaColors=[v[4] for v in vis])
        body = c.createMultiBody(spec.mass, cid, vid, basePosition=(xy[0], xy[1], obj.TABLE_TOP_Z + 1e-4),
                                 baseOrientation=c.getQuaternionFromEuler((0, 0, yaw)))
        c.changeDynamics(body, -1, lateralFriction=spec.lateral_friction, rollingFriction=0.001,
                         spinningFriction=0.001)
        return body

    def reset(self, noun: str | None = None, location: int = 0, seed: int = 0,
              posture: dict[str, float] | None = None, settle_ticks: int = 4) -> None:
        """Place object ``noun`` at ``location`` (0-5, see objects.LOCATIONS) and the robot at HOME.

        ``seed`` jitters the object's position (+-5 mm) and heading (+-10 deg) reproducibly.
        """
        if noun is not None and noun not in obj.OBJECTS:
            raise ValueError(f'unknown object {noun!r}; objects are {", ".join(obj.NAMES)}')
        if not 0 <= location < len(obj.LOCATIONS):
            raise ValueError(f'location must be 0-{len(obj.LOCATIONS) - 1}, not {location}')
        c = self.client
        self._release_all()
        with self.no_rendering():
            for body in self.objects.values():
                c.removeBody(body)
            self.objects = {}
            if noun is not None:
                x, y = obj.LOCATIONS[location]
                dx, dy, yaw = placement(seed)
                self.objects[noun] = self._make_object(obj.OBJECTS[noun], (x + dx, y + dy), yaw)
            if self.config.distractors:
                spots = [(0.40, y) for y in np.linspace(-0.32, 0.32, 8)]
                for (x, y), name in zip(spots, [n for n in obj.NAMES if n != noun]):
                    self.objects[name] = self._make_object(obj.OBJECTS[name], (x, y), 0.0)
        home = np.array([(posture or HOME).get(m, HOME.get(m, 0.0)) for m in MOTOR_JOINTS])
        home = self.map.clamp(home)
        for j, q in zip(self._urdf_idx, self.map.to_urdf(home)):
            c.resetJointState(self.robot, j, q, 0.0)
        self._targets[:] = home
        self._commanded[:] = home
        self.tracked = noun
        self.location = location
        self.ticks = 0
        self._apply(home)
        self.step(settle_ticks)
        self.ticks = 0

    def close(self) -> None:
        if self.client is not None:
            self.client.disconnect()
            self.client = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- joints --------------------------------------------------------------------------------
    def set_targets(self, targets: dict[str, float]) -> list[str]:
        """Position targets by motor name, clamped to limits; returns the names it did not know."""
        unknown = []
        for name, value in targets.items():
            i = INDEX.get(name)
            if i is None or not math.isfinite(value):
                unknown.append(name)
            else:
                self._targets[i] = value
        self._targets[:] = self.map.clamp(self._targets)
        return unknown

    def set_target_vector(self, motors: np.ndarray) -> None:
        """All 41 position targets at once (MOTOR_JOINTS order), clamped to limits."""
        self._targets[:] = self.map.clamp(np.asarray(motors, dtype=float))

    @property
    def targets(self) -> np.ndarray:
        return self._targets.copy()

    def joint_positions(self) -> np.ndarray:
        """The 41 motor positions (MOTOR_JOINTS order), radians, from the URDF joints."""
        return self.joint_state()[0]

    def joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(positions, velocities) of the 41 motors, from one read of the URDF joints."""
        states = self.client.getJointStates(self.robot, self._urdf_idx)
        q = np.array([s[0] for s in states])
        qd = np.array([s[1] for s in states])
        return self.map.to_motors(q), self.map.A_pinv @ qd

    def _apply(self, motors: np.ndarray) -> None:
        q = np.clip(self.map.to_urdf(motors), self.map.urdf_lower, self.map.urdf_upper)
        n = len(q)
        self.client.setJointMotorControlArray(self.robot, self._urdf_idx, pb.POSITION_CONTROL, targetPositions=q,
                                              forces=self._forces, positionGains=[0.25] * n, velocityGains=[1.0] * n)

    # -- time ----------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        """Simulated seconds since the last reset."""
        return self.ticks / self.config.control_hz

    def step(self, ticks: int = 1) -> None:
        """Advance ``ticks`` control ticks: rate-limit targets, run the physics substeps, grasp assist."""
        cfg = self.config
        limit = np.where(self._hand_motor, cfg.max_hand_velocity, cfg.max_velocity) / cfg.control_hz
        for _ in range(ticks):
            self._commanded += np.clip(self._targets - self._commanded, -limit, limit)
            self._apply(self._commanded)
            for _ in range(self.substeps):
                self.client.stepSimulation()
            if cfg.grasp_assist:
                self._update_grasps()
            self.ticks += 1

    # -- objects, links, contacts --------------------------------------------------------------
    def object_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(position xyz, quaternion xyzw) of object ``name`` in the world frame."""
        pos, orn = self.client.getBasePositionAndOrientation(self.objects[name])
        return np.array(pos), np.array(orn)

    def palm_position(self, side: str) -> np.ndarray:
        """World position of the ``side`` palm centre."""
        pos, orn = self.link_pose(f'{side}_hand')
        return pos + np.array(self.client.getMatrixFromQuaternion(orn)).reshape(3, 3) @ np.array(PALM_CENTRE[side])

    def link_pose(self, link: str) -> tuple[np.ndarray, np.ndarray]:
        """World (position, quaternion) of robot link ``link`` (e.g. 'r_hand', 'l_eye')."""
        s = self.client.getLinkState(self.robot, self._link_index[link], computeForwardKinematics=True)
        return np.array(s[4]), np.array(s[5])

    def hand_contacts(self, name: str, side: str) -> set[str]:
        """Links of the ``side`` ('l' or 'r') hand touching object ``name``."""
        prefix = f'{side}_hand'
        links = set()
        for cp in self.client.getContactPoints(self.robot, self.objects[name]):
            link = self._link_names[cp[3]] if cp[3] >= 0 else 'root_link'
            if link.startswith(prefix):
                links.add(link)
        return links

    def robot_contacts(self, name: str) -> set[str]:
        """All robot links touching object ``name``."""
        return {self._link_names[cp[3]] if cp[3] >= 0 else 'root_link'
                for cp in self.client.getContactPoints(self.robot, self.objects[name])}

    @property
    def _link_names(self) -> dict[int, str]:
        return self._names_by_index

    def hand_gap(self, name: str, side: str, within: float = 0.2) -> float:
        """Distance from the nearest part of the ``side`` hand to object ``name`` (m; ``within`` if farther)."""
        prefix = f'{side}_hand'
        gaps = [cp[8] for cp in self.client.getClosestPoints(self.robot, self.objects[name], within)
                if cp[3] >= 0 and self._link_names[cp[3]].startswith(prefix)]
        return float(max(min(gaps), 0.0)) if gaps else within

    def held_object(self, side: str) -> str | None:
        """Name of the object the ``side`` hand holds by grasp assist, if any."""
        g = self._grasps.get(side)
        return g[1] if g else None

    def pinch_angle(self, name: str, side: str) -> float:
        """Widest angle (degrees) between a thumb's and a finger's contact normal on object ``name``; 0 if none."""
        thumb, finger = [], []
        for cp in self.client.getContactPoints(self.robot, self.objects[name]):
            link = self._link_names.get(cp[3], '')
            if not link.startswith(f'{side}_'):
                continue
            link = link[2:]
            if link in THUMB_LINKS:
                thumb.append(cp[7])
            elif link in FINGER_LINKS:
                finger.append(cp[7])
        if not thumb or not finger:
            return 0.0
        cosines = np.asarray(thumb) @ np.asarray(finger).T
        return float(np.degrees(np.arccos(np.clip(cosines.min(), -1.0, 1.0))))

    def pinched(self, name: str, side: str, q: np.ndarray | None = None) -> bool:
        """The ``side`` hand, closed, pinches ``name`` between the thumb and an opposing finger (``q``: the
        joint positions, if read already)."""
        return self.closure(side, q) >= GRASP_CLOSURE and self.pinch_angle(name, side) > PINCH_ANGLE

    def closure(self, side: str, q: np.ndarray | None = None) -> float:
        """Measured mean of the ``side`` hand's thumb, index and middle proximal joints (rad)."""
        q = self.joint_positions() if q is None else q
        return float(np.mean([q[INDEX[f'{side}_{m}']] for m in ('thumb_proximal', 'index_proximal',
                                                                   'middle_proximal')]))

    def _hand_frame(self, side: str):
        """The hand's centre-of-mass frame: the frame createConstraint's parent pose is relative to."""
        return self.client.getLinkState(self.robot, self._link_index[f'{side}_hand'])[0:2]

    def _update_grasps(self) -> None:
        c = self.client
        q = self.joint_positions()
        self._regain_collisions()
        for side in ('l', 'r'):
            closure = self.closure(side, q)
            if side in self._grasps:
                cid, name, rel_p, rel_o = self._grasps[side]
                want = c.multiplyTransforms(*self._hand_frame(side), rel_p, rel_o)[0]
                slip = np.linalg.norm(np.subtract(c.getBasePositionAndOrientation(self.objects[name])[0], want))
                if closure < GRASP_RELEASE or slip > SLIP:
                    self._release(side)
                continue
            if closure < GRASP_CLOSURE:
                continue
            for name, body in self.objects.items():
                if self.pinch_angle(name, side) > PINCH_ANGLE:
                    hp, ho = self._hand_frame(side)
                    op, oo = c.getBasePositionAndOrientation(body)
                    rel_p, rel_o = c.multiplyTransforms(*c.invertTransform(hp, ho), op, oo)
                    cid = c.createConstraint(self.robot, self._link_index[f'{side}_hand'], body, -1, pb.JOINT_FIXED,
                                             (0, 0, 0), rel_p, (0, 0, 0), rel_o, (0, 0, 0, 1))
                    weight = c.getDynamicsInfo(body, -1)[0] * 9.81
                    c.changeConstraint(cid, maxForce=HOLD_FORCE_WEIGHTS * weight)
                    # The hold stands for the grip's friction: the fingers closing on no longer shove the
                    # object out of the hand; what it must resist is its weight, inertia and the world.
                    for link in self._hand_links[side]:
                        c.setCollisionFilterPair(self.robot, body, link, -1, 0)
                        self._unfiltered.discard((side, link, body))   # held again: no collisions come back
                    self._grasps[side] = (cid, name, rel_p, rel_o)
                    break

    def _release(self, side: str) -> None:
        cid, name, *_ = self._grasps.pop(side)
        self.client.removeConstraint(cid)
        if name in self.objects:
            for link in self._hand_links[side]:
                self._unfiltered.add((side, link, self.objects[name]))
            self._regain_collisions()

    def _regain_collisions(self) -> None:
        """Collisions between a released object and each hand link come back once the two no longer
        overlap by more than ``REGAIN_DEPTH``: restored while a finger is deep inside the object, they would
        kick it away; a touching link regains them at once (an object resting in an opened hand stays in it)."""
        c = self.client
        for side, link, body in list(self._unfiltered):
            points = c.getClosestPoints(self.robot, body, 0.0, linkIndexA=link, linkIndexB=-1)
            if all(p[8] > -REGAIN_DEPTH for p in points):
                c.setCollisionFilterPair(self.robot, body, link, -1, 1)
                self._unfiltered.discard((side, link, body))

    def _release_all(self) -> None:
        for side in list(self._grasps):
            self._release(side)
        for _, link, body in self._unfiltered:
            self.client.setCollisionFilterPair(self.robot, body, link, -1, 1)
        self._unfiltered.clear()

    # -- inverse kinematics -----------------------------------------------------------------------
    def arm_ik(self, side: str, position, palm=(0.0, 0.0, -1.0), fingers=(1.0, 0.0, 0.0),
               torso: bool = False, iterations: int = 100, start: dict[str, float] | None = None,
               orientation_weight: float = 0.3, tool=None, elbow_above: float | None = 0.06) -> dict[str, float]:
        """Motor targets that put the ``side`` palm at world ``position`` (damped least squares).

        ``palm`` and ``fingers``: world directions the palm faces and the fingers
        point (default: palm down, fingers forward); ``palm=None`` sets position
        only. Only the arm's first seven joints move (and the torso when ``torso``),
        within their limits. ``start`` seeds the search (e.g. the previous
        waypoint). The simulation's state is restored afterwards; the remaining
        position error is left in ``self.ik_error`` (m).
        """
        c = self.client
        link = self._link_index[f'{side}_hand']
        free = [f'{side}_{j}' for j in _ARM7] + (list(TORSO_JOINTS) if torso else [])
        fidx = [self._joint_index[n] for n in free]
        movable = self._movable
        cols = [movable.index(i) for i in fidx]
        lo = self.map.lower[[INDEX[n] for n in free]]
        hi = self.map.upper[[INDEX[n] for n in free]]
        want = None if palm is None else hand_axes(side, palm, fingers)
        base_rot = np.array(c.getMatrixFromQuaternion(c.getBasePositionAndOrientation(self.robot)[1])).reshape(3, 3)
        tool = np.asarray(PALM_CENTRE[side] if tool is None else tool, dtype=float)
        state = c.saveState()
        try:
            ls = c.getLinkState(self.robot, link)
            # pybullet's Jacobian point is relative to the link's centre of mass frame.
            inertial_rot = np.array(c.getMatrixFromQuaternion(ls[3])).reshape(3, 3)
            tool_com = inertial_rot.T @ (tool - np.array(ls[2]))
            q = np.array([c.getJointState(self.robot, i)[0] for i in fidx])
            if start:
                q = np.array([start.get(n, v) for n, v in zip(free, q)])
            goal = np.asarray(position, dtype=float)
            err = np.zeros(3)
            for _ in range(iterations):
                for i, v in zip(fidx, q):
                    c.resetJointState(self.robot, i, v)
                ls = c.getLinkState(self.robot, link, computeForwardKinematics=True)
                rot = np.array(c.getMatrixFromQuaternion(ls[5])).reshape(3, 3)
                err = goal - (np.array(ls[4]) + rot @ tool)
                e = err
                if want is not None:
                    # Rotation error: half the sum of the cross products of matching axes.
                    rot_err = 0.5 * sum(np.cross(rot[:, k], want[:, k]) for k in range(3))
                    e = np.concatenate([err, orientation_weight * rot_err])
                if np.linalg.norm(err) < 1e-3 and (want is None or np.linalg.norm(e[3:]) < 5e-3):
                    break
                all_q = [s[0] for s in c.getJointStates(self.robot, movable)]
                zeros = [0.0] * len(all_q)
                jl, ja = c.calculateJacobian(self.robot, link, tool_com.tolist(), all_q, zeros, zeros)
                # pybullet gives the Jacobian in the base frame; the base is turned to face +x.
                J = base_rot @ np.array(jl)[:, cols]
                if want is not None:
                    J = np.vstack([J, orientation_weight * base_rot @ np.array(ja)[:, cols]])
                if elbow_above is not None:
                    elbow = self._link_index[f'{side}_forearm']
                    ez = c.getLinkState(self.robot, elbow, computeForwardKinematics=True)[4][2]
                    short = min(goal[2] + elbow_above, ELBOW_MIN_Z) - ez
                    if short > 0:
                        je = base_rot @ np.array(c.calculateJacobian(self.robot, elbow, (0, 0, 0), all_q, zeros,
                                                                      zeros)[0])[:, cols]
                        J = np.vstack([J, 0.5 * je[2:3]])
                        e = np.concatenate([e, [0.5 * short]])
                dq = J.T @ np.linalg.solve(J @ J.T + 1e-4 * np.eye(len(e)), e)
                q = np.clip(q + np.clip(dq, -0.2, 0.2), lo, hi)
            self.ik_error = float(np.linalg.norm(err))
        finally:
            c.restoreState(state)
            c.removeState(state)
        return dict(zip(free, q.tolist()))

    # -- eye camera ----------------------------------------------------------------------------
    def eye_view(self, eye: str = 'l_eye') -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World (position, gaze direction, up direction) of an eye camera."""
        pos, orn = self.link_pose(eye)
        rot = np.array(self.client.getMatrixFromQuaternion(orn)).reshape(3, 3)
        gaze = rot @ _EYE_GAZE
        # The lens sits on the eyeball's surface, in front of the eye's own visual shape.
        return pos + EYE_RADIUS * gaze, gaze, rot @ _EYE_UP

    def camera_image(self, eye: str = 'l_eye') -> np.ndarray:
        """RGB image (height, width, 3) uint8 seen by an eye."""
        cfg = self.config
        pos, gaze, up = self.eye_view(eye)
        view = self.client.computeViewMatrix(pos, pos + gaze, up)
        proj = self.client.computeProjectionMatrixFOV(cfg.camera_fov, cfg.camera_width / cfg.camera_height,
                                                      0.02, 3.0)
        _, _, rgba, _, _ = self.client.getCameraImage(cfg.camera_width, cfg.camera_height, view, proj,
                                                      renderer=pb.ER_TINY_RENDERER, shadow=0,
                                                      lightDirection=(0.3, 0.2, 1.0), lightAmbientCoeff=0.6,
                                                      lightDiffuseCoeff=0.5, lightSpecularCoeff=0.0,
                                                      flags=pb.ER_NO_SEGMENTATION_MASK)
        return np.asarray(rgba, dtype=np.uint8).reshape(cfg.camera_height, cfg.camera_width, 4)[:, :, :3]

    def snapshot(self, width: int = 480, height: int = 360, yaw: float = 50.0, pitch: float = -30.0,
                 distance: float = 0.9, target=(0.2, 0.0, 0.0)) -> np.ndarray:
        """RGB picture of the scene from an external camera (degrees, metres), for reports."""
        c = self.client
        view = c.computeViewMatrixFromYawPitchRoll(target, distance, yaw, pitch, 0.0, 2)
        proj = c.computeProjectionMatrixFOV(45, width / height, 0.05, 5.0)
        rgba = c.getCameraImage(width, height, view, proj, renderer=pb.ER_TINY_RENDERER, shadow=1,
                                lightDirection=(0.3, 0.2, 1.0), flags=pb.ER_NO_SEGMENTATION_MASK)[2]
        return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3]

    def focal_px(self) -> float:
        """Camera focal length in pixels (pinhole model of camera_image)."""
        return self.config.camera_height / 2 / math.tan(math.radians(self.config.camera_fov) / 2)


#: Centre of the palm in each hand link's frame (from the palm's collision box).
PALM_CENTRE = {'r': (-0.037, 0.009, 0.015), 'l': (0.04, 0.01, 0.016)}
#: Height above which ``arm_ik`` never asks the elbow to be (see ``elbow_above``).
ELBOW_MIN_Z = 0.10
#: Palm surface to palm centre, and half the hand's width (index to little finger), metres.
PALM_DEPTH, HAND_HALF_WIDTH = 0.034, 0.042
_ARM7 = ('shoulder_pitch', 'shoulder_roll', 'shoulder_yaw', 'elbow', 'wrist_prosup', 'wrist_pitch', 'wrist_yaw')


def hand_axes(side: str, palm, fingers) -> np.ndarray:
    """World axes (columns) of the ``side`` hand link whose palm faces ``palm`` with fingers along ``fingers``.

    The palm faces the hand link's -y; the fingers point along its -x (right hand) or +x (left).
    """
    n = np.asarray(palm, dtype=float)
    n /= np.linalg.norm(n)
    f = np.asarray(fingers, dtype=float)
    f = f - (f @ n) * n
    f /= np.linalg.norm(f)
    x = -f if side == 'r' else f
    y = -n
    return np.column_stack([x, y, np.cross(x, y)])


HAND_FORCE = 5.0
_HAND_MOTORS = ('hand_finger', 'thumb_oppose', 'thumb_proximal', 'thumb_distal', 'index_proximal',
                'index_distal', 'middle_proximal', 'middle_distal', 'pinky')
# The eye links' local axes: gaze along +z, image up along -y (read off the URDF's eye frames).
_EYE_GAZE = np.array([0.0, 0.0, 1.0])
_EYE_UP = np.array([0.0, -1.0, 0.0])
EYE_RADIUS = 0.02


def _force(urdf_joint: str) -> float:
    """Motor strength (N m) of a URDF joint: the torso carries the arms, fingers are weak."""
    if urdf_joint.startswith('torso'):
        return 60.0
    if '_hand_' in urdf_joint:
        return HAND_FORCE
    return 25.0
