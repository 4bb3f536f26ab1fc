"""Train the SOM codecs and the MTRNN from recorded demonstrations.

Trains (or reuses RUN/codec.npz) the three SOMs on the training combinations,
then the MTRNN with a progress bar, RUN/train_log.csv and atomic checkpoints
(RUN/checkpoint.pt: config, SOMs, weights, optimiser state, epoch). --resume
continues exactly where the checkpoint stopped; a folder that holds a training
is never overwritten without --restart. --holdout keeps verb-noun
combinations out: a paper set, or a YAML/JSON file of [verb, noun] pairs given
by word or by value. --config YAML sets any MTRNNConfig or TrainConfig field, and the codec's
language_code (joint: the paper's one 2-D map of verb and noun; factorised:
a map for each) and motor_code (joint: the paper's one 2-D map of the 35 torso
and arm joints; factorised: a 1-D map per joint).
Training runs for --epochs, or until --stop-relative says the loss has levelled
off (the paper's own rule is `paper_stop: true` in the YAML).
Logs: RUN/train_log.csv and TensorBoard (`tensorboard --logdir RUN`).
"""
from __future__ import annotations

import json
from pathlib import Path


def add_arguments(parser):
    parser.add_argument('--data', type=Path, required=True, help='a `mtrnn-lang record` folder')
    parser.add_argument('--out', type=Path, required=True, help='run folder (checkpoint, logs, codec)')
    parser.add_argument('--dataset', default='9x9', choices=['9x9', '3x3'], help='which dictionary (9x9)')
    parser.add_argument('--holdout', default='none', help='none, set1, set2, set3 or FILE (default: none)')
    parser.add_argument('--validation', default='none', metavar='none|auto|FILE',
                        help='validation combinations, also kept out of training, to choose settings on: auto = '
                             "the held-out set's own (docs/interfaces.md), or a YAML/JSON file (default: none). "
                             'Their closed-loop RMS is measured every validate_every epochs (TrainConfig); the '
                             'network with the lowest is kept in OUT/best.pt, and training stops after patience '
                             'checks without a lower one')
    parser.add_argument('--config', type=Path, help='YAML with MTRNNConfig/TrainConfig fields, language_code and '
                                                       'motor_code (each joint or factorised)')
    parser.add_argument('--epochs', type=int, help='override TrainConfig.epochs')
    parser.add_argument('--optimizer', choices=['adam', 'paper'], help='override TrainConfig.optimizer')
    parser.add_argument('--stop-relative', type=float, metavar='FRACTION',
                        help='stop when the mean loss over 100 epochs falls by less than FRACTION (e.g. 0.02) '
                             'against the 100 before (overrides TrainConfig.stop_relative; default off)')
    parser.add_argument('--precision', choices=['auto', 'fp32', 'bf16', 'tf32'],
                        help='the training pass\'s arithmetic (overrides TrainConfig.precision; default auto: bf16 '
                             'matrix products where the CPU has bfloat16 units, tf32 on a CUDA GPU, else fp32)')
    parser.add_argument('--device', help='cpu, cuda or auto (overrides TrainConfig.device; default auto)')
    again = parser.add_mutually_exclusive_group()
    again.add_argument('--resume', action='store_true', help='continue from OUT/checkpoint.pt')
    again.add_argument('--restart', action='store_true',
                       help='train anew from epoch 0 where OUT already holds a training, replacing its checkpoint, '
                            'best network and logs; its SOMs (OUT/codec.npz) are reused, delete that file to fit '
                            'them anew (without --resume or --restart such a folder is refused)')
    parser.add_argument('--keep', choices=['best', 'last'],
                        help='the network the run stands for (evaluate, --ship): best, the one with the lowest '
                             'validation RMS (OUT/best.pt; the last where nothing was validated), or last, the one '
                             'training ended with (OUT/checkpoint.pt). On the validation actions in physics the '
                             'last did as well or better: docs/levers, the *_last levers (default: the --config '
                             "YAML's keep field, as a lever's YAML has it, else best)")
    parser.add_argument('--ship', type=Path, metavar='PATH',
                        help='also write the selected checkpoint (OUT/best.pt with validation, else the last) '
                             'without optimiser state to PATH (the demo\'s)')


def run(args) -> int:
    import yaml

    from som_codec.codec import CodecConfig

    from ..demos import holdout
    from ..demos.dataset import load
    from ..language import dictionary
    from ..learning import precision as arithmetic
    from ..learning.checkpoint import CHECKPOINT, selected, ship_checkpoint
    from ..learning.recipe import SplitMismatch, fit, prepare, split_of, split_overrides
    from ..learning.training import BestSoFar, TrainConfig, training_device

    d = dictionary.load(args.dataset)
    try:
        pairs = holdout.resolve(args.holdout, d)
        validation = holdout.resolve_validation(args.validation, args.holdout, d)
    except ValueError as exc:
        print(f'error: {exc}')
        return 2
    if validation & pairs:
        print(f'error: validation and held-out combinations overlap: {sorted(validation & pairs)}')
        return 2
    fields = (yaml.safe_load(args.config.read_text()) or {}) if args.config else {}
    keep = fields.pop('keep', None)
    if keep not in (None, 'best', 'last'):
        print(f'error: {args.config}: keep is best or last, not {keep!r}')
        return 2
    args.keep = args.keep or keep or 'best'       # the command line's, else the YAML's (a lever's), else best
    try:
        network, training, coding = split_overrides(fields, str(args.config))
    except ValueError as exc:
        print(f'error: {exc}')
        return 2
    if args.epochs:
        training['epochs'] = args.epochs
    if args.optimizer:
        training['optimizer'] = args.optimizer
    if args.stop_relative is not None:
        training['stop_relative'] = args.stop_relative
    for field in ('precision', 'device'):
        if getattr(args, field):
            training[field] = getattr(args, field)
    try:                                       # before the SOMs train: a precision or device that cannot run
        wanted = TrainConfig(**training)
        coding = CodecConfig(**coding)
        arithmetic.resolve(wanted.precision, training_device(wanted))
    except (ValueError, TypeError) as exc:
        print(f'error: {exc}')
        return 2
    try:
        ds = load(args.data, d, joints=wanted.joints)
    except ValueError as exc:                  # commanded joints from bags that hold none
        print(f'error: {exc}')
        return 2
    tr, te = ds.split(pairs | validation)
    if not len(tr):
        print(f'error: no training sequences in {args.data} for the {args.dataset} dictionary')
        return 2
    if not (args.resume or args.restart) and (args.out / CHECKPOINT).exists():
        print(f'error: {args.out} already holds a training ({args.out / CHECKPOINT}); --resume continues it, '
              '--restart trains anew and replaces it, or give another --out')
        return 2
    if args.restart:
        import shutil
        shutil.rmtree(args.out / 'tensorboard', ignore_errors=True)   # the old training's curves, not this one's
    split = split_of(pairs, validation)
    try:
        run = prepare(args.out, tr.steps, network, training, codec_config=coding, split=split)
    except ValueError as exc:             # a SplitMismatch, or settings that do not go together
        print(f'error: {exc}')
        return 2
    mcfg, tcfg = run.network, run.train
    (args.out / 'run.json').write_text(json.dumps({
        'data': str(args.data), 'dataset': args.dataset, 'holdout': args.holdout,
        'held_out_pairs': sorted(pairs), 'validation_pairs': sorted(validation), 'mtrnn': mcfg.as_dict(),
        'train': tcfg.__dict__, 'language_code': run.codec.language_code,
        'motor_code': run.codec.motor_code, 'keep': args.keep}, indent=2))
    print(f'MTRNN: IO {mcfg.n_io}, Cf {mcfg.n_fast} (tau {mcfg.tau_fast:g}), Cs {mcfg.n_slow} '
          f'(tau {mcfg.tau_slow:g}); {len(tr)} training sequences, {len(te)} held out or for validation; '
          f'optimiser {tcfg.optimizer}')
    try:
        history = fit(run, args.out, meta={'holdout': args.holdout, 'dataset': args.dataset}, resume=args.resume,
                      validation=ds.split(validation)[1].steps if validation else None)
    except SplitMismatch as exc:
        print(f'error: {exc}')
        return 2
    if history:
        seconds = history[-1].get('seconds')   # absent from checkpoints written before it was kept
        took = f' after {seconds:.0f} s ({seconds / 60:.1f} min) of training' if seconds is not None else ''
        print(f'final loss {history[-1]["loss"]:.4f} at epoch {history[-1]["epoch"]}{took}; '
              f'checkpoint {args.out / CHECKPOINT}')
        best = BestSoFar.of(history)
        if best.epoch:
            checks = sum('validation_rms' in h for h in history)
            print(f'lowest validation RMS {best.rms:.4f} at epoch {best.epoch} ({checks} checks)')
        print(f'{selected(args.out)} is the network evaluate and --ship use (--keep {args.keep})')
    if args.ship:
        path = ship_checkpoint(selected(args.out), args.ship)
        print(f'shipped {path} ({path.stat().st_size / 1e6:.1f} MB)')
    return 0
