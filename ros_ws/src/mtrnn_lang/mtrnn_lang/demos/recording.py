"""Record demonstrations to bags: the scripted teacher in the simulator, one bag per demonstration.

Each bag holds what the graph would carry during the demonstration, with
simulation-time stamps: /command (the spoken-style text) and
/semantic_command and an OK /command_status at the start, then each 50 ms
tick /clock, /joint_states, the torso and arm targets sent for the tick
(/joint_trajectory, one point due at the tick's end), /objects/<noun>/pose, and the tracker's
/tracker/target and /tracker/fixated at 10 Hz. The bag's custom metadata carries
verb, noun, location, index, seed and whether the verb's effect was achieved;
the manifest is rebuilt from those, so a bag is the single source of truth.

Runs in-process (no DDS, no rclpy): recording 486 demonstrations at real time
through the graph would take 40 minutes; the messages are built with
bags.message and serialise to the same bytes as the graph's rclpy messages.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path

from icub_sim_bridge.files import write_text_atomically
from icub_sim_bridge.names import N_LOCATIONS, STEPS, Key, Node, Topic, sequence_index

from ..language.dictionary import Dictionary
from .bags import BagWriter, bag_metadata, message

MANIFEST = 'manifest.jsonl'


@dataclass(frozen=True)
class Job:
    """One demonstration to record."""

    verb: str
    noun: str
    location: int
    seed: int
    index: int   # names.sequence_index: verb * 54 + noun * 6 + location
    repeat: int = 0   # the how-manieth demonstration of this verb, noun and location (record --repeats)
    lead: str = ''    # DAgger (record --dagger): the checkpoint that acts before the teacher takes over ...
    hand_over: int = 0   # ... at this tick

    @property
    def name(self) -> str:
        base = f'{self.index:03d}_{self.verb.replace(" ", "_")}_{self.noun}_{self.location}'
        base = base if self.repeat == 0 else f'{base}_r{self.repeat}'
        return f'{base}_h{self.hand_over}' if self.lead else base


REPEAT_SEED = 1_000_000   # repeat k's teacher seed is the first one's + k * this: every seed stays distinct
REDO_SEED = 100_000_000   # a demonstration done again (record --redo) takes its seed + try * this
SUPERSEDED = '.superseded'   # bags/.superseded/NAME: a failed bag that record --redo demonstrated again


def jobs(dictionary: Dictionary, verbs=None, nouns=None, locations=None, seed: int = 0,
         repeats: int = 1) -> list[Job]:
    """The demonstrations to record, in sequence-index order; with ``repeats`` K, K of each (teacher seeds
    apart: other timing, amplitude, tremor and object placement), the first one as a single recording's."""
    if repeats < 1:
        raise ValueError(f'repeats must be at least 1, not {repeats}')
    all_verbs = sorted(dictionary.verbs, key=dictionary.verbs.get)
    all_nouns = sorted(dictionary.nouns, key=dictionary.nouns.get)
    out = []
    for v, verb in enumerate(all_verbs):
        for n, noun in enumerate(all_nouns):
            for loc in range(N_LOCATIONS):
                if (verbs and verb not in verbs) or (nouns and noun not in nouns) or \
                        (locations is not None and loc not in locations):
                    continue
                index = sequence_index(v, n, loc)
                out += [Job(verb, noun, loc, seed * 1000 + index + k * REPEAT_SEED, index, k) for k in range(repeats)]
    return out


def dagger_jobs(dictionary: Dictionary, checkpoint: Path, hand_overs=(30, 60), verbs=None, nouns=None,
                locations=None, seed: int = 0) -> list[Job]:
    """DAgger's demonstrations for a trained network (``checkpoint``): every combination it was trained on (none
    of the held-out or validation ones its checkpoint records) at every location, the network acting until each
    tick of ``hand_overs`` and the teacher correcting from there; the scene of the plain demonstration."""
    import torch
    split = (torch.load(checkpoint, map_location='cpu', weights_only=True).get('meta') or {}).get('split')
    if not split:
        raise ValueError(f'dagger: {checkpoint} records no held-out and validation combinations; a correction '
                         'of one of them would leak it into training. Use a checkpoint of `mtrnn-lang train`')
    kept_out = {tuple(p) for p in split['held_out'] + split['validation']}
    bad = [t for t in hand_overs if not 0 < t < STEPS]
    if bad:
        raise ValueError(f'hand-over ticks must lie within 1..{STEPS - 1}, not {bad}')
    return [Job(j.verb, j.noun, j.location, j.seed, j.index, 0, str(checkpoint), int(t))
            for j in jobs(dictionary, verbs, nouns, locations, seed) if (j.verb, j.noun) not in kept_out
            for t in hand_overs]


def finished(out: Path) -> dict[str, dict]:
    """Complete bags under ``out/bags`` -> their metadata (unreadable ones are left out)."""
    done = {}
    bags = out / 'bags'
    if not bags.is_dir():
        return done
    for path in sorted(bags.iterdir()):
        if path.name.startswith('.') or not path.is_dir():   # PARTIAL, SUPERSEDED
            continue
        try:
            meta = bag_metadata(path)
        except Exception:  # noqa: BLE001 - a corrupt bag is re-recorded, not trusted
            continue
        if 'verb' in meta:
            done[path.name] = meta
    return done


def write_manifest(out: Path) -> list[dict]:
    """Rewrite ``out/manifest.jsonl`` atomically from the bags' metadata."""
    rows = []
    for name, meta in finished(out).items():
        rows.append({'bag': f'bags/{name}', 'verb': meta['verb'], 'noun': meta['noun'],
                     'location': int(meta['location']), 'index': int(meta['index']),
                     'repeat': int(meta.get('repeat', 0)), 'seed': int(meta['seed']),
                     'lead': meta.get('lead', ''), 'hand_over': int(meta.get('hand_over', 0)),
                     'tries': int(meta.get('tries', 1)),
                     'achieved': meta['achieved'] == 'true', 'effect': meta.get('effect', ''),
                     'held': meta.get('held') == 'true', 'criteria_met': json.loads(meta.get('criteria_met', '[]')),
                     'grasp_assist': meta.get('grasp_assist', 'true') == 'true'})
    rows.sort(key=lambda r: (r['index'], r['repeat'], r['hand_over']))
    write_text_atomically(out / MANIFEST, ''.join(json.dumps(row) + '\n' for row in rows))
    return rows


def read_manifest(out: Path) -> list[dict]:
    """The rows of ``out/manifest.jsonl`` (what `record` wrote)."""
    return [json.loads(line) for line in (Path(out) / MANIFEST).read_text().splitlines() if line]


def teacher_summary(rows: list[dict]) -> dict:
    """Manifest rows summed: achieved and total, and per verb achieved, total, how many held the object at
    some tick, and how many met each verb's criterion (a row of the teacher's confusion matrix)."""
    from icub_sim_bridge.effects import VERBS
    by_verb = {}
    for verb in VERBS:
        mine = [r for r in rows if r['verb'] == verb]
        if mine:
            by_verb[verb] = {'achieved': sum(r['achieved'] for r in mine), 'total': len(mine),
                             'held': sum(r.get('held', False) for r in mine),
                             'criteria_met': {v: sum(v in r.get('criteria_met', []) for r in mine) for v in VERBS}}
    return {'achieved': sum(r['achieved'] for r in rows), 'total': len(rows), 'by_verb': by_verb}


class Recorder:
    """Records jobs with one simulator (one per worker process)."""

    def __init__(self, dictionary: Dictionary, grasp_assist: bool = True, controller=None):
        """``controller(checkpoint)``: the network that leads DAgger jobs, with ``start`` and ``step`` as
        control.MTRNNController (which `record` passes; the demos layer does not import the control one)."""
        from icub_sim_bridge.demonstrator import Demonstrator
        from icub_sim_bridge.simulator import ICubSim, SimConfig
        self.dictionary = dictionary
        self.sim = ICubSim(SimConfig(grasp_assist=grasp_assist))
        self.teacher = Demonstrator(self.sim)
        self._controller = controller
        self._leads: dict[str, object] = {}   # checkpoint -> its controller (DAgger jobs)

    def _lead(self, job: Job):
        """The demonstrator's ``lead`` for a DAgger job: the checkpoint's network acting as the controller node
        does (its 35 torso and arm targets; the tracker keeps the head), started on the first tick's posture."""
        import numpy as np

        from icub_sim_bridge.joints import HEAD

        if self._controller is None:
            raise ValueError(f'{job.name}: a DAgger job needs the recorder made with a controller')
        if job.lead not in self._leads:
            self._leads[job.lead] = self._controller(job.lead)
        controller = self._leads[job.lead]
        first = [self.dictionary.verbs[job.verb], self.dictionary.nouns[job.noun]]

        def lead(t, measured):
            if t == 0:
                controller.start(np.concatenate([first, measured]))
            return np.concatenate([self.sim.targets[:len(HEAD)], controller.step(measured)])   # the tracker's head
        return lead

    def record(self, job: Job, out: Path, redo: int = 0, tried: int = 0) -> dict:
        """Perform ``job`` and write its bag to ``out/bags/<name>``; returns its manifest row.

        ``redo``: a demonstration that fails its verb's criterion is discarded and performed again, a new teacher
        seed each time (``REDO_SEED``: other timing, amplitude, tremor and placement), as a human teacher does a
        botched one again; at most ``redo`` times after the first, and the last try is kept whatever it achieved.
        ``tried``: tries made before (a bag moved aside to SUPERSEDED), so that a resumed run goes on counting."""
        if tried and (out / 'bags' / job.name).is_dir():
            supersede(out, job.name)   # the failed try, kept aside, no longer a bag of the dataset
        for attempt in range(tried, redo + 1):
            row = self._record_once(replace(job, seed=job.seed + attempt * REDO_SEED), out, attempt + 1,
                                    keep_failure=attempt >= redo)
            if row is not None:
                return row
        raise ValueError(f'{job.name}: {tried} tries made already, --redo {redo} allows {redo + 1}')

    def _record_once(self, job: Job, out: Path, tries: int, keep_failure: bool) -> dict | None:
        """One try of ``record``: None if it failed and ``keep_failure`` is False (nothing written)."""
        from icub_sim_bridge.demonstrator import TRACKER_EVERY
        from icub_sim_bridge.effects import criteria
        from icub_sim_bridge.joints import MOTOR_JOINTS
        from som_codec import layout

        sim, teacher = self.sim, self.teacher
        motor = [MOTOR_JOINTS.index(m) for m in layout.MOTOR]
        verb_value, noun_value = self.dictionary.verbs[job.verb], self.dictionary.nouns[job.noun]
        path = out / 'bags' / job.name
        writer = BagWriter(path)
        t0 = [0.0]

        def write(topic, msg, ns):   # bags name topics as the root namespace does: /joint_states
            writer.write_msg(Topic.root(topic), msg, ns)

        def stamp():
            t = sim.time - t0[0]
            ns = int(round(t * 1e9))
            return ns, message('builtin_interfaces/msg/Time', **seconds(ns))

        def on_start():
            t0[0] = sim.time
            ns, _ = stamp()
            text = f'{job.verb} the {job.noun}'
            write(Topic.COMMAND, message('std_msgs/msg/String', data=text), ns)
            write(Topic.SEMANTIC_COMMAND, message('std_msgs/msg/Float32MultiArray', data=[verb_value, noun_value]), ns)
            values = {Key.TEXT: text, Key.VERB: f'{verb_value:.1f}', Key.NOUN: f'{noun_value:.1f}',
                      Key.VERB_WORD: job.verb, Key.NOUN_WORD: job.noun}
            write(Topic.COMMAND_STATUS, message(
                'diagnostic_msgs/msg/DiagnosticStatus', level=OK, name=Node.PARSER, message=f'{job.verb} {job.noun}',
                values=[message('diagnostic_msgs/msg/KeyValue', key=k, value=v) for k, v in values.items()]), ns)

        def on_tick(t):
            ns, st = stamp()
            header = message('std_msgs/msg/Header', stamp=st, frame_id='world')
            write(Topic.CLOCK, message('rosgraph_msgs/msg/Clock', clock=st), ns)
            q, qd = sim.joint_state()
            write(Topic.JOINT_STATES, message(
                'sensor_msgs/msg/JointState', header=message('std_msgs/msg/Header', stamp=st),
                name=list(MOTOR_JOINTS), position=q, velocity=qd), ns)
            # The torso and arm targets sent for this tick (the teacher's; in a DAgger bag the lead network's
            # before the hand-over), due at the tick's end from the start of the action (header stamp 0, the
            # bag's own time line); the tracker owns the head. What `train` learns with joints: commanded.
            due = message('builtin_interfaces/msg/Duration', **seconds(ns))
            write(Topic.JOINT_TRAJECTORY, message(
                'trajectory_msgs/msg/JointTrajectory', header=message('std_msgs/msg/Header'),
                joint_names=list(layout.MOTOR), points=[message(
                    'trajectory_msgs/msg/JointTrajectoryPoint', positions=sim.targets[motor], time_from_start=due)]),
                ns)
            p, q = sim.object_pose(job.noun)
            orientation = message('geometry_msgs/msg/Quaternion', x=float(q[0]), y=float(q[1]), z=float(q[2]),
                                  w=float(q[3]))
            write(Topic.object_pose(job.noun), message('geometry_msgs/msg/PoseStamped', header=header, pose=message(
                'geometry_msgs/msg/Pose', position=point(p), orientation=orientation)), ns)
            last = teacher.tracker.last
            if t % TRACKER_EVERY == 0:
                write(Topic.TRACKER_FIXATED, message('std_msgs/msg/Bool', data=bool(last.fixated)), ns)
                if last.seen and last.target is not None:
                    write(Topic.TRACKER_TARGET, message(
                        'geometry_msgs/msg/PointStamped', header=header, point=point(last.target)), ns)

        try:
            demo = teacher.demonstrate(job.verb, job.noun, job.location, job.seed, on_tick=on_tick,
                                       on_start=on_start, lead=self._lead(job) if job.lead else None,
                                       hand_over=job.hand_over)
            if not demo.achieved and not keep_failure:
                writer.abort()
                return None
            met = [verb for verb, held in criteria(demo.trace).items() if held]
            meta = {'verb': job.verb, 'noun': job.noun, 'location': job.location, 'index': job.index,
                    'repeat': job.repeat, 'seed': job.seed, 'achieved': 'true' if demo.achieved else 'false',
                    'tries': tries,
                    'lead': job.lead, 'hand_over': job.hand_over,
                    'effect': demo.effect,
                    'side': demo.side, 'dictionary': self.dictionary.name, 'steps': len(demo.joints),
                    'held': 'true' if demo.trace.ever_held else 'false', 'criteria_met': json.dumps(met),
                    'grasp_assist': 'true' if sim.config.grasp_assist else 'false'}
            writer.set_metadata(meta)
            writer.close()
        except BaseException:
            writer.abort()
            raise
        return {'bag': f'bags/{job.name}', **meta, 'achieved': demo.achieved}


OK = 0   # diagnostic_msgs/DiagnosticStatus.OK


def seconds(ns: int) -> dict:
    """A builtin_interfaces Time's or Duration's fields for ``ns`` nanoseconds."""
    return {'sec': ns // 1_000_000_000, 'nanosec': ns % 1_000_000_000}


def point(p):
    """A geometry_msgs/Point from three numbers."""
    return message('geometry_msgs/msg/Point', x=float(p[0]), y=float(p[1]), z=float(p[2]))


_WORKER: Recorder | None = None


def _init_worker(dictionary_name: str, dictionary_file: str | None, grasp_assist: bool = True,
                 controller=None) -> None:
    global _WORKER
    from ..language import dictionary
    _WORKER = Recorder(dictionary.load(dictionary_name, dictionary_file), grasp_assist, controller)


def _record_in_worker(args) -> dict:
    job, out, redo, tried = args
    return _WORKER.record(job, Path(out), redo, tried)


def supersede(out: Path, name: str) -> Path:
    """Move the bag ``out/bags/NAME`` aside to ``out/bags/SUPERSEDED/NAME`` (no longer a bag of the dataset),
    for `record --redo` to demonstrate it again; the latest failed try of each is kept there."""
    aside = out / 'bags' / SUPERSEDED / name
    aside.parent.mkdir(parents=True, exist_ok=True)
    if aside.exists():
        import shutil
        shutil.rmtree(aside)   # an earlier failed try of the same demonstration: the newer failure replaces it
    (out / 'bags' / name).rename(aside)
    return aside


def restore(out: Path, name: str) -> None:
    """Put a bag that ``supersede`` moved aside back into ``out/bags`` (no tries left to redo it)."""
    (out / 'bags' / SUPERSEDED / name).rename(out / 'bags' / name)


def superseded(out: Path, names) -> dict[str, dict]:
    """Of ``names`` (bags not in ``out/bags``), those moved aside by ``supersede`` -> their metadata (as
    ``finished``): a run interrupted between moving a bag aside and trying again goes on counting its tries."""
    found = {}
    for name in names:
        aside = out / 'bags' / SUPERSEDED / name
        if aside.is_dir():
            try:
                found[name] = bag_metadata(aside)
            except Exception:  # noqa: BLE001 - unreadable: its tries are not known; start counting again
                continue
    return found
