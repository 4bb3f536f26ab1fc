"""Closed-loop generation for the robot: the MTRNN and the SOM codec behind a step-by-step API.

No rclpy: the controller node is a thin adapter. ``start(first)`` takes the
first step (command, head, torso and arm posture, raw units) and
``step()`` returns the next joint targets in radians, 100 times for one action.
Generation is closed loop in the network (the paper's r = 0); with
``feedback`` the measured joint state replaces the network's own vision and
motor prediction at each step (off by default, as in the paper).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from som_codec import layout

from .mtrnn import MTRNN
from .training import OUTPUT_DECODE, codec_from_arrays, load_checkpoint


class MTRNNController:
    """One trained run (checkpoint with its SOMs), generating one action at a time (an MTRNN or a baseline)."""

    def __init__(self, checkpoint: str | Path, feedback: bool = False):
        state = load_checkpoint(Path(checkpoint))
        self.model = state['model_obj'].eval()
        self.codec = codec_from_arrays(state['codec_arrays'])
        self.feedback = feedback
        self.lo, self.hi = layout.limits()
        self._u = None
        self._x = None
        self.t = 0

    def start(self, first_raw: np.ndarray) -> None:
        """Begin an action from the 43 raw numbers of its first step (verb, noun, 41 joints in radians)."""
        code = self.codec.encode(np.clip(layout.normalise(np.asarray(first_raw, dtype=np.float64)), 0, 1))
        m = self.model
        self._x = self._first = code
        # Generation mixes the first step back in by the model's feedback rates: 1 for the command's
        # group with command_every_step, otherwise none (the paper's closed loop).
        rates = m.feedback_rates(0.0) if isinstance(m, MTRNN) else 0.0
        self._first_rates = rates.double().numpy() if torch.is_tensor(rates) else None
        self.t = 0
        if not isinstance(m, MTRNN):                          # a baseline network: torch, step by step
            self._u = m.initial_state(1)
            return
        # One step is a 1 x N product: numpy does it without torch's per-op overhead (same equations),
        # in float32 as the network was trained (the weights are 3 MB instead of 6, read every step).
        self._wt = m.weights().detach().float().numpy().copy()
        self._b = m.b.detach().double().numpy()
        self._inv_tau = m.inv_tau.double().numpy()
        self._u = m.initial_potentials(1).detach().double().numpy()[0]

    def step(self, measured_joints: np.ndarray | None = None) -> np.ndarray:
        """The next torso and arm targets (35, radians, layout.MOTOR order); advances one 50 ms step."""
        if self._u is None:
            raise RuntimeError('start() an action first')
        if self.feedback and measured_joints is not None:
            raw = np.concatenate([[0.0, 0.0], measured_joints])
            code = self.codec.encode(np.clip(layout.normalise(raw), 0, 1))
            lang = self.codec.groups['language']
            code[lang] = self._x[lang]
            self._x = code
        if isinstance(self.model, MTRNN):
            out = self._mtrnn_step()
        else:
            with torch.no_grad():
                self._u, log_y = self.model.predict(self._u, torch.from_numpy(self._x[None].astype(np.float32)))
            out = log_y[0].double().exp().numpy()
        self._x = out if self._first_rates is None else out + self._first_rates * (self._first - out)
        self.t += 1
        motor = np.clip(self.codec.decode_modality(out, 'motor', OUTPUT_DECODE), 0.0, 1.0)
        return motor * (self.hi[_MOTOR] - self.lo[_MOTOR]) + self.lo[_MOTOR]

    def _mtrnn_step(self) -> np.ndarray:
        io_n = self.model.config.n_io
        ctx = 1.0 / (1.0 + np.exp(-self._u[io_n:]))
        pre = np.concatenate([self._x, ctx]).astype(np.float32) @ self._wt + self._b
        self._u = self._u + self._inv_tau * (pre - self._u)
        out = np.empty(io_n)
        for a, b in self.model.groups:                       # softmax within each SOM group
            e = np.exp(self._u[a:b] - self._u[a:b].max())
            out[a:b] = e / e.sum()
        return out

    def plan(self, first_raw: np.ndarray, steps: int = 100) -> np.ndarray:
        """Torso and arm targets of a whole action (steps - 1, 35), radians."""
        self.start(first_raw)
        return np.stack([self.step() for _ in range(steps - 1)])


_MOTOR = layout.MODALITIES['motor']
