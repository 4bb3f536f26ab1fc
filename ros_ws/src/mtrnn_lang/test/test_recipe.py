"""The training recipe keeps held-out combinations out: a codec or checkpoint made for another split is refused."""
import numpy as np
import pytest

from mtrnn_lang.learning.baselines import KINDS
from mtrnn_lang.learning.recipe import CODEC, RecipeMismatch, SplitMismatch, fit, prepare, split_of
from som_codec.codec import Codec, CodecConfig
from som_codec.som import SomConfig

SMALL = CodecConfig(language=SomConfig(rows=3, cols=3, epochs=2), vision=SomConfig(rows=3, cols=3, epochs=2),
                    motor=SomConfig(rows=4, cols=4, epochs=2))
NETWORK = dict(n_fast=6, n_slow=3)
TRAINING = dict(epochs=2, checkpoint_every=1)


def _steps():
    return np.random.default_rng(0).uniform(0.1, 0.9, (3, 12, 43))


def test_the_split_is_recorded_and_another_one_is_refused_naming_both(tmp_path):
    a = split_of([('lift', 'spiky')])
    run = prepare(tmp_path, _steps(), NETWORK, TRAINING, codec_config=SMALL, log=None, split=a)
    fit(run, tmp_path, progress=False, log=None)
    assert Codec.load(tmp_path / CODEC).meta['split'] == a == {'held_out': [['lift', 'spiky']], 'validation': []}
    b = split_of([('push', 'modi')])
    with pytest.raises(SplitMismatch) as err:
        prepare(tmp_path, _steps(), NETWORK, TRAINING, codec_config=SMALL, log=None, split=b)
    assert 'lift spiky' in str(err.value) and 'push modi' in str(err.value)
    # The same split reuses the codec and resumes the checkpoint.
    again = prepare(tmp_path, _steps(), NETWORK, dict(TRAINING, epochs=3), codec_config=SMALL, log=None, split=a)
    assert fit(again, tmp_path, resume=True, progress=False, log=None)[-1]['epoch'] == 3


def test_a_checkpoint_of_another_split_is_not_resumed(tmp_path):
    run = prepare(tmp_path, _steps(), NETWORK, TRAINING, codec_config=SMALL, log=None, split=split_of([('a', 'b')]))
    fit(run, tmp_path, progress=False, log=None)
    run.split = split_of([('c', 'd')])        # as if the codec had been replaced by one of another split
    with pytest.raises(SplitMismatch):
        fit(run, tmp_path, resume=True, progress=False, log=None)


@pytest.mark.parametrize('kind', KINDS)
def test_each_kind_of_network_resumes_its_own_checkpoint_and_refuses_another_size(tmp_path, kind):
    # A baseline is sized from the MTRNN config (a CTRNN has one context layer: n_slow 0), so its checkpoint
    # records other sizes than the reference it was built from; resuming it with the same recipe goes on.
    run = prepare(tmp_path, _steps(), NETWORK, TRAINING, kind=kind, codec_config=SMALL, log=None)
    fit(run, tmp_path, progress=False, log=None)
    again = prepare(tmp_path, _steps(), NETWORK, dict(TRAINING, epochs=3), kind=kind, codec_config=SMALL, log=None)
    assert fit(again, tmp_path, resume=True, progress=False, log=None)[-1]['epoch'] == 3
    bigger = prepare(tmp_path, _steps(), dict(NETWORK, n_fast=12), dict(TRAINING, epochs=4), kind=kind,
                     codec_config=SMALL, log=None)
    with pytest.raises(RecipeMismatch):
        fit(bigger, tmp_path, resume=True, progress=False, log=None)


def test_a_codec_written_before_splits_were_recorded_is_trusted_with_a_line(tmp_path):
    codec = Codec.fit(_steps(), SMALL, log=None)
    codec.save(tmp_path / CODEC)               # no split in its meta
    lines = []
    prepare(tmp_path, _steps(), NETWORK, TRAINING, codec_config=SMALL, log=lines.append, split=split_of())
    assert any('records no held-out combinations' in line for line in lines)


def test_validation_keeps_the_best_network_and_stops_when_it_no_longer_improves(tmp_path):
    import torch

    from mtrnn_lang.learning.checkpoint import BEST, CHECKPOINT, load_checkpoint, selected
    from mtrnn_lang.learning.rollout import rms_table

    steps = _steps()
    run = prepare(tmp_path, steps[:2], NETWORK, dict(epochs=60, lr=0.05, validate_every=2, patience=3),
                  codec_config=SMALL, log=None)
    lines = []
    history = fit(run, tmp_path, progress=False, log=lines.append, validation=steps[2:])
    checks = [h for h in history if 'validation_rms' in h]
    assert checks and all(h['epoch'] % 2 == 0 for h in checks)
    best = min(checks, key=lambda h: h['validation_rms'])
    assert selected(tmp_path) == tmp_path / BEST
    state = load_checkpoint(tmp_path / BEST)
    assert state['epoch'] == best['epoch']
    # The kept network is the one that was measured: its validation RMS is the lowest one logged.
    model = state['model_obj'].eval()
    with torch.no_grad():
        assert abs(rms_table(model, run.codec, steps[2:])['all'] - best['validation_rms']) < 1e-6
    # Two sequences overfit: it stopped early, 3 checks after the best without improving on it.
    assert history[-1]['epoch'] < 60
    assert len([h for h in checks if h['epoch'] > best['epoch']]) == 3
    assert any('early stop' in line for line in lines)
    assert load_checkpoint(tmp_path / CHECKPOINT)['epoch'] == history[-1]['epoch']
    # `train --keep last` (make train's recipe): the run stands for the network training ended with.
    (tmp_path / 'run.json').write_text('{"keep": "last"}')
    assert selected(tmp_path) == tmp_path / CHECKPOINT


def test_a_stopped_run_resumes_to_nothing_and_a_fresh_one_forgets_the_old_best(tmp_path):
    from mtrnn_lang.learning.checkpoint import BEST, CHECKPOINT, selected

    steps = _steps()
    training = dict(epochs=60, lr=0.05, validate_every=2, patience=3)
    run = prepare(tmp_path, steps[:2], NETWORK, training, codec_config=SMALL, log=None)
    stopped = fit(run, tmp_path, progress=False, log=None, validation=steps[2:])[-1]['epoch']
    again = prepare(tmp_path, steps[:2], NETWORK, training, codec_config=SMALL, log=None)
    assert fit(again, tmp_path, resume=True, progress=False, log=None, validation=steps[2:])[-1]['epoch'] == stopped
    fresh = prepare(tmp_path, steps[:2], NETWORK, dict(epochs=2), codec_config=SMALL, log=None)
    fit(fresh, tmp_path, progress=False, log=None)                 # no validation this time
    assert not (tmp_path / BEST).exists() and selected(tmp_path) == tmp_path / CHECKPOINT


def test_input_noise_moves_only_the_fed_back_motor_code_and_is_drawn_again_each_epoch(tmp_path):
    """drift.DriftedInputs: x_io = (1 - r) y + r inputs is (1 - r) y + r y* + d, where d is what a smooth error of
    RMS sigma on the torso and arm joints does to the motor SOM's code; the error is drawn from the seed
    and the epoch alone; and a recipe with input_noise trains."""
    import torch

    from mtrnn_lang.learning.drift import DriftedInputs, smooth_error
    from mtrnn_lang.learning.training import step_major
    from som_codec import layout

    error = smooth_error(np.random.default_rng(1), (5, 100, 35), 0.04)
    np.testing.assert_allclose(np.sqrt((error ** 2).mean(1)), 0.04)          # RMS sigma per sequence and joint
    assert np.abs(np.diff(error, axis=1)).max() < 0.04                        # a drift, not a jitter

    steps = _steps()
    codec = Codec.fit(steps, SMALL, log=None)
    targets = step_major(torch.from_numpy(codec.encode(steps).astype(np.float32)))
    drifted = DriftedInputs(codec, steps, targets, 0.05, 0.1, seed=2)
    first = drifted(7).clone()
    assert first.stride() == targets.stride()
    torch.testing.assert_close(drifted(7), first, rtol=0, atol=0)             # the epoch's draw, again
    assert not torch.allclose(drifted(8), first)
    motor = drifted.units
    assert motor.stop == targets.shape[-1] and motor.start > 0
    torch.testing.assert_close(first[..., :motor.start], targets[..., :motor.start], rtol=0, atol=0)
    rng = np.random.default_rng([2, 7])                                       # the same error, by hand
    moved = np.clip(steps[..., layout.MODALITIES['motor']] + smooth_error(rng, (3, 12, 35), 0.05), 0, 1)
    d = torch.from_numpy(codec.soms['motor'].encode(moved) - codec.soms['motor'].encode(
        steps[..., layout.MODALITIES['motor']])).float()
    torch.testing.assert_close(first[:, 0, motor] - targets[:, 0, motor], d[:, 0], atol=1e-5, rtol=0)
    torch.testing.assert_close(0.1 * (first[:, 1:, motor] - targets[:, 1:, motor]), d[:, 1:], atol=1e-5, rtol=0)
    assert d.abs().max() > 0.01
    torch.testing.assert_close(DriftedInputs(codec, steps, targets, 0.0, 0.1)(0), targets, rtol=0, atol=1e-6)
    with pytest.raises(ValueError, match='feedback rate > 0'):
        DriftedInputs(codec, steps, targets, 0.05, 0.0)

    run = prepare(tmp_path, steps, NETWORK, dict(TRAINING, input_noise=0.05), codec_config=SMALL, log=None)
    history = fit(run, tmp_path, progress=False, log=None)
    assert len(history) == 2 and all(np.isfinite(h['loss']) for h in history)


def test_noun_dropout_withholds_the_noun_of_a_drawn_share_of_the_sequences_each_epoch(tmp_path):
    """noun_dropout.NounDropout: each epoch the sequences drawn (from the seed and the epoch alone) have the noun's
    units uniform at every step, everything else as the targets, or the input noise, have it; the joint 2-D map
    has no noun units and is refused; a recipe with noun dropout and input noise trains."""
    import torch

    from mtrnn_lang.learning.drift import DriftedInputs
    from mtrnn_lang.learning.noun_dropout import NounDropout
    from mtrnn_lang.learning.training import step_major

    factorised = CodecConfig(**{**SMALL.__dict__, 'language_code': 'factorised',
                                'language': SomConfig(rows=2, cols=4, epochs=2)})
    steps = np.random.default_rng(3).uniform(0.1, 0.9, (40, 12, 43))
    codec = Codec.fit(steps, factorised, log=None)
    targets = step_major(torch.from_numpy(codec.encode(steps).astype(np.float32)))
    dropout = NounDropout(codec, targets, 0.5, seed=1)
    noun = dropout.units
    assert noun == slice(4, 8) and codec.groups['language'] == slice(0, 8)
    first, rows = dropout(3).clone(), dropout.dropped(3).tolist()
    assert 8 < len(rows) < 32 and first.stride() == targets.stride()
    kept = sorted(set(range(40)) - set(rows))
    torch.testing.assert_close(first[rows][..., noun], torch.full((len(rows), 12, 4), 0.25), rtol=0, atol=0)
    assert not torch.allclose(targets[rows][..., noun], first[rows][..., noun])
    torch.testing.assert_close(first[kept], targets[kept], rtol=0, atol=0)
    for other in (slice(0, noun.start), slice(noun.stop, None)):          # the verb and the joints untouched
        torch.testing.assert_close(first[..., other], targets[..., other], rtol=0, atol=0)
    later = dropout(4)                                                  # another draw; epoch 3's noun restored
    assert set(dropout.dropped(4).tolist()) != set(rows)
    back = sorted(set(rows) - set(dropout.dropped(4).tolist()))
    torch.testing.assert_close(later[back], targets[back], rtol=0, atol=0)
    torch.testing.assert_close(dropout(3), first, rtol=0, atol=0)       # the epoch's draw, again
    drifted = DriftedInputs(codec, steps, targets, 0.05, 0.1, seed=1)    # on top of the input noise
    both = NounDropout(codec, targets, 0.5, seed=1, base=drifted)(3)
    motor = drifted.units
    assert not torch.allclose(both[..., motor], targets[..., motor])
    torch.testing.assert_close(both[..., :motor.start], first[..., :motor.start], rtol=0, atol=0)
    joint = Codec.fit(steps, SMALL, log=None)
    with pytest.raises(ValueError, match='factorised language code'):
        NounDropout(joint, step_major(torch.from_numpy(joint.encode(steps).astype(np.float32))), 0.5)
    with pytest.raises(ValueError, match=r'in \(0, 1\]'):
        NounDropout(codec, targets, 1.5)

    run = prepare(tmp_path, steps, NETWORK, dict(TRAINING, noun_dropout=0.3, input_noise=0.05),
                  codec_config=factorised, log=None)
    history = fit(run, tmp_path, progress=False, log=None)
    assert len(history) == 2 and all(np.isfinite(h['loss']) for h in history)


def test_the_language_code_comes_from_the_yaml_and_a_run_folder_of_another_code_is_refused(tmp_path):
    from mtrnn_lang.learning.recipe import split_overrides
    network, training, coding = split_overrides({'n_fast': 6, 'epochs': 2, 'language_code': 'factorised'})
    assert (network, training, coding) == ({'n_fast': 6}, {'epochs': 2}, {'language_code': 'factorised'})
    with pytest.raises(ValueError, match=r"unknown fields \['language'\]"):
        split_overrides({'language': 'factorised'})
    with pytest.raises(ValueError, match=r"\['io_groups'\] follow from the SOM codec"):
        split_overrides({'io_groups': [4, 4, 9, 16]})
    prepare(tmp_path / 'joint', _steps(), NETWORK, TRAINING, codec_config=SMALL, log=None)
    factorised = CodecConfig(**{**SMALL.__dict__, 'language_code': 'factorised',
                                'language': SomConfig(rows=2, cols=4, epochs=2)})
    with pytest.raises(SplitMismatch, match='codes the language joint; this run asks for factorised'):
        prepare(tmp_path / 'joint', _steps(), NETWORK, TRAINING, codec_config=factorised, log=None)
    # A factorised run: the verb and the noun each a softmax group of the network, both the command.
    run = prepare(tmp_path / 'factorised', _steps(), NETWORK, TRAINING, codec_config=factorised, log=None)
    assert run.network.io_groups == run.codec.softmax_groups == (4, 4, 9, 16) and run.network.command_groups == 2
    fit(run, tmp_path / 'factorised', progress=False, log=None)
    from mtrnn_lang.learning.checkpoint import CHECKPOINT, load_network
    model, codec, _ = load_network(tmp_path / 'factorised' / CHECKPOINT)
    assert codec.language_code == 'factorised' and model.config.command_groups == 2
    with pytest.raises(ValueError, match='a number of units that 2 divides'):
        Codec.fit(_steps(), CodecConfig(**{**factorised.__dict__, 'language': SomConfig(rows=3, cols=3)}), log=None)


def test_a_network_whose_groups_are_not_its_codecs_is_refused(tmp_path):
    """A checkpoint of a network with one softmax over the language map, beside a codec with two, says so."""
    import torch

    from mtrnn_lang.learning.checkpoint import CHECKPOINT, load_network
    run = prepare(tmp_path, _steps(), NETWORK, TRAINING, codec_config=SMALL, log=None)
    fit(run, tmp_path, progress=False, log=None)
    state = torch.load(tmp_path / CHECKPOINT, weights_only=True)
    state['config']['io_groups'] = [2, 7, 9, 16]               # the codec's 34 units, grouped otherwise
    torch.save(state, tmp_path / 'other.pt')
    with pytest.raises(ValueError, match=r"IO groups \(2, 7, 9, 16\) are not its codec's \(9, 9, 16\)"):
        load_network(tmp_path / 'other.pt')


def test_the_motor_code_comes_from_the_yaml_and_a_run_folder_of_another_code_is_refused(tmp_path):
    from mtrnn_lang.learning.recipe import split_overrides
    assert split_overrides({'motor_code': 'factorised'}) == ({}, {}, {'motor_code': 'factorised'})
    with pytest.raises(ValueError, match=r"unknown fields \['motor_joint'\]"):
        split_overrides({'motor_joint': {'cols': 8}})
    prepare(tmp_path / 'joint', _steps(), NETWORK, TRAINING, codec_config=SMALL, log=None)
    factorised = CodecConfig(**{**SMALL.__dict__, 'motor_code': 'factorised',
                                'motor_joint': SomConfig(rows=1, cols=3, epochs=2)})
    with pytest.raises(SplitMismatch, match='codes the motor joint; this run asks for factorised'):
        prepare(tmp_path / 'joint', _steps(), NETWORK, TRAINING, codec_config=factorised, log=None)
    # A softmax group per joint; the network trains on them and its checkpoint keeps the code.
    run = prepare(tmp_path / 'factorised', _steps(), NETWORK, TRAINING, codec_config=factorised, log=None)
    assert run.network.io_groups == run.codec.softmax_groups == (9, 9) + (3,) * 35
    history = fit(run, tmp_path / 'factorised', progress=False, log=None)
    assert len(history) == 2 and history[-1]['loss'] < history[0]['loss']
    from mtrnn_lang.learning.checkpoint import CHECKPOINT, load_network
    _, codec, _ = load_network(tmp_path / 'factorised' / CHECKPOINT)
    assert codec.motor_code == 'factorised'
    # Input noise drifts the joints on the one 2-D motor map: with a map per joint it says so.
    with pytest.raises(ValueError, match='input_noise codes its drift on the one 2-D motor map'):
        prepare(tmp_path / 'noisy', _steps(), NETWORK, dict(TRAINING, input_noise=0.02), codec_config=factorised,
                log=None)


def test_a_run_folder_of_the_other_joint_series_is_refused_and_an_old_checkpoint_learned_the_measured(tmp_path):
    import torch

    from mtrnn_lang.learning.checkpoint import CHECKPOINT, trained_joints
    run = prepare(tmp_path, _steps(), NETWORK, TRAINING, codec_config=SMALL, log=None)
    fit(run, tmp_path, progress=False, log=None)
    assert Codec.load(tmp_path / CODEC).meta['joints'] == 'measured'
    with pytest.raises(SplitMismatch, match='fitted on the measured joints; this run learns the commanded'):
        prepare(tmp_path, _steps(), NETWORK, dict(TRAINING, joints='commanded'), codec_config=SMALL, log=None)
    # A checkpoint (and a codec) written before there was a choice learned the measured joints: resuming it on
    # the commanded ones would make one training of two series.
    state = torch.load(tmp_path / CHECKPOINT, map_location='cpu', weights_only=True)
    del state['train_config']['joints']
    torch.save(state, tmp_path / CHECKPOINT)
    assert trained_joints(state) == 'measured'
    codec = Codec.load(tmp_path / CODEC)
    del codec.meta['joints']
    codec.save(tmp_path / CODEC)
    again = prepare(tmp_path, _steps(), NETWORK, dict(TRAINING, epochs=3), codec_config=SMALL, log=None)
    assert fit(again, tmp_path, resume=True, progress=False, log=None)[-1]['epoch'] == 3
    (tmp_path / CODEC).unlink()
    other = prepare(tmp_path, _steps(), NETWORK, dict(TRAINING, epochs=4, joints='commanded'), codec_config=SMALL,
                    log=None)
    with pytest.raises(RecipeMismatch, match="joints 'measured', now 'commanded'"):
        fit(other, tmp_path, resume=True, progress=False, log=None)
