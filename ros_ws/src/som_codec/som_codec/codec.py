"""The three SOMs of the paper, one per modality, as one codec for the 43-number time step.

language (verb, noun), vision (the 6 head joints: object location) and motor
(torso and both arms, 35 joints) each have a map; a step's code is the
concatenation of the three distributions (four with a factorised language map:
the verb's and the noun's; one per joint with a factorised motor map), the
MTRNN's IO layer (a softmax per distribution, ``softmax_groups``). The default
sizes, 8x8 + 8x8 + 24x24 = 704 units, are the IO size of the paper's network.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from . import layout
from .som import SOM, FactorisedSOM, SomConfig, SomFileError, load_npz, map_from_arrays, save_npz


def _default(rows, cols, epochs, temperature=1.0):
    return field(default_factory=lambda: SomConfig(rows=rows, cols=cols, epochs=epochs, temperature=temperature))


@dataclass
class CodecConfig:
    """One SomConfig per modality."""

    language: SomConfig = _default(8, 8, 60)
    vision: SomConfig = _default(8, 8, 6)
    motor: SomConfig = _default(24, 24, 6)
    max_samples: int = 50000   # at most this many time steps per map, drawn evenly (486 x 100 fit)
    # 'joint': one 2-D map of (verb, noun), as the paper; 'factorised': a 1-D map for the verb and one for
    # the noun, the language map's units shared between them, each with its own softmax (som.FactorisedSOM).
    language_code: str = 'joint'
    # 'joint': one 2-D map of the 35 torso and arm joints, as the paper; 'factorised': a 1-D map per joint of
    # motor_joint's units (16 each: 560 units against the paper's 576), each with its own softmax, its
    # prototypes evenly spread over the joint's recorded range (FactorisedSOM.fit, spread 'even'). On the
    # 2-D map most directions of the 35-joint posture barely change the code (its Fisher information is
    # the prototypes' spread under the code, large along the map's two axes only), so the KL loss hardly
    # sees an error in them (the network of that map shipped until commit f576047 predicted each trained
    # step from the demonstrated one 2.4 times worse than holding the step: `evaluate`'s one-step RMS);
    # with a map per joint every joint's error is a loss of its own.
    motor_code: str = 'joint'
    motor_joint: SomConfig = _default(1, 16, 6, temperature=2.0)

    def __post_init__(self):
        for name in ('language_code', 'motor_code'):
            if getattr(self, name) not in CODES:
                raise ValueError(f'{name} must be one of {", ".join(CODES)}, not {getattr(self, name)!r}')


CODES = ('joint', 'factorised')   # how a modality's map codes: one map of all its values, or a 1-D map per value


MODALITIES = tuple(layout.MODALITIES)   # ('language', 'vision', 'motor')


class Codec:
    """Encode 43-number steps (normalised) into IO codes and back."""

    def __init__(self, soms: dict[str, SOM | FactorisedSOM], meta: dict | None = None):
        missing = [m for m in MODALITIES if m not in soms]
        if missing:
            raise ValueError(f'codec needs a SOM for {missing}')
        self.soms = soms
        self.meta = dict(meta or {})   # what the maps were fitted on (JSON), e.g. the held-out combinations
        self.groups: dict[str, slice] = {}
        start = 0
        for m in MODALITIES:
            self.groups[m] = slice(start, start + soms[m].units)
            start += soms[m].units
        self.io_size = start

    @property
    def softmax_groups(self) -> tuple[int, ...]:
        """The IO layer's softmax groups, in order: one per map (one per part of a factorised map: two for the
        language, 35 for the motor joints)."""
        return tuple(n for m in MODALITIES for n in self.soms[m].softmax_groups)

    @property
    def language_code(self) -> str:
        """'factorised' or 'joint' (CodecConfig.language_code): how this codec's language map codes."""
        return self.code('language')

    @property
    def motor_code(self) -> str:
        """'factorised' or 'joint' (CodecConfig.motor_code): how this codec's motor map codes."""
        return self.code('motor')

    def code(self, modality: str) -> str:
        """'factorised' (a 1-D map per value) or 'joint' (one map of them all): how ``modality``'s map codes."""
        return 'factorised' if isinstance(self.soms[modality], FactorisedSOM) else 'joint'

    @classmethod
    def fit(cls, steps: np.ndarray, config: CodecConfig | None = None, log=print) -> 'Codec':
        """Train the three maps on normalised sequences ``steps`` (N, T, 43) (training combinations only)."""
        cfg = config or CodecConfig()
        flat = np.asarray(steps, dtype=np.float64).reshape(-1, layout.STEP_DIM)
        soms = {}
        for m in MODALITIES:
            data = flat[:, layout.MODALITIES[m]]
            even = m == 'motor' and cfg.motor_code == 'factorised'   # spread from all values, extremes included
            if m == 'language':
                data = np.unique(data.round(6), axis=0)  # one point per verb-noun combination
            elif len(data) > cfg.max_samples and not even:
                data = data[np.linspace(0, len(data) - 1, cfg.max_samples).astype(int)]
            t0 = time.perf_counter()
            if even:                                                   # a 1-D map of motor_joint's units per joint
                units = cfg.motor_joint.rows * cfg.motor_joint.cols
                each = replace(cfg.motor_joint, rows=data.shape[1], cols=units)
                soms[m] = FactorisedSOM.fit(data, each, spread='even')
            else:
                kind = FactorisedSOM if m == 'language' and cfg.language_code == 'factorised' else SOM
                soms[m] = kind.fit(data, getattr(cfg, m))
            if log:
                s = soms[m]
                log(f'  {m:8s} SOM {s.shape} on {len(data)} {"combinations" if m == "language" else "samples"}: '
                    f'{time.perf_counter() - t0:.1f} s, quantisation error {s.quantisation_error(data):.4f}, '
                    f'topographic error {s.topographic_error(data):.3f}')
        return cls(soms)

    def encode(self, steps: np.ndarray) -> np.ndarray:
        """IO codes (..., io_size) of normalised steps (..., 43)."""
        steps = np.asarray(steps, dtype=np.float64)
        return np.concatenate([self.soms[m].encode(steps[..., layout.MODALITIES[m]]) for m in MODALITIES], axis=-1)

    def decode(self, codes: np.ndarray, method: str = 'loglinear') -> np.ndarray:
        """Normalised steps (..., 43) from IO codes (..., io_size)."""
        codes = np.asarray(codes, dtype=np.float64)
        return np.concatenate([self.soms[m].decode(codes[..., self.groups[m]], method) for m in MODALITIES],
                              axis=-1)

    def decode_modality(self, codes: np.ndarray, modality: str, method: str = 'loglinear') -> np.ndarray:
        """One modality's values from full IO codes (..., io_size), e.g. 'motor' for the controller."""
        return self.soms[modality].decode(np.asarray(codes, dtype=np.float64)[..., self.groups[modality]], method)

    def arrays(self) -> dict[str, np.ndarray]:
        """Every map's arrays, keyed '<modality>/<name>' (the .npz file's and a checkpoint's layout)."""
        arrays = {}
        for m in MODALITIES:
            arrays.update(self.soms[m].arrays(f'{m}/'))
        return arrays

    def save(self, path: str | Path) -> None:
        import json
        save_npz(path, {'format_version': np.array(1), 'meta_json': np.array(json.dumps(self.meta)), **self.arrays()})

    @classmethod
    def load(cls, path: str | Path) -> 'Codec':
        arrays = load_npz(path)
        soms = {m: map_from_arrays(arrays, f'{m}/', where=f'{path} ({m})') for m in MODALITIES}
        for m in MODALITIES:
            want = layout.MODALITIES[m].stop - layout.MODALITIES[m].start
            if soms[m].dim != want:
                raise SomFileError(f'{path}: the {m} SOM has {soms[m].dim} inputs, the 43-number layout gives {want}')
        import json
        return cls(soms, json.loads(str(arrays['meta_json'])) if 'meta_json' in arrays else {})
