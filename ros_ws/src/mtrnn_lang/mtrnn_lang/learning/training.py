"""Training the MTRNN on SOM-coded demonstrations: a few small functions and one loop.

The checkpoint (``checkpoint.py``) holds everything to rebuild and resume; the
history keeps the loss and the training seconds so far, per epoch, so the time
counts on across resumes (from 0 again for a checkpoint written before the
history kept seconds). A NaN or inf loss stops training and leaves the last good
checkpoint in place. The loss goes to RUN/train_log.csv and to TensorBoard
(RUN/tensorboard: `tensorboard --logdir RUN`).
"""
from __future__ import annotations

import copy
import csv
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import torch

from .bptt import minibatch
from .checkpoint import BEST, CHECKPOINT, save_checkpoint
from .mtrnn import MTRNN, target_entropy

LOG = 'train_log.csv'     # RUN/train_log.csv: epoch, loss, loss per step, training seconds, validation RMS


def training_summary(run_dir: Path) -> dict:
    """Epochs trained and training seconds, from the last row of RUN/train_log.csv ({} where it logs none).
    A training cut off resumes from its last checkpoint, at or before that epoch."""
    if not (run_dir / LOG).exists():
        return {}
    with open(run_dir / LOG, newline='') as f:
        rows = list(csv.DictReader(f))
    return {'epochs': int(rows[-1]['epoch']), 'seconds': float(rows[-1]['seconds'])} if rows else {}


@dataclass
class TrainConfig:
    """Optimisation settings."""

    epochs: int = 2000            # at most
    optimizer: str = 'adam'       # 'adam' or 'paper' (gradient descent, eta = beta = 0.7, momentum 0.9)
    lr: float = 1e-2              # Adam's learning rate at the start ...
    lr_halflife: float = 100.0    # ... halved every this many epochs (0 = constant) ...
    lr_min: float = 1e-3          # ... down to this
    paper_lr: float = 0.7         # the paper's eta and beta, applied to the loss per step
    momentum: float = 0.9
    batch: int = 48               # sequences per update; 0 = all (full batch, as the paper)
    clip_norm: float = 50.0       # gradient norm clipped to this (0 = off); BPTT has rare huge gradients
    paper_stop: bool = False      # stop when the loss falls by less than 1e-6 over 100 epochs
    stop_relative: float = 0.0    # > 0: stop when the mean loss of the last 100 epochs is less than this
    #                               fraction below the 100 before (on minibatches the paper's rule fires on noise)
    checkpoint_every: int = 25    # epochs
    validate_every: int = 50      # epochs between closed-loop RMS checks on the validation sequences, if any
    patience: int = 8             # stop after this many checks without a lower validation RMS (0 = never)
    input_noise: float = 0.0      # RMS (normalised joint units) of a drift added to the fed-back torso and arm
    #                               joints at every step, drawn anew each epoch (drift.py; 0 = off)
    noun_dropout: float = 0.0     # share of the training sequences whose noun is withheld from the input,
    #                               drawn anew each epoch (noun_dropout.py; factorised language code; 0 = off)
    joints: str = 'measured'      # the torso and arm series learned: measured (/joint_states, as the paper's
    #                               encoders) or commanded (the teacher's /joint_trajectory targets: what the
    #                               controller publishes, so the arm follows as the teacher's did); demos.dataset
    precision: str = 'auto'       # the pass's arithmetic: auto, fp32, bf16 (CPU) or tf32 (CUDA); see precision.py
    device: str = 'auto'          # cpu, cuda, or auto (cuda where PyTorch sees a GPU)
    seed: int = 0


def training_device(cfg: TrainConfig) -> torch.device:
    if cfg.device == 'auto':
        return torch.device('cuda' if torch.cuda.is_available() else 'cpu')
    if cfg.device.split(':')[0] not in ('cpu', 'cuda'):
        raise ValueError(f'device must be cpu, cuda (or cuda:N) or auto, not {cfg.device!r}')
    device = torch.device(cfg.device)
    if device.type == 'cuda' and not torch.cuda.is_available():
        raise ValueError(f'device {cfg.device!r}: PyTorch sees no CUDA GPU here (torch {torch.__version__}); '
                         'use device: cpu or auto')
    return device


def make_optimizer(model: MTRNN, cfg: TrainConfig, steps_per_sequence: int) -> torch.optim.Optimizer:
    if cfg.optimizer == 'adam':
        # fused: one kernel for all parameters (0.35 ms a step at the paper's size, against 2.3 ms)
        return torch.optim.Adam(model.parameters(), lr=cfg.lr, fused=True)
    if cfg.optimizer == 'paper':
        # The paper's update sums the gradient over time; the loss here is summed too, so its
        # learning rate per step of the sequence is eta / T.
        return torch.optim.SGD(model.parameters(), lr=cfg.paper_lr / steps_per_sequence, momentum=cfg.momentum)
    raise ValueError(f"optimizer must be 'adam' or 'paper', not {cfg.optimizer!r}")


def learning_rate(cfg: TrainConfig, epoch: int) -> float:
    """Adam's learning rate in ``epoch`` (0-based): a function of the epoch alone, so resuming is exact."""
    if not cfg.lr_halflife:
        return cfg.lr
    return max(cfg.lr_min, cfg.lr * 0.5 ** (epoch / cfg.lr_halflife))


def _tensorboard(out: Path, start_epoch: int, log):
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError as exc:   # tensorboard is in requirements.txt; a bare install still trains
        log(f'no TensorBoard log ({exc}); the CSV log is written')
        return None
    return SummaryWriter(str(out / 'tensorboard'), purge_step=start_epoch or None)


def train(model: MTRNN, targets: torch.Tensor, out: Path, cfg: TrainConfig, codec_arrays: dict,
          meta: dict | None = None, resume: bool = False, progress: bool = True, log=print,
          validate: Callable[[torch.nn.Module], float] | None = None,
          inputs: Callable[[torch.Tensor], Callable[[int], torch.Tensor]] | None = None) -> list[dict]:
    """Train ``model`` on coded sequences ``targets`` (N, T, io); checkpoints and logs under ``out``.

    ``inputs(stored_targets)``, if given, makes the function of the epoch that returns what stands for the
    targets as the network's input that epoch, stored as ``stored_targets`` are (``drift.DriftedInputs``).

    ``validate(model)``, if given, is the closed-loop RMS on the validation sequences: measured every
    ``cfg.validate_every`` epochs, the network with the lowest is kept in ``out/best.pt`` (what
    ``selected(out)`` returns), and training stops after ``cfg.patience`` checks without a lower one.
    """
    from . import precision as arithmetic

    out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(cfg.seed)
    device = training_device(cfg)
    precision = arithmetic.apply(model, arithmetic.resolve(cfg.precision, device))
    try:
        return _train(model, targets, out, cfg, codec_arrays, meta, resume, progress, log, validate, device,
                      precision, inputs)
    finally:                                      # the network leaves as it came: on the CPU, its own arithmetic
        if isinstance(model, MTRNN):
            model.workspace.clear()
        model.cpu()
        arithmetic.apply(model, 'fp32')


def _train(model, targets, out, cfg, codec_arrays, meta, resume, progress, log, validate, device, precision,
           inputs=None):
    from tqdm import tqdm

    model.to(device)
    targets = targets.to(device)
    meta = {**(meta or {}), 'precision': precision, 'device': device.type}
    log(f'training on {device.type} ({precision})')
    optimizer = make_optimizer(model, cfg, targets.shape[1] - 1)
    history: list[dict] = []
    start_epoch = 0
    ckpt = out / CHECKPOINT
    if resume and ckpt.exists():
        state = torch.load(ckpt, map_location='cpu', weights_only=True)
        model.load_state_dict(state['model'])
        optimizer.load_state_dict(state['optimizer'])
        start_epoch, history = state['epoch'], list(state['history'])
        log(f'resuming from epoch {start_epoch} (loss {history[-1]["loss"]:.5f})' if history else 'resuming')
        before = (state.get('meta') or {}).get('precision')
        if before and before != precision:
            log(f'note: epochs 1-{start_epoch} trained in {before}; from here on {precision}')
    else:
        (out / BEST).unlink(missing_ok=True)      # a fresh run: an older run's best network is not this one's
    best = BestSoFar.of(history)
    ended = (validate is not None and best.exhausted(cfg.patience)) or (history and stopping_rule(cfg, history))
    if ended:                     # a finished training resumed stays as it ended, not one epoch longer
        log(f'{ended}; nothing to resume')
        return history
    csv_path = out / LOG
    new_csv = not csv_path.exists() or not resume
    with open(csv_path, 'w' if new_csv else 'a', newline='') as f:
        writer = csv.writer(f)
        if new_csv:
            writer.writerow(['epoch', 'loss', 'loss_per_step', 'seconds', 'validation_rms'])
        board = _tensorboard(out, start_epoch, log)
        bar = tqdm(range(start_epoch, cfg.epochs), initial=start_epoch, total=cfg.epochs, unit='epoch',
                   disable=not progress, dynamic_ncols=True)
        # Training time counts on across resumes: the checkpoint's history holds the seconds so far.
        t0 = time.perf_counter() - (history[-1].get('seconds', 0.0) if history else 0.0)
        entropy = target_entropy(targets[:, 1:])
        targets = step_major(targets)
        epoch_inputs = None if inputs is None else inputs(targets)
        for epoch in bar:
            loss = train_epoch(model, optimizer, targets, cfg, epoch, entropy,
                               None if epoch_inputs is None else epoch_inputs(epoch))
            if not math.isfinite(loss):
                log(f'loss became {loss} at epoch {epoch + 1}; stopped, the last good checkpoint is {ckpt}')
                break
            per_step = loss / (targets.shape[1] - 1)
            seconds = time.perf_counter() - t0
            history.append({'epoch': epoch + 1, 'loss': loss, 'seconds': seconds})
            last = epoch + 1 == cfg.epochs
            rms = ''
            if validate is not None and ((epoch + 1) % max(cfg.validate_every, 1) == 0 or last):
                history[-1]['validation_rms'] = value = float(validate(model if device.type == 'cpu' else
                                                                       copy.deepcopy(model).cpu()))
                rms = f'{value:.6f}'
                if best.offer(value, epoch + 1):
                    save_checkpoint(out / BEST, model, optimizer, epoch + 1, history, codec_arrays, cfg, meta)
                if board is not None:
                    board.add_scalar('validation/rms', value, epoch + 1)
            writer.writerow([epoch + 1, f'{loss:.6f}', f'{per_step:.6f}', f'{seconds:.2f}', rms])
            bar.set_postfix(loss=f'{loss:.4f}', per_step=f'{per_step:.5f}')
            if board is not None:
                board.add_scalar('loss/kl', loss, epoch + 1)
                board.add_scalar('loss/kl_per_step', per_step, epoch + 1)
                board.add_scalar('learning_rate', optimizer.param_groups[0]['lr'], epoch + 1)
            stop = stopping_rule(cfg, history) or best.exhausted(cfg.patience)
            if (epoch + 1) % cfg.checkpoint_every == 0 or last or stop:
                save_checkpoint(ckpt, model, optimizer, epoch + 1, history, codec_arrays, cfg, meta)
                f.flush()
                if board is not None:
                    board.flush()
            if stop:
                log(f'{stop} (epoch {epoch + 1}, {seconds:.0f} s of training)')
                break
        if board is not None:
            board.close()
    return history


@dataclass
class BestSoFar:
    """The lowest validation RMS so far, its epoch, and how many checks came after it."""

    rms: float = math.inf
    epoch: int = 0
    checks_since: int = 0

    @classmethod
    def of(cls, history: list[dict]) -> 'BestSoFar':
        best = cls()
        for h in history:
            if 'validation_rms' in h:
                best.offer(h['validation_rms'], h['epoch'])
        return best

    def offer(self, rms: float, epoch: int) -> bool:
        """Note a check's RMS; True if it is the lowest so far."""
        if rms < self.rms:
            self.rms, self.epoch, self.checks_since = rms, epoch, 0
            return True
        self.checks_since += 1
        return False

    def exhausted(self, patience: int) -> str:
        if patience and self.checks_since >= patience:
            return (f'early stop: the validation RMS has not fallen below {self.rms:.4f} (epoch {self.epoch}) in '
                    f'{self.checks_since} checks')
        return ''


def stopping_rule(cfg: TrainConfig, history: list[dict], window: int = 100) -> str:
    """Why training should stop now ('' to go on): the paper's rule, or the relative one, if enabled."""
    losses = [h['loss'] for h in history[-2 * window - 1:]]   # all either rule looks at
    if cfg.paper_stop and len(losses) > window and losses[-window - 1] - losses[-1] < 1e-6:
        return f'paper stopping rule: the loss fell by less than 1e-6 over {window} epochs'
    if cfg.stop_relative > 0 and len(losses) >= 2 * window:
        before = sum(losses[-2 * window:-window]) / window
        last = sum(losses[-window:]) / window
        if before - last < cfg.stop_relative * before:
            return (f'converged: the mean loss of the last {window} epochs ({last:.4f}) is less than '
                    f'{cfg.stop_relative:.1%} below the {window} before ({before:.4f})')
    return ''


def step_major(targets: torch.Tensor) -> torch.Tensor:
    """(sequence, step, unit) targets stored step-major behind the same view, as train() keeps them.

    The training pass reads the targets one step at a time; a minibatch gathered from this
    storage (``minibatch``) has contiguous steps, which makes that pass faster.
    """
    return targets.transpose(0, 1).contiguous().transpose(0, 1)


def train_epoch(model: MTRNN, optimizer, targets: torch.Tensor, cfg: TrainConfig, epoch: int,
                entropy: torch.Tensor | None = None, inputs: torch.Tensor | None = None) -> float:
    """One pass over the sequences; returns the mean loss. ``entropy``: target_entropy(targets), cached;
    ``inputs``: the network's input in place of the targets (stored as they are; input noise)."""
    if inputs is not None and not isinstance(model, MTRNN):
        raise ValueError(f'input_noise and noun_dropout train the MTRNN only, not a {type(model).__name__}')
    n = targets.shape[0]
    batch = cfg.batch or n
    entropy = target_entropy(targets[:, 1:]) if entropy is None else entropy
    order = torch.randperm(n, generator=torch.Generator().manual_seed(cfg.seed * 100003 + epoch)) \
        if batch < n else torch.arange(n)
    if cfg.optimizer == 'adam':
        for group in optimizer.param_groups:
            group['lr'] = learning_rate(cfg, epoch)
    total = 0.0
    whole = batch >= n
    for start in range(0, n, batch):
        idx = order[start:start + batch]
        optimizer.zero_grad(set_to_none=True)
        if isinstance(model, MTRNN):                      # its pass reads the minibatch in place, loss only
            _, loss = model(targets, sequence_ids=idx, entropy=entropy if whole else entropy[idx],
                            rows=None if whole else idx.to(targets.device), predictions=False, inputs=inputs)
        else:
            part = targets if whole else minibatch(targets, idx)
            _, loss = model(part, sequence_ids=idx, entropy=entropy if whole else entropy[idx])
        loss.backward()
        if cfg.clip_norm:
            torch.nn.utils.clip_grad_norm_(model.parameters(), cfg.clip_norm)
        optimizer.step()
        total += loss.item() * len(idx)
    return total / n
