"""The closed loop's drift as an error model, and training's input noise made of it.

A network acting on its own predictions is off the demonstration by an error that drifts slowly
rather than jitters (``smooth_error``). ``mtrnn-lang dataset sensitivity`` replays demonstrations
with it (``control.physics.Replay``) to ask how much of it each verb survives; training with
``input_noise`` sigma (TrainConfig) feeds the network its own predictions moved by it:

    x_io(t) = (1 - r) y(t) + r y*(t) + d(t),   x_io(0) = y*(0) + d(0),

where d(t) = code(motor(t) + e(t)) - code(motor(t)) is what an error e of RMS sigma on the torso and
arm joints does to the motor SOM's code, drawn anew each epoch, while the loss stays against the
demonstration. The network so learns to return to the demonstration from states off it, the idea of
noise injection in imitation learning (EIPL's SARNN adds noise to its inputs; DART injects it into
the demonstrator). The BPTT pass takes d as ``inputs`` = y* + d / r in place of y* (bptt.py).
"""
from __future__ import annotations

import numpy as np
import torch

from icub_sim_bridge.names import STEP_SECONDS
from som_codec import layout

MOTOR = layout.MODALITIES['motor']


def smooth_error(rng: np.random.Generator, shape: tuple[int, int, int], sigma: float) -> np.ndarray:
    """Errors (sequences, steps, joints) of RMS ``sigma`` over each sequence, per joint: an offset plus two
    sines of 0.1-0.5 Hz (periods of 2-10 s, against an action of 5 s), random in amplitude and phase."""
    sequences, steps, joints = shape
    t = np.arange(steps)[None, :, None] * STEP_SECONDS
    one = (sequences, 1, joints)
    error = rng.standard_normal(one) + sum(
        rng.standard_normal(one) * np.sin(2 * np.pi * rng.uniform(0.1, 0.5, one) * t + rng.uniform(0, 2 * np.pi, one))
        for _ in range(2))
    return error * (sigma / np.maximum(np.sqrt((error ** 2).mean(1, keepdims=True)), 1e-12))


class DriftedInputs:
    """Training's noisy inputs: ``inputs(epoch)`` is a tensor stored as ``targets`` are (the training
    loop's step-major copy) with d(t) / r added to the motor SOM's units (d(0) at step 0), for an error
    drawn from ``seed`` and the epoch alone, so that a resumed training draws what it would have.

    ``steps``: the training sequences (N, T, 43), normalised, that ``targets`` code; ``rates``: the
    feedback rate of each IO unit in training, > 0 on the motor units.
    """

    def __init__(self, codec, steps: np.ndarray, targets: torch.Tensor, sigma: float, rates, seed: int = 0):
        som = codec.soms['motor']
        self.units = codec.groups['motor']
        rate = rates[self.units] if torch.is_tensor(rates) else torch.full((som.units,), float(rates))
        if float(rate.min()) <= 0:
            raise ValueError('input_noise needs a feedback rate > 0 in training (it enters the input as r y*)')
        device = targets.device
        scale = torch.ones(targets.shape[1], som.units)
        scale[1:] = 1 / rate.float().cpu()
        self.scale = scale.to(device)
        self.sigma, self.seed, self.temperature = float(sigma), int(seed), float(som.temperature)
        self.weights = torch.from_numpy(som.weights).float().to(device)
        self.weights_sq = (self.weights ** 2).sum(-1)
        self.motor = torch.from_numpy(np.asarray(steps[..., MOTOR], dtype=np.float32)).to(device)
        self.clean = self._code(self.motor)
        self.targets = targets
        self.buffer = torch.empty_strided(targets.shape, targets.stride(), dtype=targets.dtype,
                                          device=device).copy_(targets)   # stored as the targets are

    def _code(self, x: torch.Tensor) -> torch.Tensor:
        """The motor SOM's code of ``x``: ``SOM.encode`` in float32 torch (35x faster than its float64 numpy
        over a training set); differences of two such codes are what enters the input."""
        d2 = (x * x).sum(-1, keepdim=True) - 2 * x @ self.weights.T + self.weights_sq
        return torch.softmax(-d2.clamp_min(0) / self.temperature, dim=-1)

    def __call__(self, epoch: int) -> torch.Tensor:
        rng = np.random.default_rng([self.seed, epoch])
        error = torch.from_numpy(smooth_error(rng, tuple(self.motor.shape), self.sigma).astype(np.float32))
        error = error.to(self.motor.device)
        d = self._code((self.motor + error).clamp_(0, 1)) - self.clean
        self.buffer[..., self.units] = self.targets[..., self.units] + d * self.scale
        return self.buffer
