"""The paper's experiments (docs/experiments.md) as independent training jobs, and the numbers to compare.

No rclpy and no Ray here: ``jobs(plan)`` lists every training the report
needs, ``run_job`` trains and evaluates one of them into ``DIR/runs/NAME`` with the
training recipe (resuming a half-trained one; a finished one has ``result.json``
and is not redone), and ``report`` turns the results into tables and figures. The
``mtrnn-lang paper`` command hands the jobs to Ray.

The experiments:

- sweep: the paper's 12 settings (tau_s, tau_f, N_Cs, N_Cf) x 3 trials on all 486
  sequences (training error);
- generalisation: held-out sets 1, 2, 3 (closed-loop RMS per 20 steps, and every
  held-out combination at every location performed in physics);
- baselines: an LSTM, a GRU and a single-timescale CTRNN of about the MTRNN's
  parameter count on the same sets (the same RMS and physics);
- removal: the verb, the noun or the object location removed from the input
  (set to 0 before SOM coding), on the 3x3 set (tests 1, 2) and the 9x9 set
  (tests 1, 2, 3); motor training and generalisation error; the 3x3 weight
  distances to the unmodified network;
- figures and claims from the networks above (see ``report``).
"""
from __future__ import annotations

import json
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from icub_sim_bridge.files import write_atomically, write_npz_atomically, write_text_atomically
from icub_sim_bridge.names import sequence_index

# -- the paper's numbers -------------------------------------------------------------------------
#: Table "Training Error with Different Parameter Settings": (tau_s, tau_f, N_Cs, N_Cf) -> 3 trials, average.
PAPER_SWEEP = {
    (70, 5, 20, 60): ((0.084, 0.081, 0.085), 0.0833), (70, 3, 20, 60): ((0.084, 0.085, 0.082), 0.0837),
    (70, 5, 30, 60): ((0.084, 0.086, 0.083), 0.0843), (70, 5, 30, 50): ((0.082, 0.079, 0.080), 0.0803),
    (70, 5, 30, 100): ((0.079, 0.079, 0.078), 0.0787), (70, 5, 60, 100): ((0.078, 0.078, 0.077), 0.0777),
    (70, 5, 40, 120): ((0.079, 0.079, 0.078), 0.0787), (70, 5, 50, 140): ((0.075, 0.075, 0.077), 0.0757),
    (70, 5, 60, 160): ((0.072, 0.071, 0.074), 0.0723), (70, 5, 50, 120): ((0.071, 0.070, 0.071), 0.0707),
    (70, 3, 50, 120): ((0.071, 0.071, 0.070), 0.0707), (70, 5, 70, 120): ((0.070, 0.071, 0.072), 0.0710),
}
#: Table "RMS Error of the Generalisation Tests": set -> (all steps, steps 1-20 .. 81-100).
PAPER_RMS = {'set1': (0.0052, (0.0064, 0.0042, 0.0033, 0.0031, 0.0024)),
             'set2': (0.0069, (0.0082, 0.0075, 0.0069, 0.0062, 0.0052)),
             'set3': (0.0169, (0.0240, 0.0194, 0.0150, 0.0121, 0.0101))}
#: Tables "Removal Part of Input": removed input -> per test (training error, generalisation error).
PAPER_REMOVAL = {
    '3x3': {'verb': ((0.0003, 0.1041), (0.0003, 0.1129)), 'location': ((0.0003, 0.0594), (0.0003, 0.0612)),
            'noun': ((0.0003, 0.0868), (0.0003, 0.0933))},
    '9x9': {'verb': ((0.0003, 0.5311), (0.0005, 0.6623), (0.0006, 0.8574)),
            'noun': ((0.0003, 0.5223), (0.0005, 0.7473), (0.0006, 0.7494)),
            'location': ((0.0003, 0.0921), (0.0005, 0.1379), (0.0006, 0.1771))},
}
#: Table "Euclidean Distances between Partial Input Matrices and Normal Training Matrix" (3x3).
PAPER_WEIGHT_DISTANCE = {'verb': 8.9100, 'noun': 0.9450, 'location': 0.6736}
#: The paper's test sequences shown as trajectory figures (names.sequence_index).
FIGURE_SEQUENCES = (sequence_index(1, 1, 1), sequence_index(4, 2, 3), sequence_index(8, 8, 4))   # 61, 231, 484

DEFAULT_SETTING = (70.0, 5.0, 50, 120)     # the MTRNN of every experiment but the sweep
REMOVALS = ('verb', 'noun', 'location')
BASELINES = ('lstm', 'gru', 'ctrnn')
TESTS = {'3x3': ('set1', 'set2'), '9x9': ('set1', 'set2', 'set3')}
RESULT = 'result.json'
WEIGHTS = 'weights.npz'                  # a 3x3 test-1 network's masked W, for the weight distances (not in git)
DISTANCES = 'weight_distances.json'      # DIR/weight_distances.json: the distances, as soon as both networks exist
FIGURES = 'figures'                      # DIR/figures: the report's pictures, made as their networks finish
PCA_FIGURE = 'pca_contexts.png'


@dataclass(frozen=True)
class Job:
    """One training and its evaluation; ``name`` is its folder under DIR/runs."""

    name: str
    experiment: str                          # sweep | generalisation | baseline | removal
    dataset: str = '9x9'
    holdout: str = 'none'
    model: str = 'mtrnn'                     # mtrnn | lstm | gru | ctrnn
    removal: str = 'none'                    # none | verb | noun | location
    setting: tuple = DEFAULT_SETTING         # (tau_s, tau_f, N_Cs, N_Cf), the paper's notation
    trial: int = 0
    physics: bool = False                    # perform every held-out combination in the simulator


@dataclass
class Plan:
    """How big the run is: the full reproduction or `--quick`."""

    quick: bool = False
    epochs: int = 2000
    trials: int = 3
    sets: tuple = ('set1', 'set2', 'set3')
    settings: tuple = tuple(PAPER_SWEEP)
    locations: tuple = (0, 1, 2, 3, 4, 5)    # physics
    train: dict = field(default_factory=dict)   # TrainConfig overrides

    @classmethod
    def full(cls, epochs: int | None = None) -> 'Plan':
        return cls(epochs=epochs or 2000)

    @classmethod
    def reduced(cls, locations=(0,), epochs: int | None = None) -> 'Plan':
        """`--quick`: every experiment and table, on small networks and SOMs, few epochs, one trial."""
        return cls(quick=True, epochs=epochs or 12, trials=1, sets=('set1',),
                   settings=((70, 5, 20, 60), (70, 5, 50, 120)), locations=tuple(locations),
                   train={'batch': 16, 'checkpoint_every': 5})

    def scaled(self, setting: tuple) -> tuple:
        """The network actually trained for a paper setting (an eighth of the context units in quick)."""
        tau_s, tau_f, n_s, n_f = setting
        if self.quick:
            n_s, n_f = max(2, n_s // 8), max(4, n_f // 8)
        return float(tau_s), float(tau_f), int(n_s), int(n_f)

    def codec_config(self):
        from som_codec.codec import CodecConfig
        from som_codec.som import SomConfig
        if not self.quick:
            return CodecConfig()
        return CodecConfig(language=SomConfig(rows=4, cols=4, epochs=20), vision=SomConfig(rows=4, cols=4, epochs=3),
                           motor=SomConfig(rows=8, cols=8, epochs=3), max_samples=4000)


def setting_name(setting) -> str:
    return '-'.join(f'{x:g}' for x in setting)


#: The all-combinations MTRNN of the default setting, trial 0: the network of the PCA figure and the claims.
ANALYSED = f'sweep_{setting_name(DEFAULT_SETTING)}_t0'


def jobs(plan: Plan) -> list[Job]:
    """Every training the report needs, each once (the removal baseline of 9x9 is the generalisation run)."""
    out = []
    for s in plan.settings:
        for trial in range(plan.trials):
            out.append(Job(f'sweep_{setting_name(s)}_t{trial}', 'sweep', setting=tuple(s), trial=trial))
    for ho in plan.sets:
        out.append(Job(f'mtrnn_9x9_{ho}', 'generalisation', holdout=ho, physics=True))
        for kind in BASELINES:
            out.append(Job(f'{kind}_9x9_{ho}', 'baseline', holdout=ho, model=kind, physics=True))
        for what in REMOVALS:
            out.append(Job(f'no-{what}_9x9_{ho}', 'removal', holdout=ho, removal=what))
    for ho in TESTS['3x3'] if not plan.quick else ('set1',):
        out.append(Job(f'mtrnn_3x3_{ho}', 'removal', dataset='3x3', holdout=ho))
        for what in REMOVALS:
            out.append(Job(f'no-{what}_3x3_{ho}', 'removal', dataset='3x3', holdout=ho, removal=what))
    return out


#: The order trainings start in: those that resume from a checkpoint first (a sitting that ends mid-run then
#: leaves the least training unfinished), then the cheapest (the 3x3 set's 54 sequences before the 9x9 set's
#: 486), then the experiments whose tables say most, so that a session that ends mid-run leaves the most
#: tables whole; within the sweep, the network of the PCA figure and the claims first.
START_ORDER = ('generalisation', 'baseline', 'removal', 'sweep')


def start_order(pending: list[Job], resuming=frozenset()) -> list[Job]:
    """``pending`` in the order they start; ``resuming``: the names of those with a checkpoint to resume."""
    return sorted(pending, key=lambda j: (j.name not in resuming, j.dataset != '3x3',
                                          START_ORDER.index(j.experiment), j.name != ANALYSED))


def resuming(root: Path, pending: list[Job]) -> set[str]:
    """The names of the trainings in ``pending`` that resume from a checkpoint under ``root``/runs."""
    from ..learning.checkpoint import CHECKPOINT
    return {j.name for j in pending if (Path(root) / 'runs' / j.name / CHECKPOINT).is_file()}


def select(all_jobs: list[Job], only: list[str] | None) -> list[Job]:
    """The jobs ``--only`` names, each by its experiment (``sweep``) or its own name (``sweep_70-5-50-120_t0``),
    in ``all_jobs``' order; all of them without ``only``."""
    if not only:
        return list(all_jobs)
    known = {j.experiment for j in all_jobs} | {j.name for j in all_jobs}
    unknown = [w for w in only if w not in known]
    if unknown:
        raise ValueError(f'no experiment or training named {", ".join(unknown)}: name one of the experiments '
                         f'{", ".join(START_ORDER)} or a training that `mtrnn-lang paper --list` shows')
    return [j for j in all_jobs if j.experiment in only or j.name in only]


def machine() -> dict:
    """Where a training ran: the CPU's model name, its cores, PyTorch's threads and the process's niceness (the
    report's wall times)."""
    import platform

    import torch

    from ..learning.kernel import cpu_info
    name = cpu_info('model name')
    cpu = name.split(':', 1)[1].strip() if name else platform.processor() or platform.machine()
    gpu = torch.cuda.get_device_name() if torch.cuda.is_available() else None
    return {'cpu': cpu, 'cores': os.cpu_count(), 'torch_threads': torch.get_num_threads(), 'gpu': gpu,
            'niceness': os.nice(0)}


def remove_input(ds, what: str):
    """A copy of dataset ``ds`` with the verb, the noun or the object location (head joints) set to 0."""
    from dataclasses import replace

    from som_codec.layout import INDEX, MODALITIES
    if what == 'none':
        return ds
    steps = ds.steps.copy()
    if what == 'location':
        steps[..., MODALITIES['vision']] = 0.0
    elif what in ('verb', 'noun'):
        steps[..., INDEX[what]] = 0.0
    else:
        raise ValueError(f"removal must be none, verb, noun or location, not {what!r}")
    return replace(ds, steps=steps)


def _rms(model, codec, part, dims=None) -> dict:
    from ..learning.rollout import rms_table
    return rms_table(model, codec, part.steps.astype(np.float64), **({} if dims is None else {'dims': dims}))


def run_job(job: Job, datasets: dict, root: str | Path, plan: Plan, threads: int | None = None) -> dict:
    """Train (or resume) and evaluate one job on ``threads`` PyTorch threads (default: as set); returns and
    writes DIR/runs/NAME/result.json."""
    import torch

    from som_codec.layout import MODALITIES

    from ..demos import holdout
    from ..learning.baselines import parameter_count
    from ..learning.checkpoint import load_checkpoint, selected
    from ..learning.recipe import fit, prepare, split_of

    out = Path(root) / 'runs' / job.name
    if (done := finished(Path(root), job)) is not None:
        return done
    if threads:
        torch.set_num_threads(threads)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    ds = remove_input(datasets[job.dataset], job.removal)
    pairs = holdout.held_out(job.holdout, ds.dictionary)
    tr, te = ds.split(pairs)
    tau_s, tau_f, n_s, n_f = plan.scaled(job.setting)
    run = prepare(out, tr.steps, network=dict(tau_slow=tau_s, tau_fast=tau_f, n_slow=n_s, n_fast=n_f, seed=job.trial),
                  training={**plan.train, 'epochs': plan.epochs, 'seed': job.trial}, kind=job.model,
                  codec_config=plan.codec_config(), log=None, split=split_of(pairs))
    prepared = time.perf_counter()
    history = fit(run, out, meta={'job': asdict(job)}, resume=True, progress=False, log=None)
    trained = time.perf_counter()
    model, codec = run.model.eval(), run.codec
    result = {'job': asdict(job), 'epochs': history[-1]['epoch'] if history else 0,
              'loss': history[-1]['loss'] if history else float('nan'),
              'loss_per_step': (history[-1]['loss'] / (tr.steps.shape[1] - 1)) if history else float('nan'),
              'parameters': parameter_count(model), 'trained_sequences': len(tr), 'held_out_sequences': len(te),
              'network': {'tau_slow': tau_s, 'tau_fast': tau_f, 'n_slow': n_s, 'n_fast': n_f},
              'machine': {**machine(), 'precision': (load_checkpoint(selected(out)).get('meta') or {})
                          .get('precision', '?')}}
    motor = MODALITIES['motor']
    for name, part in (('held_out', te), ('trained', tr)):
        if len(part):
            result[name] = {**_rms(model, codec, part), 'motor': _rms(model, codec, part, motor)}
    if job.physics and len(te):
        from ..control.physics import success_rates
        outcomes = success_rates(selected(out), sorted(pairs), ds.dictionary, locations=plan.locations,
                                 progress=False)
        result['physics'] = [o.__dict__ for o in outcomes]
    result.update(analyse(job, model, codec, ds, Path(root), out))
    # A training resumed in a later sitting counts its earlier sittings too: its history's seconds go on
    # across resumes. Beside them, this sitting's preparation and evaluation.
    training = history[-1]['seconds'] if history else trained - prepared
    result['seconds'] = (prepared - start) + training + (time.perf_counter() - trained)
    write_json(out / RESULT, result)
    return result


def finished(root: Path, job: Job) -> dict | None:
    """A job's result if it has finished, else None. A 3x3 test-1 network has not, while a weight distance
    it takes part in is still to measure and its weights are gone (they stay out of git: a fresh checkout of a
    run that ended between the two networks trains it again, 15 minutes)."""
    path = root / 'runs' / job.name / RESULT
    if not path.exists():
        return None
    if job.dataset == '3x3' and job.holdout == 'set1' and not (path.parent / WEIGHTS).exists():
        known = weight_distances(root)
        if any(w not in known and (job.removal in ('none', w)) for w in REMOVALS):
            return None
    return json.loads(path.read_text())


def analyse(job: Job, model, codec, ds, root: Path, out: Path) -> dict:
    """What the report needs from a network itself, made while its checkpoint is here: the report is then
    written from the result.json files, DIR/weight_distances.json and DIR/figures alone, which are small
    enough for git; the checkpoints are not kept.

    - a generalisation MTRNN: the trajectory figures of the paper's sequences that its set holds out;
    - the all-combinations MTRNN of the default setting (trial 0): the PCA figure and the claims;
    - a 3x3 test-1 network: its masked weight matrix, for ``update_weight_distances`` (2.6 MB, so not in git:
      the distances are, in DIR/weight_distances.json).
    """
    extra = {}
    figures = root / FIGURES
    if job.experiment == 'generalisation':
        from ..demos.holdout import held_out
        held = set(held_out(job.holdout, ds.dictionary))
        extra['figures'] = []
        for index in FIGURE_SEQUENCES:
            i = next((i for i, k in enumerate(ds.indices) if k == index), None)
            if i is None or (ds.verbs[i], ds.nouns[i]) not in held:
                continue
            figures.mkdir(exist_ok=True)
            path = figures / f'sequence_{index}_{job.holdout}.png'     # sets share sequences, e.g. 484
            write_atomically(path, lambda tmp, i=i: _trajectory_figure(model, codec, ds, i, tmp,
                                                                  f'held out in {job.holdout}'))
            extra['figures'].append({'sequence': index, 'file': f'{FIGURES}/{path.name}', 'verb': ds.verbs[i],
                                     'noun': ds.nouns[i], 'location': int(ds.locations[i])})
    if job.name == ANALYSED:
        from . import plots
        cf, cs = context_trajectories(model, codec, ds)
        figures.mkdir(exist_ok=True)
        write_atomically(figures / PCA_FIGURE, lambda tmp: plots.pca_contexts(cf, cs, ds, tmp))
        extra['claims'] = [{**c, 'held': bool(c['held'])} for c in claims(cf, cs, ds)]
    if job.dataset == '3x3' and job.holdout == 'set1' and hasattr(model, 'mask'):
        masked = (model.W * model.mask).detach().numpy().astype(np.float32)
        write_npz_atomically(out / WEIGHTS, {'W': masked}, compressed=True)
    return extra


def _trajectory_figure(model, codec, ds, i, path, note) -> None:
    from ..learning.rollout import rollout
    from . import plots
    steps = ds.steps[i:i + 1].astype(np.float64)
    generated = rollout(model, codec, steps[:, 0], steps.shape[1])
    plots.trajectories(steps, generated, [f'sequence {ds.indices[i]}: {plots.sequence_titles(ds, [i])[0]}, {note}'],
                       path, joints=8)


def write_json(path: Path, data) -> None:
    """Atomically: a half-written result never looks finished."""
    write_text_atomically(path, json.dumps(data, indent=1))


# -- analysis of trained networks ----------------------------------------------------------------
def context_trajectories(model, codec, ds) -> tuple[np.ndarray, np.ndarray]:
    """Closed-loop Cf and Cs activities (N, T-1, units) of an MTRNN for every sequence of ``ds``."""
    from ..learning.rollout import encode_first
    _, ctx = model.generate(encode_first(codec, ds.steps[:, 0]), ds.steps.shape[1], return_states=True)
    ctx = ctx.numpy().astype(np.float64)
    nf = model.config.n_fast
    return ctx[..., :nf], ctx[..., nf:]


def explained(traj: np.ndarray, labels) -> float:
    """R^2 of a grouping: the share of the trajectories' variance that the group means explain."""
    flat = traj.reshape(len(traj), -1)
    labels = np.asarray(labels)
    total = ((flat - flat.mean(0)) ** 2).sum()
    between = sum((labels == g).sum() * ((flat[labels == g].mean(0) - flat.mean(0)) ** 2).sum()
                  for g in np.unique(labels))
    return float(between / total) if total > 0 else 0.0


def divergence_step(traj: np.ndarray, labels) -> tuple[int, np.ndarray]:
    """When groups' mean trajectories move apart: first step at which their mean pairwise
    distance reaches half its maximum (1-based), and that distance per step."""
    labels = np.asarray(labels)
    means = np.stack([traj[labels == g].mean(0) for g in np.unique(labels)])     # (G, T, units)
    diff = means[:, None] - means[None]
    g = len(means)
    dist = np.sqrt((diff ** 2).sum(-1)).sum((0, 1)) / max(g * (g - 1), 1)       # (T,)
    if dist.max() <= 0:
        return len(dist), dist
    return int(np.argmax(dist >= 0.5 * dist.max())) + 1, dist


def pca(traj: np.ndarray, k: int = 2) -> np.ndarray:
    """Project (N, T, units) onto the first k principal components of all its states."""
    flat = traj.reshape(-1, traj.shape[-1])
    centred = flat - flat.mean(0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    return (centred @ vt[:k].T).reshape(*traj.shape[:2], k)


def claims(cf: np.ndarray, cs: np.ndarray, ds) -> list[dict]:
    """The paper's three qualitative claims, each as a number and held / not held."""
    groups = {'verb': ds.verbs, 'noun': ds.nouns, 'location': ds.locations}
    r2 = {layer: {g: explained(t, lab) for g, lab in groups.items()} for layer, t in (('Cf', cf), ('Cs', cs))}
    t_noun_cf, _ = divergence_step(cf, ds.nouns)
    t_verb_cf, _ = divergence_step(cf, ds.verbs)
    t_noun_cs, _ = divergence_step(cs, ds.nouns)
    early = 20
    return [
        {'claim': 'verbs dominate the slow context (Cs)',
         'measure': 'share of the variance of Cs trajectories explained by the verb, the noun and the location '
                    '(R^2 of the group means); held if the verb\'s is the largest',
         'value': r2['Cs'], 'held': r2['Cs']['verb'] > max(r2['Cs']['noun'], r2['Cs']['location'])},
        {'claim': 'nouns make fast-context (Cf) trajectories diverge early',
         'measure': f'step at which the mean distance between the nouns\' mean Cf trajectories reaches half its '
                    f'maximum; held if within the first {early} steps',
         'value': {'noun Cf': t_noun_cf, 'verb Cf': t_verb_cf, 'noun Cs': t_noun_cs},
         'held': t_noun_cf <= early},
        {'claim': 'object location matters least',
         'measure': 'R^2 of the location against the verb\'s and the noun\'s, in Cf and in Cs; held if the '
                    'smallest in both',
         'value': r2, 'held': all(r2[layer]['location'] < min(r2[layer]['verb'], r2[layer]['noun'])
                                  for layer in r2)},
    ]


def weight_distance(a: np.ndarray, b: np.ndarray) -> float:
    """The paper's 2-norm between two networks' masked weight matrices (IO<->Cs removed; ``analyse``)."""
    return float(np.sqrt(((a.astype(np.float64) - b) ** 2).sum()))


def update_weight_distances(root: Path) -> dict:
    """DIR/weight_distances.json: each 3x3 test-1 removal network's distance to the unmodified one, added as
    soon as both networks' weights are here (the 3x3 trainings start first, so they finish in one sitting);
    distances measured in an earlier sitting are kept. Returns {removed input: distance}."""
    known = weight_distances(root)
    base = root / 'runs' / 'mtrnn_3x3_set1' / WEIGHTS
    found = {}
    for what in REMOVALS:
        other = root / 'runs' / f'no-{what}_3x3_set1' / WEIGHTS
        if what not in known and base.exists() and other.exists():
            found[what] = weight_distance(np.load(other)['W'], np.load(base)['W'])
    if found:
        known.update(found)
        write_json(root / DISTANCES, known)
    return known


def weight_distances(root: Path) -> dict:
    """DIR/weight_distances.json as measured so far (``update_weight_distances``): {removed input: distance}."""
    path = root / DISTANCES
    return json.loads(path.read_text()) if path.exists() else {}
