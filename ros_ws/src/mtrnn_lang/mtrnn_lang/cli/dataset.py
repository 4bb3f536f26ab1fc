"""Inspect a recorded dataset: `mtrnn-lang dataset info DIR`, `mtrnn-lang dataset sensitivity DIR`.

info prints the counts, the effect rate per verb (and per noun), how much the motion
varies across the nouns of a verb and across the verbs of a noun, and saves a plot
of a few demonstrations (DIR/dataset.png, or --plot FILE). sensitivity replays
the demonstrations in physics as a network would act them, with a smooth error
of each RMS --sigmas added to the joint targets (normalised units, the unit of
`evaluate`'s closed-loop RMS), and prints each verb's success at each: how much
trajectory error each verb tolerates; --joints commanded replays the teacher's
own targets instead of the joints measured after each tick.
"""
from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np

from ..demos.dataset import JOINTS


def add_arguments(parser):
    sub = parser.add_subparsers(dest='action', metavar='ACTION', required=True)
    info = sub.add_parser('info', help='counts, effect rates per verb and noun, and a plot')
    info.add_argument('folder', type=Path, help='a `mtrnn-lang record --out` folder')
    info.add_argument('--plot', type=Path, default=None, help='where the plot goes (default: FOLDER/dataset.png)')
    sens = sub.add_parser('sensitivity', help="each verb's success in physics against trajectory error")
    sens.add_argument('folder', type=Path, help='a `mtrnn-lang record --out` folder')
    sens.add_argument('--sigmas', type=float, nargs='+', default=[0.0, 0.02, 0.04, 0.08],
                      help='RMS of the error added to the torso and arm targets, normalised joint units '
                           '(default: 0 0.02 0.04 0.08; compare the closed-loop RMS `mtrnn-lang evaluate` '
                           'prints for a network)')
    sens.add_argument('--nouns', nargs='+', help='only these nouns (default: all)')
    sens.add_argument('--locations', type=int, nargs='+', help='only these locations (default: all six)')
    sens.add_argument('--joints', choices=JOINTS, default='measured',
                      help='which series is replayed as the targets: measured, the joints after each tick (what a '
                           'network trained with joints: measured learns), or commanded, the teacher\'s own targets '
                           '(default: measured)')
    sens.add_argument('--json', type=Path, help='write {sigma: {achieved, total, by_verb}} to FILE')


def run(args) -> int:
    if args.action == 'sensitivity':
        return sensitivity(args)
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
    across_nouns, across_verbs = ds.motion_spread('noun', 'verb'), ds.motion_spread('verb', 'noun')
    if across_nouns and across_verbs:
        print('motion spread (RMS of the torso and arm motion about the mean at one location, normalised units):')
        print('  across the nouns of each verb: ' + ', '.join(f'{v} {x:.3f}' for v, x in across_nouns.items()))
        print(f'  across the verbs of each noun: {min(across_verbs.values()):.3f}-{max(across_verbs.values()):.3f}'
              f' (mean {np.mean(list(across_verbs.values())):.3f})')
    if len(ds):
        path = args.plot or args.folder / 'dataset.png'
        plot(ds, path)
        print(f'plot: {path}')
    return 0


def sensitivity(args) -> int:
    import json

    from ..control.physics import sensitivity as replayed
    from ..demos.dataset import load
    ds = load(args.folder, joints=args.joints).select(nouns=args.nouns, locations=args.locations)
    ds = ds.where(ds.achieved)               # what the teacher achieved: the question is what error undoes it
    if not len(ds):
        print(f'error: no achieved demonstrations in {args.folder} for these nouns and locations')
        return 2
    print(f'replaying the {args.joints} joints of {len(ds)} demonstrations at error RMS '
          f'{", ".join(f"{s:g}" for s in args.sigmas)} ...')
    found = replayed(ds, args.sigmas)
    verbs = sorted({v for f in found.values() for v in f['by_verb']}, key=ds.dictionary.verbs.get)
    print(f'{"error RMS":>10s} {"all":>9s} ' + ' '.join(f'{v[:7]:>7s}' for v in verbs))
    for sigma, f in found.items():
        print(f'{sigma:10.3f} {f["achieved"]:4d}/{f["total"]:<4d} '
              + ' '.join(f'{100 * f["by_verb"][v]["achieved"] / f["by_verb"][v]["total"]:6.0f}%' for v in verbs))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({str(k): v for k, v in found.items()}, indent=2) + '\n')
        print(f'wrote {args.json}')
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
