"""The listener network (language/command_net.py): its features, its training data, a small training, the
shipped network inside the recogniser, and what happens with a dictionary it does not know."""
import itertools
import shutil

import numpy as np
import pytest
import torch

from mtrnn_lang.bench.speech import NEAR_COMMANDS, NON_COMMANDS
from mtrnn_lang.language import command_net, dictionary, speech
from mtrnn_lang.language.voices import VOICE_GROUPS, speak

needs_espeak = pytest.mark.skipif(shutil.which('espeak-ng') is None,
                                  reason='espeak-ng not installed: `make setup` installs it as root')


@needs_espeak
def test_log_mel_frames_every_10_ms_and_ignores_the_level():
    x = speech.to_model_audio(*speak('lift the ball'))
    feats = command_net.log_mel(x)
    assert feats.shape == (1 + (len(x) - command_net.WINDOW) // command_net.HOP, command_net.N_MELS)
    assert np.abs(feats.mean(axis=0)).max() < 1e-4                  # each band's mean removed
    quieter = command_net.log_mel((x.astype(np.float64) / 4).astype(np.int16))
    loud = feats > np.percentile(feats, 50)                           # where the speech is, not the silence
    assert np.abs(quieter - feats)[loud].mean() < 0.05
    assert command_net.log_mel(np.zeros(100, np.int16)).shape == (1, command_net.N_MELS)


def test_the_training_speaks_no_validation_or_unseen_voice_and_no_word_of_the_bench():
    d = dictionary.load('9x9')
    said = list(command_net.training_utterances(d, 2000, seed=3))
    held = {v for group in ('validation', 'unseen') for v in VOICE_GROUPS[group][1]}
    variants = {u['voice'].partition('+')[2] for u in said}
    accents = {u['voice'].partition('+')[0] for u in said}
    assert not variants & held and len(variants) > 50
    assert accents == set(VOICE_GROUPS['tuning'][0])
    assert {u['verb'] for u in said} == {*d.verbs, command_net.OTHER}
    assert {u['noun'] for u in said} == {*d.nouns, command_net.OTHER}
    other = sum(command_net.OTHER in (u['verb'], u['noun']) for u in said) / len(said)
    assert 0.25 < other < 0.35
    bench_words = {w for text in (*NEAR_COMMANDS, *NON_COMMANDS) for w in text.split()}
    ours = {w for text in (*command_net.OTHER_VERBS, *command_net.OTHER_NOUNS, *command_net.OTHER_WORDS)
            for w in text.split()}
    known = {w for phrase in d.vocabulary() for w in phrase.split()}
    assert not (ours & bench_words) - known, 'the training must not say the bench\'s own near or non-commands'
    # The command's words stand for the dictionary word the class names (synonyms too).
    parser_words = speech.spoken_phrases(d, 'verb')
    assert all(u['verb'] == command_net.OTHER or any(p in u['text'] for p, w in parser_words.items()
                                                     if w == u['verb']) for u in said)
    assert said[:50] == list(command_net.training_utterances(d, 50, seed=3))      # the same draw every run


def test_another_speakers_features_move_the_formants_and_stretch_the_time():
    t = np.arange(60)
    feats = np.zeros((60, command_net.N_MELS), np.float32)
    feats[:, 20] = np.sin(t / 3)                       # a formant in band 20 that comes and goes
    same = command_net.warped(feats, 1.0, 1.0)
    assert np.abs(same - (feats - feats.mean(axis=0))).max() < 1e-6
    def formant(f):
        return int(np.argmax(np.abs(f).sum(axis=0)))
    assert formant(command_net.warped(feats, 1.1, 1.0)) > 20 > formant(command_net.warped(feats, 0.9, 1.0))
    longer = command_net.warped(feats, 1.0, 1.2)
    assert len(longer) == 72 and np.abs(longer.mean(axis=0)).max() < 1e-5
    assert len(command_net.warped(feats[:1], 1.05, 0.5)) == 1


def test_a_listener_can_be_trained_without_an_accent_and_measured_on_it(capsys):
    from mtrnn_lang.cli import listen, options
    from mtrnn_lang.language.voices import spoken_commands
    d = dictionary.load('9x9')
    said = list(command_net.training_utterances(d, 400, seed=1, leave_out=('en-gb-scotland',)))
    assert {u['voice'].partition('+')[0] for u in said} == set(VOICE_GROUPS['tuning'][0]) - {'en-gb-scotland'}
    with pytest.raises(ValueError, match='no accent'):
        command_net.training_voices(VOICE_GROUPS['tuning'][0])
    heard = list(spoken_commands('validation', accent='en-gb-scotland'))
    assert {c['voice'].partition('+')[0] for c in heard} == {'en-gb-scotland'}
    assert {c['voice'].partition('+')[2] for c in heard} <= set(VOICE_GROUPS['validation'][1])
    assert [c['text'] for c in heard] == [c['text'] for c in spoken_commands('validation')]    # the same draw
    assert listen.run(options(listen, voices='validation', accent='en-us-nyc')) == 2     # an unseen accent
    assert '--accent' in capsys.readouterr().err


@needs_espeak
def test_an_accent_shifts_vowels_but_never_into_another_word_the_training_says():
    from mtrnn_lang.language import voices
    d = dictionary.load('9x9')
    said = list(command_net.training_utterances(d, 300, seed=2))
    texts = command_net.accented(d, said, 0.5, seed=2)
    moved = [(u, t) for u, t in zip(said, texts) if t != u['text']]
    assert 0.35 < len(moved) / len(said) < 0.65 and all(t.startswith('[[') for _, t in moved)
    assert texts == command_net.accented(d, said, 0.5, seed=2)             # the same every run
    # A moved word never sounds as a word of the vocabulary it is not ("cup" as "cop", "pull" as "pool").
    words = sorted({w for p in (*d.vocabulary(), *command_net.OTHER_VERBS, *command_net.OTHER_NOUNS)
                    for w in p.split()})
    changed = 0
    for accent in VOICE_GROUPS['tuning'][0]:
        sounds = {''.join(ph[0]).replace("'", '').replace(',', ''): w
                  for w, ph in zip(words, voices.phonemes(words, accent))}
        mine = [(u, t) for u, t in moved if u['voice'].startswith(accent + '+') or u['voice'] == accent]
        for (u, t), ph in zip(mine, voices.phonemes([u['text'] for u, _ in mine], accent)):
            for word, was in zip(t[2:-2].split(), ph):
                plain, before = (x.replace("'", '').replace(',', '') for x in (word, ''.join(was)))
                if plain != before:
                    changed += 1
                    assert sounds.get(plain) in (None, sounds.get(before)), (u['text'], t)
    assert changed > 50


@needs_espeak
def test_vowel_move_sets_how_many_vowels_an_accented_utterance_moves():
    d = dictionary.load('9x9')
    said = list(command_net.training_utterances(d, 120, seed=3))
    plain, few, many = (command_net.accented(d, said, 1.0, seed=3, move=m) for m in (0.0, 0.1, 0.6))
    assert all(t.startswith('[[') for t in plain)                    # share 1: every one said as phonemes

    def words_moved(texts):
        return sum(a != b for t, p in zip(texts, plain) for a, b in zip(t[2:-2].split(), p[2:-2].split()))
    assert 0 < words_moved(few) < words_moved(many) / 2


@needs_espeak
def test_a_small_listener_learns_and_comes_back_from_its_file_exactly(tmp_path):
    d = dictionary.load('9x9')
    config = command_net.ListenerConfig(utterances=48, epochs=40, batch=16, channels=32, hidden=24, lr=1e-2,
                                        warp=0.1, stretch=0.1)
    result = command_net.train(d, tmp_path / 'listener.pt', config, progress=False)
    losses = [e['loss'] for e in result['log']]
    assert {e['utterances'] for e in result['log']} == {48}          # every epoch hears every utterance
    assert losses[-1] < losses[0] - 0.5, losses                    # it fits what it hears
    assert not (tmp_path / 'listener.pt.tmp').exists()
    listener = command_net.Listener(tmp_path / 'listener.pt')
    assert listener.config.verbs == [*d.verbs, command_net.OTHER] and listener.fits(d)
    x = speech.to_model_audio(*speak('push the cup'))
    verbs, nouns = listener.posteriors(x)
    assert sum(verbs.values()) == pytest.approx(1) and sum(nouns.values()) == pytest.approx(1)
    feats, lengths = command_net.batch_of([command_net.log_mel(x)])
    trained = torch.load(tmp_path / 'listener.pt', weights_only=False)
    net = command_net.CommandNet(command_net.ListenerConfig(**trained['config']))
    net.load_state_dict(trained['model'])
    net.eval()
    with torch.no_grad():
        again = net(feats, lengths)[0].softmax(-1)[0].tolist()
    assert again == list(verbs.values())                              # atol 0
    # For a dictionary of fewer words, the rest count as 'other'.
    small = dictionary.load('3x3')
    verbs3, nouns3 = listener.posteriors(x, small)
    assert list(verbs3) == [*small.verbs, command_net.OTHER]
    assert verbs3[command_net.OTHER] == pytest.approx(sum(p for w, p in verbs.items() if w not in small.verbs))


@needs_espeak
def test_the_shipped_listener_hears_voices_it_never_learnt_from_and_refuses_words_it_lacks():
    recognizer = speech.Recognizer(dictionary.load('9x9'))
    assert recognizer.listener_name == 'net' and recognizer.listener.path == command_net.SHIPPED
    from mtrnn_lang.bench.speech import judged
    from mtrnn_lang.language.command_parser import CommandParser
    from mtrnn_lang.language.voices import in_noise, spoken_commands
    parser = CommandParser(recognizer.dictionary)
    exact, wrong = 0, []
    for c in itertools.islice(spoken_commands('validation'), 18):         # clean, in 18 validation voices
        result = recognizer.recognise(in_noise(speech.to_model_audio(*speak(c['text'], c['voice'], c['rate'])),
                                               None))                # in a room: 0.3 s of silence either side
        if result.accepted:
            assert min(result.verb_posterior, result.noun_posterior) >= recognizer.min_posterior
            if judged(parser, result.text, c['verb'], c['noun']) == 'exact':
                exact += 1
            else:
                wrong.append((c['text'], c['voice'], result.text))
    assert exact >= 16 and not wrong, (exact, wrong)      # it may refuse one or two ("say it again"), never mishear
    result = recognizer.recognise(speech.to_model_audio(*speak('push the chair', 'en-us+m6', 160)))
    assert not result.accepted and 'noun' in result.reason, result.reason


@needs_espeak     # the adapted acoustic model is built with espeak-ng's voices
def test_a_dictionary_the_shipped_listener_lacks_words_of_falls_back_to_the_grammar(tmp_path):
    mine = tmp_path / 'dictionary.yaml'
    mine.write_text(dictionary.DEFAULT_FILE.read_text().replace('spiky: 0.8', 'spiky: 0.8\n      pear: 0.85'))
    d = dictionary.load('9x9', mine)
    recognizer = speech.Recognizer(d)
    assert recognizer.listener is None and recognizer.listener_name == 'grammar'
    synonym = tmp_path / 'synonym.yaml'           # a synonym it never heard is a word it lacks too
    synonym.write_text(dictionary.DEFAULT_FILE.read_text().replace('  grab: grasp', '  grab: grasp\n  shove: push'))
    assert speech.Recognizer(dictionary.load('9x9', synonym)).listener_name == 'grammar'
    (tmp_path / 'broken.pt').write_bytes(b'not a network')
    with pytest.raises(ValueError, match='not a listener network'):
        speech.Recognizer(dictionary.load('9x9'), listener=tmp_path / 'broken.pt')
    assert speech.Recognizer(dictionary.load('3x3')).listener_name == 'net'     # a subset of its words
    with pytest.raises(ValueError, match='train-listener'):
        speech.Recognizer(d, listener=command_net.SHIPPED)
    with pytest.raises(FileNotFoundError, match='train-listener'):
        speech.Recognizer(d, listener=tmp_path / 'none.pt')


@needs_espeak
def test_train_listener_writes_a_network_that_listen_takes(tmp_path, capsys):
    from mtrnn_lang.cli import listen, options, train_listener
    out = tmp_path / 'mine.pt'
    assert train_listener.run(options(train_listener, dictionary='3x3', utterances=64, epochs=1)) == 2
    assert '--out' in capsys.readouterr().err                  # never over the shipped 9x9 listener
    assert train_listener.run(options(train_listener, out=out, utterances=64, epochs=1)) == 0
    said = capsys.readouterr().out
    assert str(out) in said and out.exists()
    assert 'spoke 64 utterances' in said and 'epoch 1/1: loss' in said     # a log's lines, with no terminal
    wav = tmp_path / 'cmd.wav'
    import wave
    with wave.open(str(wav), 'wb') as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(16000)
        w.writeframes(speech.to_model_audio(*speak('push the cup')).tobytes())
    assert listen.run(options(listen, file=wav, listener=str(out), no_parser=True)) in (0, 1)
    assert 'listener' not in capsys.readouterr().err
    assert listen.run(options(listen, file=wav, listener=str(tmp_path / 'none.pt'), no_parser=True)) == 2
    assert 'train-listener' in capsys.readouterr().err
