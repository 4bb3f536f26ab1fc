"""Trained networks acting in physics: the controller drives the simulated iCub, the verb criteria score it.

The same sequence as the graph (tracker fixates the object, the joint state is
the first step, 99 generated targets at one per 50 ms control tick, then the
object settles and effects.achieved judges), run in-process so that every
combination at every location takes a fraction of a second instead of the
graph's real time. No rclpy.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from icub_sim_bridge import objects
from icub_sim_bridge.demonstrator import TRACKER_EVERY, Demonstrator
from icub_sim_bridge.effects import VERBS, Trace, acting_side, criteria, judge, observe
from icub_sim_bridge.names import STEPS
from icub_sim_bridge.simulator import ICubSim, SimConfig
from som_codec import layout

from ..language.dictionary import Dictionary
from .controller import MTRNNController

SETTLE_TICKS = 10   # as the bridge: the object settles before it is judged


@dataclass
class Outcome:
    verb: str
    noun: str
    location: int
    achieved: bool
    effect: str
    criteria: dict = field(default_factory=dict)   # verb -> whether that verb's criterion held (all nine)


def perform(controller: MTRNNController, sim: ICubSim, demonstrator: Demonstrator, dictionary: Dictionary,
            verb: str, noun: str, location: int, seed: int = 0, on_tick=None) -> Outcome:
    """Reset the scene, fixate ``noun``, let the network act for 100 steps, and judge the effect.

    ``on_tick(t)``, if given, runs after each tick (e.g. to take pictures)."""
    sim.reset(noun, location, seed)
    demonstrator.fixate(noun)
    tracker = demonstrator.tracker
    pos, _ = sim.object_pose(noun)
    side = acting_side(pos[1])
    trace = Trace(object_start=pos)
    controller.start(np.concatenate([[dictionary.verbs[verb], dictionary.nouns[noun]], sim.joint_positions()]))
    for t in range(STEPS - 1 + SETTLE_TICKS):
        if t < STEPS - 1:
            sim.set_targets(dict(zip(layout.MOTOR, controller.step(sim.joint_positions()).tolist())))
        if t % TRACKER_EVERY == 0:
            tracker.update()
        sim.step(1)
        observe(sim, trace, noun, side)
        if on_tick:
            on_tick(t)
    ok, why = judge(sim, verb, noun, side, trace)
    return Outcome(verb, noun, location, bool(ok), why, criteria(trace))


def tally(outcomes, keys=('verb', 'noun')) -> dict[str, dict[str, list[bool]]]:
    """Outcomes (Outcome or its dict) grouped for success rates: {'verb': {verb: [achieved, ...]}, 'noun': ...}."""
    by: dict[str, dict[str, list[bool]]] = {key: {} for key in keys}
    for o in outcomes:
        o = o if isinstance(o, dict) else o.__dict__
        for key in by:
            by[key].setdefault(o[key], []).append(o['achieved'])
    return by


def confusion(outcomes) -> dict[str, dict[str, int]]:
    """Commanded verb -> {verb: how many of its actions met that verb's criterion} (all nine columns)."""
    matrix: dict[str, dict[str, int]] = {}
    for o in outcomes:
        o = o if isinstance(o, dict) else o.__dict__
        row = matrix.setdefault(o['verb'], {v: 0 for v in VERBS})
        for verb, held in (o.get('criteria') or {}).items():
            row[verb] += bool(held)
    return matrix


def summary(outcomes) -> dict:
    """Achieved and total, per verb, noun and location, and the confusion matrix: what `evaluate --json` writes."""
    outcomes = [o if isinstance(o, dict) else o.__dict__ for o in outcomes]
    by = tally(outcomes, ('verb', 'noun', 'location'))
    return {'achieved': sum(o['achieved'] for o in outcomes), 'total': len(outcomes),
            **{f'by_{key}': {str(k): {'achieved': sum(v), 'total': len(v)} for k, v in groups.items()}
               for key, groups in by.items()},
            'confusion': confusion(outcomes)}


def success_rates(checkpoint, pairs, dictionary: Dictionary, locations=None, progress: bool = True,
                  seed: int = 0, feedback: bool = False, grasp_assist: bool = True) -> list[Outcome]:
    """Every (verb, noun) pair at every location, performed by the checkpoint's network.

    ``feedback``: measured joint states feed back into the network (the controller node's option).
    ``grasp_assist`` False: friction alone holds what the hand grasps (SimConfig.grasp_assist).
    """
    from tqdm import tqdm

    locations = range(len(objects.LOCATIONS)) if locations is None else locations
    jobs = [(v, n, loc) for v, n in pairs for loc in locations]
    controller = MTRNNController(checkpoint, feedback=feedback)
    outcomes = []
    with ICubSim(SimConfig(grasp_assist=grasp_assist)) as sim:
        demonstrator = Demonstrator(sim)
        for verb, noun, loc in tqdm(jobs, unit='action', disable=not progress, dynamic_ncols=True):
            outcomes.append(perform(controller, sim, demonstrator, dictionary, verb, noun, loc, seed))
    return outcomes
