"""Benchmark figures of the speech recogniser, on audio spoken by espeak-ng (a Debian package)."""
from __future__ import annotations

import itertools

import numpy as np

from ..language.voices import NOISE_SNR_DB, PHRASINGS, RATES, VOICE_GROUPS, draw_voice, in_noise, speak, spoken_commands
from . import Figure

# Two speaking rates of espeak-ng's US English voice (words per minute).
VOICES = (('en-us', 160), ('en-us', 200))
NON_COMMANDS = (
    'what time is it', 'hello robot how are you today', 'open the door', 'turn on the lights',
    'the weather is nice', 'fly the kite', 'throw me a banana', 'where is the ball', 'sing me a song',
    'good morning everybody', 'I would like a cup of tea', 'stop', 'one two three four five',
    'can you hear me', 'bring the newspaper', 'dance with me', 'close the window please',
    'what is your name', 'the quick brown fox jumps over the lazy dog', 'thank you very much')

# Commands with a word the dictionary lacks, in place of its verb or its noun: each said once per noise level in
# an unseen voice (``near_commands``). None may be heard as a command ("push the chair" is not "push the car").
# No setting of the recogniser was chosen on them in these voices; `mtrnn-lang listen --voices GROUP` says the same
# texts in the tuning groups' voices, where the listener's least posterior was chosen.
NEAR_COMMANDS = (
    'push the chair', 'lift the bottle', 'touch the table', 'pull the rope', 'grasp the pen', 'point at the window',
    'reach the shelf', 'slide left the book', 'throw the cup', 'drop the hammer', 'paint the car', 'hit the ball',
    'move the tractor', 'bring the bus', 'fold the cubes', 'smell the spiky', 'push the box', 'lift the cap',
    'touch the bowl', 'pull the cart')

# Sentences that are no command, for choosing settings (`mtrnn-lang listen --voices GROUP`); none is the bench's.
TUNING_NON_COMMANDS = (
    'please sit down', 'look over there', 'is it raining outside', 'give me five', 'where are my keys',
    'turn left at the corner', 'how old are you', 'play some music', 'show me the way', 'I like the blue car',
    'the ball is red', 'put it down', 'go to sleep', 'count to ten', 'wake up robot', 'let us go home',
    'nice to meet you', 'see you later', 'what is that', 'pass the salt')


def tuning_non_commands(group: str, seed: int = 0, accent: str | None = None):
    """Each of TUNING_NON_COMMANDS once per noise level in a voice and rate of ``group`` (``accent``: in that
    accent only): dicts of text, voice, rate, snr."""
    rng = np.random.default_rng([seed, 2, list(VOICE_GROUPS).index(group)])
    for snr in NOISE_SNR_DB:
        for text in TUNING_NON_COMMANDS:
            yield dict(text=text, voice=draw_voice(group, rng, accent), rate=int(RATES[rng.integers(len(RATES))]),
                       snr=snr)


def near_commands(seed: int = 0, group: str = 'unseen', accent: str | None = None):
    """Each of NEAR_COMMANDS once per noise level in a voice and rate of ``group`` (the bench's: 'unseen';
    ``accent``: a tuning group's voices in that accent only): dicts of text, voice, rate, snr."""
    rng = np.random.default_rng([seed, 1] if group == 'unseen' else [seed, 1, list(VOICE_GROUPS).index(group)])
    for snr in NOISE_SNR_DB:
        for text in NEAR_COMMANDS:
            voice = draw_voice(group, rng, accent) if group != 'unseen' else _unseen_voice(rng)
            yield dict(text=text, voice=voice, rate=int(RATES[rng.integers(len(RATES))]), snr=snr)


def _unseen_voice(rng) -> str:
    # The bench's draw, kept as it was so that its figures stay comparable (every unseen variant is one).
    accents, variants = VOICE_GROUPS['unseen']
    return f'{accents[rng.integers(len(accents))]}+{variants[rng.integers(len(variants))]}'


def heard_commands(recognizer, parser, commands, progress: bool = False) -> list[dict]:
    """Each spoken command (``spoken_commands``) recognised: the dict with 'outcome' added, 'exact' (the
    parser gets the spoken verb and noun), 'wrong' (accepted with another verb or noun) or 'rejected',
    'heard' (the recogniser's reason) and 'best_right' (the best command the recogniser found, accepted or
    not, has the spoken verb and noun: what no confidence test can add to)."""
    from tqdm import tqdm
    results = []
    for i, c in enumerate(tqdm(list(commands), unit='utterance', disable=not progress, dynamic_ncols=True)):
        result = recognizer.recognise(said_audio(c, i))
        results.append({**c, 'outcome': outcome(parser, result, c['verb'], c['noun']), 'heard': result.reason,
                        'best_right': judged(parser, result.heard, c['verb'], c['noun']) == 'exact',
                        'best': result.heard, 'confidence': result.confidence,
                        'posteriors': [result.verb_posterior, result.noun_posterior]})
    return results


def said_audio(c: dict, seed: int) -> np.ndarray:
    """Utterance ``c`` (text, voice, rate, snr) spoken by espeak-ng, 16 kHz, in a room and its noise (``seed``)."""
    from ..language.speech import to_model_audio
    return in_noise(to_model_audio(*speak(c['text'], c['voice'], c['rate'])), c['snr'], seed=seed)


def outcome(parser, result, verb: str, noun: str) -> str:
    """'exact' (the parser gets ``verb`` and ``noun`` from what was heard), 'wrong' (accepted with another verb
    or noun) or 'rejected'."""
    return judged(parser, result.text, verb, noun)


def judged(parser, text: str | None, verb: str, noun: str) -> str:
    """'exact' (the parser gets ``verb`` and ``noun`` from ``text``), 'wrong' (another verb or noun) or
    'rejected' (no text, or not a command)."""
    parsed = parser.parse(text) if text else None
    if parsed is None or not parsed.accepted:
        return 'rejected'
    return 'exact' if (parsed.verb_word, parsed.noun_word) == (verb, noun) else 'wrong'


def tally(results: list[dict]) -> dict:
    """{'all': {'exact', 'wrong', 'rejected', 'best_right', 'total'}, and the same for 'clean', '20 dB', '10 dB'}."""
    def count(rs):
        return {**{k: sum(r['outcome'] == k for r in rs) for k in ('exact', 'wrong', 'rejected')},
                'best_right': sum(r['best_right'] for r in rs), 'total': len(rs)}
    out = {'all': count(results)}
    for snr in NOISE_SNR_DB:
        out['clean' if snr is None else f'{snr} dB'] = count([r for r in results if r['snr'] == snr])
    return out


def counted(level: str, c: dict) -> str:
    """One noise level's counts of ``tally``, as a line of text."""
    return (f'{level:6s} exact {c["exact"]}/{c["total"]}, wrong {c["wrong"]}, rejected {c["rejected"]}; '
            f'best command right {c["best_right"]}')


def near_heard(recognizer, commands) -> list[dict]:
    """The near commands (``near_commands``), or other utterances that are no command, that ``recognizer``
    accepted: each of ``commands`` with 'heard' (the command heard) and 'posterior' (the less sure of the verb's
    and the noun's) added. ``said_as`` writes one as a line."""
    out = []
    for i, c in enumerate(commands):
        result = recognizer.recognise(said_audio(c, i))
        if result.accepted:
            out.append({**c, 'heard': result.text, 'posterior': min(result.verb_posterior, result.noun_posterior)})
    return out


def said_as(n: dict) -> str:
    """One of ``near_heard``'s utterances: "'TEXT' (VOICE, NOISE) -> HEARD"."""
    return f'{n["text"]!r} ({n["voice"]}, {n["snr"] or "clean"}) -> {n["heard"]!r}'


def noise_clips(seconds: float = 2.0, seed: int = 0) -> dict[str, np.ndarray]:
    """Non-speech 16 kHz clips: silence, noises, tones, babble and reversed speech."""
    from ..language.speech import RATE, pinken, to_model_audio
    rng = np.random.default_rng(seed)
    t = np.arange(int(seconds * RATE)) / RATE
    white = rng.normal(0, 1, len(t))
    pink = pinken(white)
    brown = np.cumsum(white)
    babble = np.zeros(len(t))
    for sentence in NON_COMMANDS[:3]:   # three talkers at once
        x = to_model_audio(*speak(sentence, 'en-us', 170))[:len(t)]
        babble[:len(x)] += x / 2
    clips = {'silence': np.zeros(len(t)), 'white noise': white * 3000, 'pink noise': pink * 3000,
             'brown noise': (brown - brown.mean()) / brown.std() * 3000,
             'tone 440 Hz': np.sin(2 * np.pi * 440 * t) * 12000,
             'chirp 200-3000 Hz': np.sin(2 * np.pi * (200 * t + 1400 * t ** 2 / seconds)) * 12000,
             'square 300 Hz': np.sign(np.sin(2 * np.pi * 300 * t)) * 8000,
             'babble of three sentences': babble,
             'reversed "push the cup"': to_model_audio(*speak('push the cup'))[::-1].astype(float)}
    return {k: np.clip(v, -32768, 32767).astype(np.int16) for k, v in clips.items()}


def speech_figures() -> list[Figure]:
    """speech.voices_exact, speech.wrong_commands, speech.rejected and speech.best_command_right over many voices
    and noise levels;
    speech.command_accuracy (two en-us voices) and speech.false_commands."""
    from ..language import dictionary
    from ..language.command_parser import CommandParser
    from ..language.speech import Recognizer, to_model_audio

    d = dictionary.load('9x9')
    parser = CommandParser(d)
    recognizer = Recognizer(d)
    right = total = 0
    misses = []
    for (voice, speed), verb, noun in itertools.product(VOICES, d.verbs, d.nouns):
        text = f'{verb} the {noun}'
        result = recognizer.recognise(to_model_audio(*speak(text, voice, speed)))
        ok = outcome(parser, result, verb, noun) == 'exact'
        right += ok
        total += 1
        if not ok:
            misses.append(f'{text!r}@{voice}/{speed}: {result.reason}')
    false = []
    for i, text in enumerate(NON_COMMANDS):
        voice, speed = VOICES[i % len(VOICES)]
        result = recognizer.recognise(to_model_audio(*speak(text, voice, speed)))
        if result.accepted:
            false.append(f'{text!r} -> {result.text!r}')
    clips = noise_clips()
    for name, clip in clips.items():
        result = recognizer.recognise(clip)
        if result.accepted:
            false.append(f'{name} -> {result.text!r}')
    voices = ', '.join(f'espeak-ng -v {v} -s {s}' for v, s in VOICES)
    print(f'speech voices: {voices}')
    near = near_heard(recognizer, near_commands())
    accents, variants = VOICE_GROUPS['unseen']
    print(f'speech, unseen voices ({", ".join(accents)} with variants {", ".join(variants)}; rates '
          f'{RATES[0]}-{RATES[-1]}; {", ".join(PHRASINGS)}):')
    heard = {}
    # The recogniser, and beside it the same acoustic model with the grammar's rivals deciding the command.
    for listener in (recognizer.listener_name, 'grammar'):
        r = recognizer if listener == recognizer.listener_name else Recognizer(d, listener=listener)
        heard[listener] = tally(heard_commands(r, parser, spoken_commands('unseen')))
        for level, c in heard[listener].items():
            print(f'  listener {listener}, {counted(level, c)}')
    unseen, grammar = heard[recognizer.listener_name], heard['grammar']['all']
    for m in misses:
        print(f'  missed {m}')
    for f in false:
        print(f'  false command {f}')
    for n in near:
        print(f'  a word not in the dictionary, heard as a command: {said_as(n)}')
    every = unseen['all']
    where = (f'{every["total"]} utterances: the 81 commands, clean and in pink noise at 20 and 10 dB SNR, in '
             f'{len(accents) * len(variants)} espeak-ng voices no setting was chosen on (VOICE_GROUPS["unseen"])')
    return [Figure('speech.voices_exact', 100.0 * every['exact'] / every['total'], '%', '>= 97',
                   f'{every["exact"]}/{where}; exact = the parser gets the spoken verb and noun'),
            Figure('speech.wrong_commands', 100.0 * every['wrong'] / every['total'], '%', '<= 0.5',
                   f'{every["wrong"]}/{where}, accepted with the wrong verb or noun'),
            Figure('speech.rejected', 100.0 * every['rejected'] / every['total'], '%', '',
                   f'{every["rejected"]}/{where}, rejected (say it again)'),
            Figure('speech.best_command_right', 100.0 * every['best_right'] / every['total'], '%', '',
                   f'{every["best_right"]}/{where}: the best command the recogniser found has the spoken verb and '
                   f'noun, accepted or not (the ceiling of voices_exact for this recogniser; '
                   f'{every["best_right"] - every["exact"]} of them rejected)'),
            Figure('speech.voices_exact_grammar', 100.0 * grammar['exact'] / grammar['total'], '%', '',
                   f'{grammar["exact"]}/{grammar["total"]} of the same utterances with the grammar\'s rivals deciding '
                   f'the command (listener: grammar; {grammar["wrong"]} wrong, {grammar["rejected"]} rejected, '
                   f'best command right {grammar["best_right"]}); the figures above use listener: '
                   f'{recognizer.listener_name}, acoustic: {recognizer.acoustic}'),
            Figure('speech.command_accuracy', 100.0 * right / total, '%', '>= 95',
                   f'{right}/{total}: the {len(d.verbs)}x{len(d.nouns)} "VERB the NOUN" commands, {voices}; '
                   f'exact = the parser gets the spoken verb and noun'),
            Figure('speech.unknown_words_accepted', float(len(near)), 'commands', '<= 0',
                   f'{len(near)} of {len(NEAR_COMMANDS) * len(NOISE_SNR_DB)} commands with a verb or noun the '
                   f'dictionary lacks ("push the chair"; NEAR_COMMANDS), clean and at 20 and 10 dB in unseen voices, '
                   f'accepted as a command'),
            Figure('speech.false_commands', float(len(false)), 'commands', '<= 0',
                   f'{len(NON_COMMANDS)} non-command sentences (voices alternating) and '
                   f'{len(clips)} silence/noise/tone/babble clips; any command heard counts')]
