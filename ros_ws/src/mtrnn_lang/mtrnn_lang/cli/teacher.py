"""The teacher's margin: its success per verb and noun in fresh scenes that neither `record` nor `evaluate` uses.

A network copies the teacher's motion; it does not adapt it to where the object
lies. Each (verb, noun, location) is demonstrated in --scenes fresh scenes (the
object jittered +-5 mm and +-10 deg, the teacher's timing and amplitude drawn
anew, as `record` does with its own seeds), and the verb's strict criterion
scores it. A combination that the teacher achieves in only some scenes has a
grip or a pull (demonstrator.GRIPS, PULLS) that a small error of a network's
size undoes: the place to give the teacher more margin (then record again).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

SCENE_SEED = 100_000   # scene k is seed SCENE_SEED + k: `record` seeds a scene with its index, `evaluate` with 0


def add_arguments(parser):
    parser.add_argument('--verbs', nargs='+', metavar='VERB', help='only these verbs (default: all nine)')
    parser.add_argument('--nouns', nargs='+', metavar='NOUN', help='only these nouns (default: all nine)')
    parser.add_argument('--locations', nargs='+', type=int, metavar='L', help='only these locations (default: 0-5)')
    parser.add_argument('--scenes', type=int, default=5, metavar='K',
                        help='scenes per combination and location (default: 5)')
    parser.add_argument('--workers', type=int, default=2, help='simulator processes (default: %(default)s)')
    parser.add_argument('--json', type=Path, metavar='FILE',
                        help='write the tally and each failed demonstration (its verb, noun, location, scene seed '
                             'and effect) to FILE')


def jobs(verbs, nouns, locations, scenes: int) -> list[tuple[str, str, int, int]]:
    return [(v, n, loc, SCENE_SEED + k) for v in verbs for n in nouns for loc in locations for k in range(scenes)]


def _init_worker() -> None:
    global _TEACHER
    import atexit

    from icub_sim_bridge.demonstrator import Demonstrator
    from icub_sim_bridge.simulator import ICubSim
    sim = ICubSim()
    atexit.register(sim.close)
    _TEACHER = Demonstrator(sim)


def _demonstrate(job) -> dict:
    verb, noun, location, seed = job
    d = _TEACHER.demonstrate(verb, noun, location, seed=seed)
    return {'verb': verb, 'noun': noun, 'location': location, 'seed': seed, 'achieved': bool(d.achieved),
            'effect': d.effect}


def tally(outcomes: list[dict]) -> dict[str, dict[str, dict[str, int]]]:
    """verb -> noun -> {'achieved', 'total'}."""
    table: dict[str, dict[str, dict[str, int]]] = {}
    for o in outcomes:
        cell = table.setdefault(o['verb'], {}).setdefault(o['noun'], {'achieved': 0, 'total': 0})
        cell['achieved'] += o['achieved']
        cell['total'] += 1
    return table


def run(args) -> int:
    import multiprocessing as mp

    from tqdm import tqdm

    from icub_sim_bridge import objects
    from icub_sim_bridge.effects import VERBS

    verbs, nouns = args.verbs or list(VERBS), args.nouns or list(objects.NAMES)
    locations = range(len(objects.LOCATIONS)) if args.locations is None else args.locations
    unknown = [v for v in verbs if v not in VERBS] + [n for n in nouns if n not in objects.NAMES]
    if unknown:
        print(f'error: unknown {", ".join(map(repr, unknown))}; verbs are {", ".join(VERBS)}; '
              f'nouns are {", ".join(objects.NAMES)}', file=sys.stderr)
        return 2
    if any(not 0 <= loc < len(objects.LOCATIONS) for loc in locations) or args.scenes < 1:
        print(f'error: locations are 0-{len(objects.LOCATIONS) - 1} and --scenes at least 1', file=sys.stderr)
        return 2
    todo = jobs(verbs, nouns, locations, args.scenes)
    print(f'the teacher performs {len(todo)} demonstrations ({args.scenes} scenes per combination and location) ...')
    with mp.get_context('spawn').Pool(max(1, args.workers), initializer=_init_worker) as pool:
        outcomes = list(tqdm(pool.imap(_demonstrate, todo), total=len(todo), unit='demo', dynamic_ncols=True))
    table = tally(outcomes)
    width = max(len(n) for n in nouns)
    print(f'achieved of {len(locations) * args.scenes} per combination:')
    print(f'{"":{width}s} ' + ' '.join(f'{v[:7]:>7s}' for v in verbs))
    for n in nouns:
        print(f'{n:{width}s} ' + ' '.join(f'{table[v][n]["achieved"]:7d}' for v in verbs))
    achieved = sum(o['achieved'] for o in outcomes)
    print(f'all: {achieved}/{len(outcomes)} ({100 * achieved / len(outcomes):.1f}%)')
    weak = sorted(((c['achieved'] / c['total'], v, n) for v, row in table.items() for n, c in row.items()
                   if c['achieved'] < c['total']))
    if weak:
        print('least margin: ' + ', '.join(f'{v} {n} {100 * r:.0f}%' for r, v, n in weak[:8]))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        failed = [o for o in outcomes if not o['achieved']]   # the rest achieved: the command performs them again
        args.json.write_text(json.dumps({'scenes': args.scenes, 'scene_seed': SCENE_SEED, 'achieved': achieved,
                                         'total': len(outcomes), 'tally': table, 'failed': failed}, indent=1) + '\n')
        print(f'wrote {args.json}')
    return 0
