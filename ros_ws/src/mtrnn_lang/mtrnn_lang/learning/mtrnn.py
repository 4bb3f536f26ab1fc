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
equation "energy"), here averaged over sequences.

Gradients by BPTT: training runs the hand-written pass of ``bptt.py`` (a fused
C++ kernel, or the same steps as PyTorch ops); ``forward(..., fused=False)`` is
the plain autograd version both are tested against. ``stepper()`` is the one
closed-loop step that generation and the robot's controller run (docs/model.md).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn

from .bptt import BPTT, Workspace, minibatch


@dataclass
class MTRNNConfig:
    """Network size and time constants (the paper's chosen setting is (tau_s, tau_f, Cs, Cf) = (70, 5, 50, 120))."""

    io_groups: tuple = (64, 64, 576)   # softmax group sizes (Codec.softmax_groups): language, vision, motor
    n_fast: int = 120                  # fast context units, Cf
    n_slow: int = 50                   # slow context units, Cs
    tau_io: float = 2.0                # IO time constant
    tau_fast: float = 5.0              # fast context time constant
    tau_slow: float = 70.0             # slow context time constant
    init_range: float = 0.025          # weights start uniform in +-init_range
    feedback_rate: float = 0.1         # r in training (0 in generation)
    command_every_step: bool = False   # the command (the first command_groups IO groups) is input at every step:
    #                                    its feedback rate is 1 in training and generation (the paper: first step only)
    command_groups: int = 1            # how many of the first IO groups code the command (2: a factorised code)
    per_sequence_init: int = 0         # > 0: this many learned initial states, one per training sequence
    seed: int = 0

    def __post_init__(self):
        if not 1 <= self.command_groups <= len(self.io_groups):
            raise ValueError(f'command_groups must be between 1 and the {len(self.io_groups)} IO groups, not '
                             f'{self.command_groups}')

    @property
    def n_io(self) -> int:
        return int(sum(self.io_groups))

    @property
    def size(self) -> int:
        return self.n_io + self.n_fast + self.n_slow

    def as_dict(self) -> dict:
        return config_dict(self)


def config_dict(cfg) -> dict:
    """A network config dataclass as a plain dict (what a checkpoint stores)."""
    d = asdict(cfg)
    d['io_groups'] = list(cfg.io_groups)
    return d


def group_bounds(sizes) -> list[tuple[int, int]]:
    """(start, end) of each SOM group in the IO layer."""
    bounds, start = [], 0
    for g in sizes:
        bounds.append((start, start + g))
        start += g
    return bounds


def log_softmax_groups(u_io: torch.Tensor, groups) -> torch.Tensor:
    """Log of the IO activities: softmax within each SOM group."""
    return torch.cat([torch.log_softmax(u_io[..., a:b], dim=-1) for a, b in groups], dim=-1)


class MTRNN(nn.Module):
    """forward(targets) returns predictions and the KL loss; generate(first) runs closed loop.

    Every network of this project (the baselines too) has the same closed-loop interface:
    ``initial_state(batch)``, ``stepper()`` (one step), ``context(state)`` and ``feedback_rates(r)``.
    """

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
        self.register_buffer('mask', mask, persistent=False)   # rebuilt from the config, not saved
        tau = torch.cat([torch.full((io,), cfg.tau_io), torch.full((f,), cfg.tau_fast),
                         torch.full((cfg.n_slow,), cfg.tau_slow)])
        self.register_buffer('inv_tau', 1.0 / tau, persistent=False)
        self.groups = group_bounds(cfg.io_groups)
        self.workspace = Workspace()   # the training pass's buffers, reused between minibatches
        self.precision = 'fp32'        # the training pass's products: 'fp32' or 'bf16' (precision.resolve)

    def load_state_dict(self, state_dict, strict: bool = True, assign: bool = False):
        # Checkpoints written before mask and inv_tau were derived from the config still hold them.
        state_dict = {k: v for k, v in state_dict.items() if k not in ('mask', 'inv_tau')}
        return super().load_state_dict(state_dict, strict=strict, assign=assign)

    # -- pieces ------------------------------------------------------------------------------------
    def log_softmax_groups(self, u_io: torch.Tensor) -> torch.Tensor:
        return log_softmax_groups(u_io, self.groups)

    def feedback_rates(self, r: float):
        """The feedback rate of each IO unit: ``r``, or with ``command_every_step`` 1 for the command's groups."""
        if not self.config.command_every_step:
            return r
        rates = torch.full((self.config.n_io,), float(r))
        rates[:self.groups[self.config.command_groups - 1][1]] = 1.0
        return rates

    def initial_state(self, batch: int) -> torch.Tensor:
        """The closed loop's start: the potentials u(0) of the shared initial state."""
        return self.initial_potentials(batch)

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

    def stepper(self):
        """One step of the network, its weights prepared once: ``predict(u, x_io) -> (u(t+1), log y(t+1))``.

        Generation, the autograd training pass and the robot's controller all run this step.
        """
        wt = self.weights()
        io = self.config.n_io

        def predict(u, x_io):
            u = self.step(u, x_io, wt)
            return u, self.log_softmax_groups(u[:, :io])
        return predict

    def context(self, u: torch.Tensor) -> torch.Tensor:
        """The context activities (Cf then Cs) of potentials ``u``."""
        return torch.sigmoid(u[:, self.config.n_io:])

    # -- training and generation -------------------------------------------------------------------
    def forward(self, targets: torch.Tensor, feedback_rate: float | None = None,
                sequence_ids: torch.Tensor | None = None, return_states: bool = False,
                entropy: torch.Tensor | None = None, fused: bool = True, rows: torch.Tensor | None = None,
                predictions: bool = True, inputs: torch.Tensor | None = None):
        """Predict steps 1..T-1 of ``targets`` (batch, T, io) from step 0 and the mixed feedback.

        Returns (log predictions (batch, T-1, io), loss); with ``return_states`` also
        the context activities (batch, T-1, Cf + Cs). ``entropy``: the targets'
        entropy per sequence, if already known (training computes it once). The fused
        path (default) differentiates the loss only, not the returned predictions.
        ``rows``: the minibatch is these sequences of ``targets`` (the fused kernel reads
        them where they are; no copy is made). ``predictions=False``: the fused pass returns None for
        the log predictions and does not write them (training wants the loss only). ``inputs`` (stored as
        ``targets``): the network's input where the target would be, x(0) and the feedback mix, with the
        loss still against ``targets`` (training's input noise); None: the targets.
        """
        r = self.feedback_rates(self.config.feedback_rate if feedback_rate is None else feedback_rate)
        if torch.is_tensor(r):
            r = r.to(targets)
        io = self.config.n_io
        if fused and not return_states:
            batch = targets.shape[0] if rows is None else len(rows)
            u = self.initial_potentials(batch, sequence_ids)
            if entropy is None:
                entropy = target_entropy((targets if rows is None else minibatch(targets, rows))[:, 1:])
            log_pred, cross = BPTT.apply(self.W, self.b, u[:, io:], targets, rows, self.mask, self.inv_tau, r,
                                         tuple(self.groups), self.workspace, self.precision, predictions, inputs)
            return log_pred, cross - entropy.mean()
        if rows is not None:
            targets = minibatch(targets, rows)
            inputs = None if inputs is None else minibatch(inputs, rows)
        u = self.initial_potentials(targets.shape[0], sequence_ids)
        return unroll(self, u, targets, r, return_states, entropy, inputs)

    def generate(self, first: torch.Tensor, steps: int, return_states: bool = False):
        """Closed loop (r = 0) from the first step only: (batch, steps, io) with step 0 = ``first``.

        With ``command_every_step`` the command's group of ``first`` is the input at every step.
        """
        return closed_loop(self, first, steps, return_states)


@torch.no_grad()
def closed_loop(model, first: torch.Tensor, steps: int, return_states: bool = False):
    """Generation by any network from the first step only (r = 0): (batch, steps, io), step 0 = ``first``.

    Each prediction is the next input; IO units whose feedback rate is 1 (the command's group
    with ``command_every_step``) take ``first`` instead. With ``return_states`` also the context
    activities (batch, steps - 1, units).
    """
    predict = model.stepper()
    state = model.initial_state(first.shape[0])
    rates = model.feedback_rates(0.0)
    rates = rates.to(first.dtype) if torch.is_tensor(rates) else None
    x_io, out, contexts = first, [first], []
    for _ in range(steps - 1):
        state, log_y = predict(state, x_io)
        y = log_y.exp()
        out.append(y)
        x_io = y if rates is None else torch.lerp(y, first, rates)
        if return_states:
            contexts.append(model.context(state))
    seq = torch.stack(out, dim=1)
    return (seq, torch.stack(contexts, dim=1)) if return_states else seq


@torch.no_grad()
def teacher_forced(model, codes: torch.Tensor) -> torch.Tensor:
    """Each step's prediction by any network (its ``stepper``: an MTRNN, a baseline, an ensemble) from the
    given codes (batch, T, io) as its input at every step (feedback rate 1): (batch, T - 1, io)."""
    log_pred, _ = unroll(model, model.initial_state(codes.shape[0]), codes, 1.0, False)
    return log_pred.exp()


def unroll(model, state, targets: torch.Tensor, r, return_states: bool, entropy=None, inputs=None):
    """The autograd training pass of any network (its ``stepper`` and ``context``) from the first
    target, the input mixing prediction and target by the feedback rate r. ``inputs``: what stands for
    the targets as input (x(0) and the mix; None = the targets), the loss staying against the targets."""
    predict = model.stepper()
    inputs = targets if inputs is None else inputs
    x_io = inputs[:, 0]
    logs, contexts = [], []
    for t in range(targets.shape[1] - 1):
        state, log_y = predict(state, x_io)                                    # prediction of step t+1
        logs.append(log_y)
        if return_states:
            contexts.append(model.context(state))
        x_io = torch.lerp(log_y.exp(), inputs[:, t + 1], r)                   # (1 - r) y + r y*
    log_pred = torch.stack(logs, dim=1)                                       # (batch, T-1, io)
    loss = kl_divergence(targets[:, 1:], log_pred, entropy)
    if return_states:
        return log_pred, loss, torch.stack(contexts, dim=1)
    return log_pred, loss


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
