"""Closed-loop RMS of a trained run on held-out and trained combinations (paper table "RMS Error ...").

Each sequence is generated from its first step only (command, head, torso and
arm posture) for 100 steps, decoded through the SOMs and compared with the
demonstration, in normalised units over the 41 joints: all steps and per 20
steps. Saves plots of generated against demonstrated trajectories in RUN/eval.
With --physics the network also acts in the simulator: every held-out (or
every) combination at each of the six locations, scored by the verb success
criteria, with success rates per verb and per noun.
"""
from __future__ import annotations

import json
from pathlib import Path


def add_arguments(parser):
    parser.add_argument('--run', type=Path, required=True, help='a `mtrnn-lang train --out` folder')
    parser.add_argument('--data', type=Path, required=True, help='the recorded demonstrations')
    parser.add_argument('--physics', choices=['none', 'held-out', 'all'], default='none',
                        help='also perform these combinations in the simulator at every location (default: none)')
    parser.add_argument('--decode', choices=['mean', 'loglinear'], default=None,
                        help='how network outputs are decoded through the SOMs (default: loglinear, as the controller)')


def run(args) -> int:
    import numpy as np

    from icub_sim_bridge.names import STEPS

    from ..demos import holdout
    from ..demos.dataset import load
    from ..experiments.paper import PAPER_RMS as PAPER
    from ..language import dictionary
    from ..learning.checkpoint import CHECKPOINT, load_network
    from ..learning.rollout import OUTPUT_DECODE, closed_loop_rms
    method = args.decode or OUTPUT_DECODE

    info = json.loads((args.run / 'run.json').read_text())
    model, codec, state = load_network(args.run / CHECKPOINT)
    d = dictionary.load(info['dataset'])
    ds = load(args.data, d)
    tr, te = ds.split(holdout.resolve(info['holdout'], d))
    print(f'run {args.run}: epoch {state["epoch"]}, held out {info["holdout"]} ({len(te)} sequences)')
    if getattr(model.config, 'command_every_step', False):
        print('the command is an input at every step (command_every_step); the paper gives it at the first step only')
    results = {}
    for name, part in (('held-out', te), ('trained', tr)):
        if not len(part):
            continue
        rms = closed_loop_rms(model, codec, part.steps.astype(np.float64), method)
        ranges = [float(rms[i:i + 20].mean()) for i in range(0, STEPS, 20)]
        results[name] = {'all': float(rms.mean()), 'ranges': ranges}
        print(f'{name:9s} closed-loop RMS {rms.mean():.4f}   steps 1-20 .. 81-100: '
              + ' '.join(f'{r:.4f}' for r in ranges))
    if info['holdout'] in PAPER and 'held-out' in results:
        total, ranges = PAPER[info['holdout']]
        print(f'paper     {info["holdout"]} RMS {total:.4f}   steps 1-20 .. 81-100: '
              + ' '.join(f'{r:.4f}' for r in ranges))
    out = args.run / 'eval'
    out.mkdir(exist_ok=True)
    (out / 'rms.json').write_text(json.dumps(results, indent=2))
    if args.physics != 'none':
        physics_report(args.run / CHECKPOINT, te if args.physics == 'held-out' else ds, d, out / 'physics.json')
    plot_sequences(model, codec, te if len(te) else tr, out / 'trajectories.png', method)
    print(f'plots and numbers in {out}')
    return 0


def physics_report(checkpoint, part, d, path) -> None:
    from ..control.physics import success_rates, tally
    pairs = sorted(set(zip(part.verbs, part.nouns)))
    print(f'performing {len(pairs)} combinations at 6 locations in the simulator ...')
    outcomes = success_rates(checkpoint, pairs, d)
    by = tally(outcomes)
    total = sum(o.achieved for o in outcomes)
    print(f'physics: {total}/{len(outcomes)} = {100 * total / len(outcomes):.1f}% achieved their verb\'s effect')
    for key, groups in by.items():
        print(f'  by {key}: ' + ', '.join(f'{k} {sum(v)}/{len(v)}' for k, v in sorted(groups.items())))
    path.write_text(json.dumps([o.__dict__ for o in outcomes], indent=2))


def plot_sequences(model, codec, part, path, method: str, count: int = 3) -> None:
    import numpy as np

    from ..experiments import plots
    from ..learning.rollout import rollout
    steps = part.steps[:count].astype(np.float64)
    generated = rollout(model, codec, steps[:, 0], steps.shape[1], method)
    plots.trajectories(steps, generated, plots.sequence_titles(part, range(len(steps))), path)
