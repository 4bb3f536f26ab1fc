"""The dataset: demonstration bags -> float32 arrays (N, 100, 43) in [0, 1], and back.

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

    def raw(self) -> np.ndarray:
        """The steps in radians (joints) and dictionary values (verb, noun)."""
        from som_codec.layout import denormalise
        return denormalise(self.steps.astype(np.float64))


def _rows(folder: Path) -> list[dict]:
    manifest = folder / MANIFEST
    if manifest.exists():
        return [json.loads(line) for line in manifest.read_text().splitlines() if line.strip()]
    from .recording import write_manifest
    return write_manifest(folder)


def read_joint_states(path: Path) -> np.ndarray:
    """(100, 41) joint positions in MOTOR_JOINTS order from a bag; raises ValueError if unusable."""
    from icub_sim_bridge.joints import MOTOR_JOINTS

    from .bags import read_bag
    rows = []
    for _, _, msg in read_bag(path, [Topic.JOINT_STATES]):
        index = {n: i for i, n in enumerate(msg.name)}
        missing = [n for n in MOTOR_JOINTS if n not in index]
        if missing:
            raise ValueError(f'joint_states lacks {missing[:3]}...')
        rows.append([msg.position[index[n]] for n in MOTOR_JOINTS])
    if len(rows) < STEPS:
        raise ValueError(f'{len(rows)} joint states, need {STEPS} (truncated?)')
    return np.asarray(rows[:STEPS], dtype=np.float64)


def load(folder: str | Path, dictionary: Dictionary | None = None, quiet: bool = False) -> Dataset:
    """Every usable demonstration under ``folder`` (a `mtrnn-lang record` output)."""
    from som_codec.layout import normalise

    from ..language import dictionary as dictionaries
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f'{folder}: no such dataset folder; record one with `mtrnn-lang record --out {folder}`')
    d = dictionary or dictionaries.load('9x9')
    steps, keep, skipped = [], [], []
    for row in _rows(folder):
        path = folder / row['bag']
        if row['verb'] not in d.verbs or row['noun'] not in d.nouns:
            continue  # not a combination of this dictionary (e.g. 3x3 from the 9x9 recording)
        try:
            joints = read_joint_states(path)
        except Exception as exc:  # noqa: BLE001 - any unreadable bag is reported and skipped
            skipped.append((str(path), str(exc)))
            if not quiet:
                print(f'skipping {path}: {exc}', file=sys.stderr)
            continue
        language = np.tile([d.verbs[row['verb']], d.nouns[row['noun']]], (STEPS, 1))
        # Contact can push a finger a little past its stop; the data stay within the limits.
        steps.append(np.clip(normalise(np.concatenate([language, joints], axis=1)), 0.0, 1.0))
        keep.append(row)
    arr = np.asarray(steps, dtype=np.float32).reshape(-1, STEPS, STEP_DIM)
    verbs_sorted = sorted(d.verbs, key=d.verbs.get)
    nouns_sorted = sorted(d.nouns, key=d.nouns.get)
    return Dataset(arr, [r['verb'] for r in keep], [r['noun'] for r in keep], [r['location'] for r in keep],
                   [sequence_index(verbs_sorted.index(r['verb']), nouns_sorted.index(r['noun']), r['location'])
                    for r in keep], [r['achieved'] for r in keep], [r['bag'] for r in keep], d, skipped)
