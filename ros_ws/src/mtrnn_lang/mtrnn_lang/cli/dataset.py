"""Inspect a recorded dataset: `mtrnn-lang dataset info DIR`.

Prints the counts, the effect rate per verb (and per noun), and saves a plot
of a few demonstrations (DIR/dataset.png, or --plot FILE).
"""
from __future__ import annotations

from collections import defaultdict
from pathlib import Path


def add_arguments(parser):
    sub = parser.add_subparsers(dest='action', metavar='ACTION', required=True)
    info = sub.add_parser('info', help='counts, effect rates per verb and noun, and a plot')
    info.add_argument('folder', type=Path, help='a `mtrnn-lang record --out` folder')
    info.add_argument('--plot', type=Path, default=None, help='where the plot goes (default: FOLDER/dataset.png)')


def run(args) -> int:
    from ..demos.dataset import load
    ds = load(args.folder)
    print(f'{args.folder}: {len(ds)} usable demonstrations of 100 steps x 43 numbers'
          + (f', {len(ds.skipped)} skipped' if ds.skipped else ''))
    for title, keys in (('verb', ds.verbs), ('noun', ds.nouns)):
        rate = defaultdict(list)
        for k, ok in zip(keys, ds.achieved):
            rate[k].append(ok)
        order = sorted(rate, key=(ds.dictionary.verbs if title == 'verb' else ds.dictionary.nouns).get)
        print(f'effect rate by {title}:')
        for k in order:
            print(f'  {k:12s} {sum(rate[k]):3d}/{len(rate[k]):3d}  {100 * sum(rate[k]) / len(rate[k]):5.1f}%')
    total = sum(ds.achieved)
    print(f'all: {total}/{len(ds)} = {100 * total / max(len(ds), 1):.1f}% achieved their verb\'s effect')
    if len(ds):
        path = args.plot or args.folder / 'dataset.png'
        plot(ds, path)
        print(f'plot: {path}')
    return 0


def plot(ds, path: Path, per_row: int = 3) -> None:
    """Joint trajectories of one demonstration per verb (up to nine)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from som_codec.layout import MODALITIES, STEP

    picks = []
    for verb in sorted(set(ds.verbs), key=ds.dictionary.verbs.get)[:9]:
        picks.append(ds.verbs.index(verb))
    rows = (len(picks) + per_row - 1) // per_row
    fig, axes = plt.subplots(rows, per_row, figsize=(4.2 * per_row, 2.8 * rows), squeeze=False, sharey=True)
    for ax, i in zip(axes.flat, picks):
        seq = ds.steps[i]
        for j in range(MODALITIES['vision'].start, seq.shape[1]):
            if seq[:, j].std() > 0.01:
                ax.plot(seq[:, j], lw=0.8, label=STEP[j])
        ax.set_title(f'{ds.verbs[i]} {ds.nouns[i]} @ {ds.locations[i]}'
                     + ('' if ds.achieved[i] else ' (effect missed)'), fontsize=9)
        ax.set_xlabel('step (50 ms)')
    for ax in axes.flat[len(picks):]:
        ax.axis('off')
    axes[0, 0].set_ylabel('normalised joint')
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
