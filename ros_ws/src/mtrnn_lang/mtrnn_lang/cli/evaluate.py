"""Closed-loop RMS of a trained run on held-out and trained combinations (paper table "RMS Error ...").

Each sequence is generated from its first step only (command, head, torso and
arm posture) for 100 steps, decoded through the SOMs and compared with the
demonstration, in normalised units over the 41 joints: all steps and per 20
steps. Saves plots of generated against demonstrated trajectories in RUN/eval.
With --physics the network also acts in the simulator: every held-out (or
every) combination at each of the six locations, scored by the verb success
criteria, with success rates per verb, noun and location for the trained, the
validation (when the run kept some out: `train --validation`) and the held-out
combinations apart, and a confusion matrix: each action scored
against all nine verbs' criteria (RUN/eval/confusion_GROUP.png); grasp and
lift are performed again with the grasp assist off (friction alone holds). --json FILE
writes all of it: per group (trained, validation, held_out) achieved and total, per verb,
noun and location, the confusion matrix, why the failed actions failed
(another verb performed, the hand never within 3 cm of the object, or a
near miss), and the RMS table.
"""
from __future__ import annotations

import json
from pathlib import Path


def add_arguments(parser):
    parser.add_argument('--run', type=Path, required=True,
                        help='a `mtrnn-lang train --out` folder, or a checkpoint file (e.g. the shipped '
                             'ros_ws/src/mtrnn_lang/mtrnn_lang/data/demo_checkpoint.pt; results in out/eval/NAME)')
    parser.add_argument('--data', type=Path, required=True, help='the recorded demonstrations')
    parser.add_argument('--physics', choices=['none', 'validation', 'trained', 'held-out', 'all'], default='none',
                        help='also perform these combinations in the simulator at every location (default: none; '
                             'validation: only the combinations settings are chosen on; trained: only those '
                             'trained on)')
    parser.add_argument('--feedback', action='store_true',
                        help='in physics, feed the measured joints back as the network\'s input (the controller '
                             'node\'s feedback parameter) instead of its own prediction')
    parser.add_argument('--decode', choices=['mean', 'loglinear'], default=None,
                        help='how network outputs are decoded through the SOMs (default: loglinear, as the controller)')
    parser.add_argument('--no-held-out', action='store_true',
                        help='leave the held-out combinations alone (no RMS, plot or physics for them): for choosing '
                             'settings on the validation combinations without seeing the test set')
    parser.add_argument('--scene-seed', type=int, default=0, metavar='S',
                        help='in physics, the seed of the scene every action is performed in: it places the object '
                             '(+-5 mm, +-10 deg; printed) (default: 0); results other than seed 0\'s go to '
                             'RUN/eval/scene_S')
    parser.add_argument('--json', type=Path, metavar='FILE',
                        help='write the results (physics per group, confusion matrices, RMS) to FILE')


def run(args) -> int:
    import numpy as np

    from ..demos import holdout
    from ..demos.dataset import load
    from ..experiments.paper import PAPER_RMS as PAPER
    from ..language import dictionary
    from ..learning.checkpoint import load_network, selected, trained_joints
    from ..learning.rollout import OUTPUT_DECODE, one_step_rms, rms_table
    method = args.decode or OUTPUT_DECODE

    checkpoint = args.run if args.run.is_file() else selected(args.run)
    model, codec, state = load_network(checkpoint)
    if args.run.is_file():   # what it held out, from the checkpoint itself
        meta = state.get('meta') or {}
        info = {'dataset': meta.get('dataset', '9x9'), 'holdout': meta.get('holdout', 'none'),
                'validation_pairs': (meta.get('split') or {}).get('validation', [])}
    else:
        info = json.loads((args.run / 'run.json').read_text())
    if args.scene_seed < 0:
        print(f'error: --scene-seed is a scene\'s seed, 0 or more, not {args.scene_seed}')
        return 2
    out = output_dir(args.run)
    if args.scene_seed:
        out = out / f'scene_{args.scene_seed}'
    d = dictionary.load(info['dataset'])
    try:
        ds = load(args.data, d, joints=trained_joints(state))   # the demonstrations as the network learned them
    except ValueError as exc:                                    # e.g. commanded joints from bags without them
        print(f'error: {exc}')
        return 2
    if not len(ds):
        print(f'error: no usable demonstrations in {args.data} for the {info["dataset"]} dictionary')
        return 2
    validation = {tuple(p) for p in info.get('validation_pairs', [])}
    rest, te = ds.split(holdout.resolve(info['holdout'], d))
    tr, va = rest.split(validation)
    if args.no_held_out:
        if args.physics in ('held-out', 'all'):
            print(f'error: --no-held-out and --physics {args.physics} ask for opposite things')
            return 2
        te = te.where([False] * len(te))              # nothing of the test set is computed
    print(f'run {args.run}: epoch {state["epoch"]}, held out {info["holdout"]} ({len(te)} sequences), '
          f'{len(va)} validation sequences')
    if getattr(model.config, 'command_every_step', False):
        print('the command is an input at every step (command_every_step); the paper gives it at the first step only')
    results = {}
    groups = {'held_out': te, 'validation': va, 'trained': tr}
    for name, part in (('held-out', te), ('validation', va), ('trained', tr)):
        if not len(part):
            continue
        results[name] = table = rms_table(model, codec, part.steps.astype(np.float64), method)
        table['one_step'] = one_step_rms(model, codec, part.steps, method)
        print(f'{name:10s} closed-loop RMS {table["all"]:.4f}   steps 1-20 .. 81-99: '
              + ' '.join(f'{r:.4f}' for r in table['ranges'])
              + f'   one step {table["one_step"]["network"]:.4f} (holding the step: {table["one_step"]["hold"]:.4f})')
    if info['holdout'] in PAPER and 'held-out' in results:
        total, ranges = PAPER[info['holdout']]
        print(f'paper      {info["holdout"]} RMS {total:.4f}   steps 1-20 .. 81-100: '
              + ' '.join(f'{r:.4f}' for r in ranges))
    print('RMS over the generated steps (step 0 is given), in joints normalised to [0, 1] by their limits; '
          'the paper does not say what its unit is; one step: each step predicted from the demonstrated one')
    out.mkdir(parents=True, exist_ok=True)
    (out / 'rms.json').write_text(json.dumps(results, indent=2))
    report = {'run': str(args.run), 'epoch': state['epoch'], 'holdout': info['holdout'],
              'held_out_pairs': sorted(set(zip(te.verbs, te.nouns))), 'validation_pairs': sorted(validation),
              'rms': {k.replace('-', '_'): v for k, v in results.items()}, 'physics': {}}
    if args.physics != 'none':
        wanted = {'held-out': ('held_out',), 'validation': ('validation',), 'trained': ('trained',)}.get(
            args.physics, ('held_out', 'validation', 'trained'))
        if args.physics == 'validation' and not len(groups['validation']):
            print(f'error: {args.run} kept no validation combinations out (train --validation)')
            return 2
        report['feedback'] = args.feedback
        report['scene_seed'] = args.scene_seed
        from icub_sim_bridge.simulator import placement
        dx, dy, yaw = placement(args.scene_seed)
        print(f'scene {args.scene_seed}: each object {1000 * dx:+.1f} mm further, {1000 * dy:+.1f} mm to the left, '
              f'turned {np.degrees(yaw):+.1f} deg')
        outcomes = []
        for name in wanted:
            if len(groups[name]):
                found = physics_report(checkpoint, groups[name], d, name, out, args.feedback, args.scene_seed)
                report['physics'][name] = found[0]
                outcomes += found[1]
        (out / f'physics{"_feedback" if args.feedback else ""}.json').write_text(json.dumps(outcomes, indent=2))
    plot_sequences(model, codec, te if len(te) else (va if args.no_held_out and len(va) else tr),
                   out / 'trajectories.png', method)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=1) + '\n')
        print(f'results in {args.json}')
    print(f'plots and numbers in {out}')
    return 0


def output_dir(run: Path) -> Path:
    """Where `evaluate` writes for ``run``: RUN/eval for a run folder, out/eval/NAME for a checkpoint file."""
    return Path('out') / 'eval' / run.stem if run.is_file() else run / 'eval'


def physics_report(checkpoint, part, d, name: str, out: Path, feedback: bool = False,
                   scene_seed: int = 0) -> tuple[dict, list[dict]]:
    """Perform ``part``'s combinations at every location in scene ``scene_seed``; print and plot the summary."""
    from ..control.physics import success_rates, summary
    from ..experiments import plots
    pairs = sorted(set(zip(part.verbs, part.nouns)))
    print(f'{name}: performing {len(pairs)} combinations at 6 locations in the simulator ...')
    outcomes = [o.__dict__ for o in success_rates(checkpoint, pairs, d, feedback=feedback, seed=scene_seed)]
    found = summary(outcomes)
    print(f'{name} physics: {found["achieved"]}/{found["total"]} = {100 * found["achieved"] / found["total"]:.1f}% '
          "achieved their verb's effect")
    for key in ('verb', 'noun', 'location'):
        print(f'  by {key}: ' + ', '.join(f'{k} {v["achieved"]}/{v["total"]}'
                                          for k, v in sorted(found[f'by_{key}'].items())))
    print(f'  confusion (commanded verb: how many met each verb\'s criterion), {name}:')
    verbs = list(d.verbs)
    print('    ' + ' ' * 12 + ''.join(f'{v[:7]:>8s}' for v in verbs))
    for verb, row in found['confusion'].items():
        print(f'    {verb:12s}' + ''.join(f'{row.get(v, 0):8d}' for v in verbs))
    plots.confusion(found['confusion'], verbs, f'{name}: {found["achieved"]}/{found["total"]} achieved',
                    out / f'confusion_{name}.png')
    print_failures(found['failures'], name)
    holding = [(v, n) for v, n in pairs if v in ('grasp', 'lift')]
    if holding:   # what the grasp assist adds: the same actions with friction alone holding the object
        off = summary(success_rates(checkpoint, holding, d, progress=False, grasp_assist=False, feedback=feedback,
                                    seed=scene_seed))
        found['assist_off'] = {verb: off['by_verb'][verb] for verb in sorted(off['by_verb'])}
        print(f'  {name} without grasp assist (friction alone): ' + ', '.join(
            f'{verb} {v["achieved"]}/{v["total"]} (with it {found["by_verb"][verb]["achieved"]})'
            for verb, v in found['assist_off'].items()))
    return found, outcomes


def print_failures(found: dict, name: str) -> None:
    """Why the group's actions failed: another verb performed, the hand never near the object, or a near miss."""
    from ..control.physics import FAILURE_MEANING, FAILURES
    failed = sum(found[why] for why in FAILURES)
    print(f'  why {failed} {name} actions failed: ' + ', '.join(f'{why} {found[why]}' for why in FAILURES)
          + f' ({FAILURE_MEANING})')
    for verb, row in sorted(found['by_verb'].items()):
        print(f'    {verb:12s}' + ', '.join(f'{why} {row[why]}' for why in FAILURES))


def plot_sequences(model, codec, part, path, method: str, count: int = 3) -> None:
    import numpy as np

    from ..experiments import plots
    from ..learning.rollout import rollout
    steps = part.steps[:count].astype(np.float64)
    generated = rollout(model, codec, steps[:, 0], steps.shape[1], method)
    plots.trajectories(steps, generated, plots.sequence_titles(part, range(len(steps))), path)
