"""The controller's step is the MTRNN's closed-loop generation, decoded through the motor SOM."""
import numpy as np
import pytest
import torch

from mtrnn_lang.control.controller import MTRNNController
from mtrnn_lang.learning.checkpoint import save_checkpoint
from mtrnn_lang.learning.mtrnn import MTRNN, MTRNNConfig
from mtrnn_lang.learning.rollout import OUTPUT_DECODE
from mtrnn_lang.learning.training import TrainConfig, make_optimizer
from som_codec import layout
from som_codec.codec import Codec, CodecConfig


@pytest.mark.parametrize('command_every_step', [False, True])
def test_controller_steps_match_torch_generation(tmp_path, command_every_step):
    cfg = CodecConfig()
    for m in ('language', 'vision', 'motor'):
        getattr(cfg, m).epochs = 2
    codec = Codec.fit(np.random.default_rng(0).uniform(0.1, 0.9, (4, 30, 43)), cfg, log=None)
    model = MTRNN(MTRNNConfig(io_groups=tuple(s.units for s in codec.soms.values()), n_fast=12, n_slow=4,
                              init_range=0.5, command_every_step=command_every_step))
    arrays = codec.arrays()
    path = tmp_path / 'checkpoint.pt'
    save_checkpoint(path, model, make_optimizer(model, TrainConfig(), 10), 0, [], arrays, TrainConfig(), {})
    ctrl = MTRNNController(path)
    first = layout.denormalise(np.full(43, 0.4))
    plan = ctrl.plan(first, 15)
    assert plan.shape == (14, 35)
    code = codec.encode(np.clip(layout.normalise(first), 0, 1))
    gen = model.generate(torch.from_numpy(code.astype(np.float32))[None], 15)[0].numpy().astype(np.float64)
    motor = np.clip(codec.decode_modality(gen[1:], 'motor', OUTPUT_DECODE), 0, 1)
    lo, hi = layout.limits()
    sl = layout.MODALITIES['motor']
    np.testing.assert_allclose(plan, motor * (hi[sl] - lo[sl]) + lo[sl], atol=1e-4)
