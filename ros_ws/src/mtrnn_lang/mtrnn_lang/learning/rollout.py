"""Closed-loop rollouts: encode the first step, generate, decode (what evaluation, figures and metrics run).

A network sees only the first step of a sequence (command, head, torso and arm
posture, normalised) and runs on its own predictions for the rest (the paper's
r = 0); its outputs are decoded through the SOMs and clipped to the joint
limits, as the controller does on the robot.
"""
from __future__ import annotations

import numpy as np
import torch

# How network outputs are decoded through the SOMs: the log-linear inverse (exact on codes that
# encode() made). The probability-weighted mean of the prototypes has a smaller RMS on imperfect
# outputs, but it is biased towards the map's centre: replaying even perfect codes decoded that way,
# the iCub no longer lifts or pushes (0 of 6 lift/push demonstrations against 6 of 6), and a network
# after 300 epochs achieved 0 of 24 actions with it against 6 of 24 with the log-linear inverse.
OUTPUT_DECODE = 'loglinear'


def encode_first(codec, first: np.ndarray) -> torch.Tensor:
    """SOM codes (N, io) of first steps (N, 43), normalised, as the network's float32 input."""
    return torch.from_numpy(codec.encode(np.asarray(first, dtype=np.float64)).astype(np.float32))


def rollout(model, codec, first: np.ndarray, steps: int, method: str = OUTPUT_DECODE) -> np.ndarray:
    """Generated sequences (N, steps, 43) from first steps (N, 43), decoded and clipped to [0, 1]."""
    gen = model.generate(encode_first(codec, first), steps).numpy().astype(np.float64)
    # Joints cannot leave their limits: decoded values are clipped to [0, 1], as the controller does.
    decoded = codec.decode(gen.reshape(-1, gen.shape[-1]), method).reshape(len(first), steps, -1)
    return np.clip(decoded, 0.0, 1.0)


def closed_loop_rms(model, codec, steps: np.ndarray, method: str = OUTPUT_DECODE,
                    dims: slice = slice(2, None)) -> np.ndarray:
    """Per-step RMS (T,) of closed-loop generation from step 0 against ``steps`` (N, T, 43).

    Normalised units, decoded through the SOMs, over ``dims`` of the 43-number step: by default
    the 41 joints (vision and motor); layout.MODALITIES['motor'] for the motor output alone.
    """
    decoded = rollout(model, codec, steps[:, 0], steps.shape[1], method)
    err = (decoded[..., dims] - steps[..., dims]) ** 2
    return np.sqrt(err.mean(axis=(0, 2)))
