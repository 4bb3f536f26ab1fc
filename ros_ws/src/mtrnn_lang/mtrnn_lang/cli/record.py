"""Record demonstrations: the scripted teacher performs verbs on objects in the simulator.

One rosbag2 (MCAP) bag per demonstration under OUT/bags, and OUT/manifest.jsonl
(verb, noun, location, index = verb*54 + noun*6 + location, repeat, seed, achieved).
All 486 by default (K of each with --repeats K); an interrupted run resumes without
redoing finished bags. With --dagger CHECKPOINT, DAgger's corrections instead: the
network acts, the teacher takes over at the --hand-over ticks and finishes the verb
from where the network left the arm (`cp -r data/demos data/dagger && mtrnn-lang record
--out data/dagger --dagger runs/set1/best.pt`, then train on data/dagger).
"""
from __future__ import annotations

import sys
import time
from pathlib import Path


def add_arguments(parser):
    parser.add_argument('--out', type=Path, required=True, help='dataset folder (created; resumed if it exists)')
    parser.add_argument('--verbs', nargs='+', metavar='VERB', help='only these verbs (e.g. lift "slide left")')
    parser.add_argument('--nouns', nargs='+', metavar='NOUN', help='only these nouns (e.g. ball cup)')
    parser.add_argument('--locations', nargs='+', type=int, metavar='L', help='only these locations (0-5)')
    parser.add_argument('--workers', type=int, default=2, help='simulator processes (default: %(default)s)')
    parser.add_argument('--seed', type=int, default=0, help='variability seed of the teacher (default: 0)')
    parser.add_argument('--repeats', type=int, default=1, metavar='K',
                        help='K demonstrations of each verb, noun and location, each with its own teacher seed '
                             '(timing, amplitude, tremor, object placement); the first is the one a single '
                             'recording makes, so a folder recorded before grows by the rest (default: 1)')
    parser.add_argument('--redo', type=int, default=0, metavar='N',
                        help='a demonstration that fails its verb\'s criterion is performed again with a new teacher '
                             'seed, up to N times, as a human teacher does a botched one again; the last try is kept '
                             'whatever it achieved, and the manifest counts the tries. On a folder recorded before, '
                             'its failed bags are moved to bags/.superseded and demonstrated again (default: 0)')
    parser.add_argument('--dagger', type=Path, metavar='CHECKPOINT',
                        help="DAgger: the network of CHECKPOINT (e.g. runs/set1/best.pt) performs each combination it "
                             'was trained on, at every location, and the teacher takes over at each --hand-over tick '
                             'and corrects from the posture the network reached; bags ..._hT. Record into a copy of '
                             'the recording the network was trained on, and train on that')
    parser.add_argument('--hand-over', type=int, nargs='+', default=[30, 60], metavar='T',
                        help='with --dagger: the ticks (1-99) at which the teacher takes over (default: 30 60)')
    parser.add_argument('--dictionary', default='9x9', help='dictionary whose words are demonstrated (9x9)')
    parser.add_argument('--dictionary-file', default=None, help='your own dictionary YAML')
    parser.add_argument('--no-grasp-assist', action='store_true',
                        help='friction alone holds grasped objects (SimConfig.grasp_assist off): to measure what '
                             'the assist adds; the default records with it')


def lead_controller(checkpoint: str):
    """The network that acts before the teacher takes over in a DAgger job (`record --dagger`)."""
    from ..control.controller import MTRNNController
    return MTRNNController(checkpoint)


def print_teacher_table(rows) -> None:
    """Per verb: achieved, held at some tick, and which verbs' criteria its demonstrations met (confusion)."""
    from icub_sim_bridge.effects import VERBS

    from ..demos.recording import teacher_summary
    by_verb = teacher_summary(rows)['by_verb']
    if not by_verb:
        return
    short = {v: v.replace('slide ', 's.') for v in VERBS}
    print(f'{"commanded":>12} {"achieved":>9} {"held":>5}  criteria met: ' + ' '.join(f'{short[v]:>7}' for v in VERBS))
    for verb, v in by_verb.items():
        counts = ' '.join(f'{v["criteria_met"][c]:>7}' for c in VERBS)
        print(f'{verb:>12} {v["achieved"]:>4}/{v["total"]:<4} {v["held"]:>5}                {counts}')


def run(args) -> int:
    from concurrent.futures import ProcessPoolExecutor, as_completed

    from tqdm import tqdm

    from ..demos.recording import (
        _init_worker,
        _record_in_worker,
        dagger_jobs,
        finished,
        jobs,
        restore,
        superseded,
        write_manifest,
    )
    from ..language import dictionary

    d = dictionary.load(args.dictionary, args.dictionary_file)
    from icub_sim_bridge.effects import VERBS
    from icub_sim_bridge.objects import NAMES
    for kind, given, known in (('verb', args.verbs, d.verbs), ('noun', args.nouns, d.nouns)):
        bad = [w for w in given or [] if w not in known]
        if bad:
            print(f'error: unknown {kind}(s) {bad}; the {d.name} dictionary has {", ".join(known)}', file=sys.stderr)
            return 2
    missing = [v for v in d.verbs if v not in VERBS] + [n for n in d.nouns if n not in NAMES]
    if missing:
        print(f'error: the simulator cannot demonstrate {missing} (no skill or object for them)', file=sys.stderr)
        return 2
    try:
        if args.dagger is not None:
            if args.repeats != 1:
                raise ValueError('dagger records each trained combination once per hand-over tick; leave out --repeats')
            if not args.dagger.is_file():
                raise ValueError(f'dagger: {args.dagger}: no checkpoint here (a run\'s best.pt or checkpoint.pt)')
            todo_all = dagger_jobs(d, args.dagger, args.hand_over, args.verbs, args.nouns, args.locations, args.seed)
        else:
            todo_all = jobs(d, args.verbs, args.nouns, args.locations, args.seed, args.repeats)
    except ValueError as exc:
        print(f'error: --{exc}', file=sys.stderr)
        return 2
    if args.redo < 0:
        print(f'error: --redo is how many times a failed demonstration is done again, not {args.redo}', file=sys.stderr)
        return 2
    if args.redo and args.dagger is not None:
        print('error: --redo with --dagger would keep only the corrections that succeed, in other scenes than the '
              "network's; leave out --redo", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    done = finished(args.out)
    # A failed bag, in bags/ or moved aside by a run with --redo that was interrupted before it tried again, is
    # demonstrated again while it has tries left (the worker moves it aside just before its next try, and it goes
    # on counting); one left aside without tries left is put back where it was.
    aside = superseded(args.out, {j.name for j in todo_all} - set(done))
    tries = {name: int(meta.get('tries', 1)) for name, meta in {**done, **aside}.items()
             if meta.get('achieved') == 'false'}
    for name in aside:
        if tries.get(name, args.redo + 1) > args.redo:   # no tries left (or achieved after all)
            restore(args.out, name)
            done[name] = aside[name]
    assist = 'false' if args.no_grasp_assist else 'true'
    other = [name for name, meta in done.items() if meta.get('grasp_assist', 'true') != assist]
    if other:
        print(f'error: {args.out} holds {len(other)} bag(s) recorded with the grasp assist '
              f'{"on" if assist == "false" else "off"} (e.g. {other[0]}); record into another folder, or '
              f'{"drop" if assist == "false" else "add"} --no-grasp-assist to resume it', file=sys.stderr)
        return 2
    again = {j.name: tries[j.name] for j in todo_all if tries.get(j.name, args.redo + 1) <= args.redo}
    todo = [j for j in todo_all if j.name not in done or j.name in again]
    print(f'{len(todo_all)} demonstrations: {len(todo_all) - len(todo)} already recorded, {len(todo)} to go'
          + (f' ({len(again)} failed before, done again; their bags go to bags/.superseded)' if again else '')
          + f', {args.workers} worker(s) -> {args.out}')
    start = time.monotonic()
    failed = 0
    with tqdm(total=len(todo), unit='demo', dynamic_ncols=True) as bar:
        if args.workers <= 1:
            _init_worker(args.dictionary, args.dictionary_file, not args.no_grasp_assist, lead_controller)
            results = (_record_in_worker((j, str(args.out), args.redo, again.get(j.name, 0))) for j in todo)
            for row in results:
                failed += not row['achieved']
                bar.set_postfix(effect_failures=failed)
                bar.update()
        else:
            with ProcessPoolExecutor(args.workers, initializer=_init_worker,
                                     initargs=(args.dictionary, args.dictionary_file,
                                               not args.no_grasp_assist, lead_controller)) as pool:
                futures = [pool.submit(_record_in_worker, (j, str(args.out), args.redo, again.get(j.name, 0)))
                           for j in todo]
                for fut in as_completed(futures):
                    row = fut.result()
                    failed += not row['achieved']
                    bar.set_postfix(effect_failures=failed)
                    bar.update()
    rows = write_manifest(args.out)
    minutes = (time.monotonic() - start) / 60
    achieved = sum(r['achieved'] for r in rows)
    print(f'recorded {len(todo)} in {minutes:.1f} min; {len(rows)} bags in {args.out}, '
          f'{achieved}/{len(rows)} achieved their verb\'s effect ({100 * achieved / max(len(rows), 1):.1f}%)')
    redone = [r for r in rows if r['tries'] > 1]
    if redone:
        print(f'{len(redone)} demonstration(s) took more than one try, {sum(r["achieved"] for r in redone)} of them '
              f'achieved in the end (the manifest\'s tries)')
    print_teacher_table(rows)
    return 0
