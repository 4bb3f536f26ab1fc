"""Model averaging: several trained networks acting as one.

At every step each member predicts the next step from the same input; the
ensemble's prediction is the mean of their probabilities, per SOM group (each
group's softmax stays a distribution), and that mean is every member's next
input. So the members run the closed loop together, on one shared trajectory,
rather than each on its own. Networks trained from different seeds on the same
data err in different directions; their mean errs less (Hansen and Salamon,
"Neural network ensembles", 1990; Lakshminarayanan et al., "Deep ensembles",
2017).

An ensemble is saved as a checkpoint like any network's (``save_ensemble``):
`evaluate`, the controller and the demo load it unchanged. Its members must
share the SOM codec (the codecs are trained from the data with their own seed,
so runs on the same recording do) and the IO layout.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from torch import nn


class Ensemble(nn.Module):
    """Members (MTRNNs or baselines) with one IO layout, acting as one network (the closed-loop interface
    of ``mtrnn.MTRNN``: ``initial_state``, ``stepper``, ``context``, ``feedback_rates``, ``generate``)."""

    def __init__(self, members: list[nn.Module]):
        super().__init__()
        if len(members) < 2:
            raise ValueError(f'an ensemble needs two networks or more, got {len(members)}')
        first = members[0].config
        for m in members[1:]:
            for field in ('io_groups', 'command_every_step', 'command_groups'):
                if getattr(m.config, field, None) != getattr(first, field, None):
                    raise ValueError(f'the networks differ in {field} ({getattr(first, field, None)} and '
                                     f'{getattr(m.config, field, None)}): an ensemble\'s members share their IO')
        self.members = nn.ModuleList(members)
        self.config = first            # what callers read: io_groups, command_every_step

    def feedback_rates(self, r: float):
        return self.members[0].feedback_rates(r)

    def initial_state(self, batch: int) -> tuple:
        return tuple(m.initial_state(batch) for m in self.members)

    def stepper(self):
        """``predict(states, x_io) -> (states(t+1), log of the members' mean probabilities)``."""
        steps = [m.stepper() for m in self.members]

        def predict(states, x_io):
            new, total = [], None
            for step, state in zip(steps, states):
                state, log_y = step(state, x_io)
                new.append(state)
                total = log_y.exp() if total is None else total.add_(log_y.exp())
            return tuple(new), total.div_(len(steps)).log_()
        return predict

    def context(self, states) -> torch.Tensor:
        """The members' context activities side by side."""
        return torch.cat([m.context(s) for m, s in zip(self.members, states)], dim=-1)

    def generate(self, first: torch.Tensor, steps: int, return_states: bool = False):
        from .mtrnn import closed_loop
        return closed_loop(self, first, steps, return_states)


def ensemble_config(configs: list[dict]) -> dict:
    """The checkpoint config of an ensemble of networks with these configs (``baselines.from_config``)."""
    return {'kind': 'ensemble', 'io_groups': list(configs[0]['io_groups']), 'members': configs}


def save_ensemble(checkpoints: list[Path], out: Path) -> Path:
    """One checkpoint at ``out`` that is the ensemble of these networks' checkpoints (no optimiser state).

    Its codec is the members' (refused unless they share it), its epoch the members' epochs ("900+850"),
    its meta the first member's with 'members' (each checkpoint and epoch) added."""
    from .checkpoint import _atomic_save, load_checkpoint
    states = [load_checkpoint(p) for p in checkpoints]
    codec = states[0]['codec_arrays']
    for path, s in zip(checkpoints[1:], states[1:]):
        same = s['codec_arrays'].keys() == codec.keys() and all(
            np.array_equal(s['codec_arrays'][k], codec[k]) for k in codec)
        if not same:
            raise ValueError(f'{path} has other SOM codecs than {checkpoints[0]}: an ensemble\'s members must '
                             f'share them (train them on the same recording)')
    model = Ensemble([s['model_obj'] for s in states])
    meta = dict(states[0].get('meta') or {})
    meta['members'] = [{'checkpoint': str(p), 'epoch': s['epoch']} for p, s in zip(checkpoints, states)]
    state = {'config': ensemble_config([s['config'] for s in states]), 'model': model.state_dict(),
             'optimizer': {}, 'epoch': '+'.join(str(s['epoch']) for s in states), 'history': [],
             'train_config': states[0].get('train_config', {}), 'codec': states[0]['codec'], 'meta': meta}
    out.parent.mkdir(parents=True, exist_ok=True)
    _atomic_save(state, out)
    return out
