"""The MTRNN's training pass: BPTT with a hand-written backward (paper equations in docs/model.md).

It keeps every step's inputs and predictions, forms the weight gradient as one
large matmul over all steps, and reuses its buffers from one minibatch to the
next (``Workspace``). Each step is one matmul and one pass over the rows for
all of the step's element-wise work, in a C++ kernel compiled for the machine
(``kernel.py``, ``bptt_kernel.cpp``); where it cannot be built, the same steps
run as PyTorch ops (``_forward_steps``, ``_backward_steps``), on any device. The kernel also
runs the mixed bf16 pass (``precision.py``).
"""
from __future__ import annotations

import weakref

import torch

from . import kernel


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

    def take(self, like: torch.Tensor, dtypes: dict | None = None, **shapes) -> tuple[dict, object]:
        """Buffers of the given shapes, on the device of ``like``, of its dtype or the one ``dtypes`` names;
        and the lease (None for fresh buffers)."""
        dtypes = dtypes or {}
        lease = self._lease() if self._lease is not None else None
        if (lease is not None and lease.held) or torch.is_inference_mode_enabled():
            return {k: like.new_empty(s, dtype=dtypes.get(k, like.dtype)) for k, s in shapes.items()}, None
        out = {}
        for k, s in shapes.items():
            dtype = dtypes.get(k, like.dtype)
            key = (k, tuple(s), dtype, like.device)
            if key not in self._buffers:
                self._buffers[key] = like.new_empty(s, dtype=dtype)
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

    ``index``: the minibatch is these sequences of ``targets`` (the kernel reads them in place; the
    Python pass gathers them). ``predictions=False``: log_pred is None and the kernel does not write it.
    ``inputs`` (stored as ``targets`` are; None = the targets): what stands for y* where y* is an input,
    x_io(0) and the feedback mix, while the loss stays against the targets (training's input noise,
    ``drift.py``). No gradient flows into them.

    ``precision='bf16'`` (the fused kernel, float32 targets) is the mixed pass: every product's operands
    (W, x(t), g(t)) in bfloat16, its accumulation in float32 inside oneDNN (AMX where the CPU has it), its
    result rounded to bfloat16, W reordered once per minibatch for oneDNN; the predictions y kept for
    backward in bfloat16 too (so sigmoid' = x(1 - x) and the softmax derivative come from bf16 values);
    the bias, potentials, softmaxes, sigmoids, loss and the adjoint's recurrence stay float32, and so do
    the gradients returned (dW comes out of its bf16 product rounded to bf16; the initial context's
gradient multiplies g(1) by the bf16-rounded wk). ``'fp32'`` (or 'tf32')
    runs in the targets' dtype.
    """

    @staticmethod
    def forward(ctx, W, b, context0, targets, index, mask, inv_tau, r, groups, workspace, precision='fp32',
                predictions=True, inputs=None):
        fused = kernel.get() if _kernel_takes(targets) else None
        if inputs is not None and (inputs.shape != targets.shape or inputs.stride() != targets.stride()
                                   or inputs.dtype != targets.dtype):
            raise ValueError(f'inputs {tuple(inputs.shape)} must be stored as the targets {tuple(targets.shape)} are')
        if index is not None and fused is None:          # the Python pass reads a gathered minibatch
            inputs = None if inputs is None else minibatch(inputs, index)
            targets, index = minibatch(targets, index), None
        batch = targets.shape[0] if index is None else index.numel()
        _, steps, io = targets.shape
        n = W.shape[0]
        rows = targets.new_empty(0, dtype=torch.int64) if index is None else index.contiguous()
        mixed = precision == 'bf16'
        if mixed and (fused is None or targets.dtype != torch.float32):
            raise ValueError('the bf16 training pass needs the fused kernel and float32 CPU targets with contiguous '
                             f'units (kernel {"built" if kernel.get() else "not built"}, targets {targets.dtype} on '
                             f'{targets.device}, unit stride {targets.stride(-1)}); train with precision fp32')
        if mixed:   # both bf16 operands in one pass over W: the masked weights and the adjoint's wk (backward)
            wm, wk_t = fused.weights_bf16(W, mask, inv_tau, _adjoint_scale(W, r, io))
            wt, wk = wm.T, wk_t.T                        # wk stored transposed, as oneDNN takes it
        else:
            wm = W * mask                                # the masked weights, kept for backward
            wt, wk = wm.T, None
        shapes = dict(X=(steps - 1, batch, n), Y=(steps - 1, batch, io), G=(steps - 1, batch, n))
        if fused is None:                                # the Python pass's scratch
            shapes.update(U=(steps, batch, n), pre=(batch, n), P=(steps - 1, batch, io), S=(steps - 1, batch, n - io))
        if mixed:                                        # the adjoint's float g(1) and its sum over steps
            shapes.update(g1=(batch, n), gsum=(batch, n))
        stored = dict(X=torch.bfloat16, Y=torch.bfloat16, G=torch.bfloat16) if mixed else {}
        buf, lease = workspace.take(targets, stored, **shapes)
        X, Y = buf['X'], buf['Y']                        # inputs x(0..T-2), y(1..T-1)
        # log y(1..T-1), the caller's; training does not want it, and the kernel then writes none.
        LP = targets.new_empty((steps - 1, batch, io) if predictions or fused is None else (0,))
        bounds = None
        if fused is not None:
            bounds = _bounds(groups)                     # the SOM groups, as the kernel reads them (backward too)
            rates = r.expand(io).contiguous() if torch.is_tensor(r) else targets.new_full((io,), float(r))
            cross_rows = fused.forward(wt, b, context0, targets, targets if inputs is None else inputs, rows, inv_tau,
                                       rates, bounds, X, Y, LP, ROWS_PER_TASK)
            for written in (X, Y):                       # through raw pointers: autograd's version check must see it
                torch.autograd.graph.increment_version(written)
            cross = (-cross_rows.sum() / batch).to(targets.dtype)
        else:
            cross = _forward_steps(wt, b, context0, targets, targets if inputs is None else inputs, inv_tau, r,
                                   groups, buf, LP)
        log_pred = LP.transpose(0, 1) if LP.dim() == 3 else None
        ctx.save_for_backward(wk if mixed else wm, mask, inv_tau, targets, rows, X, Y)
        ctx.r, ctx.groups, ctx.lease, ctx.bufs, ctx.fused, ctx.bounds = r, groups, lease, buf, fused, bounds
        ctx.mixed = mixed
        if log_pred is not None:
            ctx.mark_non_differentiable(log_pred)
        ctx.set_materialize_grads(False)                 # no zeros filled in for log_pred's gradient
        return log_pred, cross

    @staticmethod
    def backward(ctx, _grad_log_pred, grad_cross):
        if grad_cross is None:                           # only log_pred was differentiated (gradcheck does)
            if ctx.lease is not None:
                ctx.lease.held = False
            return (None,) * 13
        weights, mask, inv_tau, targets, rows, X, Y = ctx.saved_tensors   # wk (bf16) for the mixed pass, else wm
        r, groups, lease = ctx.r, ctx.groups, ctx.lease
        batch, io = Y.shape[1], Y.shape[2]
        n = weights.shape[0]
        keep = 1 - inv_tau
        G = ctx.bufs['G']                                # G[t] = g(t+1) = dL/du(t+1)
        c = grad_cross / batch
        flat_g = G.reshape(-1, n)
        if ctx.mixed:
            wk = weights                                 # dx(t) = g(t+1) @ wk, in bf16
            g1, gsum = ctx.bufs['g1'], ctx.bufs['gsum']
            ctx.fused.backward(wk, keep, targets, rows, X, Y, ctx.bounds, float(c), G, g1, gsum, ROWS_PER_TASK)
            grad_b = gsum.sum(0) * inv_tau
            wk_ctx = wk[:, io:].float()
        else:
            wk = weights * torch.outer(inv_tau, _adjoint_scale(weights, r, io))   # dx(t) = g(t+1) @ wk
            wk_ctx = wk[:, io:]
            if ctx.fused is not None:
                none = G.new_empty(0)
                ctx.fused.backward(wk, keep, targets, rows, X, Y, ctx.bounds, float(c), G, none, none, ROWS_PER_TASK)
            else:
                _backward_steps(wk, keep, targets, X, Y, groups, c, ctx.bufs)
            g1 = G[0]                                    # g(1); g(0) counts only for the initial context state
            grad_b = flat_g.sum(0) * inv_tau
        x0 = X[0, :, io:].to(wk_ctx.dtype)
        grad_c0 = g1[:, io:] * keep[io:] + (g1 @ wk_ctx) * torch.mul(x0, 1 - x0)
        # dW: one product over all steps (in bf16 for the mixed pass, accumulated in float32 by oneDNN).
        product = flat_g.T @ X.reshape(-1, n)
        if ctx.mixed:
            grad_w = ctx.fused.masked_gradient(product, mask, inv_tau)   # float32
        else:
            grad_w = torch.mul(product, mask * inv_tau[:, None])
        if lease is not None:
            lease.held = False
        return grad_w, grad_b, grad_c0, None, None, None, None, None, None, None, None, None, None


def _adjoint_scale(like: torch.Tensor, r, io: int) -> torch.Tensor:
    """Per input unit, the factor by which x depends on the unit's prediction: 1 - r on IO units
    (x_io = (1 - r) y + r y*), 1 on context units."""
    scale = like.new_ones(like.shape[0])
    scale[:io] = 1 - r
    return scale


def minibatch(targets: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """Sequences ``idx`` of ``targets``: stored step-major if the targets are (``training.step_major``), else as
    targets[idx]."""
    by_step = targets.transpose(0, 1)
    if by_step.is_contiguous():   # gathered along the sequence axis, steps stay contiguous
        return by_step.index_select(1, idx.to(targets.device)).transpose(0, 1)
    return targets[idx]


def _kernel_takes(targets: torch.Tensor) -> bool:
    """The fused kernel runs float32 and float64 targets on the CPU whose units are contiguous."""
    return (targets.device.type == 'cpu' and targets.dtype in (torch.float32, torch.float64)
            and targets.stride(-1) == 1)


def _bounds(groups) -> torch.Tensor:
    return torch.tensor(groups, dtype=torch.int64).reshape(-1, 2)


ROWS_PER_TASK = 8   # the fused kernel splits a step's element-wise pass over threads, at least this many rows each


def _forward_steps(wt, b, context0, targets, inputs, inv_tau, r, groups, buf, LP) -> torch.Tensor:
    """BPTT's forward steps as PyTorch ops (where the fused kernel is not built): fills X, Y and LP;
    returns the cross-entropy. ``inputs`` stand for the targets as the network's input (x(0), the mix)."""
    batch, steps, io = targets.shape
    U, X, Y, pre = buf['U'], buf['X'], buf['Y'], buf['pre']    # potentials u(0..T-1), inputs x(0..T-2), y(1..T-1)
    U[0, :, :io] = 0
    U[0, :, io:] = context0
    X[0, :, :io] = inputs[:, 0]
    runs = _equal_runs(groups)
    # Every step's views made once (slicing in the loop costs as much as a small kernel).
    u_all, u_ctx, y_all, input_t = U.unbind(0), U[..., io:].unbind(0), Y.unbind(0), inputs.unbind(1)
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
            torch.lerp(y_all[t], input_t[t + 1], r, out=x_io[t + 1])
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
