"""Regenerate the README's pictures and the numbers of its "Where it stands" (`make docs`).

From the recorded demonstrations (DATA) and the shipped checkpoint (or --run):
the teacher's success under the verb criteria, per verb, how often it held the
object and which verbs' criteria each verb's demonstrations met (read from the
bags' metadata), and again for grasp and lift with the grasp assist off
(recorded anew into OUT/teacher_no_assist, friction alone holding); the
network's closed-loop RMS and physics success for its trained, validation and
held-out combinations with confusion matrices (`evaluate --physics all
--json`); frame strips of it lifting the ball and of a held-out action; the
trajectories of three held-out sequences; the PCA of its context layers and
the paper's claims on it. Pictures go to docs/, the numbers to
docs/results.json, and the README's block between the `make docs` markers is
rewritten from them. Takes about 10 minutes on 2 cores.

--other-sets set2 set3 (`make other-sets`) measures the recipe beyond set 1:
the lever `make train` trains (--recipe, the Makefile's RECIPE) trained as it
does but with that paper set and its validation combinations held out, into
RUNS/recipe_SET (resuming), then every group performed in physics (`evaluate
--physics all`) into DOCS/other_sets/SET.json with its confusion matrices;
the README block gains their table. Over an hour per set.
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path

BEGIN, END = '<!-- make docs: begin -->', '<!-- make docs: end -->'
OTHER_SETS = 'other_sets'           # DOCS/other_sets/SET.json: the recipe with another paper set held out
GROUPS = ('trained', 'validation', 'held_out')


def add_arguments(parser):
    parser.add_argument('--data', type=Path, default=Path('data/demos'), help='the recorded demonstrations')
    parser.add_argument('--run', type=Path, default=None,
                        help='a run folder or checkpoint (default: the shipped demo checkpoint)')
    parser.add_argument('--docs', type=Path, default=Path('docs'), help='where the pictures go (default: docs)')
    parser.add_argument('--readme', type=Path, default=Path('README.md'),
                        help='the README whose `make docs` block is rewritten (default: README.md)')
    parser.add_argument('--out', type=Path, default=Path('out/docs'), help='scratch folder (default: out/docs)')
    parser.add_argument('--from-results', action='store_true',
                        help='only rewrite the README block from DOCS/results.json (measured before)')
    parser.add_argument('--other-sets', nargs='+', choices=['set2', 'set3'], metavar='SET',
                        help='instead of the shipped network: train --recipe with SET (set2, set3) held out into '
                             'RUNS/recipe_SET (resuming), perform it in physics into DOCS/other_sets/SET.json and '
                             'rewrite the README block (`make other-sets`; over an hour per set)')
    parser.add_argument('--recipe', type=Path,
                        help='with --other-sets: the lever YAML `make train` trains (the Makefile\'s RECIPE)')
    parser.add_argument('--runs', type=Path, default=Path('runs'),
                        help='with --other-sets: where the trainings go (default: runs)')
    parser.add_argument('--location', type=int, default=None,
                        help='where the ball is lifted in the picture (default: the demo\'s location, '
                             'mtrnn_lang.cli.demo.DEMO_LOCATION)')


def run(args) -> int:
    from .. import SHIPPED_CHECKPOINT
    from ..demos.recording import MANIFEST, read_manifest, teacher_summary
    from . import demo, evaluate, options, record
    if not (args.data / MANIFEST).exists():
        print(f'error: {args.data} has no {MANIFEST}; record the demonstrations first (make record)')
        return 2
    if (args.from_results or args.other_sets) and not (args.docs / 'results.json').exists():
        print(f'error: {args.docs / "results.json"} is missing: `make docs` (mtrnn-lang docs) measures the shipped '
              'network first')
        return 2
    if args.other_sets:
        code = other_sets(args)
        if code:
            return code
    if args.from_results or args.other_sets:
        return write_block(args.readme, json.loads((args.docs / 'results.json').read_text()), args.docs)
    checkpoint = args.run or Path(SHIPPED_CHECKPOINT)
    args.docs.mkdir(parents=True, exist_ok=True)
    args.out.mkdir(parents=True, exist_ok=True)
    results = {'checkpoint': _relative(checkpoint), 'data': str(args.data)}

    results['teacher'] = teacher_summary(read_manifest(args.data))
    print('teacher, grasp and lift again with the grasp assist off ...')
    off = args.out / 'teacher_no_assist'
    shutil.rmtree(off, ignore_errors=True)     # measured anew: `record` would resume an older teacher's bags
    record.run(options(record, out=off, verbs=['grasp', 'lift'], no_grasp_assist=True))
    results['teacher_no_assist'] = teacher_summary(read_manifest(off))['by_verb']

    network = args.out / 'network.json'
    evaluate.run(options(evaluate, run=checkpoint, data=args.data, physics='all', json=network))
    results['network'] = json.loads(network.read_text())
    eval_dir = evaluate.output_dir(checkpoint)
    copy_confusion(eval_dir, args.docs)
    (args.docs / 'trajectories_set1.png').write_bytes((eval_dir / 'trajectories.png').read_bytes())

    location = demo.DEMO_LOCATION if args.location is None else args.location
    outcomes = json.loads((eval_dir / 'physics.json').read_text())
    results['pictures'] = pictures(checkpoint, results['network'], outcomes, args.docs, location)
    results['claims'] = claims(checkpoint, args.data, args.docs)
    (args.docs / 'results.json').write_text(json.dumps(results, indent=1) + '\n')
    return write_block(args.readme, results, args.docs)


def copy_confusion(eval_dir: Path, docs: Path, prefix: str = '') -> None:
    """`evaluate`'s confusion matrix pictures from ``eval_dir`` into ``docs``, named PREFIXconfusion_GROUP.png."""
    for group in GROUPS:
        source = eval_dir / f'confusion_{group}.png'
        if source.exists():
            (docs / f'{prefix}{source.name}').write_bytes(source.read_bytes())


def other_sets(args) -> int:
    """--other-sets: the recipe trained with each set held out, then performed in physics, into DOCS/other_sets."""
    from ..experiments.paper import machine
    from ..learning.checkpoint import CHECKPOINT
    from ..learning.training import training_summary
    from . import evaluate, options, train
    from .levers import EPOCHS, STOP_RELATIVE
    if args.recipe is None or not args.recipe.is_file():
        print(f'error: --other-sets trains the recipe: give --recipe, the lever YAML `make train` trains '
              f'(the Makefile\'s RECIPE); got {args.recipe}')
        return 2
    folder = args.docs / OTHER_SETS
    folder.mkdir(parents=True, exist_ok=True)
    for name in args.other_sets:
        run_dir = args.runs / f'recipe_{name}'
        print(f'{name}: the recipe {args.recipe} with {name} held out, into {run_dir} ...', flush=True)
        code = train.run(options(train, data=args.data, out=run_dir, holdout=name, validation='auto',
                                 config=args.recipe, epochs=EPOCHS, stop_relative=STOP_RELATIVE, keep='last',
                                 resume=(run_dir / CHECKPOINT).exists()))
        if code:
            print(f'error: training the recipe with {name} held out failed (exit {code})')
            return code
        report, trained = folder / f'{name}.json', training_summary(run_dir)
        if not trained:
            print(f'error: {run_dir / "train_log.csv"} logs no epoch: the training did not run (see above)')
            return 2
        if report.exists() and json.loads(report.read_text()).get('epoch') == trained['epochs']:
            print(f'{name}: performed in physics before, epoch {trained["epochs"]} ({report})')
        else:
            code = evaluate.run(options(evaluate, run=run_dir, data=args.data, physics='all', json=report))
            if code:
                print(f'error: performing the recipe with {name} held out failed (exit {code})')
                return code
            copy_confusion(evaluate.output_dir(run_dir), folder, f'{name}_')
        found = json.loads(report.read_text())
        found.setdefault('training', {**trained, 'machine': machine()})
        report.write_text(json.dumps(found, indent=1) + '\n')
    return 0


def write_block(readme: Path, results: dict, docs: Path) -> int:
    text = readme.read_text()
    others = {p.stem: json.loads(p.read_text()) for p in sorted((docs / OTHER_SETS).glob('set*.json'))}
    if BEGIN in text and END in text:
        readme.write_text(rewrite_block(text, where_it_stands(results, others)))
        print(f'rewrote the `make docs` block of {readme}')
    else:
        print(f'note: {readme} has no {BEGIN} ... {END} block; numbers in {docs / "results.json"}')
    return 0


def _relative(path: Path) -> str:
    """``path`` relative to the working directory when it lies under it (what a reader of the README runs)."""
    try:
        return str(Path(path).resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def rewrite_block(text: str, block: str, begin: str = BEGIN, end: str = END) -> str:
    """``text`` with what lies between the markers (`make docs`'s by default) replaced by ``block``."""
    head, rest = text.split(begin, 1)
    _, tail = rest.split(end, 1)
    return head + begin + '\n' + block + end + tail


def pictures(checkpoint: Path, network: dict, outcomes: list[dict], docs: Path, location: int) -> dict:
    """Frame strips of the network lifting the ball at ``location`` and of one achieved held-out action
    (of ``outcomes``, evaluate's physics.json)."""
    from icub_sim_bridge.demonstrator import Demonstrator
    from icub_sim_bridge.pictures import frame_strip, write_png
    from icub_sim_bridge.simulator import ICubSim

    from ..control.controller import MTRNNController
    from ..control.physics import perform
    from ..language import dictionary
    from ..learning.checkpoint import selected
    d = dictionary.load('9x9')
    controller = MTRNNController(checkpoint if checkpoint.is_file() else selected(checkpoint))
    shown = {}
    held_out = {tuple(p) for p in network.get('held_out_pairs', [])}
    example = next((o for o in outcomes if o['achieved'] and (o['verb'], o['noun']) in held_out), None)
    wanted = [('lift', 'ball', location, 'lift_ball.png')]
    if example:
        wanted.append((example['verb'], example['noun'], example['location'], 'held_out_action.png'))
    with ICubSim() as sim:
        teacher = Demonstrator(sim)
        for verb, noun, loc, name in wanted:
            frames = []

            def snap(t, sim=sim, frames=frames):
                if t % 18 == 0:
                    frames.append(sim.snapshot(320, 240, yaw=120.0, pitch=-30.0, distance=1.05,
                                               target=(0.15, 0.0, 0.05)))
            outcome = perform(controller, sim, teacher, d, verb, noun, loc, on_tick=snap)
            write_png(docs / name, frame_strip(frames))
            shown[name] = {'verb': verb, 'noun': noun, 'location': loc, 'achieved': outcome.achieved,
                           'effect': outcome.effect}
            print(f'{docs / name}: {verb} the {noun} at location {loc}: '
                  f'{"achieved" if outcome.achieved else "not achieved"} ({outcome.effect})')
    return shown


def claims(checkpoint: Path, data: Path, docs: Path) -> list[dict]:
    """The paper's qualitative claims on the network's context layers, with their PCA figure."""
    from ..demos.dataset import load
    from ..experiments import paper, plots
    from ..language import dictionary
    from ..learning.checkpoint import load_network, selected, trained_joints
    model, codec, state = load_network(checkpoint if checkpoint.is_file() else selected(checkpoint))
    ds = load(data, dictionary.load('9x9'), joints=trained_joints(state))
    cf, cs = paper.context_trajectories(model, codec, ds)
    plots.pca_contexts(cf, cs, ds, docs / 'pca_set1.png')
    from ..experiments.report import claim_value
    return [{'claim': c['claim'], 'measure': c['measure'], 'value': claim_value(c['value']), 'held': bool(c['held'])}
            for c in paper.claims(cf, cs, ds)]


def rate(x: dict) -> str:
    """achieved/total (percent), as the README's tables write a success rate."""
    return f'{x["achieved"]}/{x["total"]} ({100 * x["achieved"] / max(x["total"], 1):.0f}%)'


def where_it_stands(r: dict, others: dict | None = None) -> str:
    """The README's block: every number in it read from ``r`` (docs/results.json) and ``others``
    (docs/other_sets/SET.json by set: `evaluate --physics all` of the recipe with that set held out)."""
    from icub_sim_bridge.effects import VERBS

    from ..control.physics import FAILURE_MEANING, FAILURES
    t, n = r['teacher'], r['network']
    lines = [f'*Regenerated by `make docs` from `{r["checkpoint"]}` and `{r["data"]}`; numbers in '
             '`docs/results.json`.*', '']
    lines += [f'**The teacher** achieves {rate(t)} of the demonstrations under the strict criteria. Per verb '
              '(achieved, held the object at some tick):', '',
              '| verb | achieved | held | also met |', '|---|---|---|---|']
    for verb, v in t['by_verb'].items():
        also = ', '.join(f'{o} {c}' for o, c in v['criteria_met'].items() if o != verb and c) or '–'
        lines.append(f'| {verb} | {v["achieved"]}/{v["total"]} | {v["held"]} | {also} |')
    off = r.get('teacher_no_assist') or {}
    if off:
        lines += ['', 'With the grasp assist off (friction alone holds the pinched object): ' + ', '.join(
            f'{verb} {v["achieved"]}/{v["total"]} (with it {t["by_verb"][verb]["achieved"]})'
            for verb, v in off.items()) + '.']
    rms = n.get('rms', {})
    lines += ['', f'**The network** (held out: {n.get("holdout")}, epoch {n.get("epoch")}). Closed-loop RMS over the '
              'generated steps of the 41 joints, normalised to [0, 1] by their limits (the paper, 0.0052 on set 1, '
              'does not say what its unit is):', '', '| combinations | RMS | steps 1-20 … 81-99 |', '|---|---|---|']
    for group in GROUPS:
        if group in rms:
            lines.append(f'| {group.replace("_", "-")} | {rms[group]["all"]:.4f} | '
                         + ' '.join(f'{x:.4f}' for x in rms[group]['ranges']) + ' |')
    phys = n.get('physics', {})
    if phys:
        lines += ['', 'In physics, every combination at all six locations, scored by its verb\'s criterion:', '',
                  '| combinations | achieved | ' + ' | '.join(VERBS) + ' |', '|---|---|' + '---|' * len(VERBS)]
        for group in GROUPS:
            if group in phys:
                g = phys[group]
                cells = [f'{g["by_verb"][v]["achieved"]}/{g["by_verb"][v]["total"]}' if v in g['by_verb'] else '–'
                         for v in VERBS]
                lines.append(f'| {group.replace("_", "-")} | {rate(g)} | ' + ' | '.join(cells) + ' |')
        offs = [f'{group.replace("_", "-")}: ' + ', '.join(f'{v} {x["achieved"]}/{x["total"]}'
                                                         for v, x in phys[group]['assist_off'].items())
                for group in GROUPS if phys.get(group, {}).get('assist_off')]
        if offs:
            lines += ['', 'Grasp and lift with the grasp assist off: ' + '; '.join(offs) + '.']
        why = [group for group in GROUPS if 'failures' in phys.get(group, {})]
        if why:
            legend = FAILURE_MEANING.replace('wrong verb:', '*wrong verb*:').replace(
                'wrong place:', '*wrong place*:').replace('near miss:', '*near miss*:')
            lines += ['', f'Why the failed actions failed ({legend}):', '',
                      '| combinations | failed | ' + ' | '.join(FAILURES) + ' |', '|---|---|' + '---|' * len(FAILURES)]
            for group in why:
                f = phys[group]['failures']
                lines.append(f'| {group.replace("_", "-")} | {sum(f[w] for w in FAILURES)} | '
                             + ' | '.join(str(f[w]) for w in FAILURES) + ' |')
        if 'held_out' in phys:
            m = phys['held_out']['confusion']
            lines += ['', 'Confusion on the held-out combinations (row: commanded verb; column: how many of its '
                      'actions met that verb\'s criterion):', '',
                      '| commanded | ' + ' | '.join(VERBS) + ' |', '|---|' + '---|' * len(VERBS)]
            lines += [f'| {v} | ' + ' | '.join(str(m[v].get(c, 0)) for c in VERBS) + ' |' for v in VERBS if v in m]
        drawn = [f'[{group.replace("_", "-")}](docs/confusion_{group}.png)'
                 for group in GROUPS if group in phys]
        lines += ['', 'The groups\' confusion matrices, drawn: ' + ', '.join(drawn) + '.']
    if others:
        lines += other_sets_table(others)
    captions = {'lift_ball.png': 'The network lifting the ball (a trained combination)',
                'held_out_action.png': 'A combination held out of training, one of those it achieved'}
    for name, p in r.get('pictures', {}).items():
        lines += ['', f'![{captions.get(name, "")}: {p["verb"]} the {p["noun"]} at location {p["location"]}, '
                  f'{"achieved" if p["achieved"] else "not achieved"} ({p["effect"]})](docs/{name})']
    lines += ['', '![Closed loop from the first step only: demonstrated (solid) against generated (dashed) joints '
              'for three held-out sequences](docs/trajectories_set1.png)', '']
    if r.get('claims'):
        lines += ['The paper\'s claims on this network\'s context layers (`mtrnn_lang/experiments/paper.py`, '
                  '`claims`):', '', '| claim | measure | value | verdict |', '|---|---|---|---|']
        for c in r['claims']:
            lines.append(f'| {c["claim"]} | {c["measure"]} | {c["value"]} | {"held" if c["held"] else "not held"} |')
        lines += ['', '![PCA of the context layers, mean trajectory per verb, noun and location](docs/pca_set1.png)',
                  '']
    return '\n'.join(lines) + '\n'


def other_sets_table(others: dict) -> list[str]:
    """The README block's lines for the recipe with other sets held out (``where_it_stands``)."""
    from ..control.physics import FAILURES
    from .levers import where
    lines = ['', '**The same recipe with another paper set held out** (`make other-sets`: trained as `make train` '
             'does, with that set and its nine validation combinations held out, then every combination performed '
             f'at all six locations; numbers in `docs/{OTHER_SETS}/`):', '',
             '| held out | epoch kept, training time | trained | validation | held-out | held-out RMS | '
             'held-out failed: ' + ' / '.join(FAILURES) + ' | confusion |', '|---|---|---|---|---|---|---|---|']
    for name, n in others.items():
        phys = n['physics']
        why = phys['held_out'].get('failures', {})
        drawn = ', '.join(f'[{g.replace("_", "-")}](docs/{OTHER_SETS}/{name}_confusion_{g}.png)' for g in GROUPS)
        took = n.get('training')
        took = f', {took["seconds"] / 60:.0f} min{where(took.get("machine"))}' if took else ''
        lines.append(f'| {name} | {n["epoch"]}{took} | ' + ' | '.join(rate(phys[g]) for g in GROUPS)
                     + f' | {n["rms"]["held_out"]["all"]:.4f} | ' + ' / '.join(str(why.get(f, '?')) for f in FAILURES)
                     + f' | {drawn} |')
    return lines

