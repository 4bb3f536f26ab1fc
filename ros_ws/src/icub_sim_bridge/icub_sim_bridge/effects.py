"""Verb success criteria, measured in physics (written once; recording and evaluation reuse them).

A Trace collects, tick by tick, what the criteria need: the object's pose, which
robot links touch it (and whether one is of the acting hand), the acting palm's
and index fingertip's positions, whether the index is extended, and whether the
hand holds the object (pinched between the thumb and an opposing finger, or held
by grasp assist, which needs that pinch). ``achieved(verb, trace)`` then says
whether the verb's effect happened, with nothing contradicting it, and why
(world frame: +x away from the robot, +y its left):

| verb | effect |
|---|---|
| slide left | object moved >= 5 cm towards +y; never held |
| slide right | object moved >= 5 cm towards -y; never held |
| touch | a hand link touched it; it moved < 2 cm; never held |
| reach | the hand came within 4 cm of it without touching; it moved < 1 cm |
| push | a hand link moved it >= 4 cm away from the robot (+x); never held |
| pull | object moved >= 4 cm towards the robot (-x); never held |
| point | the extended index's tip within 15 cm, aimed at it (< 25 deg); no contact; it moved < 1 cm |
| grasp | the hand holds it at the end; lifted < 3 cm |
| lift | the hand holds it at the end, at least 5 cm above where it started |

``criteria(trace)`` applies all nine to one action: a row of the confusion matrix.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import objects as obj
from .joints import INDEX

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
    hand_touched: list = field(default_factory=list)   # bool per tick: a link of the acting hand on the object
    index_extended: list = field(default_factory=list)  # bool per tick: the index finger's joints straight
    holding: list = field(default_factory=list)      # bool per tick: the acting hand holds the object
    held: bool = False                               # held by the hand at the end

    @property
    def ever_held(self) -> bool:
        return any(self.holding) or self.held

    @property
    def displacement(self) -> np.ndarray:
        return np.asarray(self.object_path[-1]) - self.object_start

    @property
    def max_travel(self) -> float:
        return float(max(np.linalg.norm(np.asarray(p) - self.object_start) for p in self.object_path))


#: Index joints (proximal, distal) below these angles (rad) count as an extended, pointing index.
INDEX_EXTENDED = (0.4, 0.6)


def acting_side(y: float) -> str:
    """The hand that acts on an object at world y: 'r' on the robot's right (y < 0), else 'l'."""
    return 'r' if y < 0 else 'l'


def observe(sim, trace: Trace, noun: str, side: str) -> None:
    """Append one tick of what the criteria need, read from the simulator (an ICubSim)."""
    p, _ = sim.object_pose(noun)
    centre = p + np.array([0, 0, obj.OBJECTS[noun].height / 2])
    trace.object_path.append(p)
    trace.object_centre.append(centre)
    links = sim.robot_contacts(noun)
    trace.touched.append(bool(links))
    trace.palm_distance.append(float(np.linalg.norm(sim.palm_position(side) - centre)))
    _, orn = sim.link_pose(f'{side}_hand')
    # An extended index points along the hand's finger axis (-x of the right hand link, +x of the left).
    direction = np.array(sim.client.getMatrixFromQuaternion(orn)).reshape(3, 3)[:, 0] * (-1 if side == 'r' else 1)
    distal, _ = sim.link_pose(f'{side}_hand_index_2')
    trace.index_tip.append(distal + 0.025 * direction)
    trace.index_dir.append(direction)
    trace.hand_gap.append(sim.hand_gap(noun, side))
    trace.hand_touched.append(any(link.startswith(f'{side}_hand') for link in links))
    q = sim.joint_positions()
    trace.index_extended.append(bool(q[INDEX[f'{side}_index_proximal']] < INDEX_EXTENDED[0]
                                     and q[INDEX[f'{side}_index_distal']] < INDEX_EXTENDED[1]))
    trace.holding.append(holds(sim, noun, side, q))


def holds(sim, noun: str, side: str, q=None) -> bool:
    """The ``side`` hand holds ``noun``: by grasp assist, or (assist off) pinched by thumb and finger."""
    return sim.held_object(side) == noun or sim.pinched(noun, side, q)


def criteria(trace: Trace) -> dict[str, bool]:
    """Which of the nine verbs' criteria the traced action met (a row of the confusion matrix)."""
    return {verb: bool(achieved(verb, trace)[0]) for verb in VERBS}


def judge(sim, verb: str, noun: str, side: str, trace: Trace) -> tuple[bool, str]:
    """At the end of an action: note whether ``side``'s hand holds ``noun``, then ``achieved``."""
    trace.held = holds(sim, noun, side)
    return achieved(verb, trace)


def achieved(verb: str, trace: Trace) -> tuple[bool, str]:
    """(effect achieved, a sentence saying what was measured)."""
    if verb not in VERBS:
        raise ValueError(f'no success criterion for verb {verb!r}; verbs are {", ".join(VERBS)}')
    d = trace.displacement
    moved = trace.max_travel
    touched = any(trace.touched)
    by_hand = any(trace.hand_touched)
    free = '' if not trace.ever_held else ', but it was held'
    if verb in ('slide left', 'slide right'):
        sign = 1 if verb == 'slide left' else -1
        return sign * d[1] >= 0.05 and not free, f'moved {d[1] * 100:+.1f} cm along +y (need {sign * 5:+d}){free}'
    if verb == 'push':
        ok = d[0] >= 0.04 and by_hand and not free
        return ok, f'moved {d[0] * 100:+.1f} cm away (need >= +4), by the hand {by_hand}{free}'
    if verb == 'pull':
        return d[0] <= -0.04 and not free, f'moved {d[0] * 100:+.1f} cm away (need <= -4){free}'
    if verb == 'touch':
        ok = by_hand and moved < 0.02 and not free
        return ok, f'touched by the hand {by_hand}, moved {moved * 100:.1f} cm (need < 2){free}'
    if verb == 'reach':
        near = min(trace.hand_gap)
        ok = near < 0.04 and not touched and moved < 0.01
        return ok, f'hand came within {near * 100:.1f} cm (need < 4), touched {touched}, moved {moved * 100:.1f} cm'
    if verb == 'point':
        best = math.inf
        extended = trace.index_extended or [True] * len(trace.index_tip)
        for tip, direction, centre, straight in zip(trace.index_tip, trace.index_dir, trace.object_centre, extended):
            to = np.asarray(centre) - np.asarray(tip)
            dist = float(np.linalg.norm(to))
            if dist < 0.15 and straight:
                best = min(best, math.degrees(math.acos(np.clip(np.dot(direction, to) / dist, -1, 1))))
        ok = best < 25 and not touched and moved < 0.01
        return ok, (f'extended index aimed {best:.0f} deg off within 15 cm (need < 25), touched {touched}, '
                    f'moved {moved * 100:.1f} cm')
    if verb == 'grasp':
        return trace.held and d[2] < 0.03, f'held {trace.held}, raised {d[2] * 100:.1f} cm (need < 3)'
    return trace.held and d[2] >= 0.05, f'held {trace.held}, raised {d[2] * 100:.1f} cm (need >= 5)'
