"""`mtrnn-lang train` then `evaluate --physics all --json`, as a user runs them, on a tiny recording: one combination
trained, one for validation, one held out."""
import json

import pytest
from conftest import mtrnn_lang, record_demos

VERBS = ['slide left', 'slide right', 'touch', 'reach', 'push', 'pull', 'point', 'grasp', 'lift']


def test_evaluate_writes_physics_per_group_the_confusion_matrix_and_the_rms_table(tmp_path, ros_env):
    data = record_demos(tmp_path / 'demos', '--verbs', 'lift', 'push', 'touch', '--nouns', 'ball', '--locations', '1')
    (tmp_path / 'held.yaml').write_text('- [push, ball]\n')
    (tmp_path / 'validation.yaml').write_text('- [touch, ball]\n')
    # A lever's YAML is a recipe: its keep field is train's --keep; here with the factorised motor code,
    # learning the teacher's commanded targets.
    (tmp_path / 'small.yaml').write_text('n_fast: 12\nn_slow: 4\nmotor_code: factorised\nkeep: last\n'
                                         'joints: commanded\n')
    run = tmp_path / 'run'
    r = mtrnn_lang('train', '--data', str(data), '--out', str(run), '--holdout', str(tmp_path / 'held.yaml'),
                   '--validation', str(tmp_path / 'validation.yaml'),
                   '--config', str(tmp_path / 'small.yaml'), '--epochs', '3', env=ros_env, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert 'lowest validation RMS' in r.stdout and (run / 'best.pt').exists()   # measured at the last epoch
    assert f'{run / "checkpoint.pt"} is the network evaluate and --ship use (--keep last)' in r.stdout, r.stdout
    recorded = json.loads((run / 'run.json').read_text())
    assert (recorded['keep'], recorded['motor_code'], recorded['train']['joints']) == ('last', 'factorised',
                                                                                       'commanded')
    # A folder that holds a training is not trained over by mistake: nothing of it is lost.
    kept = (run / 'checkpoint.pt').read_bytes(), (run / 'best.pt').read_bytes(), (run / 'train_log.csv').read_text()
    r = mtrnn_lang('train', '--data', str(data), '--out', str(run), '--holdout', str(tmp_path / 'held.yaml'),
                   '--validation', str(tmp_path / 'validation.yaml'), '--epochs', '3', env=ros_env, timeout=300)
    assert r.returncode == 2 and '--resume continues it' in r.stdout and '--restart' in r.stdout, r.stdout
    assert kept == ((run / 'checkpoint.pt').read_bytes(), (run / 'best.pt').read_bytes(),
                    (run / 'train_log.csv').read_text())
    # Nor resumed with another recipe: one training of two recipes is refused, the folder kept as it was.
    r = mtrnn_lang('train', '--data', str(data), '--out', str(run), '--holdout', str(tmp_path / 'held.yaml'),
                   '--validation', str(tmp_path / 'validation.yaml'), '--config', str(tmp_path / 'small.yaml'),
                   '--epochs', '4', '--optimizer', 'paper', '--resume', env=ros_env, timeout=300)
    assert r.returncode == 2 and "optimizer 'adam', now 'paper'" in r.stdout and '--restart' in r.stdout, r.stdout
    assert kept[0] == (run / 'checkpoint.pt').read_bytes()
    out = tmp_path / 'results.json'
    r = mtrnn_lang('evaluate', '--run', str(run), '--data', str(data), '--physics', 'all', '--json', str(out),
                   env=ros_env, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    assert 'confusion' in r.stdout
    results = json.loads(out.read_text())
    groups = {'trained', 'validation', 'held_out'}
    assert set(results['physics']) == groups and set(results['rms']) == groups
    for group, verb in (('trained', 'lift'), ('validation', 'touch'), ('held_out', 'push')):
        found = results['physics'][group]
        assert found['total'] == 6 and 0 <= found['achieved'] <= 6          # one combination at six locations
        assert found['by_verb'] == {verb: {'achieved': found['achieved'], 'total': 6}}
        assert set(found['by_location']) == {str(i) for i in range(6)}
        assert list(found['confusion']) == [verb] and list(found['confusion'][verb]) == VERBS
        why = found['failures']                  # every failed action has one reason
        assert why['wrong verb'] + why['wrong place'] + why['near miss'] == 6 - found['achieved']
        assert found['confusion'][verb][verb] == found['achieved']         # achieved = its own criterion held
        assert (run / 'eval' / f'confusion_{group}.png').read_bytes()[:4] == b'\x89PNG'
    assert 'actions failed' in r.stdout
    assert len(results['rms']['held_out']['ranges']) == 5
    # The one-step RMS, beside that of holding the current step: the demonstration's own step-to-step motion,
    # in the series the network learned (the commanded targets, not the measured joints).
    import numpy as np

    from mtrnn_lang.demos.dataset import load

    def hold(joints):
        lift = load(data, quiet=True, joints=joints).select(verbs=['lift']).steps.astype(np.float64)[..., 2:]
        return np.sqrt(((lift[:, 1:] - lift[:, :-1]) ** 2).mean())
    one_step = results['rms']['trained']['one_step']
    assert one_step['hold'] == pytest.approx(hold('commanded'), rel=1e-9)
    assert one_step['hold'] != pytest.approx(hold('measured'), rel=1e-3)
    assert one_step['network'] != one_step['hold']
    assert f'one step {one_step["network"]:.4f} (holding the step: {one_step["hold"]:.4f})' in r.stdout, r.stdout
    # Lift is performed again with friction alone holding the object: what the grasp assist adds.
    assert set(results['physics']['trained']['assist_off']) == {'lift'}
    assert results['physics']['trained']['assist_off']['lift']['total'] == 6
    assert results['held_out_pairs'] == [['push', 'ball']] and results['validation_pairs'] == [['touch', 'ball']]
    # The run records what it kept out; reusing the folder for another split is refused.
    assert json.loads((run / 'run.json').read_text())['validation_pairs'] == [['touch', 'ball']]
    r = mtrnn_lang('train', '--data', str(data), '--out', str(run), '--holdout', str(tmp_path / 'held.yaml'),
                   '--epochs', '1', '--restart', env=ros_env, timeout=300)
    assert r.returncode == 2 and 'another split' in r.stdout and 'touch ball' in r.stdout, r.stdout
    # Settings are chosen on validation: its group alone, here with the measured joints fed back.
    r = mtrnn_lang('evaluate', '--run', str(run), '--data', str(data), '--physics', 'validation', '--feedback',
                   '--json', str(out), env=ros_env, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    results = json.loads(out.read_text())
    assert list(results['physics']) == ['validation'] and results['feedback'] is True
    assert results['physics']['validation']['total'] == 6
    # The trained combinations alone, the test set left alone: nothing of it computed.
    r = mtrnn_lang('evaluate', '--run', str(run), '--data', str(data), '--physics', 'trained', '--no-held-out',
                   '--json', str(out), env=ros_env, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    results = json.loads(out.read_text())
    assert list(results['physics']) == ['trained'] and 'held_out' not in results['rms'], results['rms'].keys()
    assert results['physics']['trained']['by_verb'].keys() == {'lift'} and 'held-out' not in r.stdout
    # In another scene (the object placed otherwise): the same actions, their outcomes beside scene 0's.
    default = (run / 'eval' / 'physics.json').read_text()
    r = mtrnn_lang('evaluate', '--run', str(run), '--data', str(data), '--physics', 'trained', '--no-held-out',
                   '--scene-seed', '5', '--json', str(out), env=ros_env, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    elsewhere = json.loads(out.read_text())
    assert elsewhere['scene_seed'] == 5 and results['scene_seed'] == 0
    assert elsewhere['physics']['trained']['total'] == results['physics']['trained']['total'] == 6
    assert (run / 'eval' / 'physics.json').read_text() == default
    moved = json.loads((run / 'eval' / 'scene_5' / 'physics.json').read_text())
    assert len(moved) == 6 and [o['closest'] for o in moved] != [o['closest'] for o in json.loads(default)]
    r = mtrnn_lang('evaluate', '--run', str(run), '--data', str(data), '--physics', 'trained', '--scene-seed', '-1',
                   env=ros_env, timeout=60)
    assert r.returncode == 2 and '--scene-seed' in r.stdout, r.stdout + r.stderr
    r = mtrnn_lang('evaluate', '--run', str(run), '--data', str(data), '--physics', 'all', '--no-held-out',
                   env=ros_env, timeout=60)
    assert r.returncode == 2 and 'opposite' in r.stdout
    # The demonstrations replayed as a network would act them: exactly, they do what the teacher did.
    sens = tmp_path / 'sensitivity.json'
    r = mtrnn_lang('dataset', 'sensitivity', str(data), '--sigmas', '0', '0.15', '--json', str(sens),
                   env=ros_env, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    replayed = json.loads(sens.read_text())
    assert replayed['0.0']['total'] == replayed['0.15']['total'] == 3
    assert replayed['0.0']['achieved'] == 3 and set(replayed['0.0']['by_verb']) == {'lift', 'push', 'touch'}


def test_levers_measure_a_recipe_change_on_validation_only_and_tabulate_it(tmp_path, ros_env):
    """`mtrnn-lang levers`: the make-train recipe (set 1 and its validation combinations held out) with a lever's
    change, its validation combinations performed with and without measured feedback, the held-out set never
    reported, and the table rewritten; a measured lever is not measured again."""
    data = record_demos(tmp_path / 'demos', '--verbs', 'lift', 'touch', '--nouns', 'ball', 'bus', '--locations', '1')
    levers = tmp_path / 'levers'
    levers.mkdir()
    (levers / 'small.yaml').write_text('# a small network for a test\nn_fast: 12\nn_slow: 4\nepochs: 3\n')
    (levers / 'other.yaml').write_text('# not measured in this test\nn_fast: 8\n')
    args = ['levers', '--data', str(data), '--levers', str(levers), '--runs', str(tmp_path / 'runs')]
    r = mtrnn_lang(*args, '--only', 'small', env=ros_env, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    found = json.loads((levers / 'small.json').read_text())
    assert found['changes'] == 'a small network for a test' and found['training']['epochs'] == 3
    assert found['data'] == str(data)
    machine = found['training']['machine']                                    # where the time was measured
    assert machine['cores'] >= 1 and machine['torch_threads'] >= 1 and machine['cpu']
    assert len(found['validation_pairs']) == 9 and ['touch', 'bus'] in found['validation_pairs']   # set 1's
    for key in ('own_predictions', 'feedback'):
        assert found[key]['total'] == 6 and set(found[key]['by_verb']) == {'touch'}
    assert set(found['rms']) == {'validation', 'trained'}                     # touch ball (set 1) is not reported
    runs = tmp_path / 'runs'                                                  # nor computed (evaluate --no-held-out)
    assert 'held_out' not in json.loads((runs / 'lever_small.json').read_text())['rms']
    assert 'held-out' not in (runs / 'lever_small.log').read_text()
    assert (runs / 'lever_small' / 'lever.yaml').read_text() == (levers / 'small.yaml').read_text()
    table = (levers / 'README.md').read_text()
    assert f'min on {machine["cpu"]}, {machine["torch_threads"]} thread' in table
    assert '| small | a small network for a test |' in table and '| other | not measured in this test | not measured' \
        in table
    r = mtrnn_lang(*args, '--only', 'small', env=ros_env, timeout=60)
    assert r.returncode == 0 and 'measured before' in r.stdout, r.stdout + r.stderr
    # --trained adds the trained combinations (lift ball, lift bus at six locations) to a lever measured before,
    # from its run folder: nothing trained again.
    before = (runs / 'lever_small' / 'checkpoint.pt').read_bytes()
    r = mtrnn_lang(*args, '--only', 'small', '--trained', env=ros_env, timeout=600)
    assert r.returncode == 0 and 'trained combinations in physics' in r.stdout, r.stdout + r.stderr
    assert 'training on' not in r.stdout and before == (runs / 'lever_small' / 'checkpoint.pt').read_bytes()
    trained = json.loads((levers / 'small.json').read_text())['trained']
    assert trained['total'] == 12 and set(trained['by_verb']) == {'lift'}
    assert f'{found["rms"]["validation"]["all"]:.4f}' in (levers / 'README.md').read_text()
    assert f'| {trained["achieved"]}/12 ({100 * trained["achieved"] / 12:.0f}%) |' in (levers / 'README.md').read_text()
    r = mtrnn_lang(*args, '--only', 'nosuch', env=ros_env, timeout=60)
    assert r.returncode == 2 and 'no lever nosuch' in r.stdout, r.stdout
    (levers / 'other.yaml').write_text(f'# its own recording, not made\ndata: {tmp_path / "none"}\n')
    r = mtrnn_lang(*args, '--only', 'other', env=ros_env, timeout=60)
    assert r.returncode == 2 and 'which is not recorded' in r.stdout, r.stdout
    # A changed lever is measured again and trained anew, not resumed from the run folder of its old version.
    (levers / 'small.yaml').write_text('# a small network for a test\nn_fast: 10\nn_slow: 4\nepochs: 2\n')
    r = mtrnn_lang(*args, '--only', 'small', env=ros_env, timeout=600)
    assert r.returncode == 0 and 'the lever changed' in r.stdout and 'trained anew' in r.stdout, r.stdout + r.stderr
    assert json.loads((levers / 'small.json').read_text())['training']['epochs'] == 2
    # An ensemble lever trains nothing of its own: its unmeasured member is measured first, then the members'
    # networks act as one, measured as any lever.
    (levers / 'small_seed_1.yaml').write_text('# another seed\nn_fast: 10\nn_slow: 4\nepochs: 2\nseed: 1\n')
    (levers / 'both.yaml').write_text('# the two as one\nmembers: [small, small_seed_1]\n')
    r = mtrnn_lang(*args, '--only', 'both', env=ros_env, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    assert (levers / 'small_seed_1.json').exists() and 'the ensemble of small, small_seed_1' in r.stdout
    both = json.loads((levers / 'both.json').read_text())
    assert both['epoch'].count('+') == 1 and both['training']['epochs'] == '2+2'
    assert both['training']['members'] == ['small', 'small_seed_1'] and both['own_predictions']['total'] == 6
    assert '| both | the two as one |' in (levers / 'README.md').read_text()
    # The network at the end of a lever's training, not the one of lowest validation RMS.
    (levers / 'last.yaml').write_text('# the last network\ntrained_as: small\nkeep: last\n')
    r = mtrnn_lang(*args, '--only', 'last', env=ros_env, timeout=600)
    assert r.returncode == 0 and 'the last network of small' in r.stdout, r.stdout + r.stderr
    last = json.loads((levers / 'last.json').read_text())
    assert last['epoch'] == 2 and last['training']['trained_as'] == 'small' and last['training']['keep'] == 'last'
    # A lever that trains on from where another's training ended, with that lever's fields and its own over them.
    (levers / 'longer.yaml').write_text('# two epochs more\ncontinues: small\nepochs: 4\npatience: 0\nkeep: last\n')
    r = mtrnn_lang(*args, '--only', 'longer', env=ros_env, timeout=600)
    assert r.returncode == 0 and "continues small's training" in r.stdout, r.stdout + r.stderr
    longer = json.loads((levers / 'longer.json').read_text())
    assert longer['epoch'] == 4 and longer['training']['epochs'] == 4             # its last network, epoch 4
    log = (runs / 'lever_longer' / 'train_log.csv').read_text().splitlines()
    assert log[:3] == (runs / 'lever_small' / 'train_log.csv').read_text().splitlines() and len(log) == 5
    info = json.loads((runs / 'lever_longer' / 'run.json').read_text())
    assert info['mtrnn']['n_fast'] == 10 and info['keep'] == 'last' and info['train']['patience'] == 0   # small's
    # An ensemble of networks trained with `keep: last` is its own network (RUN/best.pt), found by evaluate,
    # though the run.json it borrows is its first member's (longer's, trained with keep: last).
    (levers / 'both_last.yaml').write_text('# the last two as one\nmembers: [longer, small]\nkeep: last\n')
    r = mtrnn_lang(*args, '--only', 'both_last', env=ros_env, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    both_last = json.loads((levers / 'both_last.json').read_text())
    assert both_last['own_predictions']['total'] == 6 and both_last['training']['keep'] == 'last'
    assert json.loads((runs / 'lever_both_last' / 'run.json').read_text())['keep'] == 'best'
    (levers / 'of_both.yaml').write_text('# an ensemble\'s last network\ntrained_as: both\nkeep: last\n')
    r = mtrnn_lang(*args, '--only', 'of_both', env=ros_env, timeout=60)
    assert r.returncode == 2 and 'both kept no network at the end of a training of its own' in r.stdout, r.stdout
    (levers / 'typo.yaml').write_text('# a typo\nn_fast: 8\nkeep: Last\n')
    r = mtrnn_lang(*args, '--only', 'typo', env=ros_env, timeout=60)
    assert r.returncode == 2 and "keep is best or last, not 'Last'" in r.stdout, r.stdout
    (levers / 'bad.yaml').write_text('# one member\nmembers: [small]\n')
    r = mtrnn_lang(*args, '--only', 'bad', env=ros_env, timeout=60)
    assert r.returncode == 2 and 'two lever names or more' in r.stdout, r.stdout
