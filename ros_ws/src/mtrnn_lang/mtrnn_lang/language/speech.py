"""Offline speech recognition of verb-noun commands (pocketsphinx, and a small PyTorch listener network).

Plain logic, no ROS: the speech node and `mtrnn-lang listen` are thin adapters.

Recognition is constrained by a JSGF grammar generated from the dictionary
(fillers, verb, fillers, noun, fillers), so a word added to
``data/dictionary.yaml`` is heard without further work. An utterance becomes a
command only when it passes four checks, each with its own reason:

1. there is speech: the audio is not silent, its level rises and falls as
   syllables do (a tone or steady noise does not), and a phone loop (any
   sequence of English phones) finds at least ``MIN_SPEECH_S`` of it;
2. the grammar explains the speech: few of the frames the phone loop calls
   speech are left to silence or noise by the grammar's best path;
3. confidence: the grammar path's acoustic score per speech frame, compared
   with the free phone loop's over the same audio (a likelihood ratio, the
   classic garbage-model test), mapped to [0, 1] and held to a threshold;
4. which command: the verb and the noun each clearly beat every other, and
   both reach the least posterior ("heard 'lift' or 'reach'; say it again"
   otherwise). By default (``listener='net'``) the posteriors are the listener
   network's (``command_net``, least posterior ``NET_MIN_POSTERIOR``), which
   also knows words the dictionary lacks and refuses them; with it check 3's
   threshold is all but off (``NET_THRESHOLD``), as on the validation voices it
   refused right commands only. With ``listener='grammar'`` (and for a dictionary with words
   the shipped network lacks) the best command of the grammar is held against
   the best of the grammar without its verb (and the verb's synonyms) and the
   best without its noun, and the score margins give the posteriors; a rival
   that outscores the grammar's own choice (its beam lost the better path)
   takes its place (least posterior ``MIN_POSTERIOR``).
"""
from __future__ import annotations

import math
import os
import re
import wave
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from .command_parser import CommandParser
from .dictionary import Dictionary

RATE = 16000                # Hz, what the acoustic model expects
FRAME = RATE // 100         # samples per 10 ms recogniser frame
MIN_SPEECH_S = 0.2          # less speech than this is "no speech"
SILENCE_RMS = 30.0          # int16 RMS of the loudest 10 ms below which audio is silence (-61 dBFS)
ACTIVE_RMS = 4500.0         # level the loud part of an utterance is normalised to
MIN_SWING_DB = 3.0          # speech's frame level varies (std over loud frames) more than a tone's
DITHER = 1.0               # LSB, each of the two uniform components of the dither
# A room's noise floor where the recording has none: digital silence around a command is nothing the model
# was trained on (with it, 45% of clean commands in the tuning voices were rejected or misheard). The
# normalised audio's 10 ms frames quieter than FLOOR_RMS get pink noise of that RMS (-37 dB under the
# speech); louder frames, the speech's own consonants among them, are left as they are.
FLOOR_RMS = 60.0
MAX_UNEXPLAINED = 0.4       # fraction of speech frames the grammar may leave to silence
# confidence = logistic((ratio - CONF_CENTRE) / CONF_SCALE); ratio in log-likelihood units per speech frame
CONF_CENTRE = -7.0          # chosen on the tuning voices (voices.VOICE_GROUPS), with the rivals' test
CONF_SCALE = 3.0
DEFAULT_THRESHOLD = 0.5     # = a grammar path CONF_CENTRE per speech frame from the phone loop's
# The verb's (noun's) posterior against its closest rival: logistic(margin / POSTERIOR_SCALE), the margin
# the rival's path score below the command's (the scores ``Recognizer._decode`` returns).
POSTERIOR_SCALE = 100.0
# 0.95 = a margin of 294. On the 243 utterances of the tuning voices (seed 0, a draw apart from the model's), with
# the adapted model (then adapted to seeds 1-4): 211 exact and 3 wrong; at 0.88, 217 and 3, but "where is the
# ball" was heard as "raise the ball" (verb 0.93). With the bundled model at 0.88, 127 exact and 13 wrong,
# against 143 and 56 before the rivals' test.
MIN_POSTERIOR = 0.95
# Every senone scored in every frame (pocketsphinx's compallsen), so that the searches' scores compare: on
# the tuning voices 127 exact and 13 wrong with it (CONF_CENTRE -7), 128 and 21 without (at its -3.5). Each
# search takes about 4x longer.
ALL_SENONES = True
# The acoustic model (``acoustic.model_dir``): 'adapted' (the bundled model adapted to the tuning voices),
# 'bundled' (pocketsphinx's own), or a folder made by `mtrnn-lang adapt-speech`.
DEFAULT_ACOUSTIC = 'adapted'
# Each grammar word also in the pronunciations of England's accents that CMUdict lacks (``accent_variants``):
# off. On the validation voices (`mtrnn-lang listen --voices validation [--accent-variants]`) 210 exact, 2 wrong
# and the best command right for 233 with them, against 211, 2 and 235 without: car's K AA is nearer cup's
# K AH P, and cup and car were confused more often.
ACCENT_VARIANTS = False
# The listener network's own settings. The confidence threshold was chosen on the validation voices (`mtrnn-lang
# listen --voices validation --threshold 0 --min-posterior 0 --json`: every utterance's confidence and
# posteriors): with the network deciding, the confidence test refuses only right commands (at 0.5, 17 of the 243
# there, and no wrong one). The least posterior trades right commands refused for near commands accepted
# (`listen --voices validation [--accent en-gb-scotland --listener NET] --sweep 0.5 0.6 0.7 0.8 0.9`, the network
# from `train-listener --leave-out-accent en-gb-scotland`). Exact / wrong / near commands accepted of 60, at 0.6,
# 0.7, 0.8 and 0.9:
#   validation voices, the shipped network:   241/0/11, 241/0/11, 240/0/9, 238/0/8 of 243;
#   en-gb-scotland, a network that never heard it:  230/1/9, 223/1/8, 218/1/7, 201/0/4 of 243.
# None of the 60 sentences that are no command (bench.speech.TUNING_NON_COMMANDS) was accepted at any of them.
# For the networks before (whose 'other' words had "pool"), 0.7 was the least with no wrong command in either
# (validation 240/0/9, en-gb-scotland 214/0/7); it was measured on the bench's unseen voices and not adopted: 225
# exact against 220, but 11 near commands against 5 and one sentence that is no command ("where is the ball" as
# "lift the ball"). A command performed that was never said is the failure that matters, and the choice counted
# only wrong commands; this revert was made on the bench's figures.
NET_THRESHOLD = 0.05
NET_MIN_POSTERIOR = 0.9
# Which command (check 4): 'net', the verb and noun posteriors of the listener network (``command_net``,
# the one the project ships; for a dictionary with words it lacks, the grammar's), 'grammar', the rival searches
# of the grammar, or the path of a network from `mtrnn-lang train-listener`.
DEFAULT_LISTENER = 'net'
ALTERNATIVE = re.compile(r'\(\d+\)')   # CMUdict's mark of a word's second, third ... pronunciation
OTHER = 'other'    # the listener network's class of a word the dictionary lacks (``command_net``)
# Fillers the grammar lets a speaker say (when the dictionary has them), before the verb and noun / around it.
SPOKEN_FILLERS = {'article': ('the',), 'polite': ('please',)}
# The phone set of the bundled model (CMUdict's 39 phones); the phone loop uses one pseudo-word per phone.
PHONES = ('AA AE AH AO AW AY B CH D DH EH ER EY F G HH IH IY JH K L M N NG OW OY P R S SH T TH UH UW '
          'V W Y Z ZH').split()


class AudioError(ValueError):
    """The audio file cannot be read; the message says what to do."""


@dataclass(frozen=True)
class Recognition:
    """What was heard in one utterance; ``text`` is None when no command was recognised."""

    text: str | None        # the command as heard, e.g. "push the cup", or None
    confidence: float       # 0..1; 0 when nothing grammatical was heard
    reason: str             # why it was accepted or rejected, for users and /command_status
    heard: str = ''         # best grammar hypothesis even when rejected ('' if none)
    speech_s: float = 0.0   # seconds of speech found
    margin: float = -math.inf  # grammar minus phone-loop acoustic log-likelihood per speech frame
    unexplained: float = 1.0   # fraction of speech frames the grammar left to silence
    # How sure the heard verb is (0..1): the listener network's posterior (of 'other' where it heard a word the
    # dictionary lacks), or with the grammar's rivals, against the closest of them.
    verb_posterior: float = 0.0
    noun_posterior: float = 0.0
    rivals: tuple[str, str] = ('', '')   # the closest other verb and noun ('' if none was found)

    @property
    def accepted(self) -> bool:
        return self.text is not None


# ---------------------------------------------------------------------------- audio

def load_wav(path: str | Path) -> np.ndarray:
    """Read a PCM WAV file (8/16/24/32-bit, any rate, any channels) as 16 kHz mono int16."""
    try:
        with wave.open(str(path), 'rb') as w:
            channels, width, rate, n = w.getnchannels(), w.getsampwidth(), w.getframerate(), w.getnframes()
            data = w.readframes(n)
    except FileNotFoundError as exc:
        raise AudioError(f'{path}: no such file') from exc
    except (wave.Error, EOFError, OSError) as exc:
        raise AudioError(f'{path}: not a PCM WAV file ({exc}); convert it with '
                         f'`sox {path} -r 16000 -c 1 -b 16 out.wav`') from exc
    return to_model_audio(_pcm_to_float(data, width), rate, channels)


def _pcm_to_float(data: bytes, width: int) -> np.ndarray:
    if width == 1:   # unsigned 8-bit
        return (np.frombuffer(data, np.uint8).astype(np.float64) - 128.0) * 256.0
    if width == 2:
        return np.frombuffer(data, '<i2').astype(np.float64)
    if width == 3:
        b = np.frombuffer(data, np.uint8).reshape(-1, 3).astype(np.int32)
        v = b[:, 0] | (b[:, 1] << 8) | (b[:, 2] << 16)
        return np.where(v >= 1 << 23, v - (1 << 24), v).astype(np.float64) / 256.0
    if width == 4:
        return np.frombuffer(data, '<i4').astype(np.float64) / 65536.0
    raise AudioError(f'{width * 8}-bit samples are not supported')


def to_model_audio(samples: np.ndarray, rate: int, channels: int = 1) -> np.ndarray:
    """Interleaved samples (int16 scale) at ``rate`` -> 16 kHz mono int16: channels averaged, resampled."""
    x = np.asarray(samples, dtype=np.float64)
    if channels > 1:
        x = x[:len(x) // channels * channels].reshape(-1, channels).mean(axis=1)
    if rate != RATE and len(x):
        x = resample(x, rate, RATE)
    return np.clip(np.round(x), -32768, 32767).astype(np.int16)


def resample(x: np.ndarray, rate_in: int, rate_out: int) -> np.ndarray:
    """Band-limited resampling by FFT (ideal low-pass at the lower Nyquist frequency)."""
    n_out = max(1, int(round(len(x) * rate_out / rate_in)))
    spectrum = np.fft.rfft(x)
    keep = min(len(spectrum), n_out // 2 + 1)
    out = np.zeros(n_out // 2 + 1, dtype=complex)
    out[:keep] = spectrum[:keep]
    return np.fft.irfft(out, n_out) * (n_out / len(x))


def frame_rms(x: np.ndarray) -> np.ndarray:
    """RMS of each 10 ms frame, int16 units."""
    n = len(x) // FRAME
    if n == 0:
        return np.zeros(1)
    f = x[:n * FRAME].astype(np.float64).reshape(n, FRAME)
    return np.sqrt((f ** 2).mean(axis=1))


def pink_noise(count: int, rng: np.random.Generator) -> np.ndarray:
    """Pink (1/f power) noise of unit RMS."""
    return pinken(rng.normal(0, 1, count))


def pinken(white: np.ndarray) -> np.ndarray:
    """White noise filtered to pink (1/f power), of unit RMS."""
    pink = np.fft.irfft(np.fft.rfft(white) / np.sqrt(np.arange(len(white) // 2 + 1) + 1), len(white))
    return pink / max(float(pink.std()), 1e-12)


def active_level(x: np.ndarray) -> float:
    """The RMS of the loud part of ``x``: its 10 ms frames within 30 dB of the loudest (0 for silence)."""
    rms = frame_rms(x)
    active = rms[rms >= rms.max() * 10 ** (-30 / 20)]
    return math.sqrt(float((active ** 2).mean())) if len(active) else 0.0


def normalise(x: np.ndarray) -> np.ndarray:
    """Scale so the loud part (frames within 30 dB of the loudest) has RMS ``ACTIVE_RMS``.

    The acoustic model's scores depend on level; a quiet or loud recording is
    brought to the level its training speech had.
    """
    level = active_level(x)
    if level <= 0:
        return x
    y = x.astype(np.float64) * (ACTIVE_RMS / level)
    # Dither (triangular, 1 LSB): digitally silent frames otherwise have log energy -inf, far from
    # anything the model was trained on. Seeded, so a result does not vary between runs.
    rng = np.random.default_rng(len(x))
    y += rng.uniform(-DITHER, DITHER, len(y)) + rng.uniform(-DITHER, DITHER, len(y))
    if FLOOR_RMS > 0:
        quiet = np.repeat(frame_rms(y) < FLOOR_RMS, FRAME)
        quiet = np.concatenate([quiet, np.zeros(len(y) - len(quiet), bool)])[:len(y)]
        y[quiet] += pink_noise(len(y), rng)[quiet] * FLOOR_RMS
    return np.clip(np.round(y), -32767, 32767).astype(np.int16)


# ---------------------------------------------------------------------------- grammar

def spoken_phrases(d: Dictionary, part: str) -> dict[str, str]:
    """The phrases the grammar hears for ``part`` ('verb' or 'noun') -> the dictionary word each stands for."""
    table = d.verbs if part == 'verb' else d.nouns
    return {phrase: word for phrase, word in [*((w, w) for w in table), *d.synonyms.items()] if word in table}


def spoken_fillers(d: Dictionary, kind: str) -> list[str]:
    """The fillers of ``kind`` ('article' or 'polite', ``SPOKEN_FILLERS``) that dictionary ``d`` has."""
    return [w for w in SPOKEN_FILLERS[kind] if w in d.fillers]


def jsgf_grammar(d: Dictionary, without: tuple[str, str] | None = None) -> str:
    """The JSGF grammar of spoken verb-noun commands, from the dictionary.

    ``[please] <verb> [the] <noun> [please]``: every verb and noun with its
    synonyms, and of the dictionary's fillers only ``SPOKEN_FILLERS``. Each extra
    optional word is one more way to explain noise or a non-command as a command;
    with all of them, 26 of 40 non-command sentences were heard as commands. An
    article before the verb let "pull the cup" be heard as "the lift cup": without
    it 163 of the 243 tuning utterances were right, against 154.
    ``without`` ('verb' or 'noun', a dictionary word): the same grammar without that word and its
    synonyms, the competitor a heard command's verb or noun is held against (``Recognizer``).
    """
    def phrases(part):
        return sorted(p for p, w in spoken_phrases(d, part).items() if without != (part, w))
    verbs, nouns = phrases('verb'), phrases('noun')
    polite, article = spoken_fillers(d, 'polite'), spoken_fillers(d, 'article')
    pre = post = f'[{" | ".join(polite)}] ' if polite else ''
    art = f'[{" | ".join(article)}] ' if article else ''
    name = 'commands_' + d.name + (f'_without_{without[1]}' if without else '')
    lines = ['#JSGF V1.0;', f'grammar {re.sub(r"[^A-Za-z0-9_]", "_", name)};',
             f'public <command> = {pre}<verb> {art}<noun> {post}'.rstrip() + ';',
             '<verb> = ' + ' | '.join(verbs) + ';',
             '<noun> = ' + ' | '.join(nouns) + ';']
    return '\n'.join(lines) + '\n'


def _phone_loop_grammar() -> str:
    return ('#JSGF V1.0;\ngrammar phones;\npublic <speech> = <phone>+;\n<phone> = '
            + ' | '.join(f'ph_{p.lower()}' for p in PHONES) + ';\n')


@lru_cache(maxsize=1)
def _cmudict() -> dict[str, list[str]]:
    import pocketsphinx
    prons: dict[str, list[str]] = {}
    path = Path(pocketsphinx.get_model_path()) / 'en-us' / 'cmudict-en-us.dict'
    with open(path, encoding='utf-8') as f:
        for line in f:
            word, _, phones = line.partition(' ')
            prons.setdefault(ALTERNATIVE.sub('', word), []).append(phones.split('#')[0].strip())
    return prons


def pronunciation(word: str) -> str | None:
    """Phones of a single word: CMUdict's, else the fewest CMUdict words it splits into ("icub" = i + cub)."""
    prons = _cmudict()
    if word in prons:
        return prons[word][0]
    best: list[str] | None = None
    for i in range(1, len(word)):        # two or three known pieces
        head, tail = word[:i], word[i:]
        if head not in prons:
            continue
        if tail in prons:
            parts = [head, tail]
        else:
            parts = next(([head, tail[:j], tail[j:]] for j in range(1, len(tail))
                          if tail[:j] in prons and tail[j:] in prons), None)
        if parts and (best is None or len(parts) < len(best)):
            best = parts
    return ' '.join(prons[p][0] for p in best) if best else None


#: Vowels of CMUdict's phone set (``PHONES``).
VOWELS = frozenset('AA AE AH AO AW AY EH ER EY IH IY OW OY UH UW'.split())
#: The consonants after which British English accents say the "broad A" of "grasp" and "bath" (AA for AE).
BROAD_A_BEFORE = (('S', 'P'), ('S', 'T'), ('S', 'K'), ('F',), ('TH',), ('N', 'T'), ('N', 'S'))


def accent_variants(phones: str) -> list[str]:
    """Pronunciations of a word in the accents of England that CMUdict (US English) lacks, from its own:
    non-rhotic (no R unless a vowel follows: car K AA, hammer HH AE M AH, tractor T R AE K T AH) and with the
    broad A before S+P/T/K, F, TH, N+T/S (grasp G R AA S P). Each variant once, without ``phones`` itself."""
    p = phones.split()
    no_r = [x for i, x in enumerate(p)
            if not (x == 'R' and i > 0 and p[i - 1] in VOWELS and (i + 1 == len(p) or p[i + 1] not in VOWELS))]
    non_rhotic = [('AH' if x == 'ER' and i == len(no_r) - 1 else x) for i, x in enumerate(no_r)]
    broad = [('AA' if x == 'AE' and any(tuple(p[i + 1:i + 1 + len(c)]) == c for c in BROAD_A_BEFORE) else x)
             for i, x in enumerate(p)]
    out = []
    for v in (non_rhotic, broad):
        text = ' '.join(v)
        if text != phones and text not in out:
            out.append(text)
    return out


def grammar_words(d: Dictionary) -> list[str]:
    """The single words of the commands' grammar (``jsgf_grammar``): the verbs', nouns' and synonyms' words
    and the spoken fillers."""
    phrases = [*spoken_phrases(d, 'verb'), *spoken_phrases(d, 'noun'),
               *(w for words in SPOKEN_FILLERS.values() for w in words if w in d.fillers)]
    return sorted({w for phrase in phrases for w in phrase.split()})


def missing_words(d: Dictionary) -> list[str]:
    """Words of the dictionary the recogniser has no pronunciation for."""
    return sorted({w for phrase in d.vocabulary() for w in phrase.split() if pronunciation(w) is None})


# ---------------------------------------------------------------------------- recogniser

class Recognizer:
    """Recognises one utterance at a time against the dictionary's grammar."""

    def __init__(self, dictionary: Dictionary, threshold: float | None = None,
                 min_posterior: float | None = None, acoustic: str | Path = DEFAULT_ACOUSTIC,
                 variants: bool = ACCENT_VARIANTS, listener: str | Path = DEFAULT_LISTENER):
        import pocketsphinx

        from .acoustic import model_dir

        self.dictionary = dictionary
        missing = missing_words(dictionary)
        if missing:
            raise ValueError(f'no pronunciation for {missing}: CMUdict lacks them and they do not split into '
                             f'known words; spell them as separate words in the dictionary')
        # bestpath off: the lattice pass truncates FSG hypotheses; topn 16: more Gaussians, better scores.
        # compallsen (ALL_SENONES): each frame's scores are then normalised by the same best senone in every
        # search, so the path scores of the rivals and the phone loop compare; scoring only the active ones, a
        # smaller grammar's best path could outscore the full grammar's.
        self.decoder = pocketsphinx.Decoder(lm=None, bestpath=False, topn=16, compallsen=ALL_SENONES,
                                            loglevel='FATAL', logfn=os.devnull,
                                            hmm=str(model_dir(acoustic)))
        self.acoustic = acoustic
        known = _cmudict()
        extra = [(w, pronunciation(w)) for phrase in dictionary.vocabulary() for w in phrase.split()
                 if w not in known]
        if variants:   # "car(2)" K AA beside CMUdict's "car" K AA R: the grammar takes either
            for w in grammar_words(dictionary):
                prons = known.get(w) or [pronunciation(w)]
                new = [v for pron in prons for v in accent_variants(pron) if v not in prons]
                extra += [(f'{w}({len(prons) + i + 1})', v)
                          for i, v in enumerate(dict.fromkeys(new))]
        extra += [(f'ph_{p.lower()}', p) for p in PHONES]
        for i, (word, phones) in enumerate(extra):
            self.decoder.add_word(word, phones, i == len(extra) - 1)
        self.grammar = jsgf_grammar(dictionary)
        self.decoder.add_jsgf_string('command', self.grammar)
        # The rivals' searches: the grammar without one verb or one noun (and its synonyms).
        self._parser = CommandParser(dictionary)
        self._without = {}
        for part, table in (('verb', dictionary.verbs), ('noun', dictionary.nouns)):
            for i, word in enumerate(table):
                self._without[part, word] = f'without_{part}_{i}'
                self.decoder.add_jsgf_string(f'without_{part}_{i}', jsgf_grammar(dictionary, (part, word)))
        self.decoder.add_jsgf_string('phones', _phone_loop_grammar())
        self._logmath = self.decoder.get_logmath()
        # Cepstral mean at the start of every utterance: otherwise the decoder carries it over from the
        # last one and a result depends on what was heard before.
        self._cmn = os.environ.get('MTRNN_CMN') or self.decoder.get_cmn()
        self.listener = None if str(listener) == 'grammar' else _listener(dictionary, listener)
        # What decides which command was said, in words: 'net', a network file, or 'grammar'.
        self.listener_name = 'grammar' if self.listener is None else str(listener)
        # None: the listener's own (``defaults``).
        default_threshold, default_posterior = defaults(self.listener_name)
        self.threshold = default_threshold if threshold is None else threshold
        self.min_posterior = default_posterior if min_posterior is None else min_posterior   # verb's and noun's

    def recognise_file(self, path: str | Path) -> Recognition:
        return self.recognise(load_wav(path))

    def recognise(self, samples: np.ndarray) -> Recognition:
        """One utterance, 16 kHz mono int16 (see ``to_model_audio``)."""
        x = np.asarray(samples, dtype=np.int16)
        if len(x) < FRAME * 10 or frame_rms(x).max() < SILENCE_RMS:
            return Recognition(None, 0.0, 'silence: no sound above -60 dBFS')
        level = 20 * np.log10(frame_rms(x) + 1.0)
        swing = float(level[level > level.max() - 30].std())
        if swing < MIN_SWING_DB:
            return Recognition(None, 0.0, f'not speech: a steady sound (level varies by {swing:.1f} dB; '
                                          f'speech rises and falls with its syllables)')
        heard_audio, x = x, normalise(x)
        _, phone_score, phone_segs = self._decode('phones', x)
        speech = np.zeros(len(x) // FRAME + 2, bool)
        for word, start, end in phone_segs:
            if word.startswith('ph_'):
                speech[start:end + 1] = True
        speech_frames = int(speech.sum())
        speech_s = speech_frames / 100
        if speech_frames < MIN_SPEECH_S * 100:
            return Recognition(None, 0.0, f'no speech: {speech_s:.2f} s of speech-like sound', speech_s=speech_s)
        text, score, segs = self._decode('command', x)
        if not text:
            return Recognition(None, 0.0, 'not a command: the speech fits no verb-noun command', speech_s=speech_s)
        quiet = np.zeros_like(speech)
        for word, start, end in segs:
            if word.startswith(('<', '[', '+')):
                quiet[start:end + 1] = True
        unexplained = float((speech & quiet).sum()) / speech_frames
        ratio = (score - phone_score) / speech_frames
        confidence = _logistic((ratio - CONF_CENTRE) / CONF_SCALE)
        facts = dict(heard=text, speech_s=speech_s, margin=ratio, unexplained=unexplained)
        if unexplained > MAX_UNEXPLAINED:
            return Recognition(None, confidence, f'not a command: heard {text!r} but {unexplained:.0%} of the '
                                                 f'speech is outside the grammar', **facts)
        if confidence < self.threshold:
            return Recognition(None, confidence, f'low confidence {confidence:.2f} < {self.threshold:.2f} '
                                                 f'for {text!r}', **facts)
        if self.listener is not None:
            text, (verb, noun), (p_verb, p_noun), rivals = self._which_command_net(heard_audio)
            if text is None:
                facts.update(verb_posterior=p_verb, noun_posterior=p_noun)
                return Recognition(None, confidence, f'not a command: the {" and the ".join(rivals)} '
                                                     f'{"is" if len(rivals) == 1 else "are"} no word of the '
                                                     f'dictionary (nearest command {facts["heard"]!r})', **facts)
        else:
            text, (verb, noun), (p_verb, p_noun), rivals = self._which_command(x, text, score)
        facts.update(heard=text, verb_posterior=p_verb, noun_posterior=p_noun, rivals=rivals)
        unsure = [f'{word!r} or ' + ('a word the dictionary lacks' if rival == OTHER else repr(rival))
                  for word, rival, p in ((verb, rivals[0], p_verb), (noun, rivals[1], p_noun))
                  if p < self.min_posterior]
        if unsure:
            return Recognition(None, confidence, f'heard {" and ".join(unsure)} (posterior {min(p_verb, p_noun):.2f} '
                                                 f'< {self.min_posterior:.2f}); say it again', **facts)
        return Recognition(text, confidence, f'heard {text!r} (confidence {confidence:.2f}, verb {p_verb:.2f}, '
                                             f'noun {p_noun:.2f})', **facts)

    def _words(self, text: str) -> tuple[str, str]:
        parsed = self._parser.parse(text)
        return parsed.verb_word, parsed.noun_word

    def _which_command(self, x: np.ndarray, text: str, score: float
                       ) -> tuple[str, tuple[str, str], tuple[float, float], tuple[str, str]]:
        """The best command among the grammar's (``text``, ``score``) and its rivals' (the best without its
        verb, the best without its noun); its verb and noun, their posteriors, and their closest rivals."""
        scores, words = {text: score}, {text: self._words(text)}
        searched = set()
        while True:
            best = max(scores, key=scores.get)
            todo = [key for key in zip(('verb', 'noun'), words[best]) if key not in searched]
            if not todo:
                break
            for key in todo:                 # the rivals of the best so far (again where a rival beat it)
                searched.add(key)
                rival, rival_score, _ = self._decode(self._without[key], x)
                if rival:
                    scores[rival] = max(rival_score, scores.get(rival, -math.inf))
                    words.setdefault(rival, self._words(rival))
        posteriors, rivals = [], []
        for part in (0, 1):
            others = [t for t in scores if words[t][part] != words[best][part]]
            rival = max(others, key=scores.get) if others else None
            posteriors.append(_logistic((scores[best] - scores[rival]) / POSTERIOR_SCALE) if rival else _logistic(50))
            rivals.append(words[rival][part] if rival else '')
        return best, words[best], (posteriors[0], posteriors[1]), (rivals[0], rivals[1])

    def _which_command_net(self, x: np.ndarray):
        """``_which_command``'s answer from the listener network: the command of its most likely verb and
        noun, their posteriors and their runners-up; the text None (and in place of the rivals, which parts)
        where the most likely verb or noun is a word the dictionary lacks."""
        best, posteriors, rivals = [], [], []
        for p in self.listener.posteriors(x, self.dictionary):
            ranked = sorted(p, key=p.get, reverse=True)
            best.append(ranked[0])
            posteriors.append(p[ranked[0]])
            rivals.append(ranked[1])
        lacking = tuple(part for part, word in zip(('verb', 'noun'), best) if word == OTHER)
        if lacking:
            return None, tuple(best), tuple(posteriors), lacking
        article = next(iter(spoken_fillers(self.dictionary, 'article')), '')
        return ' '.join(w for w in (best[0], article, best[1]) if w), tuple(best), tuple(posteriors), tuple(rivals)

    def _decode(self, search: str, x: np.ndarray) -> tuple[str, float, list[tuple[str, int, int]]]:
        d = self.decoder
        d.activate_search(search)
        d.set_cmn(self._cmn)
        d.start_utt()
        d.process_raw(x.tobytes(), full_utt=True)
        d.end_utt()
        hyp = d.hyp()
        if hyp is None or not hyp.hypstr:
            return '', -math.inf, []
        # The path score (acoustic and grammar, normalised per frame by the search) comes back as a
        # probability in pocketsphinx's log domain; take the log again.
        score = self._logmath.log(hyp.score) if hyp.score > 0 else -1e12
        # A word said in one of its variants ("car(2)") stands for the word.
        return (ALTERNATIVE.sub('', hyp.hypstr), float(score),
                [(ALTERNATIVE.sub('', s.word), s.start_frame, s.end_frame) for s in d.seg()])


def defaults(listener: str | Path) -> tuple[float, float]:
    """The confidence threshold and the least posterior of the verb and of the noun for ``listener`` ('grammar',
    'net' or a network file)."""
    return (DEFAULT_THRESHOLD, MIN_POSTERIOR) if str(listener) == 'grammar' else (NET_THRESHOLD, NET_MIN_POSTERIOR)


def _listener(d: Dictionary, setting: str | Path):
    """The listener network of ``setting`` ('net': the shipped one, or a file) for dictionary ``d``; None
    (the grammar's rivals decide) where the shipped one lacks some of ``d``'s words."""
    from .command_net import SHIPPED, Listener
    listener = Listener(SHIPPED if str(setting) == 'net' else setting)
    if listener.fits(d):
        return listener
    if str(setting) == 'net':      # a dictionary of your own: its words are heard without further work
        return None
    raise ValueError(f'the listener network {listener.path} knows the verbs {listener.config.verbs[:-1]} and the '
                     f'nouns {listener.config.nouns[:-1]}, not all of dictionary {d.name!r}\'s: train one for it '
                     f'(`mtrnn-lang train-listener --dictionary-file ... --out FILE`) or use the grammar\'s '
                     f'rivals (listener: grammar)')


def _logistic(z: float) -> float:
    """1 / (1 + e^-z), for z clamped to +-50 (a confidence or a posterior)."""
    return 1.0 / (1.0 + math.exp(-min(max(z, -50.0), 50.0)))


# ---------------------------------------------------------------------------- microphone

def utterances(chunks, threshold_db: float = 12.0, hangover_s: float = 0.6, max_s: float = 8.0):
    """Split a stream of 16 kHz int16 chunks into utterances by energy over the noise floor.

    Yields each utterance (with 0.1 s before and after) once it is followed by
    ``hangover_s`` of quiet, or reaches ``max_s``.
    """
    floor = None
    active: list[np.ndarray] = []
    pre: list[np.ndarray] = []
    quiet = 0
    for chunk in chunks:
        for f in np.array_split(chunk, max(1, len(chunk) // FRAME)):
            level = float(np.sqrt((f.astype(np.float64) ** 2).mean())) + 1.0
            floor = level if floor is None else min(max(floor, 1.0) * 1.002, level) if not active else floor
            loud = level > max(floor, SILENCE_RMS) * 10 ** (threshold_db / 20)
            if active:
                active.append(f)
                quiet = 0 if loud else quiet + 1
                if quiet * FRAME >= hangover_s * RATE or sum(map(len, active)) >= max_s * RATE:
                    # Keep 0.1 s of the quiet that ended it, as a recording of one command would.
                    yield np.concatenate(active[:len(active) - max(0, quiet - 10)])
                    active, pre, quiet = [], [], 0
            elif loud:
                active = pre + [f]
            else:
                pre = (pre + [f])[-10:]
    if active:
        yield np.concatenate(active)
