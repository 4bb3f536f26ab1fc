"""The one training recipe that `mtrnn-lang train`, `mtrnn-lang paper` and the tests run.

From the training sequences to a trained network in RUN/:

1. the SOM codec, fitted on the training combinations only (or reused from RUN/codec.npz);
2. the network's config: YAML overrides merged into MTRNNConfig, the IO groups from the codec
   (and with ``per_sequence_init`` one learned initial state per training sequence);
3. the training config: overrides merged into TrainConfig;
4. the targets: the sequences' SOM codes;
5. ``fit``: the training loop (``training.train``), checkpointing into RUN/.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from .baselines import build
from .mtrnn import MTRNNConfig
from .training import TrainConfig, train

CODEC = 'codec.npz'


def split_overrides(overrides: dict, where: str = 'config') -> tuple[dict, dict]:
    """A mapping of MTRNNConfig and TrainConfig fields -> (network fields, training fields).

    Raises ValueError naming every unknown field and the known ones.
    """
    network = {f.name for f in dataclasses.fields(MTRNNConfig)}
    training = {f.name for f in dataclasses.fields(TrainConfig)}
    unknown = set(overrides) - network - training
    if unknown:
        raise ValueError(f'{where}: unknown fields {sorted(unknown)}; known: {sorted(network | training)}')
    return ({k: v for k, v in overrides.items() if k in network},
            {k: v for k, v in overrides.items() if k in training})


def codec_for(out: Path, steps: np.ndarray, config=None, log=print):
    """OUT/codec.npz if it exists, else the three SOMs fitted on ``steps`` (N, T, 43) and saved there."""
    from som_codec.codec import Codec
    path = Path(out) / CODEC
    if path.exists():
        if log:
            log(f'reusing SOMs from {path}')
        return Codec.load(path)
    if log:
        log(f'training SOMs on {len(steps)} sequences ...')
    codec = Codec.fit(steps, config, log=log)
    codec.save(path)
    return codec


@dataclass
class Prepared:
    """A network ready to train, and what it trains on."""

    codec: object              # som_codec.codec.Codec
    model: torch.nn.Module     # an MTRNN or a baseline
    network: MTRNNConfig       # the MTRNN config (a baseline is sized like it)
    train: TrainConfig
    targets: torch.Tensor      # (N, T, io) SOM codes of the training sequences


def prepare(out: Path, steps: np.ndarray, network: dict | None = None, training: dict | None = None,
            kind: str = 'mtrnn', codec_config=None, log=print) -> Prepared:
    """Steps 1-4 of the recipe for training sequences ``steps`` (N, T, 43), normalised, into ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    codec = codec_for(out, steps, codec_config, log)
    fields = dict(network or {})
    fields['io_groups'] = tuple(som.units for som in codec.soms.values())
    if fields.get('per_sequence_init'):
        fields['per_sequence_init'] = len(steps)
    config = MTRNNConfig(**fields)
    targets = torch.from_numpy(codec.encode(steps).astype(np.float32))
    return Prepared(codec, build(kind, config), config, TrainConfig(**(training or {})), targets)


def fit(prepared: Prepared, out: Path, meta: dict | None = None, resume: bool = False, progress: bool = True,
        log=print) -> list[dict]:
    """Step 5: train the prepared network into ``out`` (resuming from its checkpoint); the history."""
    return train(prepared.model, prepared.targets, Path(out), prepared.train, prepared.codec.arrays(), meta=meta,
                 resume=resume, progress=progress, log=log or (lambda _message: None))
