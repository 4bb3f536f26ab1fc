"""Speech recognition without ROS: audio conversion, the dictionary's grammar, recognition and rejection.

Audio is spoken by espeak-ng in the test; `make setup` installs it (Debian package, as root).
"""
import shutil
import wave

import numpy as np
import pytest

from mtrnn_lang.bench.speech import noise_clips
from mtrnn_lang.language import dictionary, speech
from mtrnn_lang.language.command_parser import CommandParser
from mtrnn_lang.language.voices import speak

needs_espeak = pytest.mark.skipif(shutil.which('espeak-ng') is None,
                                  reason='espeak-ng not installed: `make setup` installs it as root '
                                         '(apt-get install espeak-ng sox); no apt here')


@pytest.fixture(scope='module')
def recognizer():
    return speech.Recognizer(dictionary.load('9x9'))


def write_wav(path, samples, rate, channels=1, width=2):
    x = np.asarray(samples, dtype=np.float64)
    if channels > 1:
        x = np.repeat(x[:, None], channels, axis=1).ravel()
    if width == 1:
        data = (np.clip(x / 256 + 128, 0, 255)).astype(np.uint8).tobytes()
    else:
        data = np.clip(x, -32768, 32767).astype('<i2').tobytes()
    with wave.open(str(path), 'wb') as w:
        w.setnchannels(channels)
        w.setsampwidth(width)
        w.setframerate(rate)
        w.writeframes(data)
    return path


def test_grammar_comes_from_the_dictionary(tmp_path):
    g = speech.jsgf_grammar(dictionary.load('9x9'))
    for phrase in ('slide left', 'pick up', 'tractor', 'spiky ball', 'cubes'):
        assert phrase in g
    mine = tmp_path / 'dictionary.yaml'
    mine.write_text(dictionary.DEFAULT_FILE.read_text().replace('spiky: 0.8', 'spiky: 0.8\n      banana: 0.9'))
    assert 'banana' in speech.jsgf_grammar(dictionary.load('9x9', mine))
    assert speech.pronunciation('icub')  # not in CMUdict: i + cub
    assert speech.missing_words(dictionary.load('9x9')) == []


def test_accent_variants_drop_an_r_no_vowel_follows_and_broaden_the_a_of_grasp():
    """England's pronunciations that CMUdict lacks: no R before a consonant or at the end, ER at the end
    said AH, AE said AA before S+P (grasp); an R before a vowel stays (tractor's, grasp's)."""
    assert speech.accent_variants('K AA R') == ['K AA']                          # car
    assert speech.accent_variants('HH AE M ER') == ['HH AE M AH']                # hammer
    assert speech.accent_variants('T R AE K T ER') == ['T R AE K T AH']          # tractor
    assert speech.accent_variants('G R AE S P') == ['G R AA S P']                # grasp
    assert speech.accent_variants('K AH P') == [] and speech.accent_variants('R IY CH') == []
    words = speech.grammar_words(dictionary.load('9x9'))
    assert {'car', 'grasp', 'slide', 'left', 'up', 'the', 'please'} <= set(words) and 'robot' not in words


@needs_espeak
def test_a_word_heard_in_its_accent_variant_is_the_word():
    """The grammar takes "car(2)" (K AA) beside "car"; what comes back is "car", and the variant is in the
    decoder only when asked for (`listen --accent-variants`; not the default)."""
    d = dictionary.load('9x9')
    with_variants = speech.Recognizer(d, variants=True)
    assert with_variants.decoder.lookup_word('car(2)') == 'K AA'
    assert speech.Recognizer(d).decoder.lookup_word('car(2)') is None          # the default: none
    heard = with_variants.recognise(speech.to_model_audio(*speak('push the car', 'en-gb-x-rp', 160)))
    assert heard.text == 'push the car' and '(' not in heard.heard


def test_resampling_and_channels_are_converted(tmp_path):
    for rate, channels, width in ((44100, 2, 2), (8000, 1, 1), (16000, 1, 2), (22050, 3, 2)):
        x = 10000 * np.sin(2 * np.pi * 440 * np.arange(rate) / rate)
        y = speech.load_wav(write_wav(tmp_path / f'{rate}_{channels}.wav', x, rate, channels, width))
        assert y.dtype == np.int16 and len(y) == pytest.approx(16000, abs=2)
        spectrum = np.abs(np.fft.rfft(y.astype(float)))
        assert np.argmax(spectrum) == pytest.approx(440, abs=2)  # 1 Hz bins: the tone is still 440 Hz
        assert np.abs(y).max() == pytest.approx(10000, rel=0.05)


def test_unreadable_audio_says_what_to_do(tmp_path):
    bad = tmp_path / 'bad.wav'
    bad.write_bytes(b'not a wav file at all')
    with pytest.raises(speech.AudioError, match='convert it with'):
        speech.load_wav(bad)
    with pytest.raises(speech.AudioError, match='no such file'):
        speech.load_wav(tmp_path / 'missing.wav')


@needs_espeak
@pytest.mark.parametrize('text, voice, speed', [
    ('push the cup', 'en-us', 160), ('slide left the tractor', 'en-us', 200),
    ('lift the ball', 'en-us', 160), ('reach the modi', 'en-us', 175), ('touch the bus', 'en-us', 140)])
def test_recognises_spoken_commands(recognizer, text, voice, speed):
    result = recognizer.recognise(speech.to_model_audio(*speak(text, voice, speed)))
    assert result.accepted, result.reason
    assert result.text == text and result.confidence >= recognizer.threshold
    assert min(result.verb_posterior, result.noun_posterior) >= recognizer.min_posterior


@needs_espeak
def test_grasp_and_lift_too_alike_to_tell_are_refused_rather_than_misheard(recognizer):
    """To pocketsphinx's own model, espeak-ng's en-us 'grasp' at 175 words/min sounds nearly as much like 'lift':
    with the grammar's rivals deciding, the command is refused, naming both, instead of performed as either, and
    a lower min_posterior accepts it. The default (the model adapted to the commands, and the listener network)
    tells them apart."""
    audio = speech.to_model_audio(*speak('grasp the spiky', 'en-us', 175))
    bundled = speech.Recognizer(recognizer.dictionary, acoustic='bundled', listener='grammar')
    result = bundled.recognise(audio)
    assert not result.accepted and "'grasp' or 'lift'" in result.reason and 'say it again' in result.reason
    assert result.noun_posterior >= bundled.min_posterior > result.verb_posterior > 0.5
    lenient = speech.Recognizer(recognizer.dictionary, min_posterior=0.5, acoustic='bundled',
                                listener='grammar').recognise(audio)
    assert lenient.accepted and lenient.text == 'grasp the spiky', lenient.reason
    adapted = recognizer.recognise(audio)
    assert recognizer.acoustic == 'adapted' and adapted.accepted and adapted.text == 'grasp the spiky', adapted.reason


@needs_espeak
def test_a_command_that_could_be_another_is_not_accepted_but_says_what_it_could_be(recognizer, tmp_path):
    """The verb and the noun must each beat their closest rival: with 'pear' and 'pair' both nouns (one
    sound), 'push the pear' is refused naming both, while the verb, with no rival near, is sure."""
    ok = recognizer.recognise(speech.to_model_audio(*speak('push the cup')))
    assert ok.accepted and min(ok.verb_posterior, ok.noun_posterior) >= recognizer.min_posterior, ok.reason
    assert ok.rivals[0] in [*dictionary.load('9x9').verbs, speech.OTHER] and ok.rivals[0] != 'push'
    mine = tmp_path / 'dictionary.yaml'
    mine.write_text(dictionary.DEFAULT_FILE.read_text().replace('spiky: 0.8', 'spiky: 0.8\n      pear: 0.85\n'
                                                                               '      pair: 0.9'))
    homophones = speech.Recognizer(dictionary.load('9x9', mine))
    rules = dict(line.rstrip(';').split(' = ') for line in
                 speech.jsgf_grammar(homophones.dictionary, ('noun', 'pear')).splitlines() if ' = ' in line)
    assert 'pair' in rules['<noun>'].split(' | ') and 'pear' not in rules['<noun>'].split(' | ')
    assert 'push' in rules['<verb>'].split(' | ')
    result = homophones.recognise(speech.to_model_audio(*speak('push the pear')))
    assert not result.accepted
    assert "'pear' or 'pair'" in result.reason or "'pair' or 'pear'" in result.reason, result.reason
    assert 'say it again' in result.reason
    assert homophones.listener_name == 'grammar'                # the listener network lacks 'pear' and 'pair'
    assert result.noun_posterior < 0.6 and result.verb_posterior >= homophones.min_posterior


@needs_espeak
def test_stereo_48k_file_is_recognised(recognizer, tmp_path):
    x, rate = speak('push the cup')
    y = speech.resample(x.astype(float), rate, 48000)
    path = write_wav(tmp_path / 'stereo.wav', y, 48000, channels=2)
    result = recognizer.recognise_file(path)
    assert result.accepted and result.text == 'push the cup', result.reason


@needs_espeak
def test_silence_noise_and_non_speech_give_no_command(recognizer):
    for name, clip in noise_clips(seconds=1.5).items():
        result = recognizer.recognise(clip)
        assert not result.accepted, f'{name} heard as {result.text!r}'
        assert result.reason
    for text in ('what time is it', 'open the door', 'thank you very much'):
        result = recognizer.recognise(speech.to_model_audio(*speak(text)))
        assert not result.accepted, f'{text!r} heard as {result.text!r}'
    assert 'silence' in recognizer.recognise(np.zeros(16000, np.int16)).reason


@needs_espeak
def test_stream_splits_into_utterances(recognizer):
    quiet = np.random.default_rng(0).normal(0, 20, 16000).astype(np.int16)
    a = speech.to_model_audio(*speak('push the cup'))
    b = speech.to_model_audio(*speak('slide left the tractor'))
    stream = np.concatenate([quiet, a, quiet, b, quiet])
    chunks = np.array_split(stream, len(stream) // 3200)
    found = list(speech.utterances(chunks))
    assert len(found) == 2
    for utterance, spoken in zip(found, (a, b)):  # each holds its speech and little more
        assert len(spoken) - 8000 < len(utterance) < len(spoken) + 8000
    parse = CommandParser(recognizer.dictionary).parse
    heard = [parse(recognizer.recognise(u).text) for u in found]
    assert [(p.verb_word, p.noun_word) for p in heard] == [('push', 'cup'), ('slide left', 'tractor')]


def test_the_voice_bench_speaks_every_command_per_noise_level_and_mixes_noise_at_its_snr():
    """voices: each group says all 81 commands once per noise level, in its own voices; in_noise
    puts pink noise the given number of dB under the speech's level."""
    from mtrnn_lang.language.voices import VOICE_GROUPS, in_noise, spoken_commands
    said = list(spoken_commands('unseen'))
    assert len(said) == 243 and len({(c['verb'], c['noun'], c['snr']) for c in said}) == 243
    assert said == list(spoken_commands('unseen'))                        # the same utterances every run
    accents = {c['voice'].split('+')[0] for c in said}
    assert accents <= set(VOICE_GROUPS['unseen'][0]) and not accents & set(VOICE_GROUPS['tuning'][0])
    for group, (other_accents, other_variants) in VOICE_GROUPS.items():   # nothing chosen or adapted on them
        if group != 'unseen':
            assert not set(other_accents) & set(VOICE_GROUPS['unseen'][0]), group
            assert not set(other_variants) & set(VOICE_GROUPS['unseen'][1]), group
    assert not set(VOICE_GROUPS['validation'][1]) & set(VOICE_GROUPS['adaptation'][1])
    tone = (np.sin(np.arange(16000) * 0.05) * 8000).astype(np.int16)
    noisy = in_noise(tone, 10, pad_s=0.0).astype(float)
    snr = 10 * np.log10((tone.astype(float) ** 2).mean() / ((noisy - tone) ** 2).mean())
    assert abs(snr - 10) < 0.3
    clean = in_noise(tone, None)                                           # 0.3 s of room either side
    assert len(clean) == 16000 + 2 * 4800 and not clean[:4800].any() and (clean[4800:-4800] == tone).all()


def test_the_near_commands_of_the_bench_are_not_commands_and_are_said_in_unseen_voices():
    """speech.unknown_words_accepted counts NEAR_COMMANDS heard as commands: each has a verb or noun the
    dictionary lacks (the parser refuses its text), and is said per noise level in the unseen voices."""
    from mtrnn_lang.bench.speech import NEAR_COMMANDS, near_commands
    from mtrnn_lang.language.voices import NOISE_SNR_DB, VOICE_GROUPS
    parser = CommandParser(dictionary.load('9x9'))
    assert not any(parser.parse(text).accepted for text in NEAR_COMMANDS)
    said = list(near_commands())
    assert len(said) == len(NEAR_COMMANDS) * len(NOISE_SNR_DB) and said == list(near_commands())
    assert {c['voice'].split('+')[0] for c in said} <= set(VOICE_GROUPS['unseen'][0])
    tuning = list(near_commands(group='validation'))                         # `listen --voices validation`
    assert {c['voice'].split('+')[0] for c in tuning} <= set(VOICE_GROUPS['validation'][0])
    assert [c['text'] for c in tuning] == [c['text'] for c in said]


@needs_espeak
def test_the_voice_bench_counts_a_right_command_that_the_recogniser_rejected_as_its_best_command_right(recognizer):
    """speech.best_command_right: the best command found has the spoken verb and noun, accepted or not; a
    recogniser that demands certainty it cannot have rejects the same utterances, and they still count."""
    from mtrnn_lang.bench.speech import heard_commands, tally
    parser = CommandParser(recognizer.dictionary)
    said = [dict(text='lift the ball', verb='lift', noun='ball', voice='en-us', rate=160, snr=None),
            dict(text='push the cup', verb='push', noun='cup', voice='en-us', rate=160, snr=None),
            dict(text='what time is it', verb='lift', noun='ball', voice='en-us', rate=160, snr=None)]
    normal = tally(heard_commands(recognizer, parser, said))['all']
    assert normal == {'exact': 2, 'wrong': 0, 'rejected': 1, 'best_right': 2, 'total': 3}
    never_sure = speech.Recognizer(recognizer.dictionary, min_posterior=1.01)
    assert tally(heard_commands(never_sure, parser, said))['all'] == {**normal, 'exact': 0, 'rejected': 3}


@needs_espeak
def test_a_posterior_sweep_counts_what_a_recogniser_that_needs_that_posterior_counts(recognizer):
    """`listen --voices GROUP --sweep P...` recognises once, at the least of the posteriors, and counts the
    others from the utterances' posteriors: at each it must count what a recogniser needing it counts."""
    from mtrnn_lang.bench.speech import heard_commands, near_heard
    from mtrnn_lang.cli.listen import swept_counts
    parser = CommandParser(recognizer.dictionary)
    said = [dict(text=text, verb=verb, noun=noun, voice=voice, rate=rate, snr=snr)
            for text, verb, noun, voice, rate, snr in (
                ('lift the ball', 'lift', 'ball', 'en-us', 160, None),
                ('please slide left the cup', 'slide left', 'cup', 'en-gb-scotland+m4', 220, 10),
                ('grasp car', 'grasp', 'car', 'en-029+klatt2', 130, 10),
                ('touch the hammer', 'touch', 'hammer', 'en-gb-x-rp+f5', 205, 10))]
    near = [dict(text='touch the bowl', voice='en-gb-scotland+f5', rate=160, snr=None),
            dict(text='lift the cap', voice='en-gb-scotland+f5', rate=160, snr=None)]
    lenient = speech.Recognizer(recognizer.dictionary, min_posterior=0.0)
    results, near_accepted = heard_commands(lenient, parser, said), near_heard(lenient, near)
    least = min(min(r['posteriors']) for r in results if r['outcome'] != 'rejected')
    stricter = least + 1e-6                            # refuses at least the least sure utterance heard at 0
    assert stricter < 1
    row = swept_counts(results, near_accepted, [], [stricter, 0.0])[1]
    strict = speech.Recognizer(recognizer.dictionary, min_posterior=stricter)
    again = heard_commands(strict, parser, said)
    assert row == {'posterior': stricter, 'exact': sum(r['outcome'] == 'exact' for r in again),
                   'wrong': sum(r['outcome'] == 'wrong' for r in again), 'near': len(near_heard(strict, near)),
                   'non_commands': 0}
    assert row['exact'] + row['wrong'] < sum(r['outcome'] != 'rejected' for r in results)
