"""The Multiple Timescale Recurrent Neural Network (paper section "The MTRNN Model").

Three layers: input-output (IO, the SOM groups, softmax per group), fast
context Cf and slow context Cs (sigmoid), each neuron a leaky integrator

    u(t+1) = (1 - 1/tau) u(t) + (1/tau) (W x(t) + b)

with tau per layer. Full connectivity within a layer and to the adjacent one:
IO<->IO, IO<->Cf, Cf<->Cf, Cf<->Cs, Cs<->Cs; no IO<->Cs (a mask on W). IO
potentials start at 0; context potentials at an initial state that is learned:
one shared state by default (a new verb-noun combination needs nothing learned
for it), or one per training sequence for analysis. The IO input mixes the
network's own prediction y with the target y* by the feedback rate r
(paper equation "feedback-rate"): x = (1 - r) y + r y*, r = 0.1 in training,
0 in generation. Loss: KL(y* || y) summed over time and IO units (paper
equation "energy"), here averaged over sequences; gradients by BPTT (autograd).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn


@dataclass
class MTRNNConfig:
    """Network size and time constants (the paper's chosen setting is (tau_s, tau_f, Cs, Cf) = (70, 5, 50, 120))."""

    io_groups: tuple = (64, 64, 576)   # SOM group sizes: language, vision, motor (softmax per group)
    n_fast: int = 120                  # fast context units, Cf
    n_slow: int = 50                   # slow context units, Cs
    tau_io: float = 2.0                # IO time constant
    tau_fast: float = 5.0              # fast context time constant
    tau_slow: float = 70.0             # slow context time constant
    init_range: float = 0.025          # weights start uniform in +-init_range
    feedback_rate: float = 0.1         # r in training (0 in generation)
    per_sequence_init: int = 0         # > 0: this many learned initial states, one per training sequence
    seed: int = 0

    @property
    def n_io(self) -> int:
        return int(sum(self.io_groups))

    @property
    def size(self) -> int:
        return self.n_io + self.n_fast + self.n_slow

    def as_dict(self) -> dict:
        d = asdict(self)
        d['io_groups'] = list(self.io_groups)
        return d


class MTRNN(nn.Module):
    """forward(targets) returns predictions and the KL loss; generate(first) runs closed loop."""

    def __init__(self, config: MTRNNConfig):
        super().__init__()
        self.config = cfg = config
        gen = torch.Generator().manual_seed(cfg.seed)
        n, io, f = cfg.size, cfg.n_io, cfg.n_fast
        r = cfg.init_range
        self.W = nn.Parameter((torch.rand(n, n, generator=gen) * 2 - 1) * r)   # W[i, j]: from j to i
        self.b = nn.Parameter((torch.rand(n, generator=gen) * 2 - 1) * r)
        states = max(cfg.per_sequence_init, 1)
        self.c0 = nn.Parameter((torch.rand(states, n - io, generator=gen) * 2 - 1) * r)  # context potentials
        mask = torch.ones(n, n)
        mask[:io, io + f:] = 0   # no Cs -> IO
        mask[io + f:, :io] = 0   # no IO -> Cs
        self.register_buffer('mask', mask)
        tau = torch.cat([torch.full((io,), cfg.tau_io), torch.full((f,), cfg.tau_fast),
                         torch.full((cfg.n_slow,), cfg.tau_slow)])
        self.register_buffer('inv_tau', 1.0 / tau)
        bounds, start = [], 0
        for g in cfg.io_groups:
            bounds.append((start, start + g))
            start += g
        self.groups = bounds

    # -- pieces ------------------------------------------------------------------------------------
    def log_softmax_groups(self, u_io: torch.Tensor) -> torch.Tensor:
        """Log of the IO activities: softmax within each SOM group."""
        return torch.cat([torch.log_softmax(u_io[..., a:b], dim=-1) for a, b in self.groups], dim=-1)

    def initial_potentials(self, batch: int, sequence_ids: torch.Tensor | None = None) -> torch.Tensor:
        """u(0): IO at 0, context at its (shared or per-sequence) learned initial state."""
        io = self.config.n_io
        if sequence_ids is not None and self.c0.shape[0] > 1:
            ctx = self.c0[sequence_ids]
        else:
            ctx = self.c0[:1].expand(batch, -1)
        return torch.cat([ctx.new_zeros(batch, io), ctx], dim=-1)

    def weights(self) -> torch.Tensor:
        """W with the IO<->Cs connections removed, transposed for x @ W.T (built once per sequence)."""
        return (self.W * self.mask).T

    def step(self, u: torch.Tensor, x_io: torch.Tensor, wt: torch.Tensor | None = None) -> torch.Tensor:
        """One leaky-integrator update: u(t+1) from u(t) and the IO input x_io(t)."""
        io = self.config.n_io
        x = torch.cat([x_io, torch.sigmoid(u[:, io:])], dim=-1)                 # (batch, units)
        wt = self.weights() if wt is None else wt
        return torch.lerp(u, torch.addmm(self.b, x, wt), self.inv_tau)        # u + (Wx + b - u) / tau

    # -- training and generation -------------------------------------------------------------------
    def forward(self, targets: torch.Tensor, feedback_rate: float | None = None,
                sequence_ids: torch.Tensor | None = None, return_states: bool = False,
                target_entropy: torch.Tensor | None = None):
        """Predict steps 1..T-1 of ``targets`` (batch, T, io) from step 0 and the mixed feedback.

        Returns (log predictions (batch, T-1, io), loss); with ``return_states`` also
        the context activities (batch, T-1, Cf + Cs). ``target_entropy``: the targets'
        entropy per sequence, if already known (training computes it once).
        """
        r = self.config.feedback_rate if feedback_rate is None else feedback_rate
        batch, steps, _ = targets.shape
        io = self.config.n_io
        u = self.initial_potentials(batch, sequence_ids)
        x_io = targets[:, 0]
        wt = self.weights()
        logs, contexts = [], []
        for t in range(steps - 1):
            u = self.step(u, x_io, wt)
            log_y = self.log_softmax_groups(u[:, :io])                            # prediction of step t+1
            logs.append(log_y)
            if return_states:
                contexts.append(torch.sigmoid(u[:, io:]))
            x_io = torch.lerp(log_y.exp(), targets[:, t + 1], r)                 # (1 - r) y + r y*
        log_pred = torch.stack(logs, dim=1)                                       # (batch, T-1, io)
        loss = kl_divergence(targets[:, 1:], log_pred, target_entropy)
        if return_states:
            return log_pred, loss, torch.stack(contexts, dim=1)
        return log_pred, loss

    @torch.no_grad()
    def generate(self, first: torch.Tensor, steps: int, return_states: bool = False):
        """Closed loop (r = 0) from the first step only: (batch, steps, io) with step 0 = ``first``."""
        batch = first.shape[0]
        io = self.config.n_io
        u = self.initial_potentials(batch)
        x_io = first
        wt = self.weights()
        out, contexts = [first], []
        for _ in range(steps - 1):
            u = self.step(u, x_io, wt)
            x_io = self.log_softmax_groups(u[:, :io]).exp()
            out.append(x_io)
            contexts.append(torch.sigmoid(u[:, io:]))
        seq = torch.stack(out, dim=1)
        return (seq, torch.stack(contexts, dim=1)) if return_states else seq


def kl_divergence(target: torch.Tensor, log_pred: torch.Tensor, entropy: torch.Tensor | None = None) -> torch.Tensor:
    """KL(target || pred) summed over time and IO units, averaged over sequences.

    KL = sum t log t - sum t log pred; the first term (minus the targets' entropy,
    per sequence) does not depend on the network and may be passed in.
    """
    if entropy is None:
        entropy = target_entropy(target)
    return ((target * log_pred).sum(dim=(-1, -2)).neg() - entropy).mean()


def target_entropy(target: torch.Tensor) -> torch.Tensor:
    """-sum t log t over time and units, per sequence."""
    return -(target * target.clamp_min(1e-12).log()).sum(dim=(-1, -2))
