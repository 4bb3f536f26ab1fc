"""Checkpoints: what generation needs (config, weights, SOM codec) and what resuming needs besides.

A checkpoint holds the network's config, the SOM codec, the weights, the
optimiser state, the epoch, the history (loss and training seconds per epoch),
the training config and free-form ``meta``. It is written atomically
(temporary file, then rename). Loading one for generation needs this module
and the model files only, never the training loop; ``ship_checkpoint`` drops the
optimiser state (the demo's shipped file).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from icub_sim_bridge.files import write_atomically

CHECKPOINT = 'checkpoint.pt'   # the last epoch's state: what --resume continues
BEST = 'best.pt'               # the network with the lowest validation RMS, when validation was measured


def selected(run: str | Path) -> Path:
    """The checkpoint a run folder stands for: its best on validation if it has one, else its last; its last
    always if it was trained with `train --keep last` (RUN/run.json)."""
    import json
    run = Path(run)
    info = run / 'run.json'
    if info.exists() and json.loads(info.read_text()).get('keep') == 'last':
        return run / CHECKPOINT
    return run / BEST if (run / BEST).exists() else run / CHECKPOINT


def save_checkpoint(path: Path, model, optimizer, epoch: int, history: list, codec_arrays: dict,
                    train_cfg, meta: dict) -> None:
    state = {'config': model.config.as_dict(), 'model': model.state_dict(), 'optimizer': optimizer.state_dict(),
             'epoch': epoch, 'history': history, 'train_config': train_cfg.__dict__,
             'codec': {k: torch.from_numpy(np.asarray(v)) for k, v in codec_arrays.items()}, 'meta': meta}
    _atomic_save(state, Path(path))


def load_checkpoint(path: str | Path) -> dict:
    """The checkpoint's dict, plus 'model_obj' (the network, an MTRNN or a baseline) and 'codec_arrays'."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f'{path}: no checkpoint; train one with `mtrnn-lang train`')
    state = torch.load(path, map_location='cpu', weights_only=True)
    from .baselines import from_config
    model = from_config(state['config'])   # an MTRNN, or a baseline network
    model.load_state_dict(state['model'])
    state['model_obj'] = model
    state['codec_arrays'] = {k: v.numpy() for k, v in state['codec'].items()}
    return state


def load_network(path: str | Path):
    """(network in eval mode, its SOM codec, the checkpoint's dict): what generation needs."""
    state = load_checkpoint(path)
    model, codec = state['model_obj'].eval(), codec_from_arrays(state['codec_arrays'])
    check_groups(model.config.io_groups, codec, path)
    return model, codec, state


def trained_joints(state: dict) -> str:
    """The joint series (TrainConfig.joints) a checkpoint's network learned: its demonstrations load so
    (demos.dataset.load); measured for checkpoints written before there was a choice."""
    return (state.get('train_config') or {}).get('joints', 'measured')


def check_groups(io_groups, codec, where) -> None:
    """Refuse a network whose IO softmax groups are not its codec's (``Codec.softmax_groups``)."""
    if tuple(io_groups) != codec.softmax_groups:
        raise ValueError(f'{where}: the network\'s IO groups {tuple(io_groups)} are not its codec\'s '
                         f'{codec.softmax_groups} (trained before the factorised language code had a softmax per '
                         f'part?); train it again with `mtrnn-lang train`')


def ship_checkpoint(src: Path, dst: Path) -> Path:
    """A copy of a checkpoint without the optimiser state: enough to generate, a third of the size."""
    state = torch.load(src, map_location='cpu', weights_only=True)
    state['optimizer'] = {}
    dst.parent.mkdir(parents=True, exist_ok=True)
    _atomic_save(state, dst)
    return dst


def codec_from_arrays(arrays: dict):
    """The SOM codec stored in a checkpoint."""
    from som_codec.codec import MODALITIES, Codec
    from som_codec.som import map_from_arrays
    return Codec({m: map_from_arrays(arrays, f'{m}/', where='checkpoint') for m in MODALITIES})


def _atomic_save(state: dict, path: Path) -> None:
    write_atomically(path, lambda tmp: torch.save(state, tmp))
