"""Acoustic adaptation: the bundled model's files read and written as SphinxTrain does, a model adapted to a
few recordings that the recogniser loads and that explains those recordings better, and the errors users see.

Audio is spoken by espeak-ng; `make setup` installs it (Debian package, as root) and pstrain (SphinxTrain).
"""
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from mtrnn_lang.cli import adapt_speech, options
from mtrnn_lang.language import acoustic, dictionary, speech
from mtrnn_lang.language.voices import speak

needs_espeak = pytest.mark.skipif(shutil.which('espeak-ng') is None,
                                  reason='espeak-ng not installed: `make setup` installs it as root')


def test_the_bundled_mixture_weights_survive_sphinxtrains_round_trip(tmp_path):
    """sendump (pocketsphinx's 8-bit weights) -> SphinxTrain's float mixture_weights -> mk_s2sendump ->
    the same weights: the conversion adaptation starts from reads the format as pocketsphinx does."""
    stored = acoustic.read_sendump(acoustic.bundled() / 'sendump', normalised=False)
    assert stored.shape == (5126, 3, 128)      # each senone's weights over a stream's Gaussians: a distribution
    assert 0.85 < stored.sum(axis=-1).min() and stored.sum(axis=-1).max() <= 1.0 + 1e-9
    weights = acoustic.read_sendump(acoustic.bundled() / 'sendump')
    acoustic.write_mixture_weights(weights, tmp_path / 'mixture_weights')
    acoustic.text_mdef(acoustic.bundled() / 'mdef', tmp_path / 'mdef')
    assert (tmp_path / 'mdef').read_text().startswith('0.3\n42 n_base\n')
    tool = acoustic._sphinxtrain() / 'mk_s2sendump'
    subprocess.run([str(tool), '-pocketsphinx', 'yes', '-moddeffn', 'mdef', '-mixwfn', 'mixture_weights',
                    '-sendumpfn', 'sendump'], cwd=tmp_path, check=True, capture_output=True)
    again = acoustic.read_sendump(tmp_path / 'sendump')
    big = weights > 1e-3           # 8-bit logs: the small weights are coarse, the ones that count are close
    assert np.abs(np.log(again[big]) - np.log(weights[big])).max() < 0.02


def _score_per_frame(recognizer, audio):
    x = speech.normalise(audio)
    _, score, _ = recognizer._decode('command', x)
    return score / (len(x) / speech.FRAME)


@needs_espeak
def test_a_model_adapted_to_a_voice_loads_and_explains_that_voice_better(tmp_path):
    commands = ['lift the ball', 'push the cup', 'touch the car', 'grasp the bus', 'pull the hammer',
                'point the tractor', 'reach the spiky', 'slide left the cubes', 'slide right the modi']
    voice = 'en-gb-scotland+m3'
    recordings = [(speech.to_model_audio(*speak(text, voice, 170)), text) for text in commands]
    model = acoustic.adapt(recordings, tmp_path / 'model')
    assert sorted(p.name for p in tmp_path.iterdir()) == ['model']        # nothing half-made left beside it
    d = dictionary.load('9x9')
    bundled, adapted = speech.Recognizer(d, acoustic='bundled'), speech.Recognizer(d, acoustic=model)
    for audio, text in recordings[:3]:
        assert _score_per_frame(adapted, audio) > _score_per_frame(bundled, audio), text
    result = adapted.recognise(recordings[0][0])
    assert result.accepted and result.text == 'lift the ball', result.reason


def test_recordings_without_their_words_or_unknown_words_say_what_to_do(tmp_path, capsys):
    (tmp_path / 'a.wav').write_bytes(b'')
    with pytest.raises(acoustic.AdaptationError, match='a.txt'):
        list(acoustic.recordings_in(tmp_path))
    with pytest.raises(acoustic.AdaptationError, match='no such folder'):
        list(acoustic.recordings_in(tmp_path / 'elsewhere'))
    (tmp_path / 'empty').mkdir()
    with pytest.raises(acoustic.AdaptationError, match='no .wav'):
        list(acoustic.recordings_in(tmp_path / 'empty'))
    with pytest.raises(acoustic.AdaptationError, match='no pronunciation'):
        acoustic.adapt([(np.zeros(16000, np.int16) + 100, 'lift the qzxv')], tmp_path / 'model')
    assert not (tmp_path / 'model').exists()
    with pytest.raises(acoustic.AdaptationError, match='exists'):         # never over a folder that is there
        acoustic.adapt([(np.zeros(16000, np.int16) + 100, 'lift the ball')], tmp_path / 'empty')
    assert (tmp_path / 'empty').is_dir()
    with pytest.raises(acoustic.AdaptationError, match='adapt-speech'):
        speech.Recognizer(dictionary.load('9x9'), acoustic=tmp_path)
    assert adapt_speech.run(options(adapt_speech, folder=tmp_path)) == 2
    assert '--out' in capsys.readouterr().err
    assert adapt_speech.run(options(adapt_speech, folder=tmp_path, out=Path('adapted'))) == 2
    assert 'adapted' in capsys.readouterr().err                           # the name of the default model


def test_without_espeak_the_default_model_says_how_to_get_it_or_what_to_use_instead(tmp_path, monkeypatch):
    monkeypatch.setattr(acoustic.shutil, 'which', lambda name: None)
    with pytest.raises(acoustic.AdaptationError, match='make setup.*bundled'):
        acoustic.default_adapted(cache_dir=tmp_path)
    assert not list(tmp_path.iterdir())
