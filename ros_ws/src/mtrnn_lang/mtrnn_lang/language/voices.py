"""Synthetic voices: the commands spoken by espeak-ng (a Debian package) in many accents, variants, rates and
noise levels, for the speech bench, the tests and the acoustic model's adaptation (``acoustic``)."""
from __future__ import annotations

import itertools
import shutil
import subprocess

import numpy as np

# Voices for `speech.voices_exact` and `speech.wrong_commands`: espeak-ng's English accents, each with voice
# variants (espeak-ng -v ACCENT+VARIANT), at rates RATES, clean and in noise. The recogniser's settings were
# chosen on 'tuning' only; the figures are on 'unseen', voices that no choice looked at.
VOICE_GROUPS = {
    'tuning': (('en-us', 'en-gb-x-rp', 'en-029', 'en-gb-scotland'), ('', 'm1', 'm3', 'f1', 'f3', 'klatt')),
    'unseen': (('en-gb', 'en-gb-x-gbclan', 'en-gb-x-gbcwmd', 'en-us-nyc'), ('m2', 'm5', 'm7', 'f2', 'f4', 'klatt3')),
    # Speakers of the tuning accents in neither of the other groups nor 'adaptation': the acoustic model's
    # adaptation data are chosen on them.
    'validation': (('en-us', 'en-gb-x-rp', 'en-029', 'en-gb-scotland'),
                   ('m4', 'm6', 'f5', 'klatt2', 'klatt4', 'adam', 'john', 'linda')),
    # More speakers of the tuning accents, for adapting the acoustic model to (``acoustic``; measured on
    # 'validation', not adopted: the default adapts to 'tuning').
    'adaptation': (('en-us', 'en-gb-x-rp', 'en-029', 'en-gb-scotland'),
                   ('', 'm1', 'm3', 'f1', 'f3', 'klatt', 'm8', 'klatt5', 'klatt6', 'paul', 'robert', 'steph',
                    'edward', 'david', 'belinda', 'quincy')),
}
# Every voice variant of espeak-ng 1.51 but its whispers (the listener network learns from those of no group
# above but 'tuning' and 'adaptation': ``command_net.training_voices``).
VARIANTS = ('Alex Alicia Andrea Andy Annie AnxiousAndy Demonic Denis Diogo Gene Gene2 Henrique Hugo Jacky Lee '
            'Marco Mario Michael Mike Nguyen RicishayMax RicishayMax2 RicishayMax3 Storm Tweaky '
            'UniRobot adam anika anikaRobot announcer antonio aunty belinda benjamin boris caleb croak david ed '
            'edward edward2 f1 f2 f3 f4 f5 fast grandma grandpa gustave iven iven2 iven3 iven4 john kaukovalta '
            'klatt klatt2 klatt3 klatt4 klatt5 klatt6 linda m1 m2 m3 m4 m5 m6 m7 m8 marcelo max michel miguel '
            'norbert pablo paul pedro quincy rob robert robosoft robosoft2 robosoft3 robosoft4 robosoft5 '
            'robosoft6 robosoft7 robosoft8 sandro shelby steph steph2 steph3 travis victor zac').split()
RATES = (130, 145, 160, 175, 190, 205, 220)   # words per minute
NOISE_SNR_DB = (None, 20, 10)                 # clean, and pink noise at these signal-to-noise ratios
PHRASINGS = ('{verb} the {noun}', 'please {verb} the {noun}', '{verb} {noun}')


def spoken_commands(group: str, seed: int = 0, accent: str | None = None):
    """Each 9x9 command once per noise level, in a voice, rate and phrasing drawn for it from ``group`` (with
    ``accent``: the group's variants of that accent only): dicts of text, verb, noun, voice, rate and snr (None:
    clean)."""
    from . import dictionary
    d = dictionary.load('9x9')
    rng = np.random.default_rng([seed, list(VOICE_GROUPS).index(group)])
    for snr in NOISE_SNR_DB:
        for verb, noun in itertools.product(d.verbs, d.nouns):
            voice = draw_voice(group, rng, accent)
            text = PHRASINGS[rng.integers(len(PHRASINGS))].format(verb=verb, noun=noun)
            yield dict(text=text, verb=verb, noun=noun, voice=voice, rate=int(RATES[rng.integers(len(RATES))]),
                       snr=snr)


def draw_voice(group: str, rng: np.random.Generator, accent: str | None = None) -> str:
    """An espeak-ng voice of ``group``: one of its accents (or ``accent``) with one of its variants ('' : the
    accent's own)."""
    accents, variants = VOICE_GROUPS[group]
    variant = variants[rng.integers(len(variants))]
    drawn = accents[rng.integers(len(accents))]       # drawn all the same, so that the rest of the draw stays
    return (accent or drawn) + (f'+{variant}' if variant else '')


def in_noise(samples: np.ndarray, snr_db: float | None, seed: int = 0, pad_s: float = 0.3) -> np.ndarray:
    """16 kHz speech with ``pad_s`` of room before and after, in pink noise ``snr_db`` below the speech's
    level (its frames within 30 dB of the loudest, as the recogniser measures it); None: no noise."""
    from .speech import RATE, active_level, pink_noise
    x = np.concatenate([np.zeros(int(pad_s * RATE)), samples.astype(np.float64), np.zeros(int(pad_s * RATE))])
    if snr_db is not None:
        x += pink_noise(len(x), np.random.default_rng(seed)) * active_level(samples) * 10 ** (-snr_db / 20)
    return np.clip(np.round(x), -32768, 32767).astype(np.int16)


def _need_espeak() -> None:
    if shutil.which('espeak-ng') is None:
        raise RuntimeError('espeak-ng is not installed; `make setup` installs it as root (apt-get install espeak-ng)')


def speak(text: str, voice: str = 'en-us', speed: int = 160, pitch: int = 50) -> tuple[np.ndarray, int]:
    """espeak-ng's rendering of ``text`` at ``speed`` words per minute and ``pitch`` (0-99, espeak-ng's
    default 50): (int16 samples, rate)."""
    _need_espeak()
    wav = subprocess.run(['espeak-ng', '-v', voice, '-s', str(speed), '-p', str(pitch), '--stdout', text],
                         check=True, capture_output=True).stdout
    # --stdout writes a header with an open-ended length; the data follow the 44-byte header.
    rate = int.from_bytes(wav[24:28], 'little')
    return np.frombuffer(wav[44:len(wav) // 2 * 2], '<i2'), rate


# Vowels an accent may say in place of another (espeak-ng's English phoneme names): the near ones on the
# vowel chart, as English accents differ (STRUT said as FOOT, TRAP as BATH, FLEECE shortened, ...).
VOWEL_SHIFTS = {
    'V': ('U', '@', '0', 'a'), 'U': ('u:', 'V'), 'u:': ('U', 'ju:'), 'a': ('E', 'A:', 'aa'), 'aa': ('a', 'A:'),
    'A:': ('a', '0', 'A@'), 'A@': ('A:', 'a'), '0': ('O:', 'A:', 'V'), 'O:': ('0', 'oU', 'O@'),
    'oU': ('O:', '@U', 'o@'), 'i:': ('I', 'i@'), 'I': ('i:', 'E', '@'), 'E': ('a', 'I', 'eI'), 'eI': ('E', 'aI'),
    'aI': ('OI', 'eI', 'A:'), 'OI': ('aI', 'O:'), '3': ('3:', '@', 'a#'), '3:': ('3', 'O:'), '@': ('V', 'a#', 'I2'),
}


def phonemes(texts: list[str], voice: str = 'en-us') -> list[list[list[str]]]:
    """espeak-ng's phonemes of each text in ``voice``'s accent: per text, per word, its phoneme names (a stress
    mark ' or , before a stressed vowel), from one run of espeak-ng for them all."""
    _need_espeak()
    out = subprocess.run(['espeak-ng', '-v', voice, '-x', '-q', '--sep= '], input='\n\n'.join(texts) + '\n',
                         check=True, capture_output=True, text=True).stdout
    lines = [line.strip() for line in out.splitlines() if line.strip()]
    if len(texts) > 1 and len(lines) != len(texts):     # a text espeak-ng split in two: one run for each
        return [phonemes([t], voice)[0] for t in texts]
    if len(texts) == 1:
        lines = ['  '.join(lines)]
    return [[w.split() for w in line.split('  ')] for line in lines]


VOWEL_MOVE = 0.3    # an accented utterance's chance of moving each of its vowels (``shifted``), unless told


def shifted(words: list[list[str]], rng: np.random.Generator, share: float = VOWEL_MOVE) -> list[list[str]]:
    """``words``' phonemes with each vowel of VOWEL_SHIFTS changed, with probability ``share``, to one of its
    neighbours (stress kept): the same words in another accent."""
    out = []
    for word in words:
        new = []
        for p in word:
            stress, vowel = (p[0], p[1:]) if p[:1] in ("'", ',') else ('', p)
            if vowel in VOWEL_SHIFTS and rng.random() < share:
                others = VOWEL_SHIFTS[vowel]
                p = stress + others[rng.integers(len(others))]
            new.append(p)
        out.append(new)
    return out


def spoken(words: list[list[str]]) -> str:
    """Phonemes as espeak-ng's input ([[...]]): what ``speak`` says as they are."""
    return '[[' + ' '.join(''.join(w) for w in words) + ']]'


def espeak_version() -> str:
    """espeak-ng's version line ('' when it is not installed): what the synthetic voices depend on."""
    if shutil.which('espeak-ng') is None:
        return ''
    return subprocess.run(['espeak-ng', '--version'], capture_output=True, text=True).stdout.strip()
