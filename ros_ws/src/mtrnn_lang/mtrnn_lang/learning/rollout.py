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
    return decode_outputs(codec, model.generate(encode_first(codec, first), steps), method)


def decode_outputs(codec, codes: torch.Tensor, method: str = OUTPUT_DECODE) -> np.ndarray:
    """Network outputs (N, T, io) decoded through the SOMs to steps (N, T, 43), clipped to [0, 1]: joints
    cannot leave their limits, as the controller clips them."""
    gen = codes.numpy().astype(np.float64)
    return np.clip(codec.decode(gen.reshape(-1, gen.shape[-1]), method).reshape(*gen.shape[:2], -1), 0.0, 1.0)


def rms_table(model, codec, steps: np.ndarray, method: str = OUTPUT_DECODE, dims: slice = slice(2, None),
              span: int = 20) -> dict:
    """The closed-loop RMS as the paper tabulates it, against ``steps`` (N, T, 43) generated from step 0.

    Over the generated steps only (1 .. T-1; step 0 is given): 'all', the RMS over all of them, and
    'ranges', the RMS over each ``span`` of them (steps 1-20, 21-40, ..., 81-99), of the decoded
    values ``dims`` of the 43-number step (by default the 41 joints; layout.MODALITIES['motor'] for
    the motor output alone). The unit is ours: joints normalised by their limits to [0, 1]; the
    paper does not say what its unit is.
    """
    decoded = rollout(model, codec, steps[:, 0], steps.shape[1], method)
    per_step = ((decoded[:, 1:, dims] - steps[:, 1:, dims]) ** 2).mean(axis=(0, 2))    # (T - 1,)
    return {'all': float(np.sqrt(per_step.mean())),
            'ranges': [float(np.sqrt(per_step[a:a + span].mean())) for a in range(0, len(per_step), span)]}


def one_step_rms(model, codec, steps: np.ndarray, method: str = OUTPUT_DECODE, dims: slice = slice(2, None)) -> dict:
    """How closely the network predicts the next step from the demonstration's own (feedback rate 1).

    'network': the RMS of its decoded predictions of steps 1 .. T-1 of ``steps`` (N, T, 43), each made
    with the demonstrated steps as its input; 'hold': that of repeating the current step instead, a
    baseline that knows nothing of the motion. Closed loop (``rms_table``) adds the drift of running on
    its own predictions; a one-step RMS near the closed-loop one says the error is in the prediction
    itself (on the paper's 2-D motor map, the code: docs/model.md), not in the drift.
    """
    from .mtrnn import teacher_forced
    x = np.asarray(steps, dtype=np.float64)
    codes = torch.from_numpy(codec.encode(x).astype(np.float32))
    predicted = decode_outputs(codec, teacher_forced(model, codes), method)
    rms = lambda a, b: float(np.sqrt(((a[..., dims] - b[..., dims]) ** 2).mean()))  # noqa: E731
    return {'network': rms(predicted, x[:, 1:]), 'hold': rms(x[:, :-1], x[:, 1:])}
