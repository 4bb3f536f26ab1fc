"""Baseline recurrent networks for the paper's future-work question: LSTM, GRU and a single-timescale CTRNN.

Each has the MTRNN's interface and task: the IO layer is the SOM groups (softmax
per group), the loss is the same KL divergence, training mixes prediction and
target by the feedback rate r, generation is closed loop from the first step.
Only the recurrent core differs:

- ``lstm`` / ``gru``: a gated cell (PyTorch's LSTMCell / GRUCell) reads the IO
  activities; a linear readout gives the IO potentials. PyTorch's own
  initialisation (the MTRNN's +-0.025 starves the gates). Gradients by autograd.
- ``ctrnn``: the MTRNN with one context layer and one time constant: every
  context unit has tau = the MTRNN's fast tau, full connectivity IO<->context
  (``ctrnn_config``), sized to the MTRNN's parameters. It is an MTRNN in every other respect.

``matched_hidden`` sizes a baseline so that its parameters are about the
MTRNN's, which is how the paper's question is fair.
"""
from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from .mtrnn import MTRNN, MTRNNConfig, closed_loop, config_dict, group_bounds, log_softmax_groups, unroll

KINDS = ('mtrnn', 'lstm', 'gru', 'ctrnn')


@dataclass
class GatedConfig:
    """A gated baseline: its kind, the SOM groups and the hidden size."""

    kind: str = 'lstm'                 # 'lstm' or 'gru'
    io_groups: tuple = (64, 64, 576)
    hidden: int = 160
    feedback_rate: float = 0.1
    seed: int = 0

    @property
    def n_io(self) -> int:
        return int(sum(self.io_groups))

    def as_dict(self) -> dict:
        return config_dict(self)


class GatedRNN(nn.Module):
    """LSTM or GRU core with the MTRNN's IO layer, loss and feedback rate."""

    def __init__(self, config: GatedConfig):
        super().__init__()
        if config.kind not in ('lstm', 'gru'):
            raise ValueError(f"GatedConfig.kind must be 'lstm' or 'gru', not {config.kind!r}")
        self.config = cfg = config
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(cfg.seed)
            cell = nn.LSTMCell if cfg.kind == 'lstm' else nn.GRUCell
            self.cell = cell(cfg.n_io, cfg.hidden)
            self.readout = nn.Linear(cfg.hidden, cfg.n_io)
        states = 2 if cfg.kind == 'lstm' else 1                  # (h, c) or h
        self.s0 = nn.Parameter(torch.zeros(states, cfg.hidden))  # one learned shared initial state
        self.groups = group_bounds(cfg.io_groups)

    def log_softmax_groups(self, u_io: torch.Tensor) -> torch.Tensor:
        return log_softmax_groups(u_io, self.groups)

    def initial_state(self, batch: int):
        s = self.s0[:, None].expand(-1, batch, -1)
        return (s[0], s[1]) if self.config.kind == 'lstm' else s[0]

    def predict(self, state, x_io: torch.Tensor):
        """One step: the new state and the log IO prediction of the next step."""
        state = self.cell(x_io, state)
        h = state[0] if self.config.kind == 'lstm' else state
        return state, self.log_softmax_groups(self.readout(h))

    def stepper(self):
        """One step, as ``MTRNN.stepper``: ``predict(state, x_io) -> (state, log y)``."""
        return self.predict

    def feedback_rates(self, r: float) -> float:
        """The same feedback rate for every IO unit."""
        return r

    def context(self, state) -> torch.Tensor:
        """The hidden activity (what the MTRNN's context layers are), for analysis."""
        return torch.cat(state, -1) if self.config.kind == 'lstm' else state

    def forward(self, targets: torch.Tensor, feedback_rate: float | None = None,
                sequence_ids: torch.Tensor | None = None, return_states: bool = False,
                entropy: torch.Tensor | None = None, fused: bool = True):
        r = self.config.feedback_rate if feedback_rate is None else feedback_rate
        return unroll(self, self.initial_state(targets.shape[0]), targets, r, return_states, entropy)

    def generate(self, first: torch.Tensor, steps: int, return_states: bool = False):
        return closed_loop(self, first, steps, return_states)


def ctrnn_config(reference: MTRNNConfig) -> MTRNNConfig:
    """A single-timescale CTRNN of about ``reference``'s parameters: one fully connected context layer
    with the fast tau (fewer units than Cf + Cs, since IO<->context is not masked)."""
    target = parameter_count(MTRNN(reference))
    io = reference.n_io
    units = 1
    while (io + units + 1) ** 2 + (io + units + 1) + (units + 1) <= target:   # W, b and the initial state
        units += 1
    d = reference.as_dict()
    d.update(io_groups=tuple(reference.io_groups), n_fast=units, n_slow=0)
    return MTRNNConfig(**d)


def parameter_count(model: nn.Module) -> int:
    """Trainable parameters; the MTRNN's masked IO<->Cs weights do not count."""
    total = sum(p.numel() for p in model.parameters())
    if isinstance(model, MTRNN):
        total -= int((model.mask == 0).sum())
    return total


def matched_hidden(kind: str, reference: MTRNNConfig) -> int:
    """The hidden size at which a ``kind`` baseline has about the reference MTRNN's parameters."""
    target = parameter_count(MTRNN(reference))
    io, gates = reference.n_io, 4 if kind == 'lstm' else 3
    states = 2 if kind == 'lstm' else 1

    def count(h):   # cell weights and two biases, readout, learned initial state
        return gates * h * (io + h) + 2 * gates * h + h * io + io + states * h
    h = 1
    while count(h + 1) <= target:
        h += 1
    return h


def build(kind: str, reference: MTRNNConfig) -> nn.Module:
    """A model of ``kind`` sized like ``reference`` (an MTRNNConfig with the codec's IO groups)."""
    if kind == 'mtrnn':
        return MTRNN(reference)
    if kind == 'ctrnn':
        return MTRNN(ctrnn_config(reference))
    if kind in ('lstm', 'gru'):
        return GatedRNN(GatedConfig(kind=kind, io_groups=tuple(reference.io_groups),
                                    hidden=matched_hidden(kind, reference),
                                    feedback_rate=reference.feedback_rate, seed=reference.seed))
    raise ValueError(f'model kind must be one of {", ".join(KINDS)}, not {kind!r}')


def from_config(d: dict) -> nn.Module:
    """Rebuild a model from the config dict a checkpoint holds (an MTRNN's has no 'kind'; an ensemble's
    lists its members', ``ensemble``)."""
    d = dict(d)
    if d.get('kind') == 'ensemble':
        from .ensemble import Ensemble
        return Ensemble([from_config(m) for m in d['members']])
    d['io_groups'] = tuple(d['io_groups'])
    if d.get('kind') in ('lstm', 'gru'):
        return GatedRNN(GatedConfig(**d))
    return MTRNN(MTRNNConfig(**d))
