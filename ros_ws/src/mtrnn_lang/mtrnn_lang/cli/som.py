"""Train the three SOM codecs (language, vision, motor) from recorded demonstrations.

`mtrnn-lang som train --data DIR --out codec.npz [--holdout set1]` fits the
maps on the training combinations only and prints their quality on the
held-out ones; `mtrnn-lang train` does this as its first stage (`language_code` and
`motor_code` in its --config YAML are --language-code and --motor-code here).
"""
from __future__ import annotations

import time
from pathlib import Path


def add_arguments(parser):
    sub = parser.add_subparsers(dest='action', metavar='ACTION', required=True)
    t = sub.add_parser('train', help='fit the maps and save them as one .npz')
    t.add_argument('--data', type=Path, required=True, help='a `mtrnn-lang record` folder')
    t.add_argument('--out', type=Path, required=True, help='codec file to write (.npz)')
    t.add_argument('--holdout', default='none', help='none, set1, set2 or set3: combinations kept out of training')
    t.add_argument('--dictionary', default='9x9', help='9x9 or 3x3 (default: 9x9)')
    t.add_argument('--language-code', choices=['joint', 'factorised'], default='joint',
                   help="joint: one 2-D map of verb and noun (the paper's, default); factorised: a map for each")
    t.add_argument('--motor-code', choices=['joint', 'factorised'], default='joint',
                   help="joint: one 2-D map of the 35 torso and arm joints (the paper's, default); factorised: a 1-D "
                        'map per joint')


def run(args) -> int:
    import numpy as np

    from som_codec.codec import Codec, CodecConfig
    from som_codec.layout import MODALITIES, STEP_DIM

    from ..demos.dataset import load
    from ..demos.holdout import held_out
    from ..language import dictionary
    ds = load(args.data, dictionary.load(args.dictionary))
    train, test = ds.split(held_out(args.holdout, ds.dictionary) if args.holdout != 'none' else set())
    print(f'training SOMs on {len(train)} sequences ({len(test)} held out)')
    t0 = time.perf_counter()
    codec = Codec.fit(train.steps, CodecConfig(language_code=args.language_code, motor_code=args.motor_code))
    print(f'trained in {time.perf_counter() - t0:.1f} s')
    check = test if len(test) else train
    x = check.steps.reshape(-1, STEP_DIM)[:: max(1, len(check) * 100 // 3000)].astype(np.float64)
    for m, s in codec.soms.items():
        print(f'  {m:8s} decode RMS on {"held-out" if len(test) else "training"} steps: '
              f'{s.decode_rms(x[:, MODALITIES[m]]):.5f} (normalised units)')
    codec.save(args.out)
    print(f'wrote {args.out} ({codec.io_size} IO units)')
    return 0
