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

Gradients by BPTT. Training uses a hand-written backward pass (``BPTT``) that
keeps every step's inputs and predictions, forms the weight gradient as one
large matmul over all steps, and reuses its buffers from one minibatch to the
next (``Workspace``). Each step is one matmul and one pass over the rows for
all of the step's element-wise work, in a C++ kernel compiled for the machine
(``kernel.py``, ``bptt_kernel.cpp``); where it cannot be built, the same steps
run as PyTorch ops. ``forward(..., fused=False)`` is the plain autograd version
both are tested against.
"""
from __future__ import annotations

import weakref
from dataclasses import asdict, dataclass

import torch
from torch import nn

from . import kernel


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
    command_every_step: bool = False   # the command (the first IO group, language) is input at every step:
    #                                    its feedback rate is 1 in training and generation (the paper: first step only)
    per_sequence_init: int = 0         # > 0: this many learned initial states, one per training sequence
    seed: int = 0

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
        self.register_buffer('mask', mask, persistent=False)   # rebuilt from the config, not saved
        tau = torch.cat([torch.full((io,), cfg.tau_io), torch.full((f,), cfg.tau_fast),
                         torch.full((cfg.n_slow,), cfg.tau_slow)])
        self.register_buffer('inv_tau', 1.0 / tau, persistent=False)
        self.groups = group_bounds(cfg.io_groups)
        self.workspace = Workspace()   # the training pass's buffers, reused between minibatches

    def load_state_dict(self, state_dict, strict: bool = True, assign: bool = False):
        # Checkpoints written before mask and inv_tau were derived from the config still hold them.
        state_dict = {k: v for k, v in state_dict.items() if k not in ('mask', 'inv_tau')}
        return super().load_state_dict(state_dict, strict=strict, assign=assign)

    # -- pieces ------------------------------------------------------------------------------------
    def log_softmax_groups(self, u_io: torch.Tensor) -> torch.Tensor:
        return log_softmax_groups(u_io, self.groups)

    def feedback_rates(self, r: float):
        """The feedback rate of each IO unit: ``r``, or with ``command_every_step`` 1 for the command's group."""
        if not self.config.command_every_step:
            return r
        rates = torch.full((self.config.n_io,), float(r))
        a, z = self.groups[0]
        rates[a:z] = 1.0
        return rates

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
                entropy: torch.Tensor | None = None, fused: bool = True):
        """Predict steps 1..T-1 of ``targets`` (batch, T, io) from step 0 and the mixed feedback.

        Returns (log predictions (batch, T-1, io), loss); with ``return_states`` also
        the context activities (batch, T-1, Cf + Cs). ``entropy``: the targets'
        entropy per sequence, if already known (training computes it once). The fused
        path (default) differentiates the loss only, not the returned predictions.
        """
        r = self.feedback_rates(self.config.feedback_rate if feedback_rate is None else feedback_rate)
        if torch.is_tensor(r):
            r = r.to(targets)
        io = self.config.n_io
        u = self.initial_potentials(targets.shape[0], sequence_ids)
        if fused and not return_states:
            entropy = target_entropy(targets[:, 1:]) if entropy is None else entropy
            log_pred, cross = BPTT.apply(self.W, self.b, u[:, io:], targets, self.mask, self.inv_tau, r,
                                         tuple(self.groups), self.workspace)
            return log_pred, cross - entropy.mean()
        wt = self.weights()

        def predict(u, x_io):
            u = self.step(u, x_io, wt)
            return u, self.log_softmax_groups(u[:, :io]), torch.sigmoid(u[:, io:])
        return unroll(predict, u, targets, r, return_states, entropy)

    @torch.no_grad()
    def generate(self, first: torch.Tensor, steps: int, return_states: bool = False):
        """Closed loop (r = 0) from the first step only: (batch, steps, io) with step 0 = ``first``.

        With ``command_every_step`` the command's group of ``first`` is the input at every step.
        """
        batch = first.shape[0]
        io = self.config.n_io
        u = self.initial_potentials(batch)
        x_io = first
        wt = self.weights()
        rates = self.feedback_rates(0.0)
        rates = rates.to(first.dtype) if torch.is_tensor(rates) else None
        out, contexts = [first], []
        for _ in range(steps - 1):
            u = self.step(u, x_io, wt)
            y = self.log_softmax_groups(u[:, :io]).exp()
            out.append(y)
            x_io = y if rates is None else torch.lerp(y, first, rates)
            contexts.append(torch.sigmoid(u[:, io:]))
        seq = torch.stack(out, dim=1)
        return (seq, torch.stack(contexts, dim=1)) if return_states else seq


class Workspace:
    """Buffers the training pass reuses from one minibatch to the next.

    A (steps x batch x units) float32 buffer is many megabytes; allocated fresh
    for every minibatch, it costs its page faults each time. A pass leases the
    buffers in forward and gives them back at the end of backward; a pass that
    starts while they are leased (a second forward before the first one's
    backward) gets fresh ones, as does a pass under ``torch.inference_mode``.
    Reuse cannot go unnoticed: autograd refuses a backward whose saved inputs
    and outputs (X, Y) were written since (their version counter changed); the
    other buffers are scratch that backward writes before it reads them. One
    set is kept per shape (an epoch's last minibatch is usually smaller).
    """

    def __init__(self):
        self._buffers: dict = {}
        self._lease = None

    def take(self, like: torch.Tensor, **shapes) -> tuple[dict, object]:
        """Buffers of the given shapes, dtype and device of ``like``; and the lease (None for fresh buffers)."""
        lease = self._lease() if self._lease is not None else None
        if (lease is not None and lease.held) or torch.is_inference_mode_enabled():
            return {k: like.new_empty(s) for k, s in shapes.items()}, None
        out = {}
        for k, s in shapes.items():
            key = (k, tuple(s), like.dtype, like.device)
            if key not in self._buffers:
                self._buffers[key] = like.new_empty(s)
            out[k] = self._buffers[key]
        lease = _Lease()
        self._lease = weakref.ref(lease)
        return out, lease

    def clear(self) -> None:
        """Drop the buffers (training ends with this; at full batch they are most of a gigabyte)."""
        self._buffers.clear()

    def __reduce__(self):
        return Workspace, ()      # scratch: a copied or pickled network starts with no buffers


class _Lease:
    held = True


class BPTT(torch.autograd.Function):
    """The training pass with a hand-written backward: returns (log predictions, cross-entropy).

    Its steps run in the fused kernel (``kernel.get()``) or, without it, as the PyTorch ops of
    ``_forward_steps`` and ``_backward_steps``.

    Forward, for t = 0..T-2, with x(t) = [x_io(t), sigmoid(u_ctx(t))] and k = 1/tau:
        u(t+1) = (1 - k) u(t) + k (W x(t) + b),   y(t+1) = softmax_groups(u_io(t+1)),
        x_io(t+1) = (1 - r) y(t+1) + r y*(t+1),   x_io(0) = y*(0)   (r a number, or one per IO unit).
    The cross-entropy -sum y* log y (summed over time and units, averaged over the
    batch) is the KL loss up to the targets' entropy. Backward runs the adjoint
    g(t) = dL/du(t) from t = T-1 down to 0:
        g(t) = (1 - k) g(t+1) + [softmax'(y(t)) ((1 - r) dx_io(t)) + dloss/du_io(t),  sigmoid'(u_ctx(t)) dx_ctx(t)]
    with dx(t) = (k g(t+1)) W, one matmul per step against W scaled once by k (rows)
    and 1 - r (IO columns). Then dW = mask * k * sum_t g(t+1)^T x(t), one matmul
    over all steps. Only the loss is differentiated.
    """

    @staticmethod
    def forward(ctx, W, b, context0, targets, mask, inv_tau, r, groups, workspace):
        batch, steps, io = targets.shape
        n = W.shape[0]
        wm = W * mask                                    # the masked weights, kept for backward
        wt = wm.T
        fused = kernel.get() if _kernel_takes(targets) else None
        shapes = dict(X=(steps - 1, batch, n), Y=(steps - 1, batch, io), G=(steps - 1, batch, n))
        if fused is None:                                # the Python pass's scratch
            shapes.update(U=(steps, batch, n), pre=(batch, n), P=(steps - 1, batch, io), S=(steps - 1, batch, n - io))
        buf, lease = workspace.take(targets, **shapes)
        X, Y = buf['X'], buf['Y']                        # inputs x(0..T-2), y(1..T-1)
        LP = targets.new_empty(steps - 1, batch, io)     # log y(1..T-1) (the caller's)
        bounds = None
        if fused is not None:
            bounds = _bounds(groups)                     # the SOM groups, as the kernel reads them (backward too)
            rates = r.expand(io).contiguous() if torch.is_tensor(r) else targets.new_full((io,), float(r))
            cross_rows = fused.forward(wt, b, context0, targets, inv_tau, rates, bounds, X, Y, LP, ROWS_PER_TASK)
            for written in (X, Y):                       # through raw pointers: autograd's version check must see it
                torch.autograd.graph.increment_version(written)
            cross = (-cross_rows.sum() / batch).to(targets.dtype)
        else:
            cross = _forward_steps(wt, b, context0, targets, inv_tau, r, groups, buf, LP)
        log_pred = LP.transpose(0, 1)
        ctx.save_for_backward(wm, mask, inv_tau, targets, X, Y)
        ctx.r, ctx.groups, ctx.lease, ctx.bufs, ctx.fused, ctx.bounds = r, groups, lease, buf, fused, bounds
        ctx.mark_non_differentiable(log_pred)
        ctx.set_materialize_grads(False)                 # no zeros filled in for log_pred's gradient
        return log_pred, cross

    @staticmethod
    def backward(ctx, _grad_log_pred, grad_cross):
        if grad_cross is None:                           # only log_pred was differentiated (gradcheck does)
            if ctx.lease is not None:
                ctx.lease.held = False
            return (None,) * 9
        wm, mask, inv_tau, targets, X, Y = ctx.saved_tensors
        r, groups, lease = ctx.r, ctx.groups, ctx.lease
        batch, io = Y.shape[1], Y.shape[2]
        n = wm.shape[0]
        keep = 1 - inv_tau
        scale = wm.new_ones(n)
        scale[:io] = 1 - r                               # x_io = (1 - r) y + r y*
        wk = wm * inv_tau[:, None] * scale               # dx(t) = g(t+1) @ wk
        G = ctx.bufs['G']                                # G[t] = g(t+1) = dL/du(t+1)
        c = grad_cross / batch
        if ctx.fused is not None:
            ctx.fused.backward(wk, keep, targets, X, Y, ctx.bounds, float(c), G, ROWS_PER_TASK)
        else:
            _backward_steps(wk, keep, targets, X, Y, groups, c, ctx.bufs)
        g1 = G[0]                                        # g(1); g(0) counts only for the initial context state
        x0 = X[0, :, io:]
        grad_c0 = g1[:, io:] * keep[io:] + (g1 @ wk[:, io:]) * torch.mul(x0, 1 - x0)
        flat_g = G.reshape(-1, n)
        grad_w = (flat_g.T @ X.reshape(-1, n)) * (mask * inv_tau[:, None])
        grad_b = flat_g.sum(0) * inv_tau
        if lease is not None:
            lease.held = False
        return grad_w, grad_b, grad_c0, None, None, None, None, None, None


def _kernel_takes(targets: torch.Tensor) -> bool:
    """The fused kernel runs float32 and float64 targets on the CPU whose units are contiguous."""
    return (targets.device.type == 'cpu' and targets.dtype in (torch.float32, torch.float64)
            and targets.stride(-1) == 1)


def _bounds(groups) -> torch.Tensor:
    return torch.tensor(groups, dtype=torch.int64).reshape(-1, 2)


ROWS_PER_TASK = 8   # the fused kernel splits a step's element-wise pass over threads, at least this many rows each


def _forward_steps(wt, b, context0, targets, inv_tau, r, groups, buf, LP) -> torch.Tensor:
    """BPTT's forward steps as PyTorch ops (where the fused kernel is not built): fills X, Y and LP;
    returns the cross-entropy."""
    batch, steps, io = targets.shape
    U, X, Y, pre = buf['U'], buf['X'], buf['Y'], buf['pre']    # potentials u(0..T-1), inputs x(0..T-2), y(1..T-1)
    U[0, :, :io] = 0
    U[0, :, io:] = context0
    X[0, :, :io] = targets[:, 0]
    runs = _equal_runs(groups)
    # Every step's views made once (slicing in the loop costs as much as a small kernel).
    u_all, u_ctx, y_all, target_t = U.unbind(0), U[..., io:].unbind(0), Y.unbind(0), targets.unbind(1)
    x_all, x_ctx, x_io = X.unbind(0), X[..., io:].unbind(0), X[..., :io].unbind(0)
    u_runs = [_grouped(U[1:], *run).unbind(0) for run in runs]
    y_runs = [_grouped(Y, *run).unbind(0) for run in runs]
    for t in range(steps - 1):
        torch.sigmoid(u_ctx[t], out=x_ctx[t])
        torch.addmm(b, x_all[t], wt, out=pre)        # W x(t) + b
        torch.lerp(u_all[t], pre, inv_tau, out=u_all[t + 1])
        for u_run, y_run in zip(u_runs, y_runs):     # y(t+1): softmax groups of one size in one call
            torch.softmax(u_run[t], -1, out=y_run[t])
        if t + 1 < steps - 1:
            torch.lerp(y_all[t], target_t[t + 1], r, out=x_io[t + 1])
    for run in runs:                                 # log y(1..T-1), for all steps at once
        torch.log_softmax(_grouped(U[1:], *run), -1, out=_grouped(LP, *run))
    target = targets[:, 1:].transpose(0, 1)            # y*(1..T-1), as a view (step, batch, unit)
    # Multiplied, then summed pairwise: one float32 dot product over millions of terms is off by 1e-5 or more.
    return -torch.mul(target, LP, out=buf['P']).sum() / batch


def _backward_steps(wk, keep, targets, X, Y, groups, c, buf) -> None:
    """BPTT's backward steps as PyTorch ops (where the fused kernel is not built): fills G."""
    steps, batch, io = Y.shape[0] + 1, Y.shape[1], Y.shape[2]
    n = wk.shape[0]
    G, S, P = buf['G'], buf['S'], buf['P']
    # G[t] = g(t+1). Its IO part starts as d(cross)/du_io = (y * group sum of y* - y*) / batch,
    # for all steps at once; its context part starts at 0.
    target = targets[:, 1:].transpose(0, 1)
    for a, z in groups:
        torch.mul(Y[..., a:z], target[..., a:z].sum(-1, keepdim=True).mul_(c), out=G[..., a:z])
    G[..., :io].addcmul_(target, -c)
    G[..., io:] = 0
    torch.mul(X[..., io:], 1 - X[..., io:], out=S)   # sigmoid'(u_ctx(t)), t = 0..T-2
    runs = _equal_runs(groups)
    dx = X.new_empty(batch, n)
    dx_io, dx_ctx, p = dx[:, :io], dx[:, io:], P[0]
    p_runs = [_grouped(p, *run) for run in runs]
    sums = [Y.new_empty(batch, (z - a) // size, 1) for a, z, size in runs]
    g_all, g_io, g_ctx = G.unbind(0), G[..., :io].unbind(0), G[..., io:].unbind(0)
    s_all, y_all = S.unbind(0), Y.unbind(0)
    y_runs = [_grouped(Y, *run).unbind(0) for run in runs]
    for t in range(steps - 2, 0, -1):                # g(t) = G[t - 1] from g(t + 1) = G[t]
        torch.mm(g_all[t], wk, out=dx)
        g_all[t - 1].addcmul_(g_all[t], keep)
        g_ctx[t - 1].addcmul_(dx_ctx, s_all[t])
        torch.mul(dx_io, y_all[t - 1], out=p)        # softmax backward through y(t) = Y[t - 1]
        for p_run, y_run, total in zip(p_runs, y_runs, sums):
            torch.sum(p_run, -1, keepdim=True, out=total)
            p_run.addcmul_(y_run[t - 1], total, value=-1)
        g_io[t - 1].add_(p)


def unroll(predict, state, targets: torch.Tensor, r, return_states: bool, entropy=None):
    """The autograd training pass of any network: ``predict(state, x_io) -> (state, log y, context)``
    from the first target, the input mixing prediction and target by the feedback rate r."""
    x_io = targets[:, 0]
    logs, contexts = [], []
    for t in range(targets.shape[1] - 1):
        state, log_y, context = predict(state, x_io)                           # prediction of step t+1
        logs.append(log_y)
        if return_states:
            contexts.append(context)
        x_io = torch.lerp(log_y.exp(), targets[:, t + 1], r)                  # (1 - r) y + r y*
    log_pred = torch.stack(logs, dim=1)                                       # (batch, T-1, io)
    loss = kl_divergence(targets[:, 1:], log_pred, entropy)
    if return_states:
        return log_pred, loss, torch.stack(contexts, dim=1)
    return log_pred, loss


def _grouped(buf: torch.Tensor, a: int, z: int, size: int) -> torch.Tensor:
    """Units a..z of ``buf`` (the last dimension) as (..., groups, size): one run of equal SOM groups."""
    return buf[..., a:z].unflatten(-1, (-1, size))


def _equal_runs(groups) -> list[tuple[int, int, int]]:
    """Adjacent SOM groups of equal size merged: (start, end, group size), e.g. 64+64 then 576."""
    runs = []
    for a, z in groups:
        if runs and runs[-1][1] == a and runs[-1][2] == z - a:
            runs[-1] = (runs[-1][0], z, z - a)
        else:
            runs.append((a, z, z - a))
    return runs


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
