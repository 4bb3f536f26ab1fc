"""Baseline networks (LSTM, GRU, single-timescale CTRNN): size, learning, checkpoints and the controller."""
import numpy as np
import pytest
import torch

from mtrnn_lang.control.controller import MTRNNController
from mtrnn_lang.learning.baselines import GatedConfig, GatedRNN, build, ctrnn_config, matched_hidden, parameter_count
from mtrnn_lang.learning.checkpoint import load_checkpoint, save_checkpoint
from mtrnn_lang.learning.mtrnn import MTRNN, MTRNNConfig
from mtrnn_lang.learning.training import TrainConfig, make_optimizer, train
from som_codec import layout
from som_codec.codec import Codec, CodecConfig


def _smooth(n=4, steps=12, groups=(3, 4), seed=0):
    g = torch.Generator().manual_seed(seed)
    t = torch.linspace(0, 1, steps)[None, :, None]
    phase = torch.rand(n, 1, 1, generator=g) * 3
    parts = [torch.softmax(3 * torch.sin(6 * t + phase + torch.arange(k)[None, None]), -1) for k in groups]
    return torch.cat(parts, -1)


@pytest.mark.parametrize('kind', ['lstm', 'gru', 'ctrnn'])
def test_baselines_have_about_the_mtrnns_parameters(kind):
    ref = MTRNNConfig()   # the paper's size: IO 704, Cf 120, Cs 50
    mtrnn = parameter_count(MTRNN(ref))
    baseline = parameter_count(build(kind, ref))
    assert abs(baseline - mtrnn) / mtrnn < 0.01, (kind, baseline, mtrnn)


def test_ctrnn_is_one_context_layer_with_one_time_constant():
    ref = MTRNNConfig(io_groups=(8, 8), n_fast=12, n_slow=4, tau_fast=5.0, tau_slow=70.0)
    cfg = ctrnn_config(ref)
    model = MTRNN(cfg)
    assert cfg.n_slow == 0 and 0 < cfg.n_fast < 16
    assert parameter_count(model) <= parameter_count(MTRNN(ref))
    assert torch.allclose(model.inv_tau[cfg.n_io:], torch.tensor(1 / 5.0))
    assert model.mask.all()   # full connectivity IO <-> context


@pytest.mark.parametrize('kind', ['lstm', 'gru'])
def test_gated_loss_falls_and_checkpoint_round_trips(kind, tmp_path):
    model = GatedRNN(GatedConfig(kind=kind, io_groups=(3, 4), hidden=8))
    targets = _smooth()
    history = train(model, targets, tmp_path, TrainConfig(epochs=60, lr=0.03, checkpoint_every=30), {},
                    progress=False, log=lambda *_: None)
    assert history[-1]['loss'] < 0.5 * history[0]['loss'], (history[0], history[-1])
    loaded = load_checkpoint(tmp_path / 'checkpoint.pt')['model_obj']
    assert isinstance(loaded, GatedRNN) and loaded.config.kind == kind
    torch.testing.assert_close(loaded.generate(targets[:, 0], 12), model.generate(targets[:, 0], 12))


def test_matched_hidden_grows_with_the_reference():
    small, big = MTRNNConfig(n_fast=20, n_slow=5), MTRNNConfig(n_fast=200, n_slow=60)
    assert matched_hidden('lstm', small) < matched_hidden('lstm', big)
    assert matched_hidden('gru', big) > matched_hidden('lstm', big)   # a GRU cell has fewer gates


def test_controller_drives_a_baseline(tmp_path):
    cfg = CodecConfig()
    for m in ('language', 'vision', 'motor'):
        getattr(cfg, m).epochs = 2
    codec = Codec.fit(np.random.default_rng(0).uniform(0.1, 0.9, (4, 30, 43)), cfg, log=None)
    model = build('gru', MTRNNConfig(io_groups=tuple(s.units for s in codec.soms.values()), n_fast=12, n_slow=4))
    path = tmp_path / 'checkpoint.pt'
    save_checkpoint(path, model, make_optimizer(model, TrainConfig(), 10), 0, [], codec.arrays(), TrainConfig(), {})
    first = layout.denormalise(np.full(43, 0.4))
    plan = MTRNNController(path).plan(first, 15)
    code = codec.encode(np.clip(layout.normalise(first), 0, 1))
    gen = model.generate(torch.from_numpy(code.astype(np.float32))[None], 15)[0].numpy().astype(np.float64)
    motor = np.clip(codec.decode_modality(gen[1:], 'motor'), 0, 1)
    lo, hi = layout.limits()
    sl = layout.MODALITIES['motor']
    np.testing.assert_allclose(plan, motor * (hi[sl] - lo[sl]) + lo[sl], atol=1e-4)
