"""Measure changes to the training recipe (levers) by what the robot then does, on validation combinations.

Each lever is a YAML file of MTRNNConfig/TrainConfig fields (and language_code, motor_code, keep) in LEVERS
(default docs/levers; baseline.yaml is `train`'s paper-faithful recipe unchanged) whose
first comment line says what it changes; a `data:` field trains it on another
recording than --data (e.g. one made with `record --repeats K`). A lever may
train nothing of its own and reuse other levers' trainings: `trained_as: NAME`
(that lever's network) or `members: [NAME, ...]` (their networks acting as one,
an ensemble: learning/ensemble.py), with `keep: last` the network at the end of
each training instead of the one with the lowest validation RMS; those levers
are measured first. `continues: NAME` trains on from where lever NAME's training
ended, with NAME's fields and its own over them (e.g. `patience: 0`): the same
training as one run from epoch 0, without training the first epochs again;
`keep: last` keeps its last network. For each
lever: train as `make train` does (set 1 and its nine validation combinations held out,
early stopping on the validation RMS) into RUNS/lever_NAME, resuming an
interrupted training; then perform the validation combinations at all six
locations in physics, once on the network's own predictions and once with the
measured joints fed back (`evaluate --physics validation --no-held-out
[--feedback]`). Only validation figures are computed and kept
(LEVERS/NAME.json): settings are chosen on them, and the held-out set is looked
at once per recipe, elsewhere. The table of all
levers is written to LEVERS/README.md. A lever measured before (its JSON holds
its YAML as it is) is not measured again; --again NAME trains and measures it
anew, as does a lever whose YAML changed since its run folder was trained
(RUNS/lever_NAME/lever.yaml). --trained also performs the combinations each
lever was trained on (a lever measured before gets them from its run folder).
Each lever takes minutes to an hour and more (the table gives its training time and the machine it ran on).
"""
from __future__ import annotations

import contextlib
import json
import shutil
from pathlib import Path

import yaml

HOLDOUT, EPOCHS, STOP_RELATIVE = 'set1', 2200, 0.02   # as the Makefile's `train`
LEVER_FILE = 'lever.yaml'


def add_arguments(parser):
    parser.add_argument('--data', type=Path, default=Path('data/demos'), help='the recorded demonstrations')
    parser.add_argument('--levers', type=Path, default=Path('docs/levers'),
                        help='folder of lever YAML files; results and README.md go here too (default: docs/levers)')
    parser.add_argument('--runs', type=Path, default=Path('runs'), help='where the trainings go (default: runs)')
    parser.add_argument('--only', nargs='+', metavar='NAME',
                        help='measure only these levers (file names without .yaml)')
    parser.add_argument('--again', nargs='+', default=[], metavar='NAME', help='train and measure these levers anew')
    parser.add_argument('--trained', action='store_true',
                        help='also perform the combinations each lever was trained on, at all six locations (378 '
                             'actions, about 10 min a lever), into its JSON and the table; a lever measured before '
                             'without them gets them from its run folder, not trained again')
    parser.add_argument('--table', action='store_true', help='only rewrite LEVERS/README.md from the JSON files')


def run(args) -> int:
    if not args.levers.is_dir():
        print(f'error: {args.levers} is not a folder of lever YAML files')
        return 2
    names = sorted(p.stem for p in args.levers.glob('*.yaml'))
    unknown = sorted(set(args.only or []) - set(names) | set(args.again) - set(names))
    if unknown:
        print(f'error: no lever {", ".join(unknown)} in {args.levers} (there: {", ".join(names)})')
        return 2
    if not args.table:
        for name in args.only or names:
            if name not in args.again and measured(args.levers, name):
                found = json.loads((args.levers / f'{name}.json').read_text())
                if args.trained and 'trained' not in found:
                    if measure_trained(name, found, args) and args.only:
                        return 2
                    continue
                print(f'{name}: measured before ({args.levers / f"{name}.json"}); --again {name} trains and '
                      'measures it anew')
                continue
            code = measure(name, args)
            if code:
                return code
    write_table(args.levers, names)
    print(f'table in {args.levers / "README.md"}')
    return 0


def measure(name: str, args) -> int:
    """Train lever ``name`` with the `make train` recipe, then perform the validation combinations."""
    from ..experiments.paper import machine
    from ..learning.training import training_summary
    from . import options, train
    run_dir = args.runs / f'lever_{name}'
    log = args.runs / f'lever_{name}.log'
    config = args.levers / f'{name}.yaml'
    recorded = run_dir / LEVER_FILE                  # the lever the run folder was trained for
    if run_dir.exists() and (name in args.again or
                             (recorded.exists() and recorded.read_text() != lever_text(args.levers, name))):
        print(f'{name}: {"--again" if name in args.again else "the lever changed"}: '
              f'{run_dir} is trained anew', flush=True)
        shutil.rmtree(run_dir)
    fields = yaml.safe_load(config.read_text()) or {}
    data = Path(fields.pop('data', args.data))      # a lever's own recording (e.g. record --repeats)
    if not data.is_dir():
        print(f'error: lever {name} trains on {data}, which is not recorded (mtrnn-lang record --out {data})')
        return 2
    if any(f in fields for f in BORROWING):
        code, training = borrow(name, fields, run_dir, args)
        if code:
            return code
    else:
        keep = fields.pop('keep', 'best')
        if keep not in ('best', 'last'):
            print(f'error: lever {name}: keep is best or last, not {keep!r}')
            return 2
        code, fields = continued(name, fields, run_dir, args)
        if code:
            return code
        run_dir.mkdir(parents=True, exist_ok=True)
        recorded.write_text(lever_text(args.levers, name))
        fields_file = run_dir / 'lever_fields.yaml'     # the lever's fields, as train --config takes them
        fields_file.write_text(yaml.safe_dump(fields))
        print(f'{name}: training on {data} into {run_dir} (log {log}) ...', flush=True)
        with open(log, 'a') as out, contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
            code = train.run(options(   # the Makefile's `train` recipe; a lever's own epochs win
                train, data=data, out=run_dir, holdout=HOLDOUT, validation='auto', config=fields_file,
                epochs=None if 'epochs' in fields else EPOCHS,
                stop_relative=None if 'stop_relative' in fields else STOP_RELATIVE, keep=keep,
                resume=(run_dir / 'checkpoint.pt').exists()))
        if code:
            print(f'error: training {name} failed ({log})')
            return code
        training = {**training_summary(run_dir), 'machine': machine()}
    found = {'lever': name, 'changes': description(config), 'config': lever_text(args.levers, name), 'data': str(data),
             'training': training}
    for feedback in (False, True):
        report = args.runs / f'lever_{name}{"_feedback" if feedback else ""}.json'
        print(f'{name}: validation combinations in physics{" with measured feedback" if feedback else ""} ...',
              flush=True)
        code = evaluated(log, run=run_dir, data=data, physics='validation', feedback=feedback, json=report)
        if code:
            print(f'error: evaluating {name} failed ({log})')
            return code
        result = json.loads(report.read_text())
        found['epoch'] = result['epoch']
        found['validation_pairs'] = result['validation_pairs']
        found['rms'] = {k: v for k, v in result['rms'].items() if k != 'held_out'}   # never the test set's
        found['feedback' if feedback else 'own_predictions'] = result['physics']['validation']
    (args.levers / f'{name}.json').write_text(json.dumps(found, indent=1) + '\n')
    physics = found['own_predictions']
    print(f'{name}: validation {physics["achieved"]}/{physics["total"]}, with measured feedback '
          f'{found["feedback"]["achieved"]}/{found["feedback"]["total"]}', flush=True)
    return measure_trained(name, found, args) if args.trained else 0


def evaluated(log: Path, **fields) -> int:
    """`evaluate --no-held-out` with ``fields``, its output appended to ``log``; its exit code."""
    from . import evaluate, options
    with open(log, 'a') as out, contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
        return evaluate.run(options(evaluate, no_held_out=True, **fields))


def measure_trained(name: str, found: dict, args) -> int:
    """The trained combinations of lever ``name`` (its run folder's network) performed in physics at all six
    locations, on its own predictions, into ``found`` (its JSON, rewritten) as 'trained'."""
    run_dir, log = args.runs / f'lever_{name}', args.runs / f'lever_{name}.log'
    recorded = run_dir / LEVER_FILE
    if not (run_dir / 'run.json').exists() or not recorded.exists() or recorded.read_text() != found['config']:
        print(f'{name}: {run_dir} holds its network no more (or another lever\'s): no trained figures; '
              f'--again {name} trains it anew')
        return 2
    report = args.runs / f'lever_{name}_trained.json'
    print(f'{name}: trained combinations in physics ...', flush=True)
    code = evaluated(log, run=run_dir, data=Path(found.get('data', args.data)), physics='trained', json=report)
    result = json.loads(report.read_text()) if not code else {}
    if code or 'trained' not in result.get('physics', {}) or result['epoch'] != found['epoch']:
        print(f'error: evaluating {name}\'s trained combinations failed, or its run folder holds another epoch '
              f'than its figures ({log}); --again {name} trains and measures it anew')
        return code or 2
    found['trained'] = result['physics']['trained']
    (args.levers / f'{name}.json').write_text(json.dumps(found, indent=1) + '\n')
    print(f'{name}: trained {found["trained"]["achieved"]}/{found["trained"]["total"]}', flush=True)
    return 0


#: Lever fields that reuse other levers' trainings instead of training (``borrow``).
BORROWING = ('members', 'trained_as')
#: What a lever that ``continues`` another takes from its run folder to resume from.
RESUMED_FROM = ('checkpoint.pt', 'best.pt', 'codec.npz', 'train_log.csv')


def continued(name: str, fields: dict, run_dir: Path, args) -> tuple[int, dict]:
    """``continues: NAME``: lever NAME's fields with ``fields`` over them, and, where ``run_dir`` holds no
    training yet, NAME's training copied into it to resume from (NAME measured first where it was not).
    Without ``continues``, ``fields`` unchanged. (exit code, the fields to train with)."""
    base = fields.pop('continues', None)
    if base is None:
        return 0, fields
    source = args.levers / f'{base}.yaml'
    if not source.exists():
        print(f'error: lever {name} continues {base}: no lever {base} in {args.levers}')
        return 2, {}
    own = yaml.safe_load(source.read_text()) or {}
    other = [f for f in (*BORROWING, 'continues', 'data') if f in own]
    if other:
        print(f'error: lever {name} continues {base}, which has `{other[0]}: {own[other[0]]}`: a lever continues '
              f'a lever that trains on --data itself (continue {own[other[0]]} instead, where that is one)')
        return 2, {}
    trained = args.runs / f'lever_{base}'
    if not (run_dir / 'checkpoint.pt').exists():
        if not measured(args.levers, base) or base in args.again or not (trained / 'checkpoint.pt').exists():
            code = measure(base, args)
            if code:
                return code, {}
        run_dir.mkdir(parents=True, exist_ok=True)
        for f in RESUMED_FROM:
            if (trained / f).exists():
                shutil.copy2(trained / f, run_dir / f)
        print(f'{name}: continues {base}\'s training from {trained / "checkpoint.pt"}', flush=True)
    own.pop('keep', None)
    return 0, {**own, **fields}


def borrow(name: str, fields: dict, run_dir: Path, args) -> tuple[int, dict]:
    """Lever ``name``'s network made from other levers' trainings, into RUN/best.pt with their run.json:
    ``trained_as: NAME`` (that lever's network) or ``members: [NAME, ...]`` (their networks as one,
    ``learning.ensemble``), each kept at its lowest validation RMS (RUN/best.pt) or, with ``keep: last``,
    at the end of its training (RUN/checkpoint.pt). Each of those levers is measured first where it was
    not. (exit code, the training summary: their epochs and seconds together)."""
    from ..learning.checkpoint import BEST, CHECKPOINT, selected, ship_checkpoint
    from ..learning.ensemble import save_ensemble
    members, base, keep = fields.pop('members', None), fields.pop('trained_as', None), fields.pop('keep', 'best')
    names = list(members) if members is not None else [base] if base is not None else []
    if (fields or keep not in ('best', 'last') or (members is not None) == (base is not None)
            or not all(isinstance(m, str) for m in names) or (members is not None and len(names) < 2)):
        print(f'error: lever {name}: a lever made of other levers\' trainings holds `trained_as: NAME` or '
              f'`members:` (two lever names or more), `keep: best` or `last`, and nothing else; got '
              f'members {members}, trained_as {base}, keep {keep} and {sorted(fields)}')
        return 2, {}
    missing = [m for m in names if not (args.levers / f'{m}.yaml').exists()]
    if missing:
        print(f'error: lever {name}: no lever {", ".join(missing)} in {args.levers}')
        return 2, {}
    for m in names:                     # measured, and its network still there
        trained = selected(args.runs / f'lever_{m}').exists()
        if not measured(args.levers, m) or m in args.again or not trained:
            code = measure(m, args)
            if code:
                return code, {}
    runs = [args.runs / f'lever_{m}' for m in names]
    infos = [json.loads((r / 'run.json').read_text()) for r in runs]
    for m, info in zip(names[1:], infos[1:]):
        if (info['holdout'], info.get('validation_pairs')) != (infos[0]['holdout'], infos[0].get('validation_pairs')):
            print(f'error: lever {name}: {m} held out other combinations than {names[0]}')
            return 2, {}
    # the YAML's keep, whichever network each member's own training kept
    checkpoints = [r / CHECKPOINT if keep == 'last' or not (r / BEST).exists() else r / BEST for r in runs]
    absent = [m for m, c in zip(names, checkpoints) if not c.exists()]
    if absent:                          # checked before the old folder goes
        print(f'error: lever {name}: {", ".join(absent)} kept no network at the end of a training of its own '
              f'(made of other levers\' networks?); keep: last takes RUN/checkpoint.pt of levers that trained')
        return 2, {}
    if run_dir.exists():
        shutil.rmtree(run_dir)          # made anew from the trainings, never resumed
    run_dir.mkdir(parents=True)
    if members is not None:
        print(f'{name}: the ensemble of {", ".join(names)} ({keep} networks) into {run_dir} ...', flush=True)
        save_ensemble(checkpoints, run_dir / BEST)
    else:
        print(f'{name}: the {keep} network of {base} into {run_dir} ...', flush=True)
        ship_checkpoint(checkpoints[0], run_dir / BEST)
    # the network made is RUN/best.pt, whichever of the members' checkpoints it was made from
    (run_dir / 'run.json').write_text(json.dumps({**infos[0], 'keep': 'best'}, indent=1) + '\n')
    (run_dir / LEVER_FILE).write_text((args.levers / f'{name}.yaml').read_text())
    trained = [json.loads((args.levers / f'{m}.json').read_text())['training'] for m in names]
    summary = {'epochs': '+'.join(str(t['epochs']) for t in trained),
               'seconds': sum(t['seconds'] for t in trained), 'machine': trained[0].get('machine'), 'keep': keep}
    return 0, {**summary, 'members': names} if members is not None else {**summary, 'trained_as': base}


def measured(folder: Path, name: str) -> bool:
    """Whether LEVERS/NAME.json holds the figures of the lever's YAML as it is now."""
    path = folder / f'{name}.json'
    return path.exists() and json.loads(path.read_text()).get('config') == lever_text(folder, name)


def lever_text(folder: Path, name: str) -> str:
    """What the lever trains by: its YAML, and for ``continues: NAME`` NAME's YAML after it, so that a change
    to either makes the lever stale (measured and trained anew)."""
    text = (folder / f'{name}.yaml').read_text()
    base = (yaml.safe_load(text) or {}).get('continues')
    if isinstance(base, str) and base != name and (folder / f'{base}.yaml').exists():
        text += f'# continues {base}, whose YAML is:\n' + (folder / f'{base}.yaml').read_text()
    return text


def description(path: Path) -> str:
    """The lever's first comment line."""
    for line in path.read_text().splitlines():
        if line.startswith('#'):
            return line.lstrip('# ').strip()
    return path.stem


def where(machine: dict | None) -> str:
    """' on CPU, N threads' for the table's time column ('' for a lever measured before machines were kept)."""
    if not machine:
        return ''
    threads = machine['torch_threads']
    return f' on {machine["gpu"] or machine["cpu"]}, {threads} thread{"s" if threads > 1 else ""}'


def write_table(folder: Path, names: list[str]) -> None:
    """LEVERS/README.md: one row per measured lever, the baseline first."""
    from .docs import rate
    rows = []
    for name in sorted(names, key=lambda n: (n != 'baseline', n)):
        path = folder / f'{name}.json'
        if not path.exists():
            rows.append(f'| {name} | {description(folder / f"{name}.yaml")} | not measured yet | | | | | | |')
            continue
        r = json.loads(path.read_text())
        own, fed = r['own_predictions'], r['feedback']
        why = own.get('failures', {})
        failed = ' / '.join(str(why.get(k, '?')) for k in ('wrong verb', 'wrong place', 'near miss'))
        trained = rate(r['trained']) if 'trained' in r else ''
        rows.append(f'| {name} | {r["changes"]} | {rate(own)} | {failed} | {rate(fed)} | {trained} | '
                    f'{r["rms"]["validation"]["all"]:.4f} | {r["rms"]["trained"]["all"]:.4f} | '
                    f'{r["epoch"]} of {r["training"]["epochs"]}, {r["training"]["seconds"] / 60:.0f} min'
                    f'{where(r["training"].get("machine"))} |')
    text = '\n'.join([
        '# Levers: what each change to the recipe does to the robot\'s behaviour',
        '',
        'Written by `mtrnn-lang levers` (`make levers`) from the JSON files beside it; do not edit by hand.',
        'Every lever is the paper-faithful recipe (lever baseline: set 1 and its nine validation combinations held',
        'out, early stopping on the validation RMS) with the change its YAML file makes; `make train` trains the',
        'lever the Makefile\'s RECIPE names, keeping its last network (--keep last). "Physics" is the share of the 54',
        'validation actions (9 combinations at 6 locations) that achieved their verb\'s effect in the simulator,',
        'the network running on its own predictions (as the paper) or with the measured joints fed back as its',
        'input; why the others failed as `evaluate` tells it (wrong verb: another verb\'s criterion held; wrong',
        'place: the hand never within 3 cm of the object; near miss: the rest).',
        '"Physics, trained" is the share of the combinations it was trained on, at the six locations, that',
        'achieved their effect on its own predictions (`levers --trained`; blank where not measured).',
        'RMS is the closed-loop trajectory error in normalised joint units. The held-out set is not',
        'measured here. Training time is wall time on the machine that ran it (named where it was kept; 2 cores,',
        'other work beside it).',
        '',
        '| lever | change | physics, own predictions | failed: wrong verb / wrong place / near miss | '
        'physics, measured feedback | physics, trained | validation RMS | trained RMS | epoch kept, time |',
        '|---|---|---|---|---|---|---|---|---|',
        *rows,
        '',
    ])
    (folder / 'README.md').write_text(text)
