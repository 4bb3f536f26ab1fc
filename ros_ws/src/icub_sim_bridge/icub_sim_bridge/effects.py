"""Verb success criteria, measured in physics (written once; recording and evaluation reuse them).

A Trace collects, tick by tick, what the criteria need: the object's pose, which
robot links touch it, the acting palm's and index fingertip's positions, and
whether grasp assist holds it. ``achieved(verb, trace)`` then says whether the
verb's effect happened and why (world frame: +x away from the robot, +y its left):

| verb | effect |
|---|---|
| slide left | object moved >= 5 cm towards +y |
| slide right | object moved >= 5 cm towards -y |
| touch | the hand touched it; it moved < 2 cm |
| reach | the hand came within 4 cm of it without touching; it moved < 1 cm |
| push | object moved >= 4 cm away from the robot (+x) |
| pull | object moved >= 4 cm towards the robot (-x) |
| point | index fingertip within 15 cm, aimed at it (< 25 deg); no contact; it moved < 1 cm |
| grasp | the hand holds it at the end (thumb and another finger or the palm on it); lifted < 3 cm |
| lift | the hand holds it at the end, at least 5 cm above where it started |
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import objects as obj

VERBS = ('slide left', 'slide right', 'touch', 'reach', 'push', 'pull', 'point', 'grasp', 'lift')


@dataclass
class Trace:
    """What happened to one object during one demonstration or generated action."""

    object_start: np.ndarray                       # (3,) position at the start
    object_path: list = field(default_factory=list)  # (3,) per tick
    touched: list = field(default_factory=list)      # bool per tick: any robot link on the object
    palm_distance: list = field(default_factory=list)  # m per tick, palm centre to object centre
    hand_gap: list = field(default_factory=list)     # m per tick, nearest hand surface to the object
    index_tip: list = field(default_factory=list)    # (3,) per tick
    index_dir: list = field(default_factory=list)    # (3,) unit, per tick: direction the index points
    object_centre: list = field(default_factory=list)  # (3,) per tick
    held: bool = False                               # held by the hand at the end

    @property
    def displacement(self) -> np.ndarray:
        return np.asarray(self.object_path[-1]) - self.object_start

    @property
    def max_travel(self) -> float:
        return float(max(np.linalg.norm(np.asarray(p) - self.object_start) for p in self.object_path))


def acting_side(y: float) -> str:
    """The hand that acts on an object at world y: 'r' on the robot's right (y < 0), else 'l'."""
    return 'r' if y < 0 else 'l'


def observe(sim, trace: Trace, noun: str, side: str) -> None:
    """Append one tick of what the criteria need, read from the simulator (an ICubSim)."""
    p, _ = sim.object_pose(noun)
    centre = p + np.array([0, 0, obj.OBJECTS[noun].height / 2])
    trace.object_path.append(p)
    trace.object_centre.append(centre)
    trace.touched.append(bool(sim.robot_contacts(noun)))
    trace.palm_distance.append(float(np.linalg.norm(sim.palm_position(side) - centre)))
    _, orn = sim.link_pose(f'{side}_hand')
    # An extended index points along the hand's finger axis (-x of the right hand link, +x of the left).
    direction = np.array(sim.client.getMatrixFromQuaternion(orn)).reshape(3, 3)[:, 0] * (-1 if side == 'r' else 1)
    distal, _ = sim.link_pose(f'{side}_hand_index_2')
    trace.index_tip.append(distal + 0.025 * direction)
    trace.index_dir.append(direction)
    trace.hand_gap.append(sim.hand_gap(noun, side))


def criteria(trace: Trace) -> dict[str, bool]:
    """Which of the nine verbs' criteria the traced action met (a row of the confusion matrix)."""
    return {verb: bool(achieved(verb, trace)[0]) for verb in VERBS}


def judge(sim, verb: str, noun: str, side: str, trace: Trace) -> tuple[bool, str]:
    """At the end of an action: note whether ``side``'s hand holds ``noun``, then ``achieved``."""
    trace.held = sim.held_object(side) == noun
    return achieved(verb, trace)


def achieved(verb: str, trace: Trace) -> tuple[bool, str]:
    """(effect achieved, a sentence saying what was measured)."""
    if verb not in VERBS:
        raise ValueError(f'no success criterion for verb {verb!r}; verbs are {", ".join(VERBS)}')
    d = trace.displacement
    moved = trace.max_travel
    touched = any(trace.touched)
    if verb == 'slide left':
        return d[1] >= 0.05, f'moved {d[1] * 100:+.1f} cm along +y (need >= +5)'
    if verb == 'slide right':
        return d[1] <= -0.05, f'moved {d[1] * 100:+.1f} cm along +y (need <= -5)'
    if verb == 'push':
        return d[0] >= 0.04, f'moved {d[0] * 100:+.1f} cm away (need >= +4)'
    if verb == 'pull':
        return d[0] <= -0.04, f'moved {d[0] * 100:+.1f} cm away (need <= -4)'
    if verb == 'touch':
        return touched and moved < 0.02, f'touched {touched}, moved {moved * 100:.1f} cm (need < 2)'
    if verb == 'reach':
        near = min(trace.hand_gap)
        ok = near < 0.04 and not touched and moved < 0.01
        return ok, f'hand came within {near * 100:.1f} cm (need < 4), touched {touched}, moved {moved * 100:.1f} cm'
    if verb == 'point':
        best = math.inf
        for tip, direction, centre in zip(trace.index_tip, trace.index_dir, trace.object_centre):
            to = np.asarray(centre) - np.asarray(tip)
            dist = float(np.linalg.norm(to))
            if dist < 0.15:
                best = min(best, math.degrees(math.acos(np.clip(np.dot(direction, to) / dist, -1, 1))))
        ok = best < 25 and not touched and moved < 0.01
        return ok, f'aim {best:.0f} deg off within 15 cm (need < 25), touched {touched}, moved {moved * 100:.1f} cm'
    if verb == 'grasp':
        return trace.held and d[2] < 0.03, f'held {trace.held}, raised {d[2] * 100:.1f} cm (need < 3)'
    return trace.held and d[2] >= 0.05, f'held {trace.held}, raised {d[2] * 100:.1f} cm (need >= 5)'
