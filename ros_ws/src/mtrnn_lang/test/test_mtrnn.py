"""The MTRNN: gradients, the plain-RNN limit, learning, and exact save/load/resume."""
import csv
import os
import pickle
from copy import deepcopy

import numpy as np
import pytest
import torch
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from mtrnn_lang.learning import bptt, kernel
from mtrnn_lang.learning.checkpoint import CHECKPOINT, load_checkpoint
from mtrnn_lang.learning.mtrnn import MTRNN, MTRNNConfig, kl_divergence
from mtrnn_lang.learning.training import TrainConfig, step_major, stopping_rule, train

TINY = MTRNNConfig(io_groups=(3, 4), n_fast=5, n_slow=3, tau_io=2.0, tau_fast=3.0, tau_slow=7.0, init_range=0.3)


def _targets(n=4, steps=6, cfg=TINY, seed=0):
    g = torch.Generator().manual_seed(seed)
    parts = [torch.softmax(torch.randn(n, steps, k, generator=g) * 2, -1) for k in cfg.io_groups]
    return torch.cat(parts, -1)


def _require_kernel():
    """CI builds the kernel (make setup has g++ and the headers); elsewhere a machine without them skips."""
    if kernel.get() is None:
        if os.environ.get('CI') == 'true':
            pytest.fail('the fused training kernel did not build (MTRNN_KERNEL=0, or see the warning above)')
        pytest.skip('the fused training kernel is not built here; the PyTorch-ops pass is tested')


@pytest.fixture(params=['kernel', 'python'])
def training_pass(request, monkeypatch):
    """The hand-written pass's tests run twice: with the fused C++ kernel, its rows split over threads
    even for these small batches, and with the PyTorch ops that replace it where it cannot be built."""
    if request.param == 'python':
        with kernel.disabled():
            yield request.param
    else:
        _require_kernel()
        monkeypatch.setattr(bptt, "ROWS_PER_TASK", 1)
        yield request.param


def test_gradient_matches_finite_differences(training_pass):
    model = MTRNN(TINY).double()
    targets = _targets().double()

    def loss_of(W, b, c0):
        return torch.func.functional_call(model, {'W': W, 'b': b, 'c0': c0}, (targets,))[1]

    params = (model.W.detach().clone().requires_grad_(), model.b.detach().clone().requires_grad_(),
              model.c0.detach().clone().requires_grad_())
    # The mask zeroes the IO<->Cs blocks, so their entries have zero gradient: gradcheck checks that too.
    assert torch.autograd.gradcheck(loss_of, params, eps=1e-6, atol=1e-5)


# Equal adjacent groups share one softmax call; command_every_step gives the command's groups feedback rate 1
# (two of them: a factorised code, verb and noun).
@pytest.mark.parametrize('groups,command,command_groups', [((3, 4), False, 1), ((5, 5, 7, 3, 3), False, 1),
                                                           ((3, 4), True, 1), ((2, 2, 3), True, 2)])
def test_hand_written_bptt_matches_autograd(groups, command, command_groups, training_pass):
    cfg = MTRNNConfig(**{**TINY.as_dict(), 'io_groups': groups, 'per_sequence_init': 4,
                         'command_every_step': command, 'command_groups': command_groups})
    model = MTRNN(cfg).double()
    targets = _targets(cfg=cfg).double()
    results = []
    for fused in (True, False):
        model.zero_grad()
        log_pred, loss = model(targets, sequence_ids=torch.arange(4), fused=fused)
        loss.backward()
        results.append([log_pred.detach(), loss.detach()] + [p.grad.clone() for p in (model.W, model.b, model.c0)])
    for fused, reference in zip(*results):
        torch.testing.assert_close(fused, reference, rtol=1e-10, atol=1e-12)


def _grads(model, targets, fused):
    model.zero_grad()
    log_pred, loss = model(targets, fused=fused)
    loss.backward()
    return [log_pred.detach(), loss.detach()] + [p.grad.clone() for p in (model.W, model.b, model.c0)]


# Two steps (the adjoint loop does not run), a feedback rate that varies within a SOM group, and
# targets stored step-major (as train_epoch gathers a minibatch) behind their (sequence, step) view.
@pytest.mark.parametrize('steps,varying_rate,by_step', [(2, False, False), (6, True, False), (6, False, True)])
def test_hand_written_bptt_edge_cases_match_autograd(steps, varying_rate, by_step, monkeypatch, training_pass):
    model = MTRNN(TINY).double()
    targets = _targets(steps=steps).double()
    if by_step:
        targets = step_major(targets)
        assert not targets.is_contiguous()
    if varying_rate:
        rates = torch.linspace(0.0, 0.9, TINY.n_io, dtype=torch.float64)
        monkeypatch.setattr(model, 'feedback_rates', lambda r: rates)
    for fused, reference in zip(_grads(model, targets, True), _grads(model, targets, False)):
        torch.testing.assert_close(fused, reference, rtol=1e-10, atol=1e-12)


def test_reused_training_buffers_give_every_pass_its_own_gradient(training_pass):
    model = MTRNN(TINY).double()
    first, second = _targets(seed=1).double(), _targets(seed=2).double()

    def reference(targets):
        model.zero_grad()
        model(targets, fused=False)[1].backward()
        return model.W.grad.clone()
    expected = [reference(first), reference(second), reference(first) + reference(second)]
    got = []
    for targets in (first, second):           # one pass after another: the second reuses the first's buffers
        model.zero_grad()
        model(targets)[1].backward()
        got.append(model.W.grad.clone())
    for size in (3, 4):                       # a smaller batch between two full ones, as an epoch ends
        model.zero_grad()
        model(second[:size])[1].backward()
    torch.testing.assert_close(model.W.grad, expected[1], rtol=1e-10, atol=1e-12)
    model.zero_grad()                         # two passes before either backward: the second gets its own
    (model(first)[1] + model(second)[1]).backward()
    got.append(model.W.grad.clone())
    for g, e in zip(got, expected):
        torch.testing.assert_close(g, e, rtol=1e-10, atol=1e-12)
    # A backward whose saved buffers a later pass overwrote is refused, not silently wrong.
    _, loss = model(first)
    loss.backward(retain_graph=True)
    model(second)[1].backward()
    with pytest.raises(RuntimeError, match='modified by an inplace operation'):
        loss.backward()
    for copy in (pickle.loads(pickle.dumps(model)), deepcopy(model)):   # as Ray and users copy networks
        assert not copy.workspace._buffers
        copy.zero_grad()
        copy(first)[1].backward()
        torch.testing.assert_close(copy.W.grad, expected[0], rtol=1e-10, atol=1e-12)


def test_fused_kernel_in_float32_at_the_papers_size_matches_float64():
    """Training runs in float32, where the kernel has its own exp: loss and gradients stay within float32's reach."""
    _require_kernel()
    cfg = MTRNNConfig()
    g = torch.Generator().manual_seed(3)
    targets = torch.cat([torch.softmax(torch.randn(6, 30, k, generator=g) * 3, -1) for k in cfg.io_groups], -1)
    model = MTRNN(cfg)
    with torch.no_grad():                      # weights as large as a trained network's, so the softmaxes are peaked
        model.W.mul_(80), model.b.mul_(80), model.c0.mul_(80)
    exact = _grads(deepcopy(model).double(), targets.double(), False)
    for got, want in zip(_grads(model, targets, True), exact):
        scale = want.abs().max()
        assert (got.double() - want).abs().max() <= 5e-6 * scale, (got.double() - want).abs().max() / scale


def test_no_weights_between_io_and_slow_context():
    model = MTRNN(TINY)
    io, f = TINY.n_io, TINY.n_fast
    _, loss = model(_targets())
    loss.backward()
    assert (model.W.grad[:io, io + f:] == 0).all() and (model.W.grad[io + f:, :io] == 0).all()
    assert (model.W.abs() <= TINY.init_range).all()


def test_tau_one_everywhere_is_a_plain_rnn():
    cfg = MTRNNConfig(io_groups=(3, 4), n_fast=5, n_slow=3, tau_io=1.0, tau_fast=1.0, tau_slow=1.0,
                      init_range=0.3, feedback_rate=1.0)
    model = MTRNN(cfg)
    targets = _targets(cfg=cfg)
    log_pred, _ = model(targets)  # r = 1: the input is the target (teacher forcing)
    W, b = (model.W * model.mask).detach(), model.b.detach()
    io = cfg.n_io
    h = torch.sigmoid(model.c0[:1].detach().expand(targets.shape[0], -1))
    for t in range(targets.shape[1] - 1):
        u = torch.cat([targets[:, t], h], -1) @ W.T + b          # u(t+1) = W x(t) + b
        h = torch.sigmoid(u[:, io:])
        expected = torch.cat([torch.log_softmax(u[:, :3], -1), torch.log_softmax(u[:, 3:io], -1)], -1)
        torch.testing.assert_close(log_pred[:, t], expected, rtol=1e-5, atol=1e-6)


def _smooth(n=3, steps=12, cfg=TINY):
    """Learnable sequences: a bump travelling through each group, at a speed set by the sequence."""
    t = torch.arange(steps, dtype=torch.float32)[None, :, None]
    speed = torch.arange(1, n + 1, dtype=torch.float32)[:, None, None] * 0.3
    parts = [torch.softmax(3 * torch.cos(speed * t - torch.arange(k, dtype=torch.float32)), -1)
             for k in cfg.io_groups]
    return torch.cat(parts, -1)


def test_loss_falls_on_a_tiny_set(tmp_path):
    model = MTRNN(TINY)
    targets = _smooth()
    history = train(model, targets, tmp_path, TrainConfig(epochs=150, lr=0.03, checkpoint_every=50), {},
                    progress=False, log=lambda *_: None)
    assert history[-1]['loss'] < 0.5 * history[0]['loss'], (history[0], history[-1])
    board = EventAccumulator(str(tmp_path / 'tensorboard'))
    board.Reload()
    assert [e.step for e in board.Scalars('loss/kl')] == list(range(1, 151))
    assert kl_divergence(targets, torch.log(targets)) < 1e-6  # KL of a distribution to itself


def test_save_load_and_resume_are_exact(tmp_path):
    targets = _targets(n=3, steps=8)
    cfg = TrainConfig(epochs=20, lr=0.02, checkpoint_every=10)
    straight = MTRNN(TINY)
    h1 = train(straight, targets, tmp_path / 'a', cfg, {}, progress=False, log=lambda *_: None)
    # Stop at 10, resume to 20: bit-for-bit the same weights and losses.
    half = MTRNN(TINY)
    train(half, targets, tmp_path / 'b', TrainConfig(epochs=10, lr=0.02, checkpoint_every=10), {},
          progress=False, log=lambda *_: None)
    resumed = MTRNN(TINY)
    h2 = train(resumed, targets, tmp_path / 'b', cfg, {}, resume=True, progress=False, log=lambda *_: None)
    assert [h['loss'] for h in h1] == [h['loss'] for h in h2]
    assert straight.precision == resumed.precision == 'fp32'   # trained in the default precision, left in fp32
    from mtrnn_lang.learning import precision
    assert torch.load(tmp_path / 'b' / CHECKPOINT, weights_only=True)['meta']['precision'] == precision.resolve('auto')
    seconds = [h['seconds'] for h in h2]          # the training time counts on from the checkpoint's
    assert seconds == sorted(seconds) and seconds[10] > seconds[9] > 0
    with open(tmp_path / 'b' / 'train_log.csv') as f:
        logged = [float(row['seconds']) for row in csv.DictReader(f)]
    assert len(logged) == 20 and logged == sorted(logged)
    torch.testing.assert_close(straight.W, resumed.W, rtol=0, atol=0)
    state = load_checkpoint(tmp_path / 'b' / CHECKPOINT)
    assert state['epoch'] == 20
    torch.testing.assert_close(state['model_obj'].W, resumed.W, rtol=0, atol=0)
    first = targets[:, 0]
    torch.testing.assert_close(state['model_obj'].generate(first, 8), resumed.generate(first, 8), rtol=0, atol=0)


def test_a_training_that_stopped_itself_is_not_trained_on_by_a_resume(tmp_path):
    targets = _targets(n=3, steps=8)
    cfg = TrainConfig(epochs=400, lr=0.02, stop_relative=0.99, checkpoint_every=50)   # stops at its first chance
    h1 = train(MTRNN(TINY), targets, tmp_path, cfg, {}, progress=False, log=lambda *_: None)
    assert len(h1) == 200
    messages = []
    h2 = train(MTRNN(TINY), targets, tmp_path, cfg, {}, resume=True, progress=False, log=messages.append)
    assert h2 == h1 and any('converged' in m and 'nothing to resume' in m for m in messages), messages
    assert load_checkpoint(tmp_path / CHECKPOINT)['epoch'] == 200


def test_nan_stops_training_and_keeps_the_last_good_checkpoint(tmp_path):
    model = MTRNN(TINY)
    targets = _targets(n=3, steps=8)
    train(model, targets, tmp_path, TrainConfig(epochs=5, checkpoint_every=5), {}, progress=False,
          log=lambda *_: None)
    good = load_checkpoint(tmp_path / CHECKPOINT)['model_obj'].W.clone()
    with torch.no_grad():
        model.W[0, 0] = float('nan')
    messages = []
    train(model, targets, tmp_path, TrainConfig(epochs=10, checkpoint_every=1), {}, resume=False,
          progress=False, log=messages.append)
    assert any('loss became nan' in m for m in messages)
    torch.testing.assert_close(load_checkpoint(tmp_path / CHECKPOINT)['model_obj'].W, good, rtol=0, atol=0)


def test_stopping_rules(tmp_path):
    falling = [{'epoch': e + 1, 'loss': 100.0 * 0.999 ** e} for e in range(300)]   # 10% per 100 epochs
    flat = falling + [{'epoch': 301 + e, 'loss': falling[-1]['loss'] * (1 - 1e-5 * e)} for e in range(200)]
    relative = TrainConfig(stop_relative=0.02)
    assert stopping_rule(relative, falling) == ''
    assert stopping_rule(relative, flat).startswith('converged')
    assert stopping_rule(relative, flat[:150]) == ''                   # needs 200 epochs to compare
    assert stopping_rule(TrainConfig(), flat) == ''                     # both rules off by default
    assert stopping_rule(TrainConfig(paper_stop=True), falling) == ''
    assert stopping_rule(TrainConfig(paper_stop=True), flat + flat[-1:] * 101).startswith('paper stopping rule')
    messages = []                                                       # and train() stops on it
    history = train(MTRNN(TINY), _smooth(), tmp_path, TrainConfig(epochs=5000, stop_relative=0.5), {},
                    progress=False, log=messages.append)
    assert 200 <= len(history) < 5000 and any(m.startswith('converged') for m in messages)
    assert load_checkpoint(tmp_path / CHECKPOINT)['epoch'] == len(history)   # the stopping epoch is saved


def test_generation_needs_no_state_learned_for_the_combination():
    cfg = MTRNNConfig(io_groups=(3, 4), n_fast=5, n_slow=3, per_sequence_init=4)
    model = MTRNN(cfg)
    first = _targets(n=2, cfg=cfg)[:, 0]
    out = model.generate(first, 5)  # uses the shared (first) state, whatever the sequence
    assert out.shape == (2, 5, 7)
    np.testing.assert_allclose(out[:, :, :3].sum(-1).numpy(), 1.0, rtol=1e-5)


def test_command_every_step_keeps_the_command_as_input():
    cfg = MTRNNConfig(**{**TINY.as_dict(), 'io_groups': TINY.io_groups, 'command_every_step': True})
    model = MTRNN(cfg)
    targets = _targets()
    rates = model.feedback_rates(0.1)
    assert torch.equal(rates, torch.tensor([1.0] * 3 + [0.1] * 4))
    # Generation: the command's group of the first step is the input of every step, the rest closed loop.
    seq = model.generate(targets[:, 0], 6)
    u = model.initial_potentials(4)
    x = targets[:, 0]
    for t in range(1, 6):
        u = model.step(u, x)
        y = model.log_softmax_groups(u[:, :TINY.n_io]).exp()
        torch.testing.assert_close(seq[:, t], y)
        x = torch.cat([targets[:, 0, :3], y[:, 3:]], -1)
    # A factorised command (verb and noun, a softmax each) is the first two groups: both stay the input.
    split = MTRNN(MTRNNConfig(**{**TINY.as_dict(), 'io_groups': (1, 2, 4), 'command_groups': 2,
                                 'command_every_step': True}))
    assert torch.equal(split.feedback_rates(0.1), torch.tensor([1.0] * 3 + [0.1] * 4))


def test_a_minibatch_read_in_place_matches_the_gathered_one(training_pass):
    """train_epoch hands the MTRNN all targets and the minibatch's rows; the kernel reads them where they are."""
    cfg = MTRNNConfig(**{**TINY.as_dict(), 'per_sequence_init': 6})
    model = MTRNN(cfg).double()
    targets = step_major(_targets(n=6).double())
    rows = torch.tensor([4, 1, 5])

    def grads(**kw):
        model.zero_grad()
        log_pred, loss = model(**kw, sequence_ids=rows)
        loss.backward()
        return [log_pred.detach(), loss.detach()] + [p.grad.clone() for p in (model.W, model.b, model.c0)]
    for got, want in zip(grads(targets=targets, rows=rows), grads(targets=targets[rows].contiguous())):
        torch.testing.assert_close(got, want, rtol=1e-12, atol=1e-14)


def test_inputs_apart_from_the_targets_match_autograd(training_pass):
    """Input noise: ``inputs`` stand for the targets as input (x(0), the feedback mix), the loss stays against
    the targets; the fused pass on a minibatch read in place is the autograd pass on the gathered one."""
    cfg = MTRNNConfig(**{**TINY.as_dict(), 'per_sequence_init': 6})
    model = MTRNN(cfg).double()
    targets = step_major(_targets(n=6).double())
    inputs = step_major(targets + 0.3 * torch.randn(targets.shape, generator=torch.Generator().manual_seed(3),
                                                    dtype=torch.float64))
    rows = torch.tensor([4, 1, 5])

    def grads(**kw):
        model.zero_grad()
        log_pred, loss = model(targets, sequence_ids=rows, rows=rows, **kw)
        loss.backward()
        return [log_pred.detach(), loss.detach()] + [p.grad.clone() for p in (model.W, model.b, model.c0)]
    noisy = grads(inputs=inputs)
    for got, want in zip(noisy, grads(inputs=inputs, fused=False)):
        torch.testing.assert_close(got, want, rtol=1e-10, atol=1e-12)
    for got, want in zip(grads(inputs=targets), grads()):          # the targets as inputs: the plain pass
        torch.testing.assert_close(got, want, rtol=0, atol=0)
    assert not torch.allclose(noisy[2], grads()[2])                 # and the inputs do enter
    with pytest.raises(ValueError, match='stored as the targets'):
        model(targets, sequence_ids=rows, rows=rows, inputs=inputs.contiguous())


def _papers_size(steps=100, batch=24, scale=40.0):
    """A network of the paper's size with weights as large as a trained one's, and peaked targets."""
    cfg = MTRNNConfig()
    g = torch.Generator().manual_seed(5)
    targets = torch.cat([torch.softmax(torch.randn(batch, steps, k, generator=g) * 3, -1) for k in cfg.io_groups], -1)
    model = MTRNN(cfg)
    with torch.no_grad():
        model.W.mul_(scale), model.b.mul_(scale), model.c0.mul_(scale)
    return model, targets


def test_the_bf16_pass_stays_within_its_tolerance_of_float64():
    """The mixed pass (bf16 operands, float32 everything else) at the paper's size over 100 steps: the loss
    within 0.3% of float64's, every gradient within 3% (relative norm) and 0.9995 in direction; and it
    is really bf16, not a float32 pass (its error is far above float32's)."""
    _require_kernel()
    from mtrnn_lang.learning import precision
    if not precision.onednn_runs_bf16():
        pytest.skip("PyTorch's oneDNN has no bf16 products on this CPU")
    model, targets = _papers_size()
    exact = _grads(deepcopy(model).double(), targets.double(), False)
    model.precision = 'bf16'
    mixed = _grads(model, targets, True)
    model.precision = 'fp32'
    single = _grads(model, targets, True)
    loss_error = abs(mixed[1].item() - exact[1].item()) / abs(exact[1].item())
    assert loss_error < 3e-3, loss_error
    for name, got, fp32, want in zip(('W', 'b', 'c0'), mixed[2:], single[2:], exact[2:]):
        error = ((got.double() - want).norm() / want.norm()).item()
        direction = torch.nn.functional.cosine_similarity(got.double().flatten(), want.flatten(), 0).item()
        fp32_error = ((fp32.double() - want).norm() / want.norm()).item()
        assert error < 0.03 and direction > 0.9995, (name, error, direction)
        assert fp32_error < 1e-5 < error / 100, (name, fp32_error, error)


def test_the_bf16_pass_weight_helpers_equal_their_tensor_ops():
    """The kernel's one-pass weight operands and weight gradient are the tensor ops they replace, bit for bit:
    (W * mask) and (W * mask * outer(1/tau, scale)) transposed, in bf16; product * mask * 1/tau in float32.
    n = 75 is not a multiple of the kernel's 32-row blocks."""
    _require_kernel()
    g = torch.Generator().manual_seed(2)
    n = 75
    w, k, scale = torch.randn(n, n, generator=g), torch.rand(n, generator=g), torch.rand(n, generator=g)
    mask = (torch.rand(n, n, generator=g) > 0.3).float()
    wm, wk_t = kernel.get().weights_bf16(w, mask, k, scale)
    assert torch.equal(wm, (w * mask).to(torch.bfloat16))
    assert torch.equal(wk_t, (w * mask * torch.outer(k, scale)).T.contiguous().to(torch.bfloat16))
    product = torch.randn(n, n, generator=g).to(torch.bfloat16)
    assert torch.equal(kernel.get().masked_gradient(product, mask, k), torch.mul(product, mask * k[:, None]))

def test_precision_choices_and_what_cannot_run():
    from mtrnn_lang.learning import precision
    from mtrnn_lang.learning.training import training_device
    assert precision.resolve('fp32') == 'fp32'
    with pytest.raises(ValueError, match='one of auto, fp32, bf16, tf32'):
        precision.resolve('fp16')
    with pytest.raises(ValueError, match='tf32 is for CUDA'):
        precision.resolve('tf32', 'cpu')
    with pytest.raises(ValueError, match='on CUDA use tf32'):
        precision.resolve('bf16', 'cuda')
    auto = precision.resolve('auto', 'cpu')
    assert auto == ('bf16' if precision.cpu_has_bf16_units() and precision.onednn_runs_bf16()
                    and kernel.get() is not None else 'fp32')
    with kernel.disabled():                    # no kernel: auto falls back, bf16 says why it cannot run
        assert precision.resolve('auto', 'cpu') == 'fp32'
        with pytest.raises(ValueError, match='kernel is not built'):
            precision.resolve('bf16', 'cpu')
    from mtrnn_lang.learning.baselines import build
    lstm = build('lstm', TINY)
    assert precision.apply(lstm, 'bf16') == 'fp32'          # the baselines have no bf16 pass
    net = MTRNN(TINY)
    assert precision.apply(net, 'bf16') == 'bf16' and net.precision == 'bf16'
    assert precision.apply(MTRNN(TINY).double(), 'bf16') == 'fp32'   # a float64 network has no bf16 pass
    with pytest.raises(ValueError, match='device must be cpu, cuda'):
        training_device(TrainConfig(device='gpu'))
    assert training_device(TrainConfig(device='cpu')).type == 'cpu'
    if not torch.cuda.is_available():
        assert training_device(TrainConfig()).type == 'cpu'
        with pytest.raises(ValueError, match='sees no CUDA GPU'):
            training_device(TrainConfig(device='cuda'))


def test_float32_loss_is_accurate_at_training_size():
    # The loss sums millions of float32 terms; it goes to the log and the stopping rule, so it must
    # stay close to the float64 value (a plain float32 dot product is off by about 1e-5 here).
    cfg = MTRNNConfig(n_fast=8, n_slow=4)
    model = MTRNN(cfg)
    targets = _targets(n=48, steps=100, cfg=cfg)
    with torch.no_grad():
        loss32 = model(targets)[1].item()
        loss64 = deepcopy(model).double()(targets.double())[1].item()
    assert abs(loss32 - loss64) < 1e-6 * abs(loss64), (loss32, loss64)


def test_teacher_forced_is_the_pass_at_feedback_rate_1_for_any_network():
    """evaluate's one-step predictions: each step from the given codes, as training's pass at r = 1 predicts it."""
    from dataclasses import replace

    from mtrnn_lang.learning.ensemble import Ensemble
    from mtrnn_lang.learning.mtrnn import teacher_forced
    model = MTRNN(TINY).double()
    targets = _targets().double()
    log_pred, _ = model(targets, feedback_rate=1.0, fused=False)
    torch.testing.assert_close(teacher_forced(model, targets), log_pred.exp())
    other = MTRNN(replace(TINY, seed=1)).double()
    mean = (teacher_forced(model, targets) + teacher_forced(other, targets)) / 2
    torch.testing.assert_close(teacher_forced(Ensemble([model, other]), targets), mean)
