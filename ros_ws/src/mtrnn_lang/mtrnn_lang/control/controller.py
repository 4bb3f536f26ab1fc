"""Closed-loop generation for the robot: a trained network and its SOM codec behind a step-by-step API.

No rclpy: the controller node is a thin adapter. ``start(first)`` takes the
first step (command, head, torso and arm posture, raw units) and ``step()``
returns the next joint targets in radians, 100 times for one action. Each step
is the network's own ``stepper()`` (the step that generation runs), an MTRNN's
or a baseline's. Generation is closed loop in the network (the paper's r = 0);
with ``feedback`` the measured joint state replaces the network's own vision
and motor prediction at each step (off by default, as in the paper).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from icub_sim_bridge.names import STEPS
from som_codec import layout

from ..learning.checkpoint import load_network
from ..learning.rollout import OUTPUT_DECODE


class MTRNNController:
    """One trained run (checkpoint with its SOMs), generating one action at a time (an MTRNN or a baseline)."""

    def __init__(self, checkpoint: str | Path, feedback: bool = False):
        self.model, self.codec, _ = load_network(Path(checkpoint))
        self.feedback = feedback
        self.lo, self.hi = layout.limits()
        # One throw-away step first: PyTorch's first call is slow, and the first step of an action is timed.
        self.plan((self.lo + self.hi) / 2, steps=2)
        self._state = None
        self.t = 0

    def start(self, first_raw: np.ndarray) -> None:
        """Begin an action from the 43 raw numbers of its first step (verb, noun, 41 joints in radians)."""
        code = self.codec.encode(np.clip(layout.normalise(np.asarray(first_raw, dtype=np.float64)), 0, 1))
        self._first = self._x = torch.from_numpy(code[None].astype(np.float32))
        # Generation mixes the first step back in by the model's feedback rates: 1 for the command's
        # group with command_every_step, otherwise none (the paper's closed loop).
        rates = self.model.feedback_rates(0.0)
        self._rates = rates.float() if torch.is_tensor(rates) else None
        self._predict = self.model.stepper()          # weights prepared once per action
        self._state = self.model.initial_state(1)
        self.t = 0

    @torch.no_grad()
    def step(self, measured_joints: np.ndarray | None = None) -> np.ndarray:
        """The next torso and arm targets (35, radians, layout.MOTOR order); advances one 50 ms step."""
        if self._state is None:
            raise RuntimeError('start() an action first')
        if self.feedback and measured_joints is not None:
            raw = np.concatenate([[0.0, 0.0], measured_joints])
            code = self.codec.encode(np.clip(layout.normalise(raw), 0, 1))
            lang = self.codec.groups['language']
            code[lang] = self._x[0, lang].double().numpy()
            self._x = torch.from_numpy(code[None].astype(np.float32))
        self._state, log_y = self._predict(self._state, self._x)
        y = log_y.exp()
        self._x = y if self._rates is None else torch.lerp(y, self._first, self._rates)
        self.t += 1
        out = y[0].double().numpy()
        motor = np.clip(self.codec.decode_modality(out, 'motor', OUTPUT_DECODE), 0.0, 1.0)
        return motor * (self.hi[_MOTOR] - self.lo[_MOTOR]) + self.lo[_MOTOR]

    def plan(self, first_raw: np.ndarray, steps: int = STEPS) -> np.ndarray:
        """Torso and arm targets of a whole action (steps - 1, 35), radians."""
        self.start(first_raw)
        return np.stack([self.step() for _ in range(steps - 1)])


_MOTOR = layout.MODALITIES['motor']
