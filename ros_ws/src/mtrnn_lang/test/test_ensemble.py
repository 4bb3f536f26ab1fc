"""An ensemble: networks that run one closed loop together, on the mean of their probabilities."""
import numpy as np
import pytest
import torch

from mtrnn_lang.control.controller import MTRNNController
from mtrnn_lang.learning.checkpoint import load_network, save_checkpoint
from mtrnn_lang.learning.ensemble import Ensemble, save_ensemble
from mtrnn_lang.learning.mtrnn import MTRNN, MTRNNConfig, group_bounds
from mtrnn_lang.learning.training import TrainConfig, make_optimizer
from som_codec import layout
from som_codec.codec import Codec, CodecConfig


def fitted_codec(seed=0):
    cfg = CodecConfig()
    for m in ('language', 'vision', 'motor'):
        getattr(cfg, m).epochs = 2
    return Codec.fit(np.random.default_rng(seed).uniform(0.1, 0.9, (4, 30, 43)), cfg, log=None)


def saved(path, codec, seed, **config):
    model = MTRNN(MTRNNConfig(io_groups=tuple(s.units for s in codec.soms.values()), n_fast=12, n_slow=4,
                              init_range=0.5, seed=seed, **config))
    save_checkpoint(path, model, make_optimizer(model, TrainConfig(), 10), 10 * seed + 7, [], codec.arrays(),
                    TrainConfig(), {'holdout': 'set1'})
    return path, model


@pytest.mark.parametrize('command_every_step', [False, True])
def test_members_share_one_closed_loop_on_the_mean_of_their_probabilities(tmp_path, command_every_step):
    codec = fitted_codec()
    (a, net_a), (b, net_b) = (saved(tmp_path / f'{s}.pt', codec, s, command_every_step=command_every_step)
                              for s in (1, 2))
    path = save_ensemble([a, b], tmp_path / 'ensemble' / 'best.pt')
    model, loaded_codec, state = load_network(path)
    assert isinstance(model, Ensemble) and state['epoch'] == '17+27'
    assert [m['epoch'] for m in state['meta']['members']] == [17, 27] and state['meta']['holdout'] == 'set1'
    first = torch.from_numpy(codec.encode(np.full((2, 43), 0.4)).astype(np.float32))
    # By hand: each member steps from the same input; the mean of their probabilities is the next input.
    rates = net_a.feedback_rates(0.0)
    steps = [net.stepper() for net in (net_a, net_b)]
    states = [net.initial_state(2) for net in (net_a, net_b)]
    x, out = first, [first]
    with torch.no_grad():
        for _ in range(11):
            ys = []
            for i, step in enumerate(steps):
                states[i], log_y = step(states[i], x)
                ys.append(log_y.exp())
            y = (ys[0] + ys[1]) / 2
            out.append(y)
            x = torch.lerp(y, first, rates) if torch.is_tensor(rates) else y
    expected = torch.stack(out, 1)
    generated = model.generate(first, 12)
    torch.testing.assert_close(generated, expected, atol=1e-6, rtol=1e-5)
    for lo, hi in group_bounds(codec.softmax_groups):      # each SOM group still a distribution
        torch.testing.assert_close(generated[:, 1:, lo:hi].sum(-1), torch.ones(2, 11))
    alone = net_a.generate(first, 12)
    assert (generated - alone).abs().max() > 1e-3         # not one member's trajectory
    # The robot's controller runs it as any network.
    plan = MTRNNController(path).plan(layout.denormalise(np.full(43, 0.4)), 12)
    assert plan.shape == (11, 35) and np.isfinite(plan).all()


def test_an_ensemble_refuses_members_with_other_codecs_or_io(tmp_path):
    codec = fitted_codec()
    a, _ = saved(tmp_path / 'a.pt', codec, 1)
    other, _ = saved(tmp_path / 'other.pt', fitted_codec(seed=5), 2)
    with pytest.raises(ValueError, match='other SOM codecs'):
        save_ensemble([a, other], tmp_path / 'e.pt')
    assert not (tmp_path / 'e.pt').exists()
    one = MTRNN(MTRNNConfig(io_groups=(4, 4), n_fast=3, n_slow=2))
    with pytest.raises(ValueError, match='io_groups'):
        Ensemble([one, MTRNN(MTRNNConfig(io_groups=(4, 5), n_fast=3, n_slow=2))])
    with pytest.raises(ValueError, match='two networks or more'):
        Ensemble([one])
