"""Benchmark figures of the speech recogniser, on audio spoken by espeak-ng (a Debian package)."""
from __future__ import annotations

import itertools
import shutil
import subprocess

import numpy as np

from . import Figure

# Two speaking rates of espeak-ng's US English voice (words per minute).
VOICES = (('en-us', 160), ('en-us', 200))
NON_COMMANDS = (
    'what time is it', 'hello robot how are you today', 'open the door', 'turn on the lights',
    'the weather is nice', 'fly the kite', 'throw me a banana', 'where is the ball', 'sing me a song',
    'good morning everybody', 'I would like a cup of tea', 'stop', 'one two three four five',
    'can you hear me', 'bring the newspaper', 'dance with me', 'close the window please',
    'what is your name', 'the quick brown fox jumps over the lazy dog', 'thank you very much')


def speak(text: str, voice: str = 'en-us', speed: int = 160) -> tuple[np.ndarray, int]:
    """espeak-ng's rendering of ``text``: (int16 samples, rate)."""
    if shutil.which('espeak-ng') is None:
        raise RuntimeError('espeak-ng is not installed; `make setup` installs it as root (apt-get install espeak-ng)')
    wav = subprocess.run(['espeak-ng', '-v', voice, '-s', str(speed), '--stdout', text],
                         check=True, capture_output=True).stdout
    # --stdout writes a header with an open-ended length; the data follow the 44-byte header.
    rate = int.from_bytes(wav[24:28], 'little')
    return np.frombuffer(wav[44:len(wav) // 2 * 2], '<i2'), rate


def noise_clips(seconds: float = 2.0, seed: int = 0) -> dict[str, np.ndarray]:
    """Non-speech 16 kHz clips: silence, noises, tones, babble and reversed speech."""
    from ..language.speech import RATE, to_model_audio
    rng = np.random.default_rng(seed)
    t = np.arange(int(seconds * RATE)) / RATE
    white = rng.normal(0, 1, len(t))
    pink = np.fft.irfft(np.fft.rfft(white) / np.sqrt(np.arange(len(t) // 2 + 1) + 1), len(t))
    brown = np.cumsum(white)
    babble = np.zeros(len(t))
    for sentence in NON_COMMANDS[:3]:   # three talkers at once
        x = to_model_audio(*speak(sentence, 'en-us', 170))[:len(t)]
        babble[:len(x)] += x / 2
    clips = {'silence': np.zeros(len(t)), 'white noise': white * 3000, 'pink noise': pink / pink.std() * 3000,
             'brown noise': (brown - brown.mean()) / brown.std() * 3000,
             'tone 440 Hz': np.sin(2 * np.pi * 440 * t) * 12000,
             'chirp 200-3000 Hz': np.sin(2 * np.pi * (200 * t + 1400 * t ** 2 / seconds)) * 12000,
             'square 300 Hz': np.sign(np.sin(2 * np.pi * 300 * t)) * 8000,
             'babble of three sentences': babble,
             'reversed "push the cup"': to_model_audio(*speak('push the cup'))[::-1].astype(float)}
    return {k: np.clip(v, -32768, 32767).astype(np.int16) for k, v in clips.items()}


def speech_figures() -> list[Figure]:
    """speech.command_accuracy and speech.false_commands."""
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
        parsed = parser.parse(result.text) if result.text else None
        ok = bool(parsed and parsed.accepted and (parsed.verb_word, parsed.noun_word) == (verb, noun))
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
    for m in misses:
        print(f'  missed {m}')
    for f in false:
        print(f'  false command {f}')
    return [Figure('speech.command_accuracy', 100.0 * right / total, '%', '>= 95',
                   f'{right}/{total}: the {len(d.verbs)}x{len(d.nouns)} "VERB the NOUN" commands, {voices}; '
                   f'exact = the parser gets the spoken verb and noun'),
            Figure('speech.false_commands', float(len(false)), 'commands', '<= 0',
                   f'{len(NON_COMMANDS)} non-command sentences (voices alternating) and '
                   f'{len(clips)} silence/noise/tone/babble clips; any command heard counts')]
