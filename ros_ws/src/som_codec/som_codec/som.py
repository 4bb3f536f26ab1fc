"""A 2-D Kohonen Self-Organizing Map with soft encoding and exact decoding (paper section on SOMs).

Training is the mini-batch form of Kohonen's rule, w_j += lr * h(c, j) (x - w_j)
(paper equation "som_update"), with the best matching unit c = argmin ||x - w_j||,
a Gaussian neighbourhood h on the map grid whose width sigma decays
exponentially, as does the learning rate lr; each batch applies the
neighbourhood-weighted mean of its samples, so it is vectorised.

``encode`` turns a value into a distribution over the units, softmax of
-||x - w_j||^2 / T. The temperature T is ``temperature`` times the mean squared
distance between neighbouring prototypes, so the code is sparse (a few units
around the BMU) whatever the data's scale.

``decode`` inverts it. Since log p_j = -||x - w_j||^2 / T - log Z, the log
probabilities are linear in x: log p_j + ||w_j||^2 / T = (2/T) w_j . x + c.
A least-squares fit over the units that carry the distribution (weighted by
p_j, with a small ridge towards the probability-weighted prototype mean)
recovers x; for a code that ``encode`` made it is exact up to rounding, so the
codec does not bound the system's accuracy. That exactness rests on the small
probabilities far from the peak, which a network's imperfect output does not
reproduce; such a distribution (one that no value encodes to) is fitted over
its few most probable units only, with a stronger ridge, and kept within
their range widened by half. ``decode(p, method='mean')`` gives the plain
probability-weighted prototypes.

Saved as .npz (no pickle) with a format version; loading checks it.
"""
from __future__ import annotations

import math
import zipfile
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np

FORMAT_VERSION = 1

# The log-linear decode (SOM.decode). A code that encode() made is fitted exactly over its EXACT_TOP
# most probable units; an imperfect one over its LOCAL_TOP units, with a ridge towards the
# probability-weighted mean of all prototypes.
# Measured on the shipped network's closed-loop outputs (9x9, set 1 held out, every third sequence),
# the motor RMS against the demonstrations was 0.035 with the exact fit for every distribution (and,
# where inexact, whichever of it, the weighted mean and the best unit's prototype had the code closest
# in KL) and 0.028 with the local fit; over the last 30 steps of lift 0.060 and 0.030. In physics,
# lift ball, grasp cup and push car at 6 locations each: 3/18 and 10/18.
EXACT_TOP, EXACT_RIDGE = 96, 1e-10
LOCAL_TOP, LOCAL_RIDGE = 12, 1e-3


class SomFileError(ValueError):
    """A SOM file is missing, corrupt, of another format version, or of the wrong shape."""


@dataclass
class SomConfig:
    """Map size and training schedule; the defaults suit a few thousand samples."""

    rows: int = 8                  # map height (units)
    cols: int = 8                  # map width (units)
    epochs: int = 20               # passes over the data
    batch: int = 512               # samples per update
    lr_start: float = 0.6          # learning rate at the start ...
    lr_end: float = 0.02           # ... and at the end (exponential decay)
    sigma_start: float = 0.0       # neighbourhood width in units at the start (0: half the map)
    sigma_end: float = 0.6         # ... and at the end
    temperature: float = 1.0       # encode temperature, in mean squared neighbour distances
    seed: int = 0                  # initial prototypes and batch order


class _Map:
    """What every map offers beside encode and decode."""

    def decode_rms(self, x: np.ndarray, method: str = 'loglinear') -> float:
        """RMS of decode(encode(x)) - x over all values and dimensions."""
        x = np.asarray(x, dtype=np.float64).reshape(-1, self.dim)
        return float(np.sqrt(((self.decode(self.encode(x), method) - x) ** 2).mean()))


class SOM(_Map):
    """Prototypes ``weights`` (units, dim) on a rows x cols grid."""

    def __init__(self, config: SomConfig, weights: np.ndarray, temperature: float):
        self.config = config
        self.weights = np.asarray(weights, dtype=np.float64)
        self.temperature = float(temperature)  # absolute T of encode
        self.grid = np.stack(np.unravel_index(np.arange(config.rows * config.cols), (config.rows, config.cols)),
                             axis=1).astype(np.float64)
        self._sq = (self.weights ** 2).sum(axis=1)

    @property
    def units(self) -> int:
        return self.weights.shape[0]

    @property
    def dim(self) -> int:
        return self.weights.shape[1]

    @property
    def shape(self) -> str:
        return f'{self.config.rows}x{self.config.cols}'

    @property
    def softmax_groups(self) -> tuple[int, ...]:
        """The sizes of the distributions a code is made of: one, the map's."""
        return (self.units,)

    # -- training ----------------------------------------------------------------------------------
    @classmethod
    def fit(cls, data: np.ndarray, config: SomConfig | None = None) -> 'SOM':
        """Train a map on ``data`` (n, dim)."""
        cfg = config or SomConfig()
        x = _samples(data)
        rng = np.random.default_rng(cfg.seed)
        units = cfg.rows * cfg.cols
        weights = x[rng.choice(len(x), units, replace=len(x) < units)] + rng.normal(0, 1e-3, (units, x.shape[1]))
        som = cls(cfg, weights, 1.0)
        grid_d2 = ((som.grid[:, None, :] - som.grid[None, :, :]) ** 2).sum(-1)  # (units, units)
        sigma0 = cfg.sigma_start or max(cfg.rows, cfg.cols) / 2
        steps = cfg.epochs * math.ceil(len(x) / cfg.batch)
        step = 0
        w = som.weights
        for _ in range(cfg.epochs):
            order = rng.permutation(len(x))
            for start in range(0, len(x), cfg.batch):
                frac = step / max(steps - 1, 1)
                sigma = sigma0 * (cfg.sigma_end / sigma0) ** frac
                lr = cfg.lr_start * (cfg.lr_end / cfg.lr_start) ** frac
                xb = x[order[start:start + cfg.batch]]
                bmu = _bmu(xb, w, (w ** 2).sum(1))
                h = np.exp(-grid_d2[bmu] / (2 * sigma ** 2))        # (batch, units)
                mass = h.sum(axis=0)                               # (units,)
                target = (h.T @ xb) / np.maximum(mass, 1e-12)[:, None]
                w += lr * np.minimum(mass, 1.0)[:, None] * (target - w)
                step += 1
        som = cls(cfg, w, 1.0)
        som.temperature = cfg.temperature * som.neighbour_distance2()
        return som

    @classmethod
    def even(cls, values: np.ndarray, config: SomConfig) -> 'SOM':
        """A 1-D map (config.rows x config.cols units, one row or column) of one value, its prototypes evenly
        spaced from the least of ``values`` to the greatest (widened to 2e-3 about their middle where they
        span less)."""
        if min(config.rows, config.cols) != 1:
            raise ValueError(f'an evenly spread map is 1-D: one row or one column, not {config.rows}x{config.cols}')
        v = np.asarray(values, dtype=np.float64).ravel()
        low, high = float(v.min()), float(v.max())
        if high - low < 2e-3:
            low, high = (low + high) / 2 - 1e-3, (low + high) / 2 + 1e-3
        som = cls(config, np.linspace(low, high, config.rows * config.cols)[:, None], 1.0)
        som.temperature = config.temperature * som.neighbour_distance2()
        return som

    def neighbour_distance2(self) -> float:
        """Mean squared distance between prototypes of adjacent units."""
        w = self.weights.reshape(self.config.rows, self.config.cols, -1)
        d = []
        if self.config.cols > 1:
            d.append(((w[:, 1:] - w[:, :-1]) ** 2).sum(-1).ravel())
        if self.config.rows > 1:
            d.append(((w[1:] - w[:-1]) ** 2).sum(-1).ravel())
        return float(np.concatenate(d).mean()) if d else 1.0

    # -- codes -------------------------------------------------------------------------------------
    def distances2(self, x: np.ndarray) -> np.ndarray:
        """Squared distances (..., units) from values ``x`` (..., dim) to every prototype."""
        x = np.asarray(x, dtype=np.float64)
        d2 = (x ** 2).sum(-1, keepdims=True) - 2 * x @ self.weights.T + self._sq
        return np.maximum(d2, 0.0)

    def encode(self, x: np.ndarray) -> np.ndarray:
        """Distribution over the units (..., units) for values ``x`` (..., dim)."""
        logits = -self.distances2(x) / self.temperature
        logits -= logits.max(-1, keepdims=True)
        p = np.exp(logits)
        return p / p.sum(-1, keepdims=True)

    def decode(self, p: np.ndarray, method: str = 'loglinear', floor: float = 1e-12) -> np.ndarray:
        """Values (..., dim) whose code is (closest to) the distribution ``p`` (..., units).

        'loglinear': a code that encode() made decodes exactly, by the log-linear fit over its
        EXACT_TOP most probable units (above ``floor`` times the largest probability). Any other
        distribution (an imperfect network output) decodes by the same fit over only its LOCAL_TOP
        most probable units, ridge-regularised towards the probability-weighted prototypes and kept
        within those units' range widened by half: the small probabilities far from the peak pin the exact value down,
        and a network does not reproduce them. 'mean': the probability-weighted prototypes.
        """
        p = np.asarray(p, dtype=np.float64)
        mean = (p / p.sum(-1, keepdims=True)) @ self.weights
        if method == 'mean':
            return mean
        if method != 'loglinear':
            raise ValueError(f"decode method must be 'loglinear' or 'mean', not {method!r}")
        flat_p = p.reshape(-1, self.units)
        flat_mean = mean.reshape(-1, self.dim)
        out = np.empty_like(flat_mean)
        for start in range(0, len(flat_p), 2048):                # batched, in chunks of bounded memory
            rows = slice(start, start + 2048)
            out[rows] = self._decode_rows(flat_p[rows], flat_mean[rows], floor)
        return out.reshape(mean.shape)

    def _decode_rows(self, p: np.ndarray, mean: np.ndarray, floor: float) -> np.ndarray:
        out = self._loglinear(p, mean, floor, EXACT_RIDGE, EXACT_TOP)
        inexact = _kl_rows(p, self.encode(out)) >= 1e-6        # not a code that encode() made
        if inexact.any():
            out[inexact] = self._loglinear(p[inexact], mean[inexact], floor, LOCAL_RIDGE, LOCAL_TOP, widen=0.5)
        return out

    def _loglinear(self, p: np.ndarray, mean: np.ndarray, floor: float, ridge: float, top: int,
                   widen: float | None = None) -> np.ndarray:
        """The weighted, ridge-regularised log-linear fit of rows ``p`` (n, units), all rows at once.

        log p_u = -|x - w_u|^2 / T + c is linear in (x, c): over the ``top`` most probable units
        above ``floor`` times the largest, weighted by p, with a ridge towards the weighted mean.
        Units left out get weight 0. Rows with at most one such unit keep the mean. With ``widen``,
        the fit is kept within the per-dimension range of the units it used, widened by that
        fraction of the range on each side.
        """
        n, T = len(p), self.temperature
        k = min(top, self.units)
        use = np.argpartition(p, self.units - k, axis=1)[:, self.units - k:] if k < self.units \
            else np.broadcast_to(np.arange(self.units), (n, k))
        pu = np.take_along_axis(p, use, axis=1)                                   # (n, k)
        peak = pu.max(1, keepdims=True)                                           # the top units hold the peak
        keep = pu > floor * peak
        W = self.weights[use]                                                     # (n, k, dim)
        A = np.empty((n, k, self.dim + 1))                                        # unknowns: x (dim), c
        A[..., :-1] = W * (2 / T)
        A[..., -1] = 1.0
        sq = self._sq[use]                                                        # |w_u|^2
        y = np.log(np.where(keep, pu, 1.0)) + sq / T
        weight = np.where(keep, pu / peak, 0.0)[..., None]
        # The normal equations of the weighted least squares: one small solve per row.
        weighted = A * weight
        normal = np.swapaxes(weighted, 1, 2) @ A                                  # (n, dim + 1, dim + 1)
        rhs = (weighted * y[..., None]).sum(1)                                    # (n, dim + 1)
        lam = ridge * (4 / T ** 2) * (sq * keep).sum(1) / self.dim                # |2 w_u / T|^2 over kept units
        diag = np.arange(self.dim)
        normal[:, diag, diag] += lam[:, None]
        rhs[:, :-1] += lam[:, None] * mean
        fit = np.linalg.solve(normal, rhs[..., None])[..., 0][:, :-1]
        enough = (keep.sum(1) > 1)[:, None]
        fit = np.where(enough, fit, mean)
        if widen is None:
            return fit
        lows = np.where(keep[..., None], W, np.inf).min(1)
        highs = np.where(keep[..., None], W, -np.inf).max(1)
        span = highs - lows
        return np.where(enough, np.clip(fit, lows - widen * span, highs + widen * span), fit)

    # -- metrics -----------------------------------------------------------------------------------
    def quantisation_error(self, x: np.ndarray) -> float:
        """Mean distance from each value to its best matching prototype."""
        return float(np.sqrt(self.distances2(x).min(-1)).mean())

    def topographic_error(self, x: np.ndarray) -> float:
        """Fraction of values whose two best units are not neighbours on the grid."""
        d2 = self.distances2(x).reshape(-1, self.units)
        best2 = np.argsort(d2, axis=1)[:, :2]
        gap = np.abs(self.grid[best2[:, 0]] - self.grid[best2[:, 1]]).max(axis=1)
        return float((gap > 1).mean())


    # -- files -------------------------------------------------------------------------------------
    def arrays(self, prefix: str = '') -> dict[str, np.ndarray]:
        cfg = asdict(self.config)
        return {f'{prefix}weights': self.weights, f'{prefix}temperature': np.array(self.temperature),
                f'{prefix}config': np.array([cfg[f.name] for f in fields(SomConfig)], dtype=np.float64)}

    @classmethod
    def from_arrays(cls, arrays, prefix: str = '', where: str = '') -> 'SOM':
        try:
            weights = np.asarray(arrays[f'{prefix}weights'], dtype=np.float64)
            temperature = float(arrays[f'{prefix}temperature'])
            raw = np.asarray(arrays[f'{prefix}config'], dtype=np.float64)
        except KeyError as exc:
            raise SomFileError(f'{where}: missing {exc.args[0]!r}') from exc
        names = [f.name for f in fields(SomConfig)]
        if raw.shape != (len(names),):
            raise SomFileError(f'{where}: config has {raw.shape} values, expected {len(names)}')
        kinds = {f.name: f.type for f in fields(SomConfig)}
        cfg = SomConfig(**{n: (int(v) if kinds[n] in (int, 'int') else float(v)) for n, v in zip(names, raw)})
        if weights.ndim != 2 or weights.shape[0] != cfg.rows * cfg.cols:
            raise SomFileError(f'{where}: weights {weights.shape} do not fit a {cfg.rows}x{cfg.cols} map')
        if not np.isfinite(weights).all() or not temperature > 0:
            raise SomFileError(f'{where}: weights or temperature are not finite and positive')
        return cls(cfg, weights, temperature)

    def save(self, path: str | Path) -> None:
        save_npz(path, {'format_version': np.array(FORMAT_VERSION), **self.arrays()})

    @classmethod
    def load(cls, path: str | Path) -> 'SOM':
        return cls.from_arrays(load_npz(path), where=str(path))



class FactorisedSOM(_Map):
    """One 1-D map per input dimension; the code is their codes side by side, each a distribution of its own
    (``softmax_groups``: the network's IO layer gives each its own softmax).

    For the language modality (verb, noun): a verb-noun combination that training never saw still has
    the verb's code of every trained combination with that verb, and the noun's. The paper's single 2-D
    map codes such a combination as a blend of its trained neighbours, whose verbs differ (fitted on
    set 1's training combinations, validation's slide right ball lies nearest slide left ball). With
    one softmax over both halves, each holding half the mass, a trained network missed that split by
    0.10 on average and its language loss was ten times the joint map's: hence a softmax per part.
    """

    def __init__(self, parts: list[SOM]):
        self.parts = list(parts)
        self.bounds = np.cumsum([0] + [s.units for s in self.parts])

    @property
    def units(self) -> int:
        return int(self.bounds[-1])

    @property
    def dim(self) -> int:
        return len(self.parts)

    @property
    def shape(self) -> str:
        shapes = [s.shape for s in self.parts]
        return f'{len(shapes)} x {shapes[0]}' if len(shapes) > 2 and len(set(shapes)) == 1 else ' + '.join(shapes)

    @property
    def softmax_groups(self) -> tuple[int, ...]:
        return tuple(s.units for s in self.parts)

    @classmethod
    def fit(cls, data: np.ndarray, config: SomConfig | None = None, spread: str = 'kohonen') -> 'FactorisedSOM':
        """One map of ``config``'s units in a row per column of ``data`` (n, dim).

        ``spread``: 'kohonen' fits each map by Kohonen's rule on the column's distinct values (the language
        code: one point per verb or noun); 'even' lays its prototypes evenly over the column's range, its
        ends at the least and the greatest value (the motor code: a Kohonen map's ends draw in from the
        extremes, and the joints rest at their limits, so their extreme values would lie beyond its end
        prototypes, where an imperfect code decodes worst).
        """
        cfg = config or SomConfig()
        x = _samples(data)
        if cfg.rows * cfg.cols % x.shape[1]:
            raise ValueError(f'a factorised map shares its {cfg.rows}x{cfg.cols} units among {x.shape[1]} parts: '
                             f'give it a number of units that {x.shape[1]} divides')
        each = SomConfig(**{**asdict(cfg), 'rows': 1, 'cols': cfg.rows * cfg.cols // x.shape[1]})
        if spread == 'kohonen':
            return cls([SOM.fit(np.unique(x[:, [i]].round(6), axis=0), each) for i in range(x.shape[1])])
        if spread != 'even':
            raise ValueError(f"a factorised map's spread is 'kohonen' or 'even', not {spread!r}")
        return cls([SOM.even(x[:, i], each) for i in range(x.shape[1])])

    def _split(self, p: np.ndarray) -> list[np.ndarray]:
        p = np.asarray(p, dtype=np.float64)
        return [p[..., a:b] / np.maximum(p[..., a:b].sum(-1, keepdims=True), 1e-300)
                for a, b in zip(self.bounds[:-1], self.bounds[1:])]

    def encode(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        return np.concatenate([s.encode(x[..., [i]]) for i, s in enumerate(self.parts)], axis=-1)

    def decode(self, p: np.ndarray, method: str = 'loglinear', floor: float = 1e-12) -> np.ndarray:
        return np.concatenate([s.decode(q, method, floor) for s, q in zip(self.parts, self._split(p))], axis=-1)

    def quantisation_error(self, x: np.ndarray) -> float:
        return self._mean_over_parts('quantisation_error', x)

    def topographic_error(self, x: np.ndarray) -> float:
        return self._mean_over_parts('topographic_error', x)

    def _mean_over_parts(self, metric: str, x: np.ndarray) -> float:
        """The parts' ``metric`` (a SOM method), each on its own column of ``x``, averaged."""
        x = np.asarray(x, dtype=np.float64).reshape(-1, self.dim)
        return float(np.mean([getattr(s, metric)(x[:, [i]]) for i, s in enumerate(self.parts)]))

    def arrays(self, prefix: str = '') -> dict[str, np.ndarray]:
        arrays = {f'{prefix}parts': np.array(self.dim)}
        for i, s in enumerate(self.parts):
            arrays.update(s.arrays(f'{prefix}{i}/'))
        return arrays

    @classmethod
    def from_arrays(cls, arrays, prefix: str = '', where: str = '') -> 'FactorisedSOM':
        return cls([SOM.from_arrays(arrays, f'{prefix}{i}/', where) for i in range(int(arrays[f'{prefix}parts']))])


def map_from_arrays(arrays, prefix: str = '', where: str = '') -> 'SOM | FactorisedSOM':
    """The map stored under ``prefix``: a FactorisedSOM where its parts are recorded, else a SOM."""
    kind = FactorisedSOM if f'{prefix}parts' in arrays else SOM
    return kind.from_arrays(arrays, prefix, where)


def _samples(data) -> np.ndarray:
    """A map's training data as (n, dim) float64, n > 0."""
    x = np.asarray(data, dtype=np.float64)
    if x.ndim != 2 or len(x) == 0:
        raise ValueError(f'SOM data must be (n, dim) with n > 0, got shape {x.shape}')
    return x


def _kl_rows(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """KL(p || q) per row."""
    return (p * (np.log(np.maximum(p, 1e-300)) - np.log(np.maximum(q, 1e-300)))).sum(-1)


def _bmu(x: np.ndarray, w: np.ndarray, w_sq: np.ndarray) -> np.ndarray:
    return np.argmin(w_sq[None, :] - 2 * x @ w.T, axis=1)


def save_npz(path: str | Path, arrays: dict[str, np.ndarray]) -> None:
    """Write ``arrays`` to ``path`` atomically (.npz, no pickle)."""
    from icub_sim_bridge.files import write_npz_atomically
    write_npz_atomically(path, arrays)


def load_npz(path: str | Path) -> dict[str, np.ndarray]:
    """Read an .npz written by save_npz, checking the format version; SomFileError otherwise."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except FileNotFoundError as exc:
        raise SomFileError(f'{path}: no such file') from exc
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise SomFileError(f'{path}: not a readable .npz file ({exc})') from exc
    version = arrays.get('format_version')
    if version is None or int(version) != FORMAT_VERSION:
        raise SomFileError(f'{path}: format version {None if version is None else int(version)}, '
                           f'this code reads {FORMAT_VERSION}; retrain with `mtrnn-lang train`')
    return arrays
