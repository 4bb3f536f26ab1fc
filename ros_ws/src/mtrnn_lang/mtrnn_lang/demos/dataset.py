"""The dataset: demonstration bags -> float32 arrays (N, 100, 43) in [0, 1], and back.

Two kinds of folder hold demonstrations: a `mtrnn-lang record` output (one bag
per demonstration under bags/, and manifest.jsonl), or a folder of bags that
the recorder node wrote on a live graph, where each command in a bag is one
sequence (``recorded_rows``).

One sequence is 100 steps of the 43-number layout (som_codec.layout): verb and
noun values of the chosen dictionary, then the 41 joints normalised by their
limits (and clipped to them: contact can push a finger slightly past its stop).
Sequences are selected by verb, noun and location, and split by the held-out
sets. A corrupt or truncated bag is named on stderr and skipped, never
silently used.
"""
from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from icub_sim_bridge.names import STEPS, Topic, sequence_index
from som_codec.layout import STEP_DIM

from ..language.dictionary import Dictionary
from .recording import MANIFEST


@dataclass
class Dataset:
    """Sequences and what each one is."""

    steps: np.ndarray                      # (N, 100, 43) float32, normalised to [0, 1]
    verbs: list[str]
    nouns: list[str]
    locations: list[int]
    indices: list[int]                     # names.sequence_index: verb * 54 + noun * 6 + location
    achieved: list[bool]
    bags: list[str]
    dictionary: Dictionary
    skipped: list[tuple[str, str]] = field(default_factory=list)  # (bag, why)

    def __len__(self) -> int:
        return len(self.verbs)

    def where(self, mask) -> 'Dataset':
        """The sequences where boolean ``mask`` is true."""
        idx = [i for i, keep in enumerate(mask) if keep]
        pick = lambda xs: [xs[i] for i in idx]  # noqa: E731
        return Dataset(self.steps[idx], pick(self.verbs), pick(self.nouns), pick(self.locations),
                       pick(self.indices), pick(self.achieved), pick(self.bags), self.dictionary, self.skipped)

    def select(self, verbs=None, nouns=None, locations=None) -> 'Dataset':
        return self.where([(not verbs or v in verbs) and (not nouns or n in nouns) and
                           (locations is None or loc in locations)
                           for v, n, loc in zip(self.verbs, self.nouns, self.locations)])

    def split(self, held_out: set[tuple[str, str]]) -> tuple['Dataset', 'Dataset']:
        """(training, held-out) by verb-noun pairs."""
        test = [(v, n) in held_out for v, n in zip(self.verbs, self.nouns)]
        return self.where([not t for t in test]), self.where(test)

    def motion_spread(self, across: str, by: str) -> dict[str, float]:
        """How much the torso and arm motion varies ``across`` the words of one kind ('noun' or 'verb') for
        each word of the other (``by``) at one location: per word of ``by``, the RMS (normalised joint units)
        of the demonstrations about their mean over each (word, location) group of two or more, averaged
        over the locations. Noun dropout (learning/noun_dropout.py) rests on the spread across nouns."""
        from som_codec.layout import MODALITIES
        if {across, by} != {'noun', 'verb'}:
            raise ValueError(f"motion_spread is across one of 'noun' and 'verb', by the other; not {across}, {by}")
        motion = self.steps[..., MODALITIES['motor']].astype(np.float64)
        words, locations = np.asarray(getattr(self, by + 's')), np.asarray(self.locations)
        table = self.dictionary.verbs if by == 'verb' else self.dictionary.nouns
        spread = {}
        for word in sorted(set(words), key=table.get):
            groups = [motion[(words == word) & (locations == at)] for at in np.unique(locations)]
            rms = [np.sqrt(((g - g.mean(0)) ** 2).mean()) for g in groups if len(g) > 1]
            if rms:
                spread[word] = float(np.mean(rms))
        return spread

    def raw(self) -> np.ndarray:
        """The steps in radians (joints) and dictionary values (verb, noun)."""
        from som_codec.layout import denormalise
        return denormalise(self.steps.astype(np.float64))


def _rows(folder: Path, d: Dictionary, skipped: list) -> list[dict]:
    manifest = folder / MANIFEST
    if manifest.exists():
        return [json.loads(line) for line in manifest.read_text().splitlines() if line.strip()]
    if (folder / 'bags').is_dir():
        from .recording import write_manifest
        return write_manifest(folder)
    rows = []
    for bag in sorted(p for p in folder.iterdir() if (p / 'metadata.yaml').exists()):
        try:
            found, problems = recorded_rows(bag, d)
        except Exception as exc:  # noqa: BLE001 - any unreadable bag is reported and skipped
            found, problems = [], [str(exc)]
        rows += [{**row, 'bag': bag.name} for row in found]
        skipped += [(str(bag), why) for why in problems]
    return rows


def recorded_rows(path: Path, d: Dictionary) -> tuple[list[dict], list[str]]:
    """The sequences in a bag the recorder node wrote: one per /semantic_command that an action followed.

    Verb and noun come from the command's values (the dictionary's nearest words); the 100 steps start
    at the joint state on which the first /joint_trajectory after the command was made; the location
    is the named object's nearest table location; achieved is the bridge's verdict, if it came.
    Returns (rows with their 'joints' (100, 41)), and why any command of the bag gave no sequence.
    """
    from icub_sim_bridge import objects
    from icub_sim_bridge.joints import MOTOR_JOINTS
    from icub_sim_bridge.names import Key

    from .bags import read_bag
    commands, states, trajectories, poses, verdicts = [], [], [], {}, []
    for topic, stamp, msg in read_bag(path):
        if Topic.matches(topic, Topic.SEMANTIC_COMMAND):
            commands.append((stamp, list(msg.data)))
        elif Topic.matches(topic, Topic.JOINT_STATES):
            index = {n: i for i, n in enumerate(msg.name)}
            if all(n in index for n in MOTOR_JOINTS):
                states.append((stamp, _ns(msg.header.stamp), [msg.position[index[n]] for n in MOTOR_JOINTS]))
        elif Topic.matches(topic, Topic.JOINT_TRAJECTORY):
            trajectories.append((stamp, _ns(msg.header.stamp)))
        elif topic.endswith('/pose') and '/objects/' in topic:
            poses.setdefault(topic.split('/')[-2], []).append((stamp, msg.pose.position))
        elif Topic.matches(topic, Topic.COMMAND_STATUS):
            values = {kv.key: kv.value for kv in msg.values}
            if Key.ACHIEVED in values:
                verdicts.append((stamp, values))
    if not commands:
        return [], [f'no {Topic.root(Topic.SEMANTIC_COMMAND)} in this bag: record the graph while a command is given']
    rows, problems = [], []
    ends = [c[0] for c in commands[1:]] + [float('inf')]
    for (start, data), end in zip(commands, ends):
        if len(data) != 2:
            problems.append(f'command {data} at {start * 1e-9:.2f} s is not [verb, noun]')
            continue
        verb, noun = d.verb_word(data[0]), d.noun_word(data[1])
        if abs(d.verbs[verb] - data[0]) > 0.05 or abs(d.nouns[noun] - data[1]) > 0.05:
            problems.append(f'command {data} at {start * 1e-9:.2f} s is not a combination of the {d.name} dictionary')
            continue
        first = next(((t, made) for t, made in trajectories if start <= t < end), None)
        if first is None:
            problems.append(f'{verb} {noun} at {start * 1e-9:.2f} s: no {Topic.root(Topic.JOINT_TRAJECTORY)} '
                            'followed it (nothing acted)')
            continue
        # The joint state the first trajectory was made on: the one its header stamps (the controller's
        # start), or else the last one recorded before it.
        at = next((i for i, (_, made, _) in enumerate(states) if first[1] and made == first[1]), None)
        if at is None:
            at = max((i for i, (t, _, _) in enumerate(states) if t <= first[0]), default=0)
        joints = [q for _, _, q in states[at:at + STEPS]]
        if len(joints) < STEPS:
            problems.append(f'{verb} {noun} at {start * 1e-9:.2f} s: {len(joints)} joint states after it, '
                            f'need {STEPS} (stopped too early?)')
            continue
        where = next((p for t, p in poses.get(noun, []) if t >= start), None)
        location = 0 if where is None else int(np.argmin([np.hypot(where.x - x, where.y - y)
                                                          for x, y in objects.LOCATIONS]))
        verdict = next((v for t, v in verdicts if start <= t < end and v.get(Key.NOUN_WORD) == noun), {})
        rows.append({'verb': verb, 'noun': noun, 'location': location, 'achieved': verdict.get(Key.ACHIEVED) == 'true',
                     'effect': verdict.get(Key.EFFECT, ''), 'joints': np.asarray(joints, dtype=np.float64)})
    return rows, problems


JOINTS = ('measured', 'commanded')   # which series a sequence's torso and arm joints are (TrainConfig.joints)


class NoTargets(ValueError):
    """A bag without the teacher's commanded targets: recorded before `record` kept them."""


def check_joints(joints: str) -> None:
    if joints not in JOINTS:
        raise ValueError(f'joints is one of {", ".join(JOINTS)}, not {joints!r}')


def read_joint_states(path: Path, joints: str = 'measured') -> np.ndarray:
    """(100, 41) joint positions in MOTOR_JOINTS order from a `mtrnn-lang record` bag; raises ValueError if
    unusable. ``joints``: measured, the /joint_states the simulator reported after each tick; or commanded,
    the torso and arm targets the teacher sent (its /joint_trajectory) with the measured head (the tracker's,
    which no controller commands). Step k of either is tick k's: the joints after it, or its target. A
    controller sends step k during tick k - 1 (control.physics.perform; the node's step k is due at that
    tick's end), a tick ahead of the teacher's own timing for the commanded series."""
    from icub_sim_bridge.joints import MOTOR_JOINTS
    from som_codec import layout

    from .bags import read_bag
    check_joints(joints)
    rows, targets = [], []
    topics = [Topic.JOINT_STATES] + ([Topic.JOINT_TRAJECTORY] if joints == 'commanded' else [])
    for topic, _, msg in read_bag(path, topics):
        if Topic.matches(topic, Topic.JOINT_TRAJECTORY):
            named = dict(zip(msg.joint_names, msg.points[0].positions)) if len(msg.points) == 1 else {}
            if any(m not in named for m in layout.MOTOR):
                raise ValueError('its joint_trajectory is not one point of the 35 torso and arm joints a tick')
            targets.append([named[m] for m in layout.MOTOR])
            continue
        index = {n: i for i, n in enumerate(msg.name)}
        missing = [n for n in MOTOR_JOINTS if n not in index]
        if missing:
            raise ValueError(f'joint_states lacks {missing[:3]}...')
        rows.append([msg.position[index[n]] for n in MOTOR_JOINTS])
    if len(rows) < STEPS:
        raise ValueError(f'{len(rows)} joint states, need {STEPS} (truncated?)')
    out = np.asarray(rows[:STEPS], dtype=np.float64)
    if joints == 'commanded':
        if not targets:
            raise NoTargets('no commanded targets (/joint_trajectory): recorded before `record` kept them')
        if len(targets) < STEPS:
            raise ValueError(f'{len(targets)} commanded targets, need {STEPS} (truncated?)')
        out[:, [MOTOR_JOINTS.index(m) for m in layout.MOTOR]] = np.asarray(targets[:STEPS], dtype=np.float64)
    return out


def _ns(stamp) -> int:
    return int(stamp.sec) * 10 ** 9 + int(stamp.nanosec)


def load(folder: str | Path, dictionary: Dictionary | None = None, quiet: bool = False,
         joints: str = 'measured') -> Dataset:
    """Every usable demonstration under ``folder``: a `mtrnn-lang record` output, or recorder node bags.
    ``joints``: the series of the torso and arm joints (read_joint_states), measured or commanded."""
    from som_codec.layout import normalise

    from ..language import dictionary as dictionaries
    folder = Path(folder)
    check_joints(joints)
    if not folder.is_dir():
        raise FileNotFoundError(f'{folder}: no such dataset folder; record one with `mtrnn-lang record --out {folder}`')
    d = dictionary or dictionaries.load('9x9')
    steps, keep, skipped = [], [], []
    rows = _rows(folder, d, skipped)
    if joints == 'commanded' and any('joints' in row for row in rows):
        raise ValueError(f'{folder}: commanded joints are read from `mtrnn-lang record` bags; the bags of a live '
                         'graph give measured joints (joints: measured)')
    if not quiet:
        for bag, why in skipped:
            print(f'skipping {bag}: {why}', file=sys.stderr)
    untargeted = 0
    for row in rows:
        path = folder / row['bag']
        if row['verb'] not in d.verbs or row['noun'] not in d.nouns:
            continue  # not a combination of this dictionary (e.g. 3x3 from the 9x9 recording)
        try:
            series = row['joints'] if 'joints' in row else read_joint_states(path, joints)
        except NoTargets as exc:          # told once, below, not bag by bag
            skipped.append((str(path), str(exc)))
            untargeted += 1
            continue
        except Exception as exc:  # noqa: BLE001 - any unreadable bag is reported and skipped
            skipped.append((str(path), str(exc)))
            if not quiet:
                print(f'skipping {path}: {exc}', file=sys.stderr)
            continue
        language = np.tile([d.verbs[row['verb']], d.nouns[row['noun']]], (STEPS, 1))
        # Contact can push a finger a little past its stop; the data stay within the limits.
        steps.append(np.clip(normalise(np.concatenate([language, series], axis=1)), 0.0, 1.0))
        keep.append(row)
    if untargeted:
        advice = (f'{untargeted} of the bags in {folder} hold no commanded targets (recorded before `record` '
                  'kept them): record into a new folder (`mtrnn-lang record --out NEW`), or learn the measured '
                  'joints (joints: measured)')
        if not steps:
            raise ValueError(advice)
        if not quiet:
            print(f'skipping {advice}', file=sys.stderr)
    arr = np.asarray(steps, dtype=np.float32).reshape(-1, STEPS, STEP_DIM)
    verbs_sorted = sorted(d.verbs, key=d.verbs.get)
    nouns_sorted = sorted(d.nouns, key=d.nouns.get)
    return Dataset(arr, [r['verb'] for r in keep], [r['noun'] for r in keep], [r['location'] for r in keep],
                   [sequence_index(verbs_sorted.index(r['verb']), nouns_sorted.index(r['noun']), r['location'])
                    for r in keep], [r['achieved'] for r in keep], [r['bag'] for r in keep], d, skipped)
