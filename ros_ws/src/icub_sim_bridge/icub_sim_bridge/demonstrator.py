"""A scripted teacher: it performs any verb on any object at any location, in physics.

The paper's teacher guided the iCub's arms by hand. Here the tracker first
fixates the named object (the head moves before the hand), then the arm on the
object's side, with the torso, performs the verb through keyframes placed
relative to the object and solved by inverse kinematics, joined by
minimum-jerk interpolation. The noun shapes the motion: approach height,
stand-off and grip aperture follow the object's height and width, and where a
toy needs it, its own grip (``GRIPS``: grasp and lift pinch it between the thumb
and the fingers) and pull (``PULLS``), chosen by trial in physics so that every
verb's strict criterion holds (effects.py). A seed adds
human-like variability: keyframe timing (+-10%), amplitude (+-10%) and a small
low-pass tremor on the arm joints, so no two demonstrations are alike.

One demonstration is 100 control ticks (5 s at 20 Hz) after fixation.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from . import objects as obj
from .effects import VERBS, Trace, acting_side, judge, observe
from .joints import INDEX, MOTOR_JOINTS
from .names import STEPS  # ticks per demonstration (5 s at 20 Hz)
from .simulator import HAND_HALF_WIDTH, PALM_DEPTH, ICubSim
from .tracker import ObjectTracker

#: Push: the palm centre starts ``reach`` behind the object's near face, ``lift`` above the low hand, and moves
#: ``travel`` forward. Pull: it starts ``reach`` short of the far face and rakes ``travel`` back.
PUSH = {'reach': 0.075, 'travel': 0.113, 'lift': -0.011}
PULL = {'reach': 0.055, 'travel': 0.132, 'lift': -0.0034}
PULLS: dict[str, dict[str, float]] = {   # per object, where it differs (chosen by trial in physics)
    'bus': {'reach': 0.043, 'travel': 0.104, 'lift': -0.0012},
    'car': {'reach': 0.066, 'travel': 0.141, 'lift': -0.0036},
    'cup': {'reach': 0.069, 'travel': 0.102, 'lift': -0.0032},
    'hammer': {'reach': 0.042, 'travel': 0.084, 'lift': -0.0137},
}
FIXATION_TICKS = 60    # at most, before the demonstration starts
TRACKER_EVERY = 2      # ticks per tracker update (10 Hz)

#: The hand's motors (without the side prefix) and its postures: motor values in radians, by name.
HAND_MOTORS = ('hand_finger', 'thumb_oppose', 'thumb_proximal', 'thumb_distal', 'index_proximal', 'index_distal',
               'middle_proximal', 'middle_distal', 'pinky')
HAND = {name: dict(zip(HAND_MOTORS, values)) for name, values in {
    'open':     (0.3, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    'flat':     (0.9, 0.1, 0.3, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0),
    'point':    (0.6, 0.6, 0.9, 1.2, 0.0, 0.0, 1.5, 2.6, 4.2),
    # Push's fist and pull's hook are never closed enough to hold (simulator.GRASP_CLOSURE): the thumb lies
    # straight along the index, the fingers bend at their middle joints.
    'fist':     (0.8, 0.2, 0.0, 0.0, 0.52, 2.05, 0.52, 2.05, 3.0),
    'hook':     (0.8, 0.2, 0.0, 0.0, 0.75, 2.0, 0.75, 2.0, 4.05),
    'preshape': (0.5, 1.3, 0.1, 0.2, 0.1, 0.2, 0.1, 0.2, 0.3),
}.items()}


@dataclass(frozen=True)
class Grip:
    """How the teacher grasps one object: where the palm goes and how the thumb waits to oppose the fingers.

    The palm comes down behind the grasp point, ``back`` metres further back, then forward until its centre
    is ``stand_off`` metres behind the object's near face, ``press`` above its top (or above ``low`` over
    the table for flat objects). The thumb, opposed (``thumb_oppose``) and only a little bent
    (``thumb_proximal``), reaches down behind the object; closing, it comes forward as the fingers curl
    back over the front: the object is pinched between them (chosen by trial in physics, per object).
    """

    stand_off: float = 0.0378
    press: float = -0.0065
    thumb_proximal: float = 0.52
    thumb_oppose: float = 1.25
    back: float = 0.015
    low: float = 0.02
    point: float = 0.0          # the grasp point, along the object's own x from its origin (m)
    depth: float | None = None  # half the object's extent along x at the grasp point (None: half its width)


GRIPS: dict[str, Grip] = {
    'ball': Grip(0.0407, -0.0128, 0.66, 1.29, 0.007, 0.025),
    'bus': Grip(0.0318, -0.0115, 0.53, 1.12, 0.007, 0.015),
    'car': Grip(0.0434, -0.0073, 0.80, 0.79, 0.044, 0.029),
    'cubes': Grip(0.0385, -0.0129, 0.50, 1.15, 0.022, 0.016),
    'cup': Grip(0.0049, -0.0141, 0.28, 1.08, 0.036, 0.044),
    'hammer': Grip(0.0423, 0.0125, 0.07, 0.52, 0.001, 0.0216, point=0.045, depth=0.012),   # by its head
    'modi': Grip(0.0309, -0.0110, 0.51, 1.29, 0.021, 0.029),
}


def grip(width: float) -> dict[str, float]:
    """Closed-hand posture for an object ``width`` metres across: narrower closes further."""
    g = float(np.clip((0.085 - width) / 0.05, 0.0, 1.0))  # 0 for 8.5 cm, 1 for 3.5 cm
    return {'hand_finger': 0.5, 'thumb_oppose': 1.3, 'thumb_proximal': 0.8 + 0.5 * g,
            'thumb_distal': 1.0 + 0.8 * g, 'index_proximal': 1.0 + 0.5 * g, 'index_distal': 1.4 + 0.8 * g,
            'middle_proximal': 1.0 + 0.5 * g, 'middle_distal': 1.4 + 0.8 * g, 'pinky': 3.0 + 1.0 * g}


@dataclass
class Keyframe:
    """Where the palm centre should be at ``tick``, facing ``palm``, with hand posture ``hand``."""

    tick: float
    position: tuple[float, float, float] | None   # None: the arm's home posture
    hand: dict[str, float]
    palm: tuple[float, float, float] = (0.0, 0.0, -1.0)
    fingers: tuple[float, float, float] = (1.0, 0.0, 0.0)
    torso: bool = False   # the torso joins the arm (else it keeps its posture)


@dataclass
class Demonstration:
    """One recorded demonstration: the command, the 100 joint states, and what it achieved."""

    verb: str
    noun: str
    location: int
    seed: int
    side: str
    joints: np.ndarray                  # (100, 41) measured motor positions, radians
    object_poses: np.ndarray            # (100, 7) position xyz + quaternion xyzw
    tracker_targets: np.ndarray         # (100, 3) the tracker's estimate of the object position
    achieved: bool
    effect: str
    fixation_ticks: int
    trace: Trace = field(repr=False, default=None)


class Demonstrator:
    """Performs verbs in ``sim`` while ``tracker`` keeps the head on the object."""

    def __init__(self, sim: ICubSim, tracker: ObjectTracker | None = None):
        self.sim = sim
        self.tracker = tracker or ObjectTracker(sim)

    def fixate(self, noun: str) -> int:
        """Turn the head to ``noun`` until the tracker fixates it; returns the ticks it took."""
        self.tracker.set_target(noun)
        self.tracker.reset()
        for tick in range(FIXATION_TICKS):
            if tick % TRACKER_EVERY == 0 and self.tracker.update().fixated:
                return tick
            self.sim.step(1)
        return FIXATION_TICKS

    def demonstrate(self, verb: str, noun: str, location: int, seed: int = 0,
                    on_tick: Callable[[int], None] | None = None,
                    on_start: Callable[[], None] | None = None,
                    lead: Callable[[int, np.ndarray], np.ndarray] | None = None,
                    hand_over: int = 0) -> Demonstration:
        """Reset the scene, fixate, and perform ``verb`` on ``noun`` at ``location``.

        ``on_start`` runs once the head has fixated, before the first of the 100
        ticks (the command is published there); ``on_tick(t)`` after each tick.

        ``lead(t, measured_joints)`` (41 motor targets), if given, acts for the ticks before ``hand_over``
        (a network, as it would on its own); from there the teacher takes over and performs the rest of the
        verb from the posture and the object pose that the lead left: the keyframes after ``hand_over``,
        reached from where the arm is. What a network is shown in DAgger: a correction from a state it reached.
        """
        if verb not in VERBS:
            raise ValueError(f'no demonstration for verb {verb!r}; verbs are {", ".join(VERBS)}')
        sim = self.sim
        sim.reset(noun, location, seed)
        rng = _variability(seed, verb, noun, location)
        fixation = self.fixate(noun)
        side = acting_side(obj.LOCATIONS[location][1])
        home = sim.joint_positions()
        plan = self._solve(side, self.keyframes(verb, noun, side, rng))
        tremor = _tremor(rng, len(MOTOR_JOINTS))
        pos, _ = sim.object_pose(noun)
        trace = Trace(object_start=pos)
        joints, poses, seen = [], [], []
        if on_start:
            on_start()
        for t in range(STEPS):
            if lead is not None and t < hand_over:
                targets = np.asarray(lead(t, sim.joint_positions()), dtype=float)
            else:
                if lead is not None and t == hand_over:   # the teacher takes over from where the lead left it
                    again = _variability(seed, verb, noun, location)   # the same timing and amplitude
                    rest = [f for f in self.keyframes(verb, noun, side, again) if f.tick > t]
                    plan = self._solve(side, rest, start=t, base=home)
                targets = _interpolate(plan, t) + tremor[t] * _ARM_MASK[side]
            head = sim.targets[_HEAD]
            sim.set_target_vector(targets)
            sim.set_targets({m: v for m, v in zip(_HEAD_NAMES, head)})  # the tracker owns the head
            if t % TRACKER_EVERY == 0:
                self.tracker.update()
            sim.step(1)
            joints.append(sim.joint_positions())
            p, q = sim.object_pose(noun)
            poses.append(np.concatenate([p, q]))
            last = self.tracker.last.target
            seen.append(last if last is not None else (seen[-1] if seen else p))
            observe(self.sim, trace, noun, side)
            if on_tick:
                on_tick(t)
        ok, why = judge(sim, verb, noun, side, trace)
        return Demonstration(verb, noun, location, seed, side, np.array(joints), np.array(poses),
                             np.array(seen), ok, why, fixation, trace)

    # -- motion ----------------------------------------------------------------------------------
    def keyframes(self, verb: str, noun: str, side: str, rng) -> list[Keyframe]:
        """The verb's keyframes for ``noun`` (relative to where it is now), with seeded variability."""
        spec = obj.OBJECTS[noun]
        p, quat = self.sim.object_pose(noun)
        x, y = p[0], p[1]
        table = obj.TABLE_TOP_Z
        top = table + spec.height
        low = table + PALM_DEPTH + 0.008               # palm-down hand just clear of the table
        r = spec.width / 2
        amp = rng.uniform(0.9, 1.1)
        slow = rng.uniform(0.9, 1.1)
        open_, flat = HAND['open'], HAND['flat']
        above = top + PALM_DEPTH + 0.06
        down = (0.0, 0.0, -1.0)

        def k(tick, pos, hand, palm=down, fingers=(1.0, 0.0, 0.0), torso=True):
            return Keyframe(min(tick * slow, STEPS - 1), pos, hand, palm, fingers, torso)

        if verb in ('slide left', 'slide right'):
            # The side of the flat hand sweeps the object sideways (+y is the robot's left).
            d = 1.0 if verb == 'slide left' else -1.0
            y0 = y - d * (r + HAND_HALF_WIDTH + 0.02)
            y1 = y + d * (0.085 * amp - r - HAND_HALF_WIDTH + 0.02)
            return [k(22, (x, y0, above), flat), k(40, (x, y0, low), flat),
                    k(75, (x, y1, low), flat), k(92, (x, y1, above), flat)]
        if verb == 'push':
            # A loose fist behind the object pushes it away; its knuckles lead.
            fist = HAND['fist']
            x0 = x - r - PUSH['reach']
            x1 = x0 + PUSH['travel'] * amp
            z = low + PUSH['lift']
            return [k(22, (x0 - 0.03, y, above), fist), k(42, (x0, y, z), fist),
                    k(75, (x1, y, z), fist), k(92, (x1, y, above), fist)]
        if verb == 'pull':
            # Curled fingers beyond the object rake it towards the robot.
            how = {**PULL, **PULLS.get(noun, {})}
            x0 = x + r - how['reach']
            hook = HAND['hook']
            x1 = x0 - how['travel'] * amp
            z = low + how['lift']
            return [k(22, (x0, y, above), open_), k(38, (x0, y, above), hook), k(50, (x0, y, z), hook),
                    k(80, (x1, y, z), hook), k(94, (x1, y, above), hook)]
        if verb == 'touch':
            rest = top + PALM_DEPTH - 0.012   # pressing lightly: the palm meets the top
            return [k(25, (x, y, top + 0.09), flat), k(45, (x, y, rest), flat),
                    k(62, (x, y, rest), flat), k(85, (x, y, top + 0.1), flat)]
        if verb == 'reach':
            # The open hand comes to hover over the object, close but not touching.
            near = (x, y, top + PALM_DEPTH + 0.022 * amp)
            return [k(25, (x - 0.03, y, above + 0.03), open_), k(50, near, open_),
                    k(70, near, open_), k(92, (x - 0.03, y, above + 0.03), open_)]
        if verb == 'point':
            # Leaning back, the hand behind and above the object, the index finger tilted 30 deg
            # down at it: the iCub's wrist cannot aim steeper, nor its arm fold closer.
            tilt = np.radians(30 * amp)
            palm, fingers = (-np.sin(tilt), 0.0, -np.cos(tilt)), (np.cos(tilt), 0.0, -np.sin(tilt))
            hand = (x - 0.17, y, top + 0.08)
            pose = HAND['point']
            return [k(30, hand, pose, palm, fingers, torso=True), k(55, hand, pose, palm, fingers, torso=True),
                    k(75, hand, pose, palm, fingers, torso=True),
                    k(95, (hand[0], hand[1], hand[2] + 0.04), pose, palm, fingers, torso=True)]
        # grasp and lift: see Grip
        g = GRIPS.get(noun, Grip())
        yaw = np.arctan2(2 * (quat[3] * quat[2] + quat[0] * quat[1]), 1 - 2 * (quat[1] ** 2 + quat[2] ** 2))
        gx, gy = x + g.point * np.cos(yaw), y + g.point * np.sin(yaw)
        depth = r if g.depth is None else g.depth
        at = (gx - depth - g.stand_off, gy, max(top, table + g.low) + PALM_DEPTH + g.press)
        back = (at[0] - g.back, gy, at[2])
        closed = grip(spec.width)
        pre = {**HAND['preshape'], 'thumb_proximal': g.thumb_proximal, 'thumb_oppose': g.thumb_oppose}
        frames = [k(20, (back[0], gy, above), pre), k(36, back, pre), k(48, at, pre), k(62, at, closed)]
        if verb == 'lift':
            frames.append(k(92, (at[0], at[1], at[2] + 0.11 * amp), closed))
        else:  # hold it closed on the table: the hand keeps pressing down a little
            frames.append(k(92, (at[0], at[1], at[2] - 0.012), closed))
        return frames

    def _solve(self, side: str, frames: list[Keyframe], start: float = 0.0,
               base: np.ndarray | None = None) -> list[tuple[float, np.ndarray]]:
        """Keyframes -> (tick, 41 motor targets), from the current posture at tick ``start``. ``base``: the posture
        the joints that no keyframe sets go back to by the first keyframe (else they keep the current one)."""
        sim = self.sim
        current = sim.joint_positions()
        plan = [(float(start), current.copy())]
        seed = None
        for i, f in enumerate(frames):
            q = (plan[-1][1] if i or base is None else base).copy()
            if f.position is not None:
                ik = sim.arm_ik(side, f.position, palm=f.palm, fingers=f.fingers, torso=f.torso, start=seed)
                seed = ik
                for name, value in ik.items():
                    q[INDEX[name]] = value
            for name, value in f.hand.items():
                q[INDEX[f'{side}_{name}']] = value
            plan.append((f.tick, q))
        return plan


def _variability(seed: int, verb: str, noun: str, location: int) -> np.random.Generator:
    """The random stream of one demonstration's timing, amplitude and tremor."""
    return np.random.default_rng([seed, VERBS.index(verb), obj.NAMES.index(noun), location])


def _interpolate(plan: list[tuple[float, np.ndarray]], t: float) -> np.ndarray:
    """Minimum-jerk interpolation of the keyframe targets at tick ``t``."""
    for (t0, q0), (t1, q1) in zip(plan, plan[1:]):
        if t <= t1:
            s = np.clip((t - t0) / max(t1 - t0, 1e-6), 0.0, 1.0)
            return q0 + (q1 - q0) * (10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5)
    return plan[-1][1]


def _tremor(rng, n: int, amplitude: float = 0.006) -> np.ndarray:
    """(STEPS, n) low-pass noise in radians: a physiological tremor of a few millimetres."""
    noise = rng.normal(0.0, amplitude, (STEPS + 10, n))
    kernel = np.ones(5) / 5
    smooth = np.stack([np.convolve(noise[:, j], kernel, mode='same') for j in range(n)], axis=1)
    return smooth[5:STEPS + 5] * np.sqrt(5)


_HEAD_NAMES = MOTOR_JOINTS[:6]
_HEAD = [INDEX[m] for m in _HEAD_NAMES]
_ARM_MASK = {side: np.array([1.0 if m.startswith(f'{side}_') and m[2:] in (
    'shoulder_pitch', 'shoulder_roll', 'shoulder_yaw', 'elbow', 'wrist_prosup') else 0.0 for m in MOTOR_JOINTS])
    for side in 'lr'}
