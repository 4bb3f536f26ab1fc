"""Rerun the paper's experiments and write DIR/README.md with every table beside the paper's numbers.

The experiments of docs/experiments.md: the 12-setting x 3-trial parameter
sweep; generalisation on held-out sets 1-3 (RMS per 20 steps, and every
held-out combination at every location performed in physics); LSTM, GRU and
single-timescale CTRNN baselines of the MTRNN's size; input removal (verb,
noun, location) on the 3x3 and 9x9 sets with the weight distances; trajectory
figures of sequences 61, 231 and 484; PCA of the context layers and the
paper's qualitative claims, each checked with a number.

The independent trainings run as Ray tasks, one core each: on this machine's
cores by default, or on a Ray cluster with --address (DIR must then be on a
filesystem the cluster's nodes share, and mtrnn_lang installed on them).
Rerunning the command resumes: finished trainings are kept, half-finished ones
continue from their last checkpoint. Ctrl-C or SIGTERM ends a sitting with its
wall time and the report saved (exit status 128 + the signal); so does
--time-limit at its end (exit status 75, for a batch job's requeue). The full run is
many hours on a laptop; --quick runs every experiment small (a few minutes) to
check the pipeline.
"""
from __future__ import annotations

import contextlib
import json
import os
import signal
import time
from pathlib import Path

SAVE_EVERY_S = 300   # seconds between saves of the timing and the report while trainings run
TIME_LIMIT_EXIT = 75   # EX_TEMPFAIL: the sitting reached --time-limit with trainings left; run it again


def add_arguments(parser):
    parser.add_argument('--out', type=Path, required=True, help='report folder (README.md, figures/, runs/)')
    parser.add_argument('--data', type=Path, default=Path('data/demos'),
                        help='a `mtrnn-lang record` folder with the 486 demonstrations (default: data/demos)')
    parser.add_argument('--quick', action='store_true',
                        help='every experiment on small networks, one trial, held-out set 1, a few epochs')
    parser.add_argument('--epochs', type=int, help='epochs per training (default: 2000; --quick: 12)')
    parser.add_argument('--workers', type=int, default=os.cpu_count() or 1,
                        help='trainings at once on this machine (default: one per core)')
    parser.add_argument('--threads', type=int,
                        help='PyTorch threads (cores) per training (default: the cores over --workers). One per '
                             'core gives the most trainings per hour; more per training finish each one sooner, so '
                             'that a session that must end soon still finishes some')
    parser.add_argument('--address', help='a running Ray cluster to use instead (e.g. auto or HOST:PORT)')
    parser.add_argument('--nice', type=int, default=0, metavar='N',
                        help='added to the command\'s niceness for the trainings on this machine (default 0: '
                             'the command\'s priority; 0-19. Ray\'s own default, 15, gives any other work on the '
                             'machine the cores first, so that a training on several threads waits at each step). '
                             'Not with --address')
    parser.add_argument('--time-limit', type=float, metavar='MIN',
                        help='end the sitting MIN minutes after the command started, as SIGTERM does (the wall '
                             'time and the report saved, which takes some seconds more; each unfinished training '
                             'resumes from its last checkpoint, saved every 25 epochs) with exit status 75: for a '
                             'session or a batch job with a time limit')
    parser.add_argument('--only', nargs='+', metavar='NAME',
                        help='train only these experiments\' networks (sweep, generalisation, baseline, removal) '
                             'or these trainings (e.g. sweep_70-5-50-120_t0, the network of the PCA and the claims; '
                             '--list names them); the report shows what exists')
    parser.add_argument('--list', action='store_true',
                        help='list every training with its state (finished, the epoch it reached, not started) '
                             'and exit')
    parser.add_argument('--report-only', action='store_true', help='write the report from what has finished')
    parser.add_argument('--readme', type=Path,
                        help='also rewrite the summary between this file\'s "<!-- mtrnn-lang paper: begin -->" and '
                             '"end -->" markers (`make paper`: README.md)')
    parser.add_argument('--shipped', type=Path, default=Path('docs/results.json'),
                        help="the shipped network's numbers (`mtrnn-lang docs`), shown beside the paper-faithful "
                             'networks; left out if the file is missing (default: docs/results.json)')


def run(args) -> int:
    begun = time.perf_counter()     # --time-limit counts from here
    from ..experiments.paper import Plan, jobs, resuming, select, start_order, update_weight_distances, write_json
    from ..experiments.report import write_report

    plan = Plan.reduced(epochs=args.epochs) if args.quick else Plan.full(args.epochs)
    all_jobs = jobs(plan)
    try:
        todo = select(all_jobs, args.only)
    except ValueError as e:
        print(f'error: --only: {e}')
        return 2
    if args.time_limit is not None and not args.time_limit > 0:
        print(f'error: --time-limit: give the minutes the sitting may run (more than 0), not {args.time_limit:g}')
        return 2
    if not 0 <= args.nice <= 19:
        print(f'error: --nice: a number from 0 to 19, not {args.nice}')
        return 2
    if args.nice and args.address:
        print('error: --nice is for the trainings on this machine; a Ray cluster (--address) runs them at its own')
        return 2
    results = _finished(args.out, all_jobs)
    pending = [j for j in todo if j.name not in results]
    resume = resuming(args.out, pending)
    pending = start_order(pending, resume)
    if args.list:
        _list(args.out, plan, todo, results, pending, resume)
        return 0
    datasets = None
    if args.report_only:     # from the results alone: no demonstrations needed (a fresh checkout has none)
        seen = sorted({o['location'] for r in results.values() for o in r.get('physics', [])})
        plan.locations = tuple(seen) or plan.locations
    else:
        datasets = _datasets(args.data)
        if datasets is None:
            return 2
        if args.quick:
            plan.locations = tuple(sorted(set(datasets['9x9'].locations)))[:1]
    args.out.mkdir(parents=True, exist_ok=True)
    print(f'{len(todo)} trainings, {len(todo) - len(pending)} already finished'
          + (f'; {len(datasets["9x9"])} + {len(datasets["3x3"])} sequences (9x9 + 3x3) from {args.data}'
             if datasets else ''))
    timing_path = args.out / 'timing.json'
    timing = json.loads(timing_path.read_text()) if timing_path.exists() else {'runs': []}
    shipped = json.loads(args.shipped.read_text()) if args.shipped and args.shipped.is_file() else None
    start, already = time.perf_counter(), len(results)
    sitting = {'started': time.strftime('%Y-%m-%d %H:%M:%S'), 'seconds': 0.0, 'trained': 0, 'quick': args.quick}
    if pending and not args.report_only:   # a sitting that trains; a report-only run is not one
        timing['runs'].append(sitting)

    def save() -> Path:
        """timing.json, the report and the README's summary, rewritten as each training finishes and every few
        minutes: a sitting cut off loses at most those minutes of its wall time."""
        if timing['runs'] and timing['runs'][-1] is sitting:
            sitting['seconds'] = time.perf_counter() - start
            sitting['trained'] = len(results) - already
            write_json(timing_path, timing)
        update_weight_distances(args.out)     # the report and the summary read them
        runs = timing['runs']
        path = write_report(args.out, plan, all_jobs, results, {
            'total': sum(r['seconds'] for r in runs), 'this_run': runs[-1]['seconds'] if runs else 0.0,
            'runs': runs}, shipped)
        if args.readme:
            _summary_to(args.readme, path, plan, all_jobs, results)
        return path
    stop = None
    if pending and not args.report_only:
        stop = _StopOnSignals()
        deadline = begun + 60 * args.time_limit if args.time_limit else None
        failed = _run_with_ray(pending, datasets, args, plan, results, save, stop, deadline)   # leaves stopping()
        results.update(_finished(args.out, all_jobs))   # one that finished as the run was stopped counts too
        if failed:
            print(f'{len(failed)} trainings failed: {", ".join(failed)}; rerun to retry them')
    path = save()
    total = sum(r['seconds'] for r in timing['runs'])
    print(f'report: {path} (this sitting {sitting["seconds"] / 60:.1f} min, all sittings {total / 60:.1f} min)')
    if stop:
        stop.restore()
        if stop.signum:
            print(f'stopped by {signal.Signals(stop.signum).name}: the unfinished trainings resume from their last '
                  'checkpoint when this command is run again')
            return 128 + stop.signum
        if stop.timed_out and any(j.name not in results for j in pending):
            print(f'stopped at the time limit ({args.time_limit:g} min): the unfinished trainings resume from their '
                  'last checkpoint when this command is run again')
            return TIME_LIMIT_EXIT
    return 0 if len(results) == len(all_jobs) or args.only or args.report_only else 1


class _StopOnSignals:
    """From its making until restore(), SIGTERM and SIGINT end a sitting as Ctrl-C does (KeyboardInterrupt),
    so that its wall time and the report are saved before it exits. SIGINT too is taken over, because a command
    started in the background from a non-interactive shell inherits it ignored. ``signum`` names the first signal
    received. Inside ``held()`` (a save) a signal is only noted and raised when the block ends, so that no file is
    left half-written; after ``stopping()`` it is only noted."""

    def __init__(self):
        self.signum = None
        self.timed_out = False    # the sitting reached its --time-limit
        self._holding = self._stopping = False
        self._previous = {s: signal.getsignal(s) for s in (signal.SIGTERM, signal.SIGINT)}
        self.install()

    def install(self) -> None:
        """Take the signals (again: ray.init puts in its own SIGTERM handler, which exits at once)."""
        for s in self._previous:
            signal.signal(s, self._handler)

    def _handler(self, signum, frame):
        if self.signum is None:
            self.signum = signum
            if not (self._holding or self._stopping):
                raise KeyboardInterrupt

    @contextlib.contextmanager
    def held(self):
        self._holding = True
        try:
            yield
        finally:
            self._holding = False
        if self.signum is not None and not self._stopping:
            raise KeyboardInterrupt

    def stopping(self) -> None:
        self._stopping = True

    def restore(self) -> None:
        for s, h in self._previous.items():
            signal.signal(s, h)


def _list(root: Path, plan, todo, results, pending, resume) -> None:
    """One line per training, in the order a run would start the unfinished ones after the finished ones."""
    from ..learning.training import training_summary
    for job in [j for j in todo if j.name in results] + pending:
        folder = root / 'runs' / job.name
        epochs = None if job.name in results else training_summary(folder).get('epochs')
        if job.name in results:
            state = f'finished ({results[job.name]["seconds"] / 60:.0f} min)'
        elif epochs is None:
            state = 'not started'
        elif job.name in resume:
            state = f'at epoch {epochs} of {plan.epochs}, resumes from its last checkpoint'
        else:
            state = f'reached epoch {epochs} of {plan.epochs}; its checkpoint is not here, so it starts again'
        print(f'{job.name:28s} {job.experiment:15s} {state}')
    print(f'{len(todo) - len(pending)} of {len(todo)} finished')


def _datasets(data: Path) -> dict | None:
    """The 9x9 and 3x3 demonstrations of ``data``; None (with the reason printed) if it lacks them."""
    from ..demos.dataset import load
    from ..language import dictionary
    if not data.is_dir():
        print(f'error: {data}: no demonstrations; record them with `mtrnn-lang record --out {data}`')
        return None
    datasets = {name: load(data, dictionary.load(name), quiet=True) for name in ('9x9', '3x3')}
    if not len(datasets['9x9']) or not len(datasets['3x3']):
        print(f'error: {data} lacks the 9x9 or the 3x3 combinations; record them with `mtrnn-lang record`')
        return None
    return datasets


def _summary_to(readme: Path, report: Path, plan, all_jobs, results) -> None:
    from icub_sim_bridge.files import write_text_atomically

    from ..experiments.report import SUMMARY_BEGIN, SUMMARY_END, summary
    from .docs import rewrite_block
    text = readme.read_text() if readme.is_file() else ''
    if SUMMARY_BEGIN not in text or SUMMARY_END not in text:
        print(f'note: {readme} has no {SUMMARY_BEGIN} ... {SUMMARY_END} block; the summary is not written')
        return
    link = os.path.relpath(os.path.abspath(report), os.path.abspath(readme.parent))
    write_text_atomically(readme, rewrite_block(text, summary(report.parent, plan, all_jobs, results, link),
                                                SUMMARY_BEGIN, SUMMARY_END))


def _finished(root: Path, all_jobs) -> dict:
    """The results of the finished trainings (paper.finished decides which are)."""
    from ..experiments.paper import finished
    return {j.name: r for j in all_jobs if (r := finished(root, j)) is not None}


def _run_with_ray(pending, datasets, args, plan, results, save, stop: _StopOnSignals,
                  deadline: float | None = None) -> list[str]:
    """Each training a Ray task with its threads' CPUs; results arrive as they finish (``save()`` is called after
    each, and every SAVE_EVERY_S without one). Returns the failed names; a signal (``stop``) or the
    ``time.perf_counter()`` ``deadline`` (then ``stop.timed_out``) ends it early, with Ray shut down."""
    os.environ.setdefault('RAY_USAGE_STATS_ENABLED', '0')   # no usage reports leave the machine
    if not args.address:
        # Ray's processes otherwise talk over the machine's network address; this keeps them on loopback.
        os.environ['RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER'] = '0'
        # Ray starts its workers at niceness 15: then any other process, Ray's own included, holds up a
        # training's threads at every barrier. The trainings run at the command's priority unless --nice says.
        os.environ['RAY_worker_niceness'] = str(args.nice)
    import ray
    from tqdm import tqdm

    from ..experiments.paper import run_job
    threads = args.threads or max(1, (os.cpu_count() or 1) // max(1, args.workers))
    failed = []
    try:
        if args.address:
            ray.init(address=args.address, log_to_driver=False)
        else:   # a private local cluster on loopback only, no dashboard
            ray.init(num_cpus=max(1, args.workers) * threads, include_dashboard=False, log_to_driver=False,
                     configure_logging=False)
            print(f'Ray on this machine: {args.workers} workers at {ray.get_runtime_context().gcs_address}, '
                  f'{threads} thread{"s" if threads > 1 else ""} each')
        stop.install()
        data_ref = ray.put(datasets)
        task = ray.remote(num_cpus=threads, max_retries=0)(run_job)
        refs = {task.remote(j, data_ref, str(args.out.resolve()), plan, threads): j for j in pending}
        bar = tqdm(total=len(refs), unit='training', dynamic_ncols=True)
        while refs:
            left = SAVE_EVERY_S if deadline is None else deadline - time.perf_counter()
            done, _ = ray.wait(list(refs), num_returns=1, timeout=max(0.0, min(SAVE_EVERY_S, left)))
            if not done and deadline is not None and left <= SAVE_EVERY_S:   # the time limit: run() saves
                stop.timed_out = True
                break
            if not done:        # nothing finished for a while: the sitting's wall time so far goes on disk
                with stop.held():
                    save()
                continue
            job = refs.pop(done[0])
            try:
                results[job.name] = ray.get(done[0])
                bar.set_postfix_str(job.name)
            except Exception as exc:  # noqa: BLE001 - one failed training must not lose the others
                failed.append(job.name)
                tqdm.write(f'{job.name} failed: {str(exc).splitlines()[-1] if str(exc) else exc!r}')
            else:
                with stop.held():
                    save()      # outside the try: a report that fails is not a failed training
            bar.update()
        bar.close()
    except KeyboardInterrupt:
        stop.signum = stop.signum or signal.SIGINT    # Ray's own Ctrl-C, should one reach here without ours
    finally:
        stop.stopping()     # from here a signal is only noted: Ray's shutdown and the last save run to their end
        ray.shutdown()
    return failed
