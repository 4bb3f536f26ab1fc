"""Record demonstrations to bags: the scripted teacher in the simulator, one bag per demonstration.

Each bag holds what the graph would carry during the demonstration, with
simulation-time stamps: /command (the spoken-style text) and
/semantic_command and an OK /command_status at the start, then each 50 ms
tick /clock, /joint_states, /objects/<noun>/pose, and the tracker's
/tracker/target and /tracker/fixated at 10 Hz. The bag's custom metadata carries
verb, noun, location, index, seed and whether the verb's effect was achieved;
the manifest is rebuilt from those, so a bag is the single source of truth.

Runs in-process (no DDS): recording 486 demonstrations at real time through the
graph would take 40 minutes; the bytes written are the same rclpy messages.
"""
from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

from .bags import PARTIAL, BagWriter, bag_metadata
from .dictionary import Dictionary

MANIFEST = 'manifest.jsonl'


@dataclass(frozen=True)
class Job:
    """One demonstration to record."""

    verb: str
    noun: str
    location: int
    seed: int
    index: int   # verb * 54 + noun * 6 + location (DESIGN.md section 4)

    @property
    def name(self) -> str:
        return f'{self.index:03d}_{self.verb.replace(" ", "_")}_{self.noun}_{self.location}'


def jobs(dictionary: Dictionary, verbs=None, nouns=None, locations=None, seed: int = 0) -> list[Job]:
    """The demonstrations to record, in sequence-index order."""
    all_verbs = sorted(dictionary.verbs, key=dictionary.verbs.get)
    all_nouns = sorted(dictionary.nouns, key=dictionary.nouns.get)
    out = []
    for v, verb in enumerate(all_verbs):
        for n, noun in enumerate(all_nouns):
            for loc in range(6):
                if (verbs and verb not in verbs) or (nouns and noun not in nouns) or \
                        (locations is not None and loc not in locations):
                    continue
                index = v * 54 + n * 6 + loc
                out.append(Job(verb, noun, loc, seed * 1000 + index, index))
    return out


def finished(out: Path) -> dict[str, dict]:
    """Complete bags under ``out/bags`` -> their metadata (unreadable ones are left out)."""
    done = {}
    bags = out / 'bags'
    if not bags.is_dir():
        return done
    for path in sorted(bags.iterdir()):
        if path.name == PARTIAL or not path.is_dir():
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
                     'location': int(meta['location']), 'index': int(meta['index']), 'seed': int(meta['seed']),
                     'achieved': meta['achieved'] == 'true', 'effect': meta.get('effect', '')})
    rows.sort(key=lambda r: r['index'])
    fd, tmp = tempfile.mkstemp(dir=out, suffix='.tmp')
    with os.fdopen(fd, 'w') as f:
        for row in rows:
            f.write(json.dumps(row) + '\n')
    os.replace(tmp, out / MANIFEST)
    return rows


class Recorder:
    """Records jobs with one simulator (one per worker process)."""

    def __init__(self, dictionary: Dictionary):
        from icub_sim_bridge.demonstrator import Demonstrator
        from icub_sim_bridge.simulator import ICubSim
        self.dictionary = dictionary
        self.sim = ICubSim()
        self.teacher = Demonstrator(self.sim)

    def record(self, job: Job, out: Path) -> dict:
        """Perform ``job`` and write its bag to ``out/bags/<name>``; returns its manifest row."""
        from builtin_interfaces.msg import Time
        from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
        from geometry_msgs.msg import Point, PointStamped, Pose, PoseStamped, Quaternion
        from icub_sim_bridge.joints import MOTOR_JOINTS
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Bool, Float32MultiArray, Header, String

        sim, teacher = self.sim, self.teacher
        verb_value, noun_value = self.dictionary.verbs[job.verb], self.dictionary.nouns[job.noun]
        path = out / 'bags' / job.name
        writer = BagWriter(path)
        t0 = [0.0]

        def stamp():
            t = sim.time - t0[0]
            ns = int(round(t * 1e9))
            return ns, Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

        def on_start():
            t0[0] = sim.time
            ns, _ = stamp()
            text = f'{job.verb} the {job.noun}'
            writer.write_msg('/command', String(data=text), ns)
            writer.write_msg('/semantic_command', Float32MultiArray(data=[verb_value, noun_value]), ns)
            writer.write_msg('/command_status', DiagnosticStatus(
                level=DiagnosticStatus.OK, name='command_parser', message=f'{job.verb} {job.noun}',
                values=[KeyValue(key=k, value=v) for k, v in (
                    ('text', text), ('verb', f'{verb_value:.1f}'), ('noun', f'{noun_value:.1f}'),
                    ('verb_word', job.verb), ('noun_word', job.noun))]), ns)

        def on_tick(t):
            ns, st = stamp()
            header = Header(stamp=st, frame_id='world')
            writer.write_msg('/clock', Clock(clock=st), ns)
            q, qd = sim.joint_state()
            writer.write_msg('/joint_states', JointState(header=Header(stamp=st), name=list(MOTOR_JOINTS),
                                                         position=q.tolist(), velocity=qd.tolist()), ns)
            p, q = sim.object_pose(job.noun)
            writer.write_msg(f'/objects/{job.noun}/pose', PoseStamped(header=header, pose=Pose(
                position=Point(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                orientation=Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])))), ns)
            last = teacher.tracker.last
            if t % 2 == 0:
                writer.write_msg('/tracker/fixated', Bool(data=bool(last.fixated)), ns)
                if last.seen and last.target is not None:
                    writer.write_msg('/tracker/target', PointStamped(header=header, point=Point(
                        x=float(last.target[0]), y=float(last.target[1]), z=float(last.target[2]))), ns)

        try:
            demo = teacher.demonstrate(job.verb, job.noun, job.location, job.seed, on_tick=on_tick,
                                       on_start=on_start)
            meta = {'verb': job.verb, 'noun': job.noun, 'location': job.location, 'index': job.index,
                    'seed': job.seed, 'achieved': 'true' if demo.achieved else 'false', 'effect': demo.effect,
                    'side': demo.side, 'dictionary': self.dictionary.name, 'steps': len(demo.joints)}
            writer.set_metadata(meta)
            writer.close()
        except BaseException:
            writer.abort()
            raise
        return {'bag': f'bags/{job.name}', **meta, 'achieved': demo.achieved}


_WORKER: Recorder | None = None


def _init_worker(dictionary_name: str, dictionary_file: str | None) -> None:
    global _WORKER
    from . import dictionary
    _WORKER = Recorder(dictionary.load(dictionary_name, dictionary_file))


def _record_in_worker(args) -> dict:
    job, out = args
    return _WORKER.record(job, Path(out))
