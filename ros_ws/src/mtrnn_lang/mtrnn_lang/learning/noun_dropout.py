"""Noun dropout: the noun withheld from the network's input for a share of the training sequences.

The teacher's motion hardly depends on the noun (`mtrnn-lang dataset info`): over the nine nouns of one verb
at one location the demonstrations differ by an RMS of 0.013-0.040 (grasp and lift the most, the object's
size), against 0.14 between the verbs of one noun. A network that generalises to an untrained verb-noun
combination should so act mostly on the verb and the location and take from the noun only what it changes.
With ``noun_dropout`` p (TrainConfig), each epoch a share p of the training sequences, drawn from the seed
and the epoch alone, has the noun's part of the factorised language code replaced in the input by the
uniform distribution (the code of no noun in particular), while the loss stays against the demonstration:
the network learns each verb's motion at each location without its noun, and the noun's part as a correction
to it (word dropout in language models; modality dropout in multimodal learning).
"""
from __future__ import annotations

from typing import Callable

import numpy as np
import torch


def noun_units(codec) -> slice:
    """The noun's IO units of ``codec``: the second part of its factorised language map."""
    som = codec.soms['language']
    if codec.language_code != 'factorised':
        raise ValueError('noun_dropout needs the factorised language code (language_code: factorised): '
                         'the joint 2-D map has no units of the noun alone')
    start = codec.groups['language'].start
    return slice(start + int(som.bounds[1]), start + int(som.bounds[2]))


class NounDropout:
    """Training's inputs with the noun withheld: ``inputs(epoch)`` is ``base(epoch)`` (or the stored
    ``targets``) with the noun's units of a share ``p`` of the sequences set to 1 / units, the rest as
    the targets have them; stored as ``targets`` are (the training loop's step-major copy)."""

    def __init__(self, codec, targets: torch.Tensor, p: float, seed: int = 0,
                 base: Callable[[int], torch.Tensor] | None = None):
        if not 0 < p <= 1:
            raise ValueError(f'noun_dropout is a share of the sequences, in (0, 1], not {p}')
        self.units, self.p, self.seed, self.targets, self.base = noun_units(codec), float(p), int(seed), targets, base
        self.buffer = None if base is not None else torch.empty_strided(
            targets.shape, targets.stride(), dtype=targets.dtype, device=targets.device).copy_(targets)

    def dropped(self, epoch: int) -> torch.Tensor:
        """The indices of the sequences whose noun is withheld in ``epoch``."""
        rng = np.random.default_rng([self.seed, epoch, 0x4E])      # apart from the input noise's draw
        return torch.from_numpy(np.flatnonzero(rng.random(self.targets.shape[0]) < self.p))

    def __call__(self, epoch: int) -> torch.Tensor:
        out = self.buffer if self.base is None else self.base(epoch)
        noun = self.units
        out[..., noun] = self.targets[..., noun]                    # last epoch's dropped sequences back
        rows = self.dropped(epoch).to(out.device)
        out[rows, :, noun] = 1.0 / (noun.stop - noun.start)
        return out
