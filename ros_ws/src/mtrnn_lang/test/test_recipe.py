"""The training recipe keeps held-out combinations out: a codec or checkpoint made for another split is refused."""
import numpy as np
import pytest

from mtrnn_lang.learning.recipe import CODEC, SplitMismatch, fit, prepare, split_of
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


def test_a_codec_written_before_splits_were_recorded_is_trusted_with_a_line(tmp_path):
    codec = Codec.fit(_steps(), SMALL, log=None)
    codec.save(tmp_path / CODEC)               # no split in its meta
    lines = []
    prepare(tmp_path, _steps(), NETWORK, TRAINING, codec_config=SMALL, log=lines.append, split=split_of())
    assert any('records no held-out combinations' in line for line in lines)
