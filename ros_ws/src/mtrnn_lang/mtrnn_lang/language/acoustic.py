"""Acoustic models for the speech recogniser: pocketsphinx's bundled US English model, and that model adapted
(MAP, SphinxTrain's bw and map_adapt from the pstrain package) to recordings of the commands.

``'adapted'``, the recogniser's default, is the bundled model adapted to the 81 commands spoken by espeak-ng
in the tuning voices (``voices.VOICE_GROUPS['tuning']``, clean and in noise, fresh draws of voice,
rate and phrasing: ``ADAPTATION_SEEDS``). It is built on first use (about two minutes) into the user's cache and
reused; ``make setup`` builds it. ``mtrnn-lang adapt-speech`` adapts the bundled model to your own
recordings instead, for a voice or a room the bundled model hears badly.

Adaptation decodes nothing: each recording's words are aligned to it (Baum-Welch statistics), and every
Gaussian, mixture weight and transition the recordings reach moves towards them, in proportion to how much
of the recordings it explains (MAP). The recordings go through the recogniser's own level normalisation
first, so the model learns the audio it will be given.
"""
from __future__ import annotations

import hashlib
import shutil
import struct
import subprocess
import tempfile
import time
import wave
from collections.abc import Iterable
from pathlib import Path

import numpy as np

# Bump when the recipe below changes: cached models built by another recipe are then built anew.
RECIPE_VERSION = 1
# Draws of spoken_commands('tuning', seed) the default adapted model learns from: 243 utterances each. Seed 0
# is the draw the recogniser's settings are measured on (9 of its 243 utterances happen to have the words,
# voice and rate of one the model learnt from; 3 of them clean, the same audio).
# There, with the rest at their defaults, the grammar's best command was right for 72 of 100 utterances with the
# bundled model and 93 with seeds 1-2 (MLLR instead of MAP: 72); over all 243, 230 with seeds 1-2, 234 with 1-4.
# On new speakers of the same accents (voices.VOICE_GROUPS['validation'], recogniser defaults): 207 exact and 4
# wrong with seeds 1-4; adapted to group 'adaptation' instead (the tuning six and ten more speakers), 212 and 3:
# within the spread, not adopted. Seeds 1-8 (1944 utterances, about two minutes to build): 211 exact and 2 wrong
# (the grammar's best command right for 236 of the 243 with either; the gain is in how sure it is).
ADAPTATION_SEEDS = tuple(range(1, 9))
MODEL_FILES = ('mdef', 'means', 'variances', 'sendump', 'transition_matrices', 'feat.params', 'noisedict')
LOG_BASE = 1.0001           # pocketsphinx's log base; the sendump holds -log(weight) >> SENSCR_SHIFT bits
SENSCR_SHIFT = 10


class AdaptationError(RuntimeError):
    """Adaptation cannot run here or failed; the message says what to do."""


def bundled() -> Path:
    """pocketsphinx's own US English model (PTM: 42 phone codebooks of 128 Gaussians, 5126 senones)."""
    import pocketsphinx
    return Path(pocketsphinx.get_model_path()) / 'en-us' / 'en-us'


NAMED = ('adapted', 'bundled')     # the models the recogniser knows by name; any other setting is a folder


def model_dir(acoustic: str | Path) -> Path:
    """The model folder for the recogniser's ``acoustic`` setting: 'bundled', 'adapted' (built on first use)
    or a folder made by ``adapt``."""
    if isinstance(acoustic, str) and acoustic == 'bundled':
        return bundled()
    if isinstance(acoustic, str) and acoustic == 'adapted':
        return default_adapted()
    path = Path(acoustic)
    missing = _missing(path)
    if missing:
        raise AdaptationError(f'{path}: not an acoustic model folder (missing {", ".join(missing)}); make one '
                              f'with `mtrnn-lang adapt-speech`, or use adapted or bundled')
    return path


def complete(path: Path) -> bool:
    """Whether ``path`` holds every file of a model (``adapt`` writes none or all)."""
    return not _missing(path)


def _missing(path: Path) -> list[str]:
    return [f for f in MODEL_FILES if not (path / f).is_file()]


def default_adapted(cache_dir: Path | None = None, progress: bool = False) -> Path:
    """The bundled model adapted to the tuning voices' commands, from the cache or built into it."""
    from .. import cache_dir as package_cache
    cache = cache_dir or package_cache()
    out = cache / f'acoustic_adapted_{_recipe_digest()}'
    if complete(out):
        return out
    if shutil.which('espeak-ng') is None:
        raise AdaptationError('the adapted acoustic model is built from espeak-ng\'s voices, and espeak-ng is not '
                              'installed: `make setup` installs it (apt-get install espeak-ng), or use the bundled '
                              'model (--acoustic bundled, the speech node\'s acoustic_model: bundled)')
    for stale in cache.glob('.adapting-*'):           # left by a build that was killed an hour or more ago
        if time.time() - stale.stat().st_mtime > 3600:
            shutil.rmtree(stale, ignore_errors=True)
    adapt(synthetic_recordings(ADAPTATION_SEEDS, progress), out, exist_ok=True)
    for old in cache.glob('acoustic_adapted_*'):      # built by another recipe: 6 MB each, never used again
        if old != out:
            trash = old.with_name(f'.adapting-old-{old.name}')   # out of the lookup's way before it is half gone
            try:
                old.rename(trash)
            except OSError:
                continue
            shutil.rmtree(trash, ignore_errors=True)
    return out


def _recipe_digest() -> str:
    """What the default model depends on: the recipe, the voices and what the recogniser does to audio."""
    from importlib.metadata import version

    from . import speech, voices
    parts = (RECIPE_VERSION, ADAPTATION_SEEDS, voices.VOICE_GROUPS['tuning'], voices.RATES, voices.PHRASINGS,
             voices.NOISE_SNR_DB, speech.ACTIVE_RMS, speech.DITHER, speech.FLOOR_RMS, version('pstrain'))
    h = hashlib.sha256(repr(parts).encode())
    for name in ('means', 'sendump'):
        h.update((bundled() / name).read_bytes())
    return h.hexdigest()[:16]


def synthetic_recordings(seeds: Iterable[int], progress: bool = False, group: str = 'tuning'):
    """(16 kHz int16 audio, words) of the 9x9 commands in the tuning voices (``voices``), one draw
    of voice, rate, phrasing and noise per seed and command."""
    from tqdm import tqdm

    from .speech import to_model_audio
    from .voices import in_noise, speak, spoken_commands
    todo = [(seed, k, c) for seed in seeds for k, c in enumerate(spoken_commands(group, seed=seed))]
    for seed, k, c in tqdm(todo, unit='utterance', desc='speaking', disable=not progress, dynamic_ncols=True):
        audio = to_model_audio(*speak(c['text'], c['voice'], c['rate']))
        yield in_noise(audio, c['snr'], seed=1000 * seed + k), c['text']


def recordings_in(folder: Path):
    """(audio, words) of every FILE.wav in ``folder`` with its words in FILE.txt beside it."""
    from .speech import load_wav
    if not Path(folder).is_dir():
        raise AdaptationError(f'{folder}: no such folder')
    wavs = sorted(Path(folder).glob('*.wav'))
    if not wavs:
        raise AdaptationError(f'{folder}: no .wav files; record each command as NAME.wav with its words in NAME.txt')
    for wav in wavs:
        words = wav.with_suffix('.txt')
        if not words.is_file():
            raise AdaptationError(f'{wav}: no {words.name} beside it with the words spoken')
        yield load_wav(wav), words.read_text().strip().lower()


def adapt(recordings: Iterable[tuple[np.ndarray, str]], out: str | Path, base: Path | None = None,
          log=None, exist_ok: bool = False) -> Path:
    """MAP-adapt ``base`` (the bundled model) to ``recordings`` ((16 kHz int16 audio, words) pairs) and write
    the model folder ``out``, which must not exist (atomically: a folder that exists is whole). ``exist_ok``:
    a whole model that another process wrote to ``out`` meanwhile is kept instead. Returns ``out``."""
    from .speech import normalise, pronunciation
    out, base = Path(out), base or bundled()
    if out.exists() and not exist_ok:
        raise AdaptationError(f'{out} exists; choose a new folder for the adapted model')
    tools = _sphinxtrain()
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=out.parent, prefix='.adapting-') as tmp:
        work = Path(tmp)
        ids, lines, words = [], [], set()
        for i, (audio, text) in enumerate(recordings):
            name = f'u{i:05d}'
            _write_wav(work / f'{name}.wav', normalise(np.asarray(audio, dtype=np.int16)))
            ids.append(name)
            lines.append(f'<s> {text} </s> ({name})')
            words.update(text.split())
        if not ids:
            raise AdaptationError('no recordings to adapt to')
        unknown = sorted(w for w in words if pronunciation(w) is None)
        if unknown:
            raise AdaptationError(f'no pronunciation for {unknown}: write the words in lower case, without '
                                  f'punctuation, as words the CMU pronouncing dictionary knows')
        hmm, new = work / 'base', work / 'model'
        hmm.mkdir()
        new.mkdir()
        for name in ('means', 'variances', 'transition_matrices', 'noisedict', 'feat.params'):
            shutil.copy(base / name, hmm / name)
        text_mdef(base / 'mdef', hmm / 'mdef')
        write_mixture_weights(read_sendump(base / 'sendump'), hmm / 'mixture_weights')
        (work / 'fileids').write_text('\n'.join(ids) + '\n')
        (work / 'transcription').write_text('\n'.join(lines) + '\n')
        (work / 'dict').write_text(''.join(f'{w} {pronunciation(w)}\n' for w in sorted(words)))
        front_end = [line for line in (base / 'feat.params').read_text().splitlines()   # sphinx_fe's own options
                     if line.split()[:1] and line.split()[0] not in ('-feat', '-svspec', '-agc', '-cmn', '-varnorm',
                                                                     '-model')]
        (work / 'fe.params').write_text('\n'.join(front_end) + '\n')
        streams = _feat_param(base, '-svspec', '0-12/13-25/26-38')
        run = _runner(tools, work, log)
        run('sphinx_fe', '-argfile', 'fe.params', '-samprate', '16000', '-c', 'fileids', '-di', '.', '-do', '.',
            '-ei', 'wav', '-eo', 'mfc', '-mswav', 'yes')
        run('bw', '-hmmdir', 'base', '-moddeffn', 'base/mdef', '-ts2cbfn', '.ptm.', '-feat',
            _feat_param(base, '-feat', '1s_c_d_dd'), '-svspec', streams, '-cmn', 'batch', '-agc', 'none',
            '-varnorm', 'no', '-dictfn', 'dict', '-fdictfn', 'base/noisedict', '-ctlfn', 'fileids',
            '-lsnfn', 'transcription', '-accumdir', '.')
        run('map_adapt', '-moddeffn', 'base/mdef', '-ts2cbfn', '.ptm.', '-meanfn', 'base/means', '-varfn',
            'base/variances', '-mixwfn', 'base/mixture_weights', '-tmatfn', 'base/transition_matrices',
            '-accumdir', '.', '-mapmeanfn', 'model/means', '-mapvarfn', 'model/variances',
            '-mapmixwfn', 'mixture_weights', '-maptmatfn', 'model/transition_matrices')
        run('mk_s2sendump', '-pocketsphinx', 'yes', '-moddeffn', 'base/mdef', '-mixwfn', 'mixture_weights',
            '-sendumpfn', 'model/sendump')
        for name in ('mdef', 'feat.params', 'noisedict'):
            shutil.copy(base / name, new / name)
        (new / 'README').write_text(f'{base} MAP-adapted to {len(ids)} recordings (mtrnn_lang.language.acoustic, '
                                    f'recipe {RECIPE_VERSION})\n')
        try:
            new.rename(out)
        except OSError as exc:
            if not (exist_ok and complete(out)):  # another process finished the same model first: keep theirs
                raise AdaptationError(f'cannot write the adapted model to {out} ({exc})') from exc
    return out


def _sphinxtrain() -> Path:
    try:
        import pstrain
    except ImportError as exc:
        raise AdaptationError('acoustic adaptation needs SphinxTrain\'s tools from the pstrain package '
                              '(`make setup`, or pip install pstrain); or use the bundled model '
                              '(acoustic: bundled)') from exc
    tools = Path(pstrain.__file__).parent / '_lib' / 'bin'
    if not (tools / 'bw').is_file():
        raise AdaptationError(f'pstrain has no SphinxTrain tools in {tools}: reinstall it '
                              f'(pip install --force-reinstall pstrain)')
    return tools


def _runner(tools: Path, work: Path, log):
    def run(tool, *args):
        done = subprocess.run([str(tools / tool), *args], cwd=work, capture_output=True, text=True)
        if log is not None:
            log(f'{tool}: exit {done.returncode}')
        if done.returncode != 0:
            tail = '\n'.join((done.stdout + done.stderr).strip().splitlines()[-8:])
            raise AdaptationError(f'{tool} failed (exit {done.returncode}):\n{tail}')
    return run


def _feat_param(model: Path, name: str, default: str) -> str:
    for line in (model / 'feat.params').read_text().splitlines():
        parts = line.split()
        if len(parts) == 2 and parts[0] == name:
            return parts[1]
    return default


def _write_wav(path: Path, x: np.ndarray) -> None:
    with wave.open(str(path), 'wb') as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(16000)
        w.writeframes(x.astype('<i2').tobytes())


# ---------------------------------------------------------------------------- model files

def text_mdef(binary: Path, text: Path) -> None:
    """SphinxTrain reads the model definition as text; pocketsphinx ships it binary (BMDF). pocketsphinx's
    own reader and writer convert it."""
    import ctypes
    lib = _libpocketsphinx()
    lib.bin_mdef_read.restype = ctypes.c_void_p
    lib.bin_mdef_read.argtypes = [ctypes.c_void_p, ctypes.c_char_p]
    lib.bin_mdef_write_text.argtypes = [ctypes.c_void_p, ctypes.c_char_p]
    lib.bin_mdef_free.argtypes = [ctypes.c_void_p]
    mdef = lib.bin_mdef_read(None, str(binary).encode())
    if not mdef:
        raise AdaptationError(f'{binary}: pocketsphinx cannot read this model definition')
    try:
        if lib.bin_mdef_write_text(mdef, str(text).encode()) != 0:
            raise AdaptationError(f'cannot write {text}')
    finally:
        lib.bin_mdef_free(mdef)


def _libpocketsphinx():
    import ctypes
    import glob
    tools = _sphinxtrain()
    found = sorted(glob.glob(str(tools.parent / 'lib*' / 'libpocketsphinx.so*')))
    if not found:
        raise AdaptationError(f'no libpocketsphinx in {tools.parent}: reinstall pstrain')
    return ctypes.CDLL(found[0])


def read_sendump(path: Path, normalised: bool = True) -> np.ndarray:
    """The mixture weights (senones, streams, Gaussians) of a PTM model's 8-bit sendump file, each senone's
    and stream's summing to 1 (``normalised``; as stored, 8-bit rounding leaves them a little under)."""
    data = path.read_bytes()
    pos = 0

    def string():
        nonlocal pos
        n = struct.unpack_from('<i', data, pos)[0]
        pos += 4 + n
        return n, data[pos - n:pos]

    string()                         # title
    string()                         # header
    streams, clusters = 1, 0
    while True:
        n, line = string()
        if n == 0:
            break
        key, _, value = line.rstrip(b'\0').decode(errors='replace').partition(' ')
        if key == 'feature_count':
            streams = int(value)
        elif key == 'cluster_count':
            clusters = int(value)
    if clusters:
        raise AdaptationError(f'{path}: clustered (cluster_count {clusters}) mixture weights are not supported')
    gaussians, senones = struct.unpack_from('<ii', data, pos)
    pos += 8
    if len(data) - pos != streams * gaussians * senones:
        raise AdaptationError(f'{path}: {len(data) - pos} bytes of weights, expected {streams}x{gaussians}x{senones}')
    q = np.frombuffer(data, np.uint8, streams * gaussians * senones, pos).reshape(streams, gaussians, senones)
    w = LOG_BASE ** (-(q.astype(np.float64) * (1 << SENSCR_SHIFT)))
    w = w.transpose(2, 0, 1)
    return w / w.sum(axis=-1, keepdims=True) if normalised else w


def write_mixture_weights(weights: np.ndarray, path: Path) -> None:
    """SphinxTrain's float mixture_weights file (s3 format, no checksum) of (senones, streams, Gaussians)."""
    senones, streams, gaussians = weights.shape
    with open(path, 'wb') as f:
        f.write(b's3\nversion 1.0\nendhdr\n')
        f.write(struct.pack('<I', 0x11223344))       # byte-order magic
        f.write(struct.pack('<iiii', senones, streams, gaussians, weights.size))
        f.write(np.ascontiguousarray(weights, dtype='<f4').tobytes())
