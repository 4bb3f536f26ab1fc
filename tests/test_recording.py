"""Demonstrations recorded to bags, read back with rosbags and the mcap library, loaded as arrays."""
import glob
import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import record
from mcap.reader import make_reader

from mtrnn_lang.demos.bags import BagWriter, read_bag
from mtrnn_lang.demos.dataset import load
from mtrnn_lang.demos.holdout import held_out
from mtrnn_lang.language import dictionary
from som_codec.layout import STEP_DIM, denormalise, normalise


@pytest.fixture(scope='module')
def dataset_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp('demos')
    r = record(out, '--verbs', 'lift', 'push', '--nouns', 'ball', 'tractor', '--locations', '1', '4',
               '--workers', '2')
    assert r.returncode == 0, r.stdout + r.stderr
    return out


def test_record_writes_bags_and_a_manifest(dataset_dir):
    rows = [json.loads(line) for line in (dataset_dir / 'manifest.jsonl').read_text().splitlines()]
    assert len(rows) == 8
    assert {(r['verb'], r['noun']) for r in rows} == {(v, n) for v in ('lift', 'push') for n in ('ball', 'tractor')}
    lift_ball_1 = next(r for r in rows if r['verb'] == 'lift' and r['noun'] == 'ball' and r['location'] == 1)
    assert lift_ball_1['index'] == 8 * 54 + 2 * 6 + 1
    assert sum(r['achieved'] for r in rows) >= 7
    # Each row says whether the hand held the object and which verbs' criteria the demonstration met.
    for r in rows:
        assert r['grasp_assist'] is True
        assert not r['held'] if r['verb'] == 'push' else r['held'] or not r['achieved']   # a lift holds
        assert (r['verb'] in r['criteria_met']) == r['achieved']


def test_record_without_the_grasp_assist_says_so_per_verb(tmp_path):
    r = record(tmp_path, '--verbs', 'lift', '--nouns', 'cup', '--locations', '4', '--workers', '1',
               '--no-grasp-assist')
    assert r.returncode == 0, r.stdout + r.stderr
    [row] = [json.loads(line) for line in (tmp_path / 'manifest.jsonl').read_text().splitlines()]
    assert row['grasp_assist'] is False
    assert 'commanded' in r.stdout and 'criteria met' in r.stdout     # the per-verb table


def test_bags_are_readable_with_rosbags_and_mcap(dataset_dir):
    bag = sorted((dataset_dir / 'bags').glob('[0-9]*'))[0]
    topics = {}
    for topic, _, msg in read_bag(bag):
        topics.setdefault(topic, []).append(msg)
    assert len(topics['/joint_states']) == 100 and len(topics['/joint_states'][0].name) == 41
    assert topics['/command'][0].data.endswith('the ball') or topics['/command'][0].data.endswith('the tractor')
    assert len(topics['/semantic_command'][0].data) == 2
    with open(glob.glob(str(bag / '*.mcap'))[0], 'rb') as f:
        summary = make_reader(f).get_summary()
    assert '/joint_states' in {c.topic for c in summary.channels.values()}
    assert summary.statistics.message_count == sum(len(v) for v in topics.values())


def test_loader_returns_normalised_sequences_and_splits(dataset_dir):
    ds = load(dataset_dir)
    assert ds.steps.shape == (8, 100, STEP_DIM) and ds.steps.dtype == np.float32
    assert ds.steps.min() >= -0.01 and ds.steps.max() <= 1.01
    d = dictionary.load()
    assert np.allclose(ds.steps[:, :, 0], [[d.verbs[v]] * 100 for v in ds.verbs])
    raw = ds.raw()
    np.testing.assert_allclose(normalise(raw), ds.steps, atol=1e-6)
    np.testing.assert_allclose(denormalise(ds.steps.astype(np.float64)), raw, atol=1e-9)
    assert set(ds.select(verbs=['lift']).verbs) == {'lift'}
    train, test = ds.split({('push', 'ball')})
    assert len(test) == 2 and ('push', 'ball') not in set(zip(train.verbs, train.nouns))
    set1 = held_out('set1', ds.dictionary)
    assert all((v, n) not in set1 for v, n in zip(ds.verbs, ds.nouns))  # none of these are in set 1


def test_the_commanded_series_is_the_teachers_targets_which_the_measured_joints_follow(dataset_dir, tmp_path):
    from som_codec.layout import MODALITIES
    bag = sorted((dataset_dir / 'bags').glob('[0-9]*'))[0]
    trajectories = [msg for topic, _, msg in read_bag(bag) if topic == '/joint_trajectory']
    states = [msg for topic, _, msg in read_bag(bag) if topic == '/joint_states']
    assert len(trajectories) == 100 and len(trajectories[0].joint_names) == 35   # torso and arms: no head
    # Tick k's target is due at the end of tick k, where the joint state it led to is stamped.
    due = [m.points[0].time_from_start for m in trajectories]
    assert [(d.sec, d.nanosec) for d in due] == [(s.header.stamp.sec, s.header.stamp.nanosec) for s in states]
    assert all((m.header.stamp.sec, m.header.stamp.nanosec) == (0, 0) for m in trajectories)
    measured, commanded = load(dataset_dir), load(dataset_dir, joints='commanded')
    assert measured.bags == commanded.bags
    motor, rest = MODALITIES['motor'], slice(0, MODALITIES['motor'].start)   # command and head are the same
    np.testing.assert_array_equal(measured.steps[..., rest], commanded.steps[..., rest])
    # Step k is tick k's target, as step k of the measured series is the joints after tick k.
    i = commanded.bags.index(f'bags/{bag.name}')
    sent = np.array([m.points[0].positions for m in trajectories])
    np.testing.assert_allclose(commanded.raw()[i][:, motor], sent, atol=1e-5)
    gap = np.abs(measured.steps[..., motor] - commanded.steps[..., motor])
    assert 1e-4 < gap.mean() < 0.05, gap.mean()       # the arm follows its targets, a little behind
    lift = [i for i, v in enumerate(commanded.verbs) if v == 'lift']
    # A grasp commands the fingers past where the object stops them: the measured ones close less.
    closing = (commanded.steps[lift][..., motor] - measured.steps[lift][..., motor])[:, 60:].max(axis=(1, 2))
    assert (closing > 0.05).all(), closing
    old = tmp_path / 'old'                          # bags recorded before the targets were: a clear error
    import shutil
    shutil.copytree(dataset_dir, old)
    for name in commanded.bags[1:]:                # all but the first lose their targets
        writer_bag = old / name
        kept = [(t, s, m) for t, s, m in read_bag(writer_bag) if t != '/joint_trajectory']
        shutil.rmtree(writer_bag)
        w = BagWriter(writer_bag)
        for t, s, m in kept:
            w.write_msg(t, m, s)
        w.close()
    stale = load(old, joints='commanded', quiet=True)      # each such bag skipped, saying why
    assert len(stale) == 1 and len(stale.skipped) == 7 and stale.bags == commanded.bags[:1]
    assert all('recorded before' in why for _, why in stale.skipped)
    shutil.rmtree(old / commanded.bags[0])        # none has them: what to do, said once
    (old / 'manifest.jsonl').write_text(''.join(line + '\n' for line in (old / 'manifest.jsonl').read_text()
                                                .splitlines() if commanded.bags[0] not in line))
    with pytest.raises(ValueError, match=r'7 of the bags .* hold no commanded targets.*record --out NEW'):
        load(old, joints='commanded', quiet=True)
    with pytest.raises(ValueError, match='joints is one of'):
        load(dataset_dir, joints='desired')


def test_a_truncated_bag_is_named_and_skipped(dataset_dir, tmp_path, capsys):
    import shutil
    copy = tmp_path / 'copy'
    shutil.copytree(dataset_dir, copy)
    victim = sorted((copy / 'bags').glob('[0-9]*'))[0]
    mcap = next(victim.glob('*.mcap'))
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 3])
    ds = load(copy)
    assert len(ds) == 7
    assert ds.skipped and victim.name in ds.skipped[0][0]
    assert victim.name in capsys.readouterr().err


def test_record_resumes_without_redoing_finished_bags(dataset_dir):
    before = {p.name: p.stat().st_mtime_ns for p in (dataset_dir / 'bags').glob('[0-9]*')}
    r = record(dataset_dir, '--verbs', 'lift', 'push', '--nouns', 'ball', 'tractor', '--locations', '1', '4',
               '--workers', '1')
    assert r.returncode == 0 and '8 already recorded, 0 to go' in r.stdout
    after = {p.name: p.stat().st_mtime_ns for p in (dataset_dir / 'bags').glob('[0-9]*')}
    assert before == after



def test_repeats_add_demonstrations_with_their_own_seeds_to_a_recording(dataset_dir, tmp_path):
    """record --repeats 2 on a folder recorded once keeps its bags and adds a second demonstration of each, with
    another teacher seed (so other joints); the loader returns both."""
    import shutil
    out = tmp_path / 'demos'
    shutil.copytree(dataset_dir, out)
    before = {p.name: p.stat().st_mtime_ns for p in (out / 'bags').glob('[0-9]*')}
    r = record(out, '--verbs', 'lift', '--nouns', 'ball', '--locations', '1', '--repeats', '2', '--workers', '1')
    assert r.returncode == 0 and '2 demonstrations: 1 already recorded, 1 to go' in r.stdout, r.stdout + r.stderr
    assert all((out / 'bags' / name).stat().st_mtime_ns == t for name, t in before.items())
    rows = [json.loads(line) for line in (out / 'manifest.jsonl').read_text().splitlines()]
    pair = [row for row in rows if (row['verb'], row['noun'], row['location']) == ('lift', 'ball', 1)]
    assert [row['repeat'] for row in pair] == [0, 1] and pair[1]['bag'].endswith('_r1')
    assert pair[0]['seed'] != pair[1]['seed'] and pair[0]['index'] == pair[1]['index']
    ds = load(out).select(verbs=['lift'], nouns=['ball'], locations=[1])
    assert len(ds) == 2 and not np.allclose(ds.steps[0], ds.steps[1])
    r = record(out, '--verbs', 'lift', '--repeats', '0')
    assert r.returncode == 2 and 'at least 1' in r.stderr

def test_redo_demonstrates_a_failed_demonstration_again_and_keeps_the_failed_bag_aside(tmp_path):
    """record --redo N: a demonstration that failed its verb's criterion (the hammer's grasps at locations 0 and 2
    fail with the teacher seeds a plain recording gives them) is performed again with a new seed until it is
    achieved; on a folder recorded before, its failed bag is moved to bags/.superseded, not lost; the manifest
    counts the tries, and a finished folder has nothing left to redo."""
    out = tmp_path / 'demos'
    args = ('--verbs', 'grasp', '--nouns', 'hammer', '--locations', '0', '2', '--workers', '1')
    r = record(out, *args)
    assert r.returncode == 0, r.stdout + r.stderr
    first = {row['bag']: row for row in map(json.loads, (out / 'manifest.jsonl').read_text().splitlines())}
    assert all(row['tries'] == 1 for row in first.values())
    failed = [bag for bag, row in first.items() if not row['achieved']]
    if not failed:
        pytest.skip('both grasps succeeded with their first seeds on this machine: nothing to redo')
    # A run with --redo interrupted after it moved a failed bag aside: without tries left, it is put back.
    from mtrnn_lang.demos.recording import REDO_SEED, supersede
    supersede(out, failed[0].split('/')[1])
    r = record(out, *args)
    assert r.returncode == 0 and '2 already recorded, 0 to go' in r.stdout, r.stdout + r.stderr
    r = record(out, *args, '--redo', '4')
    assert r.returncode == 0 and f'{len(failed)} failed before, done again' in r.stdout, r.stdout + r.stderr
    rows = {row['bag']: row for row in map(json.loads, (out / 'manifest.jsonl').read_text().splitlines())}
    assert rows.keys() == first.keys()
    for bag in failed:
        tries = rows[bag]['tries']
        assert tries >= 2 and rows[bag]['seed'] == first[bag]['seed'] + (tries - 1) * REDO_SEED
        assert rows[bag]['achieved'] or rows[bag]['tries'] == 5
        assert (out / 'bags' / '.superseded' / bag.split('/')[1]).is_dir()   # the failed try, kept
    assert 'took more than one try' in r.stdout
    assert len(load(out)) == 2   # the superseded bag is not part of the dataset
    r = record(out, *args, '--redo', '4')
    assert r.returncode == 0 and '0 to go' in r.stdout, r.stdout
    r = record(out, *args, '--redo', '-1')
    assert r.returncode == 2 and '--redo' in r.stderr


def test_record_rejects_unknown_words(tmp_path):
    r = record(tmp_path, '--verbs', 'fly')
    assert r.returncode == 2 and "unknown verb(s) ['fly']" in r.stderr


def test_dataset_info_reports_effect_rates(dataset_dir):
    r = subprocess.run([sys.executable, '-m', 'mtrnn_lang.cli', 'dataset', 'info', str(dataset_dir)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert 'effect rate by verb' in r.stdout and 'lift' in r.stdout and '8 usable' in r.stdout
    assert (dataset_dir / 'dataset.png').stat().st_size > 1000


def test_an_aborted_bag_leaves_nothing(tmp_path):
    from std_msgs.msg import String
    with pytest.raises(RuntimeError):
        with BagWriter(tmp_path / 'b') as w:
            w.write_msg('/command', String(data='lift ball'), 1)
            raise RuntimeError('interrupted')
    assert not (tmp_path / 'b').exists()
    with BagWriter(tmp_path / 'b') as w:
        w.write_msg('/command', String(data='lift ball'), 1)
    assert [m.data for _, _, m in read_bag(tmp_path / 'b')] == ['lift ball']
    with pytest.raises(FileExistsError):
        BagWriter(tmp_path / 'b')


def test_a_recorder_bag_without_a_command_is_named_and_skipped(tmp_path):
    from mtrnn_lang.demos.bags import message

    folder = tmp_path / 'recordings'
    with BagWriter(folder / 'idle', metadata={'recorded_by': 'recorder node'}) as bag:
        for i in range(5):
            bag.write_msg('/joint_states', message('sensor_msgs/msg/JointState', name=['r_elbow'], position=[0.1]),
                          i * 50_000_000)
    ds = load(folder, quiet=True)
    assert len(ds) == 0
    assert ds.skipped == [(str(folder / 'idle'), 'no /semantic_command in this bag: record the graph while a command '
                                                 'is given')]


def test_record_refuses_to_mix_bags_with_and_without_the_grasp_assist(dataset_dir):
    r = record(dataset_dir, '--verbs', 'lift', '--nouns', 'ball', '--locations', '1', '--no-grasp-assist')
    assert r.returncode == 2 and 'grasp assist on' in r.stderr, r.stderr


def test_dagger_corrects_from_where_a_network_left_the_arm(dataset_dir, tmp_path):
    """record --dagger: a network acts for the first ticks of each combination it was trained on (none it was
    kept from), then the teacher takes over and performs the rest from the posture the network reached; the
    bags join the recording, and the loader returns them beside the plain demonstrations."""
    import shutil

    from mtrnn_lang.learning.checkpoint import save_checkpoint
    from mtrnn_lang.learning.mtrnn import MTRNN, MTRNNConfig
    from mtrnn_lang.learning.recipe import split_of
    from mtrnn_lang.learning.training import TrainConfig, make_optimizer
    from som_codec.codec import Codec, CodecConfig
    cfg = CodecConfig()
    for m in ('language', 'vision', 'motor'):
        getattr(cfg, m).epochs = 2
    codec = Codec.fit(np.random.default_rng(0).uniform(0.1, 0.9, (4, 30, 43)), cfg, log=None)
    model = MTRNN(MTRNNConfig(io_groups=tuple(s.units for s in codec.soms.values()), n_fast=8, n_slow=4))

    def checkpoint(path, meta):
        save_checkpoint(path, model, make_optimizer(model, TrainConfig(), 10), 0, [], codec.arrays(), TrainConfig(),
                        meta)
        return path
    network = checkpoint(tmp_path / 'best.pt', {'split': split_of([('push', 'tractor')], [('lift', 'tractor')])})
    out = tmp_path / 'dagger'
    shutil.copytree(dataset_dir, out)
    args = ('--verbs', 'lift', 'push', '--nouns', 'ball', 'tractor', '--locations', '1', '--workers', '1')
    r = record(out, '--dagger', str(network), '--hand-over', '40', *args)
    assert r.returncode == 0 and '2 demonstrations: 0 already recorded, 2 to go' in r.stdout, r.stdout + r.stderr
    rows = [json.loads(line) for line in (out / 'manifest.jsonl').read_text().splitlines()]
    corrections = [row for row in rows if row['hand_over']]
    assert sorted((row['verb'], row['noun']) for row in corrections) == [('lift', 'ball'), ('push', 'ball')]
    assert all(row['bag'].endswith('_h40') and row['lead'] == str(network) for row in corrections)
    ds = load(out).select(verbs=['push'], nouns=['ball'], locations=[1])
    assert len(ds) == 2
    plain, corrected = (ds.steps[i] for i in np.argsort(['_h40' in bag for bag in ds.bags]))
    motor = slice(8, STEP_DIM)                     # torso and arms, normalised

    def gap(a, b):
        return float(np.sqrt(((a[..., motor] - b[..., motor]) ** 2).mean()))
    led, finished = gap(corrected[20:40], plain[20:40]), gap(corrected[-5:], plain[-5:])
    assert led > 0.02 and finished < led / 2, (led, finished)   # the network went its own way; the teacher came back
    r = record(out, '--dagger', str(checkpoint(tmp_path / 'old.pt', {})), *args)
    assert r.returncode == 2 and 'leak' in r.stderr
    r = record(out, '--dagger', str(network), '--hand-over', '0', *args)
    assert r.returncode == 2 and 'within 1..99' in r.stderr
