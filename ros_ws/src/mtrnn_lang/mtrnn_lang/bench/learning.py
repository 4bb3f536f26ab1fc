"""Benchmark figures of recording, the SOMs and the MTRNN (no ROS)."""
from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

from . import Figure


def record_figures(n_demos: int = 18, workers: int = 2) -> list[Figure]:
    """record.demos_per_minute: demonstrations recorded to bags per minute, as `mtrnn-lang record` runs.

    Two verbs of every kind of motion over three nouns and three locations, in
    ``workers`` simulator processes; the full 486 must record in 15 minutes.
    """
    import subprocess
    import sys

    with tempfile.TemporaryDirectory() as out:
        cmd = [sys.executable, '-m', 'mtrnn_lang.cli', 'record', '--out', out, '--workers', str(workers),
               '--verbs', 'slide left', 'lift', '--nouns', 'ball', 'cup', 'hammer', '--locations', '0', '2', '4']
        start = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        elapsed = time.perf_counter() - start
    rate = n_demos / elapsed * 60
    return [Figure('record.demos_per_minute', rate, 'demos/min', '>= 32.4',
                   f'{n_demos} demonstrations, {workers} workers, process start included; '
                   f'486 would take {486 / rate:.1f} min')]


def bench_dataset() -> Path:
    """The full 486-demonstration set for benchmarks: $MTRNN_LANG_DATA, data/demos, or recorded once into
    ~/.cache/mtrnn_lang/demos (about 3 minutes on 2 cores; resumed if interrupted)."""
    import subprocess
    import sys

    from ..demos.recording import finished
    for candidate in (os.environ.get('MTRNN_LANG_DATA'), 'data/demos'):
        if candidate and len(finished(Path(candidate))) >= 486:
            return Path(candidate)
    cache = Path(os.environ.get('XDG_CACHE_HOME', Path.home() / '.cache')) / 'mtrnn_lang' / 'demos'
    if len(finished(cache)) < 486:
        print(f'recording the 486 demonstrations for the benchmarks into {cache} ...', flush=True)
        subprocess.run([sys.executable, '-m', 'mtrnn_lang.cli', 'record', '--out', str(cache)], check=True)
    return cache


def som_figures() -> list[Figure]:
    """som.train_seconds, som.motor_decode_rms (held-out demonstrations, set 1), som.step_ms."""
    import numpy as np

    from som_codec.codec import Codec
    from som_codec.layout import MODALITIES

    from ..demos.dataset import load
    from ..demos.holdout import held_out

    ds = load(bench_dataset(), quiet=True)
    start = time.perf_counter()
    Codec.fit(ds.steps, log=None)
    train_s = time.perf_counter() - start
    train, test = ds.split(held_out('set1', ds.dictionary))
    codec = Codec.fit(train.steps, log=None)
    motor = test.steps.reshape(-1, 43)[:, MODALITIES['motor']].astype(np.float64)
    rms = codec.soms['motor'].decode_rms(motor)
    steps = test.steps.reshape(-1, 43)[:500].astype(np.float64)
    start = time.perf_counter()
    for step in steps:
        codec.decode(codec.encode(step))
    step_ms = (time.perf_counter() - start) / len(steps) * 1000
    sizes = ' + '.join(f'{s.config.rows}x{s.config.cols}' for s in codec.soms.values())
    return [Figure('som.train_seconds', train_s, 's', '<= 60', f'all three maps ({sizes}) on {len(ds)} sequences'),
            Figure('som.motor_decode_rms', rms, 'normalised', '<= 0.005',
                   f'decode(encode(x)) on {len(test)} held-out (set 1) sequences, maps trained without them'),
            Figure('som.step_ms', step_ms, 'ms', '<= 1', 'encode + decode of one 43-number step, 704 units')]


def mtrnn_figures(sequences: int = 486, steps: int = 100, repeats: int = 3) -> list[Figure]:
    """mtrnn.epoch_vs_matmul_floor and mtrnn.controller_step_ms, at the paper's network size.

    One training epoch as `mtrnn-lang train` runs it (forward and BPTT over
    ``sequences`` x ``steps`` in minibatches of TrainConfig.batch, Adam) against
    this machine's fp32 matmul floor for the same FLOPs: per minibatch and step
    the three (batch x N) @ (N x N) products (forward, and the input and weight
    gradients). Epoch and floor alternate in the same run, best of ``repeats`` each. The detail
    also gives the epoch with the fused kernel's fallback, the training pass as PyTorch ops.
    """
    import numpy as np
    import torch

    from ..learning import kernel
    from ..learning.mtrnn import MTRNN, MTRNNConfig, target_entropy
    from ..learning.training import TrainConfig, make_optimizer, step_major, train_epoch

    cfg = MTRNNConfig()
    model = MTRNN(cfg)
    gen = torch.Generator().manual_seed(0)
    targets = step_major(torch.softmax(torch.randn(sequences, steps, cfg.n_io, generator=gen), -1))   # as train()
    tcfg = TrainConfig()
    opt = make_optimizer(model, tcfg, steps - 1)
    entropy = target_entropy(targets[:, 1:])      # computed once per training run, as train() does
    train_epoch(model, opt, targets[:8], tcfg, 0)  # warm-up
    n = cfg.size
    batch = tcfg.batch or sequences
    sizes = [min(batch, sequences - start) for start in range(0, sequences, batch)]
    w = torch.randn(n, n)
    operands = {b: (torch.randn(b, n), torch.randn(b, n)) for b in set(sizes)}

    def floor_run():
        for b in sizes:
            a, g = operands[b]
            for _ in range(steps - 1):
                a @ w.T          # forward
                g @ w            # gradient to the inputs
                g.T @ a          # gradient to the weights
    # Epoch and floor alternate, so that a change in the machine's speed meets both alike; best of each.
    epochs, floors = [], []
    for _ in range(repeats):
        epochs.append(_timed(lambda: train_epoch(model, opt, targets, tcfg, 0, entropy)))
        floors.append(_timed(floor_run))
    epoch, floor = min(epochs), min(floors)
    fused = kernel.get() is not None
    if fused:
        with kernel.disabled():
            python_pass = min(_timed(lambda: train_epoch(model, opt, targets, tcfg, 0, entropy)) for _ in range(2))
    # Controller: one network step and a motor decode, as the node does every 50 ms.
    from som_codec.codec import Codec

    from ..control.controller import MTRNNController
    with tempfile.TemporaryDirectory() as tmp:
        codec = Codec.fit(np.random.default_rng(0).uniform(0.1, 0.9, (4, 50, 43)), log=None)
        from ..learning.checkpoint import save_checkpoint
        path = Path(tmp) / 'checkpoint.pt'
        save_checkpoint(path, model, opt, 0, [], codec.arrays(), tcfg, {})
        ctrl = MTRNNController(path)
        ctrl.start(np.full(43, 0.3))
        for _ in range(5):
            ctrl.step()
        t0 = time.perf_counter()
        for _ in range(50):
            ctrl.step()
        step_ms = (time.perf_counter() - t0) / 50 * 1000
    return [Figure('mtrnn.epoch_vs_matmul_floor', epoch / floor, 'x floor', '<= 1.5',
                   f'epoch {epoch:.2f} s vs matmul floor {floor:.2f} s; {sequences} x {steps} steps in '
                   f'batches of {batch}, IO {cfg.n_io} + Cf {cfg.n_fast} + Cs {cfg.n_slow}; '
                   + (f'fused kernel (its PyTorch-ops fallback: {python_pass:.2f} s)' if fused else
                      'the fused kernel did not build: PyTorch-ops pass')),
            Figure('mtrnn.controller_step_ms', step_ms, 'ms', '<= 1', 'network step + motor SOM decode')]


def _timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start
