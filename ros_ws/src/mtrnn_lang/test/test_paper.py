"""The paper's experiment list and the numbers its claims are checked with."""
import numpy as np
import pytest

from mtrnn_lang.demos.dataset import Dataset
from mtrnn_lang.experiments import paper
from mtrnn_lang.language.dictionary import load as load_dictionary


def test_full_plan_has_every_experiment_once():
    jobs = paper.jobs(paper.Plan.full())
    names = [j.name for j in jobs]
    assert len(names) == len(set(names))
    count = lambda e: sum(j.experiment == e for j in jobs)  # noqa: E731
    assert count('sweep') == 12 * 3                       # the paper's table, 3 trials each
    assert count('generalisation') == 3                   # held-out sets 1, 2, 3
    assert count('baseline') == 3 * 3                     # LSTM, GRU, CTRNN on each set
    assert count('removal') == 3 * 3 + 2 * 4              # 9x9: 3 removals x 3 tests; 3x3: base + 3 x 2 tests
    assert all(j.physics for j in jobs if j.experiment in ('generalisation', 'baseline'))
    assert {j.setting for j in jobs if j.experiment == 'sweep'} == set(paper.PAPER_SWEEP)


def test_cheapest_trainings_start_first_and_every_one_still_runs():
    jobs = paper.jobs(paper.Plan.full())
    order = paper.start_order(jobs)
    assert sorted(j.name for j in order) == sorted(j.name for j in jobs)
    assert [j.dataset for j in order[:8]] == ['3x3'] * 8          # 54 sequences each, before any 486-sequence one
    # test 1's four (the weight distances need all four at once) first of all
    assert [j.name for j in order[:4]] == ['mtrnn_3x3_set1', 'no-verb_3x3_set1', 'no-noun_3x3_set1',
                                           'no-location_3x3_set1']
    assert [j.name for j in order[8:11]] == ['mtrnn_9x9_set1', 'mtrnn_9x9_set2', 'mtrnn_9x9_set3']
    assert order[-1].experiment == 'sweep'
    sweep = [j.name for j in order if j.experiment == 'sweep']
    assert sweep[0] == paper.ANALYSED == 'sweep_70-5-50-120_t0'   # the PCA and the claims' network first


def test_trainings_with_a_checkpoint_resume_before_any_other_starts(tmp_path):
    jobs = paper.jobs(paper.Plan.full())
    for name in ('no-location_9x9_set2', 'sweep_70-5-20-60_t1'):   # part-trained: a checkpoint and no result
        (tmp_path / 'runs' / name).mkdir(parents=True)
        (tmp_path / 'runs' / name / 'checkpoint.pt').write_bytes(b'')
    (tmp_path / 'runs' / 'gru_9x9_set1').mkdir()                     # a folder alone resumes nothing
    resuming = paper.resuming(tmp_path, jobs)
    assert resuming == {'no-location_9x9_set2', 'sweep_70-5-20-60_t1'}
    order = [j.name for j in paper.start_order(jobs, resuming)]
    assert order[:2] == ['no-location_9x9_set2', 'sweep_70-5-20-60_t1']   # in the usual order among themselves
    assert order[2:] == [j.name for j in paper.start_order([j for j in jobs if j.name not in resuming])]


def test_only_names_experiments_or_trainings_and_refuses_unknown_names():
    jobs = paper.jobs(paper.Plan.full())
    assert paper.select(jobs, None) == jobs
    chosen = paper.select(jobs, ['baseline', 'no-noun_9x9_set1'])
    assert [j.name for j in chosen if j.experiment == 'removal'] == ['no-noun_9x9_set1']
    assert sum(j.experiment == 'baseline' for j in chosen) == len(chosen) - 1 == 9
    with pytest.raises(ValueError, match='no-nouns_9x9_set1'):
        paper.select(jobs, ['removal', 'no-nouns_9x9_set1'])


def test_weight_distance_is_the_two_norm_of_the_difference():
    a = np.zeros((3, 3), np.float32)
    b = np.full((3, 3), 2.0, np.float32)
    assert paper.weight_distance(a, b) == pytest.approx(6.0) and paper.weight_distance(b, b) == 0.0


def test_quick_plan_keeps_every_table():
    jobs = paper.jobs(paper.Plan.reduced())
    assert {j.experiment for j in jobs} == {'sweep', 'generalisation', 'baseline', 'removal'}
    assert {j.model for j in jobs} == {'mtrnn', 'lstm', 'gru', 'ctrnn'}
    assert {j.removal for j in jobs} == {'none', 'verb', 'noun', 'location'}
    assert len(jobs) <= 16


def _toy(labels_v, labels_n, traj):
    n = len(labels_v)
    return Dataset(np.zeros((n, 100, 43), np.float32), labels_v, labels_n, [i % 2 for i in range(n)],
                   list(range(n)), [True] * n, [''] * n, load_dictionary('9x9'))


def test_motion_spread_is_large_across_the_words_that_shape_the_motion_and_zero_across_the_rest():
    """Dataset.motion_spread (`dataset info`): a motion of the verb and location alone spreads across the verbs of
    a noun, not across the nouns of a verb; a noun's offset makes its own spread, of the offset's size."""
    from som_codec.layout import MODALITIES
    verbs, nouns = ['lift', 'push'] * 8, ['ball'] * 4 + ['cup'] * 4 + ['car'] * 4 + ['modi'] * 4
    ds = _toy(verbs, nouns, None)
    ds.locations = [i // 2 % 2 for i in range(16)]     # each verb with each noun at both locations
    ds.steps[..., MODALITIES['motor']] = np.array([0.8 if v == 'lift' else 0.2 for v in verbs])[:, None, None]
    assert ds.motion_spread('noun', 'verb') == pytest.approx({'lift': 0.0, 'push': 0.0})
    assert ds.motion_spread('verb', 'noun') == pytest.approx(dict.fromkeys(['ball', 'cup', 'car', 'modi'], 0.3))
    ds.steps[[i for i, n in enumerate(nouns) if n == 'cup'], :, MODALITIES['motor']] += 0.04
    spread = ds.motion_spread('noun', 'verb')           # one noun of four off by 0.04: sqrt(3) 0.04 / 4 about it
    assert spread == pytest.approx({'lift': np.sqrt(3) * 0.01, 'push': np.sqrt(3) * 0.01}, rel=1e-5)
    with pytest.raises(ValueError, match='across one of'):
        ds.motion_spread('noun', 'noun')


def test_explained_variance_finds_the_grouping_that_shapes_the_trajectories():
    rng = np.random.default_rng(0)
    verbs = ['lift', 'push'] * 8
    nouns = ['ball'] * 8 + ['cup'] * 8
    traj = rng.normal(0, 0.1, (16, 30, 4)) + np.array([3.0 if v == 'lift' else -3.0 for v in verbs])[:, None, None]
    assert paper.explained(traj, verbs) > 0.95
    assert paper.explained(traj, nouns) < 0.05


def test_divergence_step_is_when_groups_part():
    t = np.arange(50)
    early = np.stack([np.outer(np.clip(t / 5, 0, 1), [s, 0]) for s in (1, -1) for _ in range(3)])
    late = np.stack([np.outer(np.clip((t - 35) / 5, 0, 1), [s, 0]) for s in (1, -1) for _ in range(3)])
    labels = [0, 0, 0, 1, 1, 1]
    assert paper.divergence_step(early, labels)[0] <= 4
    assert paper.divergence_step(late, labels)[0] >= 37


def test_claims_are_judged_from_the_numbers():
    rng = np.random.default_rng(1)
    verbs = [v for v in ('lift', 'push', 'pull') for _ in range(12)]
    nouns = [n for _ in range(3) for n in ('ball', 'cup', 'car') for _ in range(4)]
    ds = _toy(verbs, nouns, None)
    code_v = {'lift': 2.0, 'push': 0.0, 'pull': -2.0}
    code_n = {'ball': 1.0, 'cup': 0.0, 'car': -1.0}
    t = np.arange(99) / 99
    cs = np.stack([np.outer(t, [code_v[v], 0.2 * code_n[n]]) for v, n in zip(verbs, nouns)]) \
        + rng.normal(0, 0.01, (36, 99, 2))
    cf = np.stack([np.outer(np.clip(t * 10, 0, 1), [code_n[n], 0.1]) for n in nouns]) + rng.normal(0, 0.01, (36, 99, 2))
    verdict = {c['claim']: c['held'] for c in paper.claims(cf, cs, ds)}
    assert all(verdict.values()), verdict
    swapped = {c['claim']: c['held'] for c in paper.claims(cs, cf, ds)}   # nouns in Cs, verbs absent
    assert not swapped['verbs dominate the slow context (Cs)']


@pytest.mark.parametrize('what,dims', [('verb', slice(0, 1)), ('noun', slice(1, 2)), ('location', slice(2, 8))])
def test_remove_input_zeroes_only_that_input(what, dims):
    ds = _toy(['lift'] * 2, ['ball'] * 2, None)
    ds.steps[:] = 0.5
    out = paper.remove_input(ds, what)
    assert (out.steps[..., dims] == 0).all()
    rest = np.ones(43, bool)
    rest[dims] = False
    assert (out.steps[..., rest] == 0.5).all() and (ds.steps == 0.5).all()
