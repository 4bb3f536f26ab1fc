"""Figures a person would rather look at than read: demonstrated against generated joints, and PCA of the contexts."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def _pyplot():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def trajectories(demonstrated: np.ndarray, generated: np.ndarray, titles: list[str], path: Path,
                 joints: int = 6) -> None:
    """One panel per sequence: its ``joints`` most moving joints, demonstrated (solid) and generated (dashed).

    ``demonstrated`` and ``generated``: (K, T, 43) normalised steps.
    """
    from som_codec.layout import STEP
    plt = _pyplot()
    k = len(demonstrated)
    fig, axes = plt.subplots(1, k, figsize=(max(7.0, 5 * k), 3.4), squeeze=False)
    for ax, demo, gen, title in zip(axes[0], demonstrated, generated, titles):
        for j in np.argsort(-demo.std(0))[:joints]:
            line, = ax.plot(demo[:, j], lw=1.3, label=STEP[j])
            ax.plot(gen[:, j], '--', lw=1.0, color=line.get_color())
        ax.set_title(f'{title} (solid: demonstration, dashed: network)', fontsize=8)
        ax.set_xlabel('step (50 ms)')
    axes[0][0].set_ylabel('normalised joint')
    axes[0][0].legend(fontsize=6, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=85)
    plt.close(fig)


def sequence_titles(part, indices) -> list[str]:
    """'verb noun @ location' of sequences ``indices`` of dataset ``part``."""
    return [f'{part.verbs[i]} {part.nouns[i]} @ {part.locations[i]}' for i in indices]


def pca_contexts(cf: np.ndarray, cs: np.ndarray, ds, path: Path) -> None:
    """Mean PCA trajectory of Cf and Cs per verb, noun and location (the start marked)."""
    from .paper import pca
    plt = _pyplot()
    groups = (('verb', ds.verbs), ('noun', ds.nouns), ('location', ds.locations))
    fig, axes = plt.subplots(2, 3, figsize=(12, 7))
    for row, (layer, traj) in enumerate((('Cf', cf), ('Cs', cs))):
        proj = pca(traj)
        for col, (key, labels) in enumerate(groups):
            ax = axes[row][col]
            labels = np.asarray(labels)
            for g in sorted(set(labels.tolist()), key=str):
                mean = proj[labels == g].mean(0)
                line, = ax.plot(mean[:, 0], mean[:, 1], lw=1.2, label=str(g))
                ax.plot(mean[0, 0], mean[0, 1], 'o', ms=3, color=line.get_color())
            ax.set_title(f'{layer} by {key}', fontsize=9)
            ax.set_xlabel('PC 1', fontsize=7)
            ax.set_ylabel('PC 2', fontsize=7)
            ax.legend(fontsize=5, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def confusion(matrix: dict[str, dict[str, int]], verbs: list[str], title: str, path: Path) -> None:
    """Commanded verb (rows) against the verbs whose criterion each action met (columns), as counts."""
    plt = _pyplot()
    rows = [v for v in verbs if v in matrix]
    counts = np.array([[matrix[r].get(c, 0) for c in verbs] for r in rows])
    fig, ax = plt.subplots(figsize=(6.4, 0.45 * len(rows) + 1.6))
    ax.imshow(counts, cmap='Blues', vmin=0)
    ax.set_xticks(range(len(verbs)), verbs, rotation=45, ha='right', fontsize=7)
    ax.set_yticks(range(len(rows)), rows, fontsize=7)
    for i in range(len(rows)):
        for j in range(len(verbs)):
            ax.text(j, i, counts[i, j], ha='center', va='center', fontsize=7,
                    color='white' if counts[i, j] > counts.max() / 2 else 'black')
    ax.set_xlabel("verbs whose criterion held")
    ax.set_ylabel('commanded verb')
    ax.set_title(title, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
