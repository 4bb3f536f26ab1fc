"""DIR/README.md of `mtrnn-lang paper`: every table beside the paper's numbers, and the figures as PNG.

Input: the jobs' result.json files, DIR/weight_distances.json and DIR/figures
(paper.run_job and paper.analyse), no checkpoints: a report from another
session's results is the same report. RMS values are closed-loop, in normalised units; the removal tables
use the motor output alone, as the paper does.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from icub_sim_bridge.files import write_text_atomically

from ..control.physics import VERBS, confusion, tally
from . import paper
from .paper import PAPER_REMOVAL, PAPER_RMS, PAPER_SWEEP, PAPER_WEIGHT_DISTANCE, Job, Plan, setting_name

SUMMARY_BEGIN, SUMMARY_END = '<!-- mtrnn-lang paper: begin -->', '<!-- mtrnn-lang paper: end -->'


def summary(root: Path, plan: Plan, jobs: list[Job], results: dict, link: str) -> str:
    """A few lines for the project's README: what has reproduced so far and what has not, from the results."""
    by = {j.name: results.get(j.name) for j in jobs}
    done = sum(1 for r in by.values() if r)
    lines = [f'From [the report]({link}) (`make paper`; {done} of {len(jobs)} trainings finished'
             f'{" so far" if done < len(jobs) else ""}):', '']
    for ho in plan.sets:
        r = by.get(f'mtrnn_9x9_{ho}')
        if r:
            ok, n = _physics(r.get('physics', []))
            lines.append(f'- Generalisation, {ho} held out: closed-loop RMS {_f(r["held_out"]["all"])} on the held-out '
                         f'combinations against the paper\'s {PAPER_RMS[ho][0]:.4f} (trained: '
                         f'{_f(r["trained"]["all"])}); in physics {_pct(ok, n)} of the held-out actions achieved.')
    rows = []
    for ho in plan.sets:          # the baselines of the MTRNN's size beside it, where all of a set's have finished
        nets = {kind: by.get(f'{kind}_9x9_{ho}') for kind in ('mtrnn', *paper.BASELINES)}
        if all(nets.values()):
            best = min(nets, key=lambda k: nets[k]['held_out']['all'])
            rows.append(f'{ho}: ' + ', '.join(f'{k.upper()} {_f(r["held_out"]["all"])} '
                                             f'({_fraction(*_physics(r.get("physics", [])))})'
                                             for k, r in nets.items()) + f', lowest: {best.upper()}')
    if rows:
        lines.append('- The MTRNN beside baselines of its size, held-out RMS (actions achieved in physics): '
                     + '; '.join(rows) + '.')
    for dataset in ('3x3', '9x9'):
        base = by.get(f'mtrnn_{dataset}_set1')
        removed = {w: by.get(f'no-{w}_{dataset}_set1') for w in paper.REMOVALS}
        if base and all(removed.values()):
            gen = {w: r['held_out']['motor']['all'] for w, r in removed.items()}
            lines.append(f'- Input removal, {dataset} test 1: generalisation error '
                         f'{_f(base["held_out"]["motor"]["all"])} with every input, '
                         + ', '.join(f'{_f(gen[w])} without the {w}' for w in paper.REMOVALS) + '. '
                         + _ranking(gen, {w: PAPER_REMOVAL[dataset][w][0][1] for w in paper.REMOVALS}))
    distances = paper.weight_distances(root)
    if all(w in distances for w in paper.REMOVALS):
        lines.append('- Weight distances to the unmodified 3x3 network: ' + ', '.join(
            f'{distances[w]:.3g} without the {w}' for w in paper.REMOVALS) + ' (paper: ' + ', '.join(
            f'{PAPER_WEIGHT_DISTANCE[w]:.4g}' for w in paper.REMOVALS) + '). '
            + _ranking(distances, PAPER_WEIGHT_DISTANCE))
    claims = (by.get(paper.ANALYSED) or {}).get('claims')
    if claims:
        lines.append('- The qualitative claims: ' + '; '.join(
            f'{c["claim"]}: {"held" if c["held"] else "not held"}' for c in claims) + '.')
    if len(lines) == 2:
        lines.append('- Nothing has finished yet.')
    return '\n'.join(lines) + '\n\n'


def _ranking(ours: dict, theirs: dict) -> str:
    """Whether the paper's order of the removed inputs (largest first) holds in ours."""
    order = [sorted(paper.REMOVALS, key=d.get, reverse=True) for d in (ours, theirs)]
    return f'The paper\'s ranking ({" > ".join(order[1])}) ' + (
        'holds.' if order[0] == order[1] else f'does not hold here ({" > ".join(order[0])}).')


def _f(x, digits=4) -> str:
    return '–' if x is None else f'{x:.{digits}f}'


def _section(title: str, text: str) -> list[str]:
    """A report section's heading and its opening paragraph."""
    return [f'## {title}', '', text, '']


def _table(header, rows) -> list[str]:
    lines = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    lines += ['| ' + ' | '.join(str(c) for c in row) + ' |' for row in rows]
    return lines + ['']


def _physics(outcomes) -> tuple[int, int]:
    return sum(o['achieved'] for o in outcomes), len(outcomes)


def _pct(ok, n) -> str:
    return f'{ok}/{n} ({100 * ok / n:.0f}%)' if n else '–'


def _fraction(ok, n) -> str:
    return f'{ok}/{n}' if n else '–'


def write_report(root: Path, plan: Plan, jobs: list[Job], results: dict, wall: dict,
                 shipped: dict | None = None) -> Path:
    """Write root/README.md from the results; returns its path. ``shipped``: the network `make train` ships
    (``mtrnn-lang docs``'s results.json), shown beside the paper-faithful ones where it applies."""
    by = {j.name: results.get(j.name) for j in jobs}
    md = ['# Reproduction of Zhong et al., "Sensorimotor Input as a Language Generalisation Tool"', '',
          f'Written by `mtrnn-lang paper`{" --quick" if plan.quick else ""}. '
          f'{len([r for r in by.values() if r])}/{len(jobs)} trainings finished; '
          f'wall time {wall["total"] / 60:.1f} min in all ({wall["this_run"] / 60:.1f} min in the last run). '
          f'Each network trained for {plan.epochs} epochs (Adam, `mtrnn-lang train`\'s default recipe).', '']
    if plan.quick:
        md += ['**Quick mode**: one trial, held-out set 1 only, context layers an eighth of the paper\'s, small '
               'SOMs and a few epochs. It checks that every experiment runs end to end; its numbers are not a '
               'reproduction.', '']
    md += _sweep(plan, jobs, by)
    shipped = (shipped or {}).get('network')
    md += _generalisation(plan, by, shipped)
    md += _physics_tables(plan, by, shipped)
    md += _removal(plan, by)
    md += _weights(root, plan, by)
    md += _figures(root, plan, by)
    md += _wall_time(jobs, by, wall.get('runs', []))
    path = root / 'README.md'
    write_text_atomically(path, '\n'.join(md) + '\n')
    return path


def _sweep(plan, jobs, by) -> list[str]:
    md = _section('Experiment 1: parameter settings (every combination trained)',
                  'Training error per setting (tau_s, tau_f, N_Cs, N_Cf) and trial. Ours: the closed-loop RMS over '
                  'the trained sequences (the paper does not define its training error; its values are printed '
                  'beside), and the final KL loss per step.')
    rows = []
    for s in plan.settings:
        res = [by.get(f'sweep_{setting_name(s)}_t{t}') for t in range(plan.trials)]
        rms = [r['trained']['all'] for r in res if r]
        loss = [r['loss_per_step'] for r in res if r]
        trials, avg = PAPER_SWEEP[tuple(s)]
        rows.append([setting_name(s).replace('-', ', '), ' / '.join(_f(x) for x in rms) or '–',
                     _f(np.mean(rms)) if rms else '–', _f(np.mean(loss)) if loss else '–',
                     ' / '.join(f'{x:.3f}' for x in trials), f'{avg:.4f}'])
    return md + _table(['setting', 'ours: RMS per trial', 'ours: mean', 'ours: KL/step', 'paper: trials',
                        'paper: mean'], rows)


SHIPPED = 'shipped (`make train`)'
SHIPPED_NOTE = ('*shipped*: the network `make train` ships for the demo (`docs/results.json`, from `mtrnn-lang docs`): '
                'the same MTRNN and held-out set, trained with nine more combinations kept out for validation and '
                'stopped at its lowest validation RMS.')


def _generalisation(plan, by, shipped=None) -> list[str]:
    md = _section('Experiment 2: generalisation to held-out combinations',
                  'Closed-loop RMS from the first step only, on the held-out combinations (paper table "RMS Error '
                  'of the Generalisation Tests"), for the MTRNN and the baselines of about its parameter count: over '
                  'the generated steps (all, and steps 1-20 ... 81-99), of the 41 joints normalised to [0, 1] by '
                  'their limits. The paper does not say what its unit is.')
    rows = []
    for ho in plan.sets:
        total, ranges = PAPER_RMS[ho]
        rows.append([ho, 'paper MTRNN', '–', _f(total), *(_f(x) for x in ranges), '–'])
        for kind in ('mtrnn', *paper.BASELINES):
            r = by.get(f'{kind}_9x9_{ho}')
            if not r:
                rows.append([ho, kind, '–', 'not run yet', '', '', '', '', '', ''])
                continue
            h = r['held_out']
            rows.append([ho, kind, f'{r["parameters"]:,}', _f(h['all']), *(_f(x) for x in h['ranges']),
                         _f(r['trained']['all'])])
        if shipped and shipped.get('holdout') == ho:
            h = shipped['rms']['held_out']
            rows.append([ho, SHIPPED, '–', _f(h['all']), *(_f(x) for x in h['ranges']),
                         _f(shipped['rms']['trained']['all'])])
    md += _table(['set', 'network', 'parameters', 'held-out RMS', '1-20', '21-40', '41-60', '61-80',
                  '81-100', 'trained RMS'], rows)
    return md + ([SHIPPED_NOTE, ''] if shipped else [])


def _physics_tables(plan, by, shipped=None) -> list[str]:
    md = _section('Behaviour in physics',
                  f'Every held-out combination at locations {", ".join(map(str, plan.locations))}, performed by '
                  'the controller in the simulator (fixate, 99 generated targets, settle) and scored by the verb\'s '
                  'success criterion (`icub_sim_bridge.effects`). The paper shows this only in a video.')
    kinds = ('mtrnn', *paper.BASELINES)
    rows, every = [], {k: [] for k in kinds}
    for ho in plan.sets:
        row = [ho]
        for kind in kinds:
            r = by.get(f'{kind}_9x9_{ho}')
            outcomes = (r or {}).get('physics', [])
            row.append(_pct(*_physics(outcomes)) if r else 'not run yet')
            every[kind] += outcomes
        rows.append(row)
    per = {k: tally(every[k]) for k in kinds}
    md += _table(['held-out set', 'MTRNN', 'LSTM', 'GRU', 'CTRNN'], rows)
    if shipped and 'physics' in shipped:
        p = shipped['physics']['held_out']
        md += [f'The {SHIPPED} network (see above) on {shipped["holdout"]}: {_pct(p["achieved"], p["total"])}.', '']
    for key in ('verb', 'noun'):
        names = sorted({n for k in per for n in per[k][key]})
        if not names:
            continue
        md += [f'By {key}, over all held-out sets:', '']
        md += _table([key, 'MTRNN', 'LSTM', 'GRU', 'CTRNN'],
                     [[n, *(_pct(sum(a), len(a)) for a in (per[k][key].get(n, []) for k in kinds))] for n in names])
    matrix = confusion(every['mtrnn'])
    if matrix:
        md += ['Confusion of the MTRNN over all held-out sets: each row a commanded verb, each column how many of '
               'its actions met that verb\'s criterion (an action is achieved when its own holds and nothing '
               'contradicts it; one may meet several).', '']
        md += _table(['commanded', *VERBS], [[v, *(matrix[v][c] for c in VERBS)] for v in VERBS if v in matrix])
    return md


def _removal(plan, by) -> list[str]:
    md = _section('Experiment 3: input removal',
                  'The verb, the noun or the object location (the six head joints) set to 0 in every step before SOM '
                  'coding. Motor output only: training error = closed-loop RMS on the trained combinations, '
                  'generalisation error = on the held-out ones. Paper values in brackets. Each held-out set leaves '
                  'out verb–noun pairs at all six locations, so every verb–location pair of a held-out sequence was '
                  'trained: without the noun, a held-out sequence differs from the trained ones only where the noun '
                  'shapes the motion (approach height, stand-off, grip), which the head joints, fixating the object, '
                  'partly show. Compare its generalisation error with its training error.')
    for dataset, base in (('3x3', 'mtrnn_3x3_{}'), ('9x9', 'mtrnn_9x9_{}')):
        tests = paper.TESTS[dataset] if not plan.quick else ('set1',)
        rows = []
        for i, ho in enumerate(tests):
            b = by.get(base.format(ho))
            row = [f'test {i + 1}', _f(b['held_out']['motor']['all']) if b else '–']
            for what in paper.REMOVALS:
                r = by.get(f'no-{what}_{dataset}_{ho}')
                tr_p, gen_p = PAPER_REMOVAL[dataset][what][i]
                row += [f'{_f(r["trained"]["motor"]["all"]) if r else "–"} ({tr_p})',
                        f'{_f(r["held_out"]["motor"]["all"]) if r else "–"} ({gen_p})']
            rows.append(row)
        md += [f'{dataset} set:', '']
        md += _table(['', 'nothing removed: gen.', 'w/o verb: train', 'w/o verb: gen.', 'w/o noun: train',
                      'w/o noun: gen.', 'w/o location: train', 'w/o location: gen.'], rows)
    return md


def _weights(root, plan, by) -> list[str]:
    md = _section('Weight distances to the unmodified network (3x3, test 1)',
                  'The paper\'s 2-norm between the weight matrix trained without an input and the one trained with '
                  'everything, same initial weights.')

    distances = paper.weight_distances(root)
    rows = [[f'without {what}', _f(distances.get(what)), f'{PAPER_WEIGHT_DISTANCE[what]:.4f}']
            for what in paper.REMOVALS]
    return md + _table(['network', 'ours', 'paper'], rows)


def _mean_seconds(results: list[dict]) -> float | None:
    return sum(r.get('seconds', 0) for r in results) / len(results) if results else None


def _estimated_seconds(job: Job, jobs: list[Job], by: dict) -> float:
    """A waiting training's time: the finished ones' mean, of the same experiment on the same demonstrations,
    else of any experiment on them, else of the same experiment, else of all; 0 when none has finished."""
    finished = [j for j in jobs if by.get(j.name)]
    for alike in (lambda j: j.experiment == job.experiment and j.dataset == job.dataset,
                  lambda j: j.dataset == job.dataset, lambda j: j.experiment == job.experiment, lambda j: True):
        mean = _mean_seconds([by[j.name] for j in finished if alike(j)])
        if mean:
            return mean
    return 0.0


def _duration(seconds: float) -> str:
    return f'{seconds / 60:.0f} min' if seconds < 3600 else f'{seconds / 3600:.1f} h'


def _wall_time(jobs, by, runs) -> list[str]:
    """Per experiment: trainings finished, their wall time (training and evaluation) and where they ran; and
    how the run was split into sessions (timing.json)."""
    md = _section('Wall time', 'Each training with its evaluation, summed per experiment, and the machines and '
                  'arithmetic they ran on (trainings run side by side, one or more cores each); and the trainings '
                  'left, with an estimate of their time.')
    if runs:      # every sitting, those that finished no training too (their time is in the total)
        md += [f'The run was split into {len(runs)} sitting{"s" if len(runs) > 1 else ""} of '
               '`mtrnn-lang paper` (each resumes the last: a training cut off by the end of a sitting continues '
               'from its last checkpoint where the folder was kept, and starts again on a fresh checkout, since '
               'checkpoints stay out of git):', '']
        md += [f'- {r["started"]}: {r["seconds"] / 60:.0f} min, '
               + (f'{r["trained"]} training{"s" if r["trained"] != 1 else ""} finished' if r.get('trained')
                  else 'no training finished') for r in runs]
        md += ['']
    rows, left = [], []
    for experiment in paper.START_ORDER:
        mine = [j for j in jobs if j.experiment == experiment]
        done = [by[j.name] for j in mine if by.get(j.name)]
        where = sorted({f'{r["machine"]["cpu"]} ({r["machine"]["precision"]}, {r["machine"]["torch_threads"]} '
                        f'thread{"s" if r["machine"]["torch_threads"] > 1 else ""})' for r in done if 'machine' in r})
        hours = sum(r.get('seconds', 0) for r in done) / 3600
        waiting = [j for j in mine if not by.get(j.name)]
        estimate = sum(_estimated_seconds(j, jobs, by) for j in waiting)
        left.append(estimate)
        rows.append([experiment, f'{len(done)}/{len(mine)}', f'{hours:.1f} h' if done else '–',
                     f'{hours / len(done) * 60:.0f} min' if done else '–',
                     f'{len(waiting)} ({_duration(estimate)})' if estimate else str(len(waiting)),
                     '; '.join(where) or '–'])
    md += _table(['experiment', 'finished', 'wall time', 'per training', 'left (estimate)', 'machine'], rows)
    if sum(left):
        md += [f'Left: {sum(1 for j in jobs if not by.get(j.name))} trainings, about '
               f'{_duration(sum(left))} one after another at the finished ones\' mean time per training (of '
               'the same experiment on the same demonstrations, else of any on them, else of the same experiment, '
               'else of all), on the machines above.', '']
    return md


def _figures(root, plan, by) -> list[str]:
    """The pictures and claims that paper.analyse made as their networks finished."""
    md = ['## Figures', '']
    shown = {}
    for ho in plan.sets:     # the first set that holds a sequence out shows it
        for fig in (by.get(f'mtrnn_9x9_{ho}') or {}).get('figures', []):
            shown.setdefault(fig['sequence'], (ho, fig))
    for index in paper.FIGURE_SEQUENCES:
        if index not in shown:
            md += [f'- Sequence {index}: not in this data, or no finished network holds it out.', '']
            continue
        ho, fig = shown[index]
        md += [f'Sequence {index} ({fig["verb"]} {fig["noun"]}, location {fig["location"]}), generated by the '
               f'network that never saw it ({ho}):', '', f'![sequence {index}]({fig["file"]})', '']
    name = paper.ANALYSED
    result = by.get(name) or {}
    if 'claims' not in result:
        return md + [f'- PCA and claims: the all-combinations network ({name}) has not finished yet.', '']
    md += [f'PCA of the context activities of the network trained on all combinations ({name}), mean trajectory '
           'of each group, by verb, by noun and by location (the start is marked):', '',
           f'![PCA]({paper.FIGURES}/{paper.PCA_FIGURE})', '', '## The paper\'s qualitative claims', '']
    rows = [[c['claim'], c['measure'], claim_value(c['value']), 'held' if c['held'] else 'not held']
            for c in result['claims']]
    return md + _table(['claim', 'measure', 'ours', 'verdict'], rows)


def claim_value(v) -> str:
    if isinstance(v, dict) and all(isinstance(x, dict) for x in v.values()):
        return '; '.join(f'{layer}: ' + ', '.join(f'{g} {x:.2f}' for g, x in d.items()) for layer, d in v.items())
    return ', '.join(f'{k} {x:.2f}' if isinstance(x, float) else f'{k} {x}' for k, x in v.items())
