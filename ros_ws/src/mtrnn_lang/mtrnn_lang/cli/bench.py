"""Measure the project's speed and accuracy figures and compare them with their targets.

Groups register through the mtrnn_lang.bench entry points (parser, sim, som, ...).
"""
from __future__ import annotations

import sys
from pathlib import Path


def add_arguments(parser):
    parser.add_argument('--only', metavar='NAME', action='append',
                        help='run only the group NAME (e.g. sim) or figure NAME (e.g. sim.realtime_factor); '
                             'repeatable')
    parser.add_argument('--json', metavar='FILE', type=Path,
                        help='also write {"machine": {"cpu", "cores", ...}, "figures": {"figure.name": {"value", '
                             '"unit", "target", "note"}}} to FILE (`make bench`: out/bench.json)')
    parser.add_argument('--list', action='store_true', help='list the registered groups and exit')


def run(args) -> int:
    from ..bench import Figure, registered
    groups = registered()
    if args.list:
        print('\n'.join(sorted(groups)))
        return 0
    wanted = args.only or sorted(groups)
    selected = sorted({w.split('.')[0] for w in wanted})
    missing = [g for g in selected if g not in groups]
    if missing:
        print(f'error: no benchmark group {missing}; registered: {sorted(groups)}', file=sys.stderr)
        return 2
    figures = []
    for group in selected:
        print(f'[{group}] measuring ...', flush=True)
        for fig in groups[group].load()():
            fig = fig if isinstance(fig, Figure) else Figure(**fig)
            if args.only and not any(fig.name == w or fig.name.startswith(w + '.') or w == group
                                     for w in args.only):
                continue
            figures.append(fig)
            verdict = {True: 'met', False: 'MISSED', None: ''}[fig.met]
            print(f'{fig.name:40s} {fig.value:12.4g} {fig.unit:12s} target {fig.target:10s} {verdict}'
                  + (f'  ({fig.note})' if fig.note else ''), flush=True)
    if args.json:
        from ..experiments.paper import machine, write_json
        write_json(args.json, {'machine': machine(), 'figures': {f.name: f.as_json() for f in figures}})
        print(f'wrote {args.json}')
    return 0 if all(f.met is not False for f in figures) else 1
