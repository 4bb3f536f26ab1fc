"""Trained networks acting in physics: the controller drives the simulated iCub, the verb criteria score it.

The same sequence as the graph (tracker fixates the object, the joint state is
the first step, 99 generated targets at one per 50 ms control tick, then the
object settles and effects.achieved judges), run in-process so that every
combination at every location takes a fraction of a second instead of the
graph's real time. No rclpy.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from icub_sim_bridge import objects
from icub_sim_bridge.demonstrator import TRACKER_EVERY, Demonstrator
from icub_sim_bridge.effects import VERBS, Trace, acting_side, criteria, judge, observe
from icub_sim_bridge.names import STEPS
from icub_sim_bridge.simulator import ICubSim, SimConfig
from som_codec import layout

from ..language.dictionary import Dictionary
from ..learning.drift import smooth_error
from .controller import MTRNNController

SETTLE_TICKS = 10   # as the bridge: the object settles before it is judged
#: A failed action whose acting hand never came this close to the object (m) went to the wrong place.
NEAR = 0.03
#: Why an action failed, in the order they are told apart (``failure``), and what each means.
FAILURES = ('wrong verb', 'wrong place', 'near miss')
FAILURE_MEANING = (f"wrong verb: another verb's criterion held, reach aside; wrong place: the acting hand never came "
                   f'within {100 * NEAR:.0f} cm of the object; near miss: the rest')


@dataclass
class Outcome:
    verb: str
    noun: str
    location: int
    achieved: bool
    effect: str
    criteria: dict = field(default_factory=dict)   # verb -> whether that verb's criterion held (all nine)
    closest: float = math.nan                      # m: the acting hand's closest approach to the object


def failure(outcome) -> str:
    """Why an action (Outcome or its dict) failed: '' if it did not; 'wrong verb' if another verb's criterion
    held (it did something else; reach does not count, as any action that brings the hand to the object
    meets it); 'wrong place' if the acting hand never came within NEAR of the object; else 'near miss'
    (the right place, the action slightly off)."""
    o = outcome if isinstance(outcome, dict) else outcome.__dict__
    if o['achieved']:
        return ''
    if any(held for verb, held in (o.get('criteria') or {}).items() if verb not in (o['verb'], 'reach')):
        return 'wrong verb'
    closest = o.get('closest', math.nan)
    return 'wrong place' if not math.isnan(closest) and closest > NEAR else 'near miss'


def failures(outcomes) -> dict:
    """How many actions failed for each reason (FAILURES), overall and per commanded verb."""
    outcomes = [o if isinstance(o, dict) else o.__dict__ for o in outcomes]
    count = {why: 0 for why in FAILURES}
    by_verb: dict[str, dict[str, int]] = {}
    for o in outcomes:
        why = failure(o)
        if why:
            count[why] += 1
            by_verb.setdefault(o['verb'], {w: 0 for w in FAILURES})[why] += 1
    return {**count, 'by_verb': by_verb, 'near_m': NEAR}


def perform(controller: MTRNNController | Replay, sim: ICubSim, demonstrator: Demonstrator, dictionary: Dictionary,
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
    return Outcome(verb, noun, location, bool(ok), why, criteria(trace), float(min(trace.hand_gap)))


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
    """Achieved and total, per verb, noun and location, the confusion matrix and why actions failed
    (``failures``): what `evaluate --json` writes."""
    outcomes = [o if isinstance(o, dict) else o.__dict__ for o in outcomes]
    by = tally(outcomes, ('verb', 'noun', 'location'))
    return {'achieved': sum(o['achieved'] for o in outcomes), 'total': len(outcomes),
            **{f'by_{key}': {str(k): {'achieved': sum(v), 'total': len(v)} for k, v in groups.items()}
               for key, groups in by.items()},
            'confusion': confusion(outcomes), 'failures': failures(outcomes)}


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


class Replay:
    """A recorded demonstration's own joint sequence as the controller's targets (``start``, ``step``, as
    MTRNNController), with a smooth error of RMS ``sigma`` (normalised joint units, per joint) added: what
    a network that reproduced the demonstration up to a closed-loop RMS of ``sigma`` would do.

    A network's error drifts slowly rather than jitters; so per torso and arm joint the error is
    ``drift.smooth_error``: an offset plus two slow sines, scaled to RMS ``sigma`` over the action.
    """

    def __init__(self, steps: np.ndarray, sigma: float = 0.0, seed: int = 0):
        lo, hi = layout.limits()
        motor = layout.MODALITIES['motor']
        error = smooth_error(np.random.default_rng(seed), (1, steps.shape[0], motor.stop - motor.start), sigma)[0]
        self.targets = np.clip(steps[:, motor] + error, 0, 1) * (hi[motor] - lo[motor]) + lo[motor]
        self.t = 0

    def start(self, first_raw: np.ndarray) -> None:
        self.t = 0

    def step(self, measured_joints: np.ndarray | None = None) -> np.ndarray:
        self.t += 1
        return self.targets[self.t]


def sensitivity(data, sigmas=(0.0, 0.02, 0.04, 0.08), progress: bool = True, seed: int = 0) -> dict:
    """How each verb's success falls with trajectory error: every demonstration of ``data`` (a Dataset)
    replayed in physics (``perform``, as a network acts) at each error ``sigma`` (``Replay``), scored by its
    verb's criterion. {sigma: {'achieved', 'total', 'by_verb': {verb: {'achieved', 'total'}}}}."""
    from tqdm import tqdm

    jobs = [(sigma, i) for sigma in sigmas for i in range(len(data))]
    outcomes: dict[float, list[Outcome]] = {sigma: [] for sigma in sigmas}
    with ICubSim() as sim:
        demonstrator = Demonstrator(sim)
        for sigma, i in tqdm(jobs, unit='action', disable=not progress, dynamic_ncols=True):
            replay = Replay(data.steps[i], sigma, seed * 100003 + data.indices[i])
            # The scene as it was recorded: `record` seeds each demonstration's jitter with its index.
            outcomes[sigma].append(perform(replay, sim, demonstrator, data.dictionary, data.verbs[i],
                                           data.nouns[i], data.locations[i], seed=data.indices[i]))
    found = {sigma: summary(done) for sigma, done in outcomes.items()}
    return {sigma: {key: f[key] for key in ('achieved', 'total', 'by_verb')} for sigma, f in found.items()}
