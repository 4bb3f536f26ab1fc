"""Benchmark figures of recording, the SOMs and the MTRNN (no ROS)."""
from __future__ import annotations

import dataclasses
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
    from .. import cache_dir
    cache = cache_dir() / 'demos'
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
    sizes = ' + '.join(s.shape for s in codec.soms.values())
    return [Figure('som.train_seconds', train_s, 's', '<= 60', f'all three maps ({sizes}) on {len(ds)} sequences'),
            Figure('som.motor_decode_rms', rms, 'normalised', '<= 0.005',
                   f'decode(encode(x)) on {len(test)} held-out (set 1) sequences, maps trained without them'),
            Figure('som.step_ms', step_ms, 'ms', '<= 1', 'encode + decode of one 43-number step, 704 units')]


def mtrnn_figures(steps: int = 100, repeats: int = 3, gap_epochs: int = 40) -> list[Figure]:
    """The training pass at the paper's network size on the 486 recorded demonstrations' SOM codes.

    - mtrnn.epoch_seconds: one epoch as `mtrnn-lang train` runs it (TrainConfig's batch, Adam) in the
      default precision (precision.resolve('auto'): bf16 where the CPU has bfloat16 units);
    - mtrnn.speedup_vs_fp32: the same epoch in fp32 over the default one;
    - mtrnn.speedup_ceiling: the fp32 pass's floor over the default one's, the most the speedup could be;
    - mtrnn.epoch_vs_matmul_floor: the default epoch against the floor, the pass's own products at its
      precision and as it runs them (in bf16 on weights reordered once per minibatch): per minibatch the
      T-1 forward products (batch x N) @ (N x N), the T-2 products of the adjoint, and the one
      weight-gradient product (N x batch(T-1)) @ (batch(T-1) x N);
    - mtrnn.precision_loss_gap: the loss after ``gap_epochs`` epochs from one initialisation, bf16 against fp32
      (relative), on the same sequences;
    - mtrnn.controller_step_ms: one closed-loop network step and a motor decode, as the node runs it.

    Default epoch, fp32 epoch and floor alternate in the same run, best of ``repeats`` each, so a change
    in the machine's speed meets all alike. The detail gives the fused kernel's PyTorch-ops fallback too.
    """
    import numpy as np
    import torch

    from som_codec.codec import Codec

    from ..demos.dataset import load
    from ..learning import kernel
    from ..learning import precision as arithmetic
    from ..learning.mtrnn import MTRNN, MTRNNConfig, target_entropy
    from ..learning.training import TrainConfig, make_optimizer, step_major, train_epoch

    ds = load(bench_dataset(), quiet=True)
    codec = Codec.fit(ds.steps, log=None)
    targets = step_major(torch.from_numpy(codec.encode(ds.steps[:, :steps]).astype(np.float32)))   # as train()
    sequences = targets.shape[0]
    cfg = MTRNNConfig(io_groups=tuple(som.units for som in codec.soms.values()))
    tcfg = TrainConfig()
    default = arithmetic.resolve(tcfg.precision)
    entropy = target_entropy(targets[:, 1:])      # computed once per training run, as train() does
    n = cfg.size
    batch = tcfg.batch or sequences
    sizes = [min(batch, sequences - start) for start in range(0, sequences, batch)]
    def floor_in(precision):
        """The pass's own products at ``precision``, as it runs them: in bf16 on weights reordered once per
        minibatch for oneDNN (bptt_kernel.cpp), in fp32 through at::mm."""
        dtype = torch.bfloat16 if precision == 'bf16' else torch.float32
        w = torch.randn(n, n).to(dtype)
        operands = {b: (torch.randn(b, n).to(dtype), torch.randn(b, n).to(dtype),
                        torch.randn(b * (steps - 1), n).to(dtype), torch.randn(b * (steps - 1), n).to(dtype))
                    for b in set(sizes)}
        packs = dtype == torch.bfloat16 and hasattr(torch.ops.mkldnn, '_reorder_linear_weight')

        def product(b):
            if not packs:
                return lambda x: x @ w
            packed = torch.ops.mkldnn._reorder_linear_weight(w.T.contiguous(), b)
            return lambda x: torch.ops.mkldnn._linear_pointwise(x, packed, None, 'none', [], '')

        def run():
            for b in sizes:
                x, g, xs, gs = operands[b]
                forward, adjoint = product(b), product(b)
                for _ in range(steps - 1):
                    forward(x)       # forward: W x(t)
                for _ in range(steps - 2):
                    adjoint(g)       # the adjoint: g(t+1) W
                gs.T @ xs            # the weight gradient, over all steps at once
        return run

    def fresh(precision, train_cfg=tcfg):
        """A network at its initialisation (MTRNNConfig.seed: the same each time) and its optimiser."""
        model = MTRNN(cfg)
        model.precision = precision
        return model, make_optimizer(model, train_cfg, steps - 1)

    def epoch_in(precision, train_cfg=tcfg):
        model, opt = fresh(precision, train_cfg)
        train_epoch(model, opt, targets, train_cfg, 0, entropy)   # warm-up: buffers, kernel, oneDNN
        return lambda: train_epoch(model, opt, targets, train_cfg, 0, entropy)
    full = dataclasses.replace(tcfg, batch=0)     # the paper's full batch: bf16 gains more on larger products
    runs = {'epoch': epoch_in(default), 'fp32': epoch_in('fp32'), 'floor': floor_in(default),
            'fp32_floor': floor_in('fp32'), 'full': epoch_in(default, full), 'full_fp32': epoch_in('fp32', full)}
    times = {name: [] for name in runs}
    for _ in range(repeats):                      # alternated, best of each
        for name, run in runs.items():
            times[name].append(_timed(run))
    epoch, fp32_epoch, floor, fp32_floor, full_epoch, full_fp32_epoch = (min(times[name]) for name in runs)
    fused = kernel.get() is not None
    if fused:
        with kernel.disabled():
            run_python = epoch_in('fp32')
            python_pass = min(_timed(run_python) for _ in range(2))
    losses = {}
    try:
        mixed = arithmetic.resolve('bf16') == 'bf16'
    except ValueError:                            # no bf16 pass here
        mixed = False
    for precision in ('fp32', 'bf16') if mixed else ('fp32',):
        model, opt = fresh(precision)
        torch.manual_seed(tcfg.seed)
        for e in range(gap_epochs):
            loss = train_epoch(model, opt, targets, tcfg, e, entropy)
        losses[precision] = loss
    gap = abs(losses.get('bf16', losses['fp32']) - losses['fp32']) / losses['fp32']
    step_ms = _controller_step_ms(MTRNN(MTRNNConfig()), tcfg)
    shape = (f'{sequences} x {steps} steps in batches of {batch}, IO {cfg.n_io} + Cf {cfg.n_fast} + '
             f'Cs {cfg.n_slow}')
    return [Figure('mtrnn.epoch_seconds', epoch, 's', '<= 0.5',
                   f'{default} epoch, {shape}; fp32 {fp32_epoch:.3f} s'
                   + (f'; the PyTorch-ops fallback (fp32) {python_pass:.2f} s' if fused else
                      '; the fused kernel did not build: PyTorch-ops pass')),
            Figure('mtrnn.speedup_vs_fp32', fp32_epoch / epoch, 'x', '>= 4',
                   f'fp32 epoch {fp32_epoch:.3f} s / {default} epoch {epoch:.3f} s, side by side'),
            Figure('mtrnn.speedup_ceiling', fp32_floor / floor, 'x', '',
                   f'the most {default} can gain over fp32 here: fp32 products {fp32_floor:.3f} s / {default} '
                   f'products {floor:.3f} s, each pass at its floor'),
            Figure('mtrnn.speedup_vs_fp32_full_batch', full_fp32_epoch / full_epoch, 'x', '',
                   f'the same at batch 0 (all {sequences} sequences in one): fp32 {full_fp32_epoch:.3f} s / '
                   f'{default} {full_epoch:.3f} s'),
            Figure('mtrnn.epoch_vs_matmul_floor', epoch / floor, 'x floor', '<= 1.3',
                   f'{default} epoch {epoch:.3f} s vs its own products in {default} {floor:.3f} s'),
            Figure('mtrnn.precision_loss_gap', gap, 'relative', '<= 0.03',
                   f'loss after {gap_epochs} epochs from one initialisation: '
                   f'bf16 {losses.get("bf16", float("nan")):.3f}, fp32 {losses["fp32"]:.3f}'
                   + ('' if mixed else ' (no bf16 pass here to compare)')),
            Figure('mtrnn.controller_step_ms', step_ms, 'ms', '<= 1', 'network step + motor SOM decode')]


def _controller_step_ms(model, tcfg) -> float:
    """One network step and a motor decode, as the controller node does every 50 ms (ms, best of 5 x 20 steps)."""
    import numpy as np

    from som_codec.codec import Codec

    from ..control.controller import MTRNNController
    from ..learning.checkpoint import save_checkpoint
    from ..learning.training import make_optimizer
    with tempfile.TemporaryDirectory() as tmp:
        codec = Codec.fit(np.random.default_rng(0).uniform(0.1, 0.9, (4, 50, 43)), log=None)
        path = Path(tmp) / 'checkpoint.pt'
        save_checkpoint(path, model, make_optimizer(model, tcfg, 99), 0, [], codec.arrays(), tcfg, {})
        ctrl = MTRNNController(path)
        ctrl.start(np.full(43, 0.3))
        for _ in range(5):
            ctrl.step()
        best = float('inf')
        for _ in range(5):       # best of 5 runs of 20 steps, as the epochs are timed: best of their repeats
            t0 = time.perf_counter()
            for _ in range(20):
                ctrl.step()
            best = min(best, (time.perf_counter() - t0) / 20 * 1000)
        return best


def _timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start
