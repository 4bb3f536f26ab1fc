"""The one training recipe that `mtrnn-lang train`, `mtrnn-lang paper` and the tests run.

From the training sequences to a trained network in RUN/:

1. the SOM codec, fitted on the training combinations only (or reused from RUN/codec.npz, if it was
   fitted for the same held-out and validation combinations: ``split``; refused otherwise);
   Its config may come from the YAML too (``codec_fields``: the language and the motor code, joint or
   factorised);
2. the network's config: YAML overrides merged into MTRNNConfig, the IO groups from the codec
   (and with ``per_sequence_init`` one learned initial state per training sequence);
3. the training config: overrides merged into TrainConfig;
4. the targets: the sequences' SOM codes;
5. ``fit``: the training loop (``training.train``), checkpointing into RUN/ (resuming only a
   checkpoint made for the same split).

The split (the combinations kept out of training) is recorded in the codec and the checkpoint:
{'held_out': [[verb, noun], ...], 'validation': [...]}.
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


FROM_CODEC = {'io_groups', 'command_groups'}   # MTRNNConfig fields that ``prepare`` takes from the codec


def codec_fields() -> set[str]:
    """The CodecConfig fields a YAML config may set: its plain ones (the maps' sizes are the recipe's)."""
    from som_codec.codec import CodecConfig
    return {f.name for f in dataclasses.fields(CodecConfig)
            if f.name not in ('language', 'vision', 'motor', 'motor_joint')}


def split_overrides(overrides: dict, where: str = 'config') -> tuple[dict, dict, dict]:
    """A mapping of MTRNNConfig, TrainConfig and CodecConfig fields -> (network, training, codec fields).

    Raises ValueError naming every unknown field and the known ones.
    """
    parts = ({f.name for f in dataclasses.fields(MTRNNConfig)} - FROM_CODEC,
             {f.name for f in dataclasses.fields(TrainConfig)}, codec_fields())
    fixed = set(overrides) & FROM_CODEC
    if fixed:
        raise ValueError(f'{where}: {sorted(fixed)} follow from the SOM codec (set language_code or motor_code '
                         'instead)')
    unknown = set(overrides) - set().union(*parts)
    if unknown:
        raise ValueError(f'{where}: unknown fields {sorted(unknown)}; known: {sorted(set().union(*parts))}')
    network, training, codec = ({k: v for k, v in overrides.items() if k in names} for names in parts)
    return network, training, codec


class SplitMismatch(ValueError):
    """A codec or checkpoint in the run folder was made with other combinations kept out of training (or
    the codec with another language or motor code)."""


class RecipeMismatch(SplitMismatch):
    """A checkpoint in the run folder was trained with another network or other training settings."""


#: TrainConfig fields a resumed training may change: when it stops, how often it checks and saves, and where
#: and in what arithmetic it runs. Any other change would make one training of two recipes.
RESUMABLE_CHANGES = ('epochs', 'patience', 'stop_relative', 'paper_stop', 'validate_every', 'checkpoint_every',
                     'precision', 'device')


#: TrainConfig fields added since checkpoints were first written, with what the checkpoints without them did.
BEFORE_THE_FIELD = {'joints': 'measured'}


def check_recipe(state: dict, prepared: 'Prepared', what: Path) -> None:
    """Refuse to resume checkpoint ``what`` (its dict ``state``) with another network or training recipe."""
    import json

    def same(a, b):
        return json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    trained_net, trained = state.get('config') or {}, state.get('train_config') or {}
    # The network as built, not the MTRNN config it was sized from: a CTRNN baseline is an MTRNN with one
    # context layer (n_slow 0), so its checkpoint's sizes differ from the reference's by design.
    differ = [f'{k} {trained_net[k]!r}, now {v!r}' for k, v in prepared.model.config.as_dict().items()
              if k in trained_net and not same(trained_net[k], v)]
    trained = {**BEFORE_THE_FIELD, **trained}   # a field a checkpoint lacks had its value of then
    differ += [f'{k} {trained[k]!r}, now {v!r}' for k, v in prepared.train.__dict__.items()
               if k not in RESUMABLE_CHANGES and k in trained and not same(trained[k], v)]
    if differ:
        raise RecipeMismatch(f'{what} was trained with other settings ({"; ".join(differ)}); resuming it would make '
                             'one training of two recipes: --restart trains anew, or give another --out folder')


def split_of(held_out=(), validation=()) -> dict:
    """The record of which combinations a run keeps out of training (sorted, JSON-ready)."""
    return {'held_out': sorted([list(p) for p in held_out]), 'validation': sorted([list(p) for p in validation])}


def check_split(recorded: dict | None, split: dict, what: Path, log=print) -> None:
    """Refuse ``what`` if it records another split than ``split``; say so if it records none."""
    if not recorded or 'held_out' not in recorded:
        if log:
            log(f'{what} records no held-out combinations (written before they were kept); trusting it')
        return
    mine = split_of(recorded.get('held_out', ()), recorded.get('validation', ()))
    if mine != split:
        def show(s):
            return f'held out {_pairs(s["held_out"])}, validation {_pairs(s["validation"])}'
        raise SplitMismatch(f'{what} was made for another split ({show(mine)}); this run has {show(split)}. '
                            'Training on it would leak combinations kept out: use a new --out folder or delete it.')


def _pairs(pairs) -> str:
    return '[' + ', '.join(f'{v} {n}' for v, n in pairs) + ']' if pairs else 'none'


def codec_for(out: Path, steps: np.ndarray, config=None, log=print, split: dict | None = None,
              joints: str = 'measured'):
    """OUT/codec.npz if it exists (for the same ``split`` and joint series ``joints``), else the three SOMs
    fitted on ``steps`` (N, T, 43) and saved there with the split and the series they were fitted for."""
    from som_codec.codec import Codec
    split = split or split_of()
    path = Path(out) / CODEC
    if path.exists():
        codec = Codec.load(path)
        check_split(codec.meta.get('split'), split, path, log)
        for modality in ('language', 'motor'):
            mine, asked = codec.code(modality), getattr(config, f'{modality}_code', None) if config else None
            if asked is not None and mine != asked:
                raise SplitMismatch(f'{path} codes the {modality} {mine}; this run asks for {asked}: use a new '
                                    '--out folder or delete it')
        fitted = codec.meta.get('joints', BEFORE_THE_FIELD['joints'])
        if fitted != joints:
            raise SplitMismatch(f'{path} was fitted on the {fitted} joints; this run learns the {joints} ones: use '
                                'a new --out folder or delete it')
        if log:
            log(f'reusing SOMs from {path}')
        return codec
    if log:
        log(f'training SOMs on {len(steps)} sequences ...')
    codec = Codec.fit(steps, config, log=log)
    codec.meta['split'], codec.meta['joints'] = split, joints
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
    split: dict                # the combinations kept out of training (split_of)
    steps: np.ndarray | None = None   # (N, T, 43) the training sequences, normalised (what input noise moves)


def prepare(out: Path, steps: np.ndarray, network: dict | None = None, training: dict | None = None,
            kind: str = 'mtrnn', codec_config=None, log=print, split: dict | None = None) -> Prepared:
    """Steps 1-4 of the recipe for training sequences ``steps`` (N, T, 43), normalised, into ``out``;
    ``split`` (split_of): the combinations kept out of them."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    split = split or split_of()
    codec = codec_for(out, steps, codec_config, log, split, (training or {}).get('joints', 'measured'))
    fields = dict(network or {})
    fields['io_groups'] = codec.softmax_groups
    fields['command_groups'] = len(codec.soms['language'].softmax_groups)
    if fields.get('per_sequence_init'):
        fields['per_sequence_init'] = len(steps)
    config, train_config = MTRNNConfig(**fields), TrainConfig(**(training or {}))
    if train_config.input_noise and codec.motor_code != 'joint':
        raise ValueError('input_noise codes its drift on the one 2-D motor map (motor_code: joint), not on a '
                         f'{codec.motor_code} motor code: set one of them only')
    targets = torch.from_numpy(codec.encode(steps).astype(np.float32))
    return Prepared(codec, build(kind, config), config, train_config, targets, split, steps)


def fit(prepared: Prepared, out: Path, meta: dict | None = None, resume: bool = False, progress: bool = True,
        log=print, validation: np.ndarray | None = None) -> list[dict]:
    """Step 5: train the prepared network into ``out`` (resuming from its checkpoint, if it was made for the
    same split); the history. The checkpoint's meta records the split. ``validation`` (N, T, 43), normalised:
    sequences of the validation combinations, whose closed-loop RMS picks the epoch and stops training."""
    from .checkpoint import CHECKPOINT, check_groups
    from .rollout import rms_table
    path = Path(out) / CHECKPOINT
    if resume and path.exists():
        state = torch.load(path, map_location='cpu', weights_only=True)
        check_split((state.get('meta') or {}).get('split'), prepared.split, path, log)
        check_groups(state['config'].get('io_groups', prepared.network.io_groups), prepared.codec, path)
        check_recipe(state, prepared, path)
    validate = None
    if validation is not None and len(validation):
        def validate(model):
            return rms_table(model, prepared.codec, validation)['all']
    inputs = None
    cfg = prepared.train
    if cfg.input_noise or cfg.noun_dropout:
        from .drift import DriftedInputs
        from .noun_dropout import NounDropout
        rates = prepared.model.feedback_rates(prepared.network.feedback_rate)

        def inputs(stored):
            drifted = DriftedInputs(prepared.codec, prepared.steps, stored, cfg.input_noise, rates,
                                    cfg.seed) if cfg.input_noise else None
            return NounDropout(prepared.codec, stored, cfg.noun_dropout, cfg.seed, drifted) \
                if cfg.noun_dropout else drifted
    return train(prepared.model, prepared.targets, Path(out), prepared.train, prepared.codec.arrays(),
                 meta={**(meta or {}), 'split': prepared.split}, resume=resume, progress=progress,
                 log=log or (lambda _message: None), validate=validate, inputs=inputs)
