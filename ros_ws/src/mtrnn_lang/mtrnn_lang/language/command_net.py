"""A small neural listener for verb-noun commands: log-mel features, a convolution, a bidirectional GRU and
one attention-pooled head for the verb and one for the noun, each with an 'other' class.

It is a closed-vocabulary classifier (keyword spotting), trained with PyTorch on commands spoken by
espeak-ng in many voices, rates, pitches and noise levels (``training_utterances``), and on commands with a
word the dictionary lacks and sentences that are no command, which it learns to call 'other'. The
recogniser (``speech.Recognizer``, ``listener='net'``) keeps pocketsphinx's checks that there is speech and
that it sounds like a command, and takes the verb and the noun, with their posteriors, from this network.
Half the training's utterances are said with some vowels moved (``accented``), as other accents say them.

Plain logic, no ROS. ``mtrnn-lang train-listener`` trains one; the project ships one (``SHIPPED``).
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
from torch import nn

from .dictionary import Dictionary
from .speech import OTHER, RATE  # OTHER: the class of a word the dictionary lacks, or of no command at all
from .voices import VARIANTS, VOICE_GROUPS, VOWEL_MOVE, in_noise, phonemes, shifted, speak, spoken

N_MELS = 40
WINDOW = 400                 # 25 ms
HOP = 160                    # 10 ms
N_FFT = 512
NOISE_SEEDS = 1_000_000_000  # the training's noise seeds start here, far from the bench's (``training_set``)
SHIPPED = Path(__file__).resolve().parent.parent / 'data' / 'listener.pt'

# Words the training says in place of the verb or the noun, for the 'other' class. None of them is in the
# bench's near commands (bench.speech.NEAR_COMMANDS) or its non-commands; some sound like a dictionary word, but
# none the same as one in an accent: "pool" is gone, as Scottish English says "pull" and "pool" alike (a listener
# that never heard en-gb-scotland refused 27 of its 42 refused validation commands there as "pool").
OTHER_VERBS = ('kick', 'hold', 'shake', 'drag', 'press', 'squeeze', 'tap', 'wash', 'carry', 'stack', 'spin',
               'flip', 'roll', 'kiss', 'bite', 'hug', 'wave', 'pour', 'tilt', 'swing', 'poke', 'rub', 'clean',
               'draw', 'cut', 'tie', 'hide', 'find', 'take', 'give', 'put', 'get', 'place', 'catch', 'pat',
               'nudge', 'lick', 'list', 'look at', 'rest', 'grace', 'rich', 'bush', 'pinch', 'lock',
               'slice', 'slip', 'stride', 'ride', 'teach', 'punch', 'lead', 'leave', 'rise')
OTHER_NOUNS = ('plate', 'spoon', 'fork', 'knife', 'phone', 'shoe', 'sock', 'hat', 'lamp', 'clock', 'key',
               'ring', 'doll', 'duck', 'bear', 'train', 'truck', 'boat', 'plane', 'bike', 'apple', 'carrot',
               'brick', 'block', 'stick', 'stone', 'rock', 'bell', 'drum', 'horn', 'bag', 'basket', 'bucket',
               'glass', 'jar', 'mug', 'card', 'coin', 'cat', 'cop', 'carp', 'cab', 'bun', 'bass', 'bowling',
               'mode', 'model', 'tractors', 'hummer', 'hamster', 'cake', 'cupboard', 'spike', 'bull', 'boss',
               'cuff', 'cable', 'tube', 'trailer', 'gap', 'map', 'cape', 'coal', 'goal', 'pole', 'bold', 'cord')
# Words of sentences that are no command (none of the bench's non-commands' words but the dictionary's).
OTHER_WORDS = ('yes', 'no', 'maybe', 'here', 'there', 'go', 'come', 'water', 'coffee', 'big', 'small', 'red',
               'blue', 'green', 'seven', 'nine', 'ten', 'sit', 'down', 'up', 'look', 'happy', 'sad', 'evening',
               'night', 'house', 'garden', 'music', 'play', 'run', 'walk', 'his', 'her', 'they', 'we', 'hi',
               'said', 'went', 'school', 'friend', 'mother', 'father', 'eat', 'drink', 'sleep', 'bed')


@dataclass
class ListenerConfig:
    """The network and its training (``train``)."""
    channels: int = 128          # convolution channels
    hidden: int = 96             # GRU units per direction
    dropout: float = 0.1
    utterances: int = 24000      # training utterances, drawn anew from ``seed``
    epochs: int = 14
    batch: int = 64
    lr: float = 2e-3
    seed: int = 0
    warp: float = 0.0            # each utterance's frequencies scaled by up to 1 +- warp (a vocal tract's length)
    stretch: float = 0.0         # and its duration by up to 1 +- stretch, anew each epoch (``warped``)
    vowel_shift: float = 0.5     # share of utterances said with some vowels moved, as in another accent
    vowel_move: float = VOWEL_MOVE   # and in them, each vowel's chance of moving (``voices.shifted``)
    leave_out: list[str] = field(default_factory=list)   # tuning accents it never hears (``training_voices``)
    verbs: list[str] = field(default_factory=list)   # the dictionary's words, then OTHER (set by ``train``)
    nouns: list[str] = field(default_factory=list)
    phrases: dict[str, str] = field(default_factory=dict)   # every verb and noun phrase it heard -> its word


# ---------------------------------------------------------------------------- features

def _mel_edges() -> np.ndarray:
    """Hz: the bands' lower edges, then their centres and upper edges (each band's centre is the next one's
    lower edge), evenly spaced in mel from 60 to 7600 Hz."""
    def mel(f):
        return 2595 * np.log10(1 + f / 700)
    return 700 * (10 ** (np.linspace(mel(60), mel(7600), N_MELS + 2) / 2595) - 1)


def _mel_filters() -> np.ndarray:
    edges = _mel_edges()
    bins = np.fft.rfftfreq(N_FFT, 1 / RATE)
    lo, mid, hi = edges[:-2, None], edges[1:-1, None], edges[2:, None]
    return np.maximum(0, np.minimum((bins - lo) / (mid - lo), (hi - bins) / (hi - mid))).astype(np.float32)


MEL = _mel_filters()                                  # (N_MELS, N_FFT // 2 + 1)
HANN = np.hanning(WINDOW).astype(np.float32)


def log_mel(samples: np.ndarray) -> np.ndarray:
    """16 kHz int16 audio -> (frames, N_MELS) log-mel energies of the audio brought to one level (its loud part's,
    as the recogniser measures it), each band's mean over the utterance removed (cepstral mean normalisation's
    counterpart: the channel's colour drops out)."""
    from .speech import ACTIVE_RMS, active_level
    level = active_level(np.asarray(samples))
    x = np.asarray(samples, np.float32) * np.float32(ACTIVE_RMS / level / 32768.0 if level > 0 else 1 / 32768.0)
    if len(x) < WINDOW:
        x = np.pad(x, (0, WINDOW - len(x)))
    n = 1 + (len(x) - WINDOW) // HOP
    frames = np.lib.stride_tricks.sliding_window_view(x, WINDOW)[::HOP][:n] * HANN
    power = np.abs(np.fft.rfft(frames, N_FFT)) ** 2
    feats = np.log(power @ MEL.T + 1e-8)
    return (feats - feats.mean(axis=0)).astype(np.float32)


# ---------------------------------------------------------------------------- the network

class CommandNet(nn.Module):
    def __init__(self, config: ListenerConfig):
        super().__init__()
        c = config
        self.config = c
        self.conv = nn.Sequential(nn.Conv1d(N_MELS, c.channels, 5, padding=2), nn.ReLU(),
                                  nn.Conv1d(c.channels, c.channels, 5, stride=2, padding=2), nn.ReLU())
        self.gru = nn.GRU(c.channels, c.hidden, batch_first=True, bidirectional=True)
        self.drop = nn.Dropout(c.dropout)
        self.attend = nn.Linear(2 * c.hidden, 2)            # one attention per head: verb, noun
        self.verb = nn.Linear(2 * c.hidden, len(c.verbs))
        self.noun = nn.Linear(2 * c.hidden, len(c.nouns))

    def forward(self, feats: torch.Tensor, lengths: torch.Tensor, targets: tuple | None = None):
        """feats (batch, frames, N_MELS), lengths (batch,) -> verb and noun logits; with targets (verb, noun
        class indices), also the mean cross-entropy of the two."""
        h = self.conv(feats.transpose(1, 2)).transpose(1, 2)            # (batch, frames / 2, channels)
        steps = torch.clamp((lengths + 1) // 2, min=1, max=h.shape[1])
        packed = nn.utils.rnn.pack_padded_sequence(h, steps.cpu(), batch_first=True, enforce_sorted=False)
        h, _ = self.gru(packed)
        h, _ = nn.utils.rnn.pad_packed_sequence(h, batch_first=True, total_length=feats.shape[1] // 2 +
                                                feats.shape[1] % 2)
        h = self.drop(h)                                                  # (batch, steps, 2 hidden)
        mask = torch.arange(h.shape[1])[None, :] < steps[:, None]
        weights = self.attend(h).masked_fill(~mask[..., None], -1e9).softmax(dim=1)   # (batch, steps, 2)
        pooled = torch.einsum('bsh,bsk->bkh', h, weights)                # (batch, 2, 2 hidden)
        logits = self.verb(pooled[:, 0]), self.noun(pooled[:, 1])
        if targets is None:
            return logits
        loss = (nn.functional.cross_entropy(logits[0], targets[0]) +
                nn.functional.cross_entropy(logits[1], targets[1])) / 2
        return logits, loss


def batch_of(feats: list[np.ndarray]) -> tuple[torch.Tensor, torch.Tensor]:
    """Utterances' features, padded with zeros (the bands' means) to the longest: (feats, lengths)."""
    lengths = torch.tensor([len(f) for f in feats])
    out = torch.zeros(len(feats), int(lengths.max()), N_MELS)
    for i, f in enumerate(feats):
        out[i, :len(f)] = torch.from_numpy(f)
    return out, lengths


class Listener:
    """A trained CommandNet: ``posteriors(samples)`` -> ({verb: p}, {noun: p}), OTHER among the keys."""

    def __init__(self, path: str | Path = SHIPPED):
        path = Path(path)
        if not path.exists():
            raise FileNotFoundError(f'{path}: no listener network; train one with `mtrnn-lang train-listener`')
        try:
            state = torch.load(path, map_location='cpu', weights_only=True)
            self.config = ListenerConfig(**state['config'])
            self.net = CommandNet(self.config)
            self.net.load_state_dict(state['model'])
        except Exception as exc:      # a truncated file, another kind of checkpoint, another version's network
            raise ValueError(f'{path}: not a listener network ({exc}); train one with `mtrnn-lang '
                             f'train-listener`') from exc
        self.net.eval()
        self.path = path

    def fits(self, d: Dictionary) -> bool:
        """Whether the network heard every verb and noun of ``d``, and every synonym of theirs meaning the same
        word (it may know more)."""
        return known_phrases(d).items() <= self.config.phrases.items()

    @torch.no_grad()
    def posteriors(self, samples: np.ndarray, d: Dictionary | None = None
                   ) -> tuple[dict[str, float], dict[str, float]]:
        """The verb's and the noun's posterior distributions over the words the network knows and OTHER;
        with ``d``, over ``d``'s words and OTHER (the words ``d`` lacks count as OTHER)."""
        feats, lengths = batch_of([log_mel(samples)])
        out = []
        for classes, logits, table in zip((self.config.verbs, self.config.nouns), self.net(feats, lengths),
                                          (d.verbs, d.nouns) if d else (None, None)):
            p = dict(zip(classes, logits.softmax(-1)[0].tolist()))
            if table is not None:
                p = {**{w: p[w] for w in table}, OTHER: sum(v for w, v in p.items() if w not in table)}
            out.append(p)
        return out[0], out[1]


# ---------------------------------------------------------------------------- training data

def classes(d: Dictionary) -> tuple[list[str], list[str]]:
    """The network's verb and noun classes for dictionary ``d``: its words, then OTHER."""
    return [*d.verbs, OTHER], [*d.nouns, OTHER]


def known_phrases(d: Dictionary) -> dict[str, str]:
    """Every phrase of ``d`` that says a verb or a noun (synonyms too) -> the word it stands for."""
    from .speech import spoken_phrases
    return {**spoken_phrases(d, 'verb'), **spoken_phrases(d, 'noun')}


def training_voices(leave_out=()) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The accents and variants the listener learns from: the tuning accents but ``leave_out`` with every
    espeak-ng variant that neither the validation nor the unseen voices use (``voices.VOICE_GROUPS``)."""
    held = {v for group in ('validation', 'unseen') for v in VOICE_GROUPS[group][1]}
    accents = tuple(a for a in VOICE_GROUPS['tuning'][0] if a not in leave_out)
    if not accents:
        raise ValueError(f'leaving out {", ".join(leave_out)} leaves no accent to learn from')
    return accents, tuple(v for v in ('', *VARIANTS) if v not in held)


def training_utterances(d: Dictionary, count: int, seed: int, other_share: float = 0.3, leave_out=()):
    """``count`` utterances to learn from (in ``training_voices(leave_out)``): dicts of text, verb and noun
    class, voice, rate, pitch and snr. A share ``other_share`` has a word the dictionary lacks in place of the
    verb, the noun or both (class OTHER)."""
    from .speech import SPOKEN_FILLERS, spoken_phrases
    rng = np.random.default_rng([seed, 7])
    accents, variants = training_voices(leave_out)
    verbs, nouns = spoken_phrases(d, 'verb'), spoken_phrases(d, 'noun')
    verb_phrases, noun_phrases = sorted(verbs), sorted(nouns)
    polite, article = SPOKEN_FILLERS['polite'], SPOKEN_FILLERS['article']
    known = set(d.vocabulary())      # a word of your dictionary is never 'other'
    other_verbs, other_nouns, other_words = (tuple(w for w in words if w not in known)
                                             for words in (OTHER_VERBS, OTHER_NOUNS, OTHER_WORDS))

    def pick(seq):
        return seq[rng.integers(len(seq))]
    for _ in range(count):
        kind = rng.random()
        verb, noun = pick(verb_phrases), pick(noun_phrases)
        verb_class, noun_class = verbs[verb], nouns[noun]
        if kind < other_share / 3:
            verb, verb_class = pick(other_verbs), OTHER
        elif kind < 2 * other_share / 3:
            noun, noun_class = pick(other_nouns), OTHER
        if 2 * other_share / 3 <= kind < other_share:    # no command: other words, perhaps with a noun
            words = [pick(other_words + other_verbs + other_nouns) for _ in range(rng.integers(1, 6))]
            verb_class = OTHER
            if rng.random() < 0.4:
                words.insert(int(rng.integers(len(words) + 1)), noun)
            else:
                noun_class = OTHER
            text = ' '.join(words)
        else:
            text = ' '.join(w for w in (pick(polite) if rng.random() < 0.3 else '', verb,
                                        pick(article) if rng.random() < 0.6 else '', noun,
                                        pick(polite) if rng.random() < 0.1 else '') if w)
        variant = pick(variants)
        yield dict(text=text, verb=verb_class, noun=noun_class,
                   voice=pick(accents) + (f'+{variant}' if variant else ''), rate=int(rng.integers(120, 235)),
                   pitch=int(rng.integers(20, 80)), snr=pick((None, None, 30, 20, 15, 10, 5)))


def accented(d: Dictionary, said: list[dict], share: float, seed: int, move: float = VOWEL_MOVE) -> list[str]:
    """What to say for each of ``said``: its text, or for a share ``share`` of them its phonemes with each vowel
    moved with probability ``move`` (``voices.shifted``), as another accent would say them; a moved word that
    would sound as another word the training says (``cup`` as ``cop``) keeps its own vowels."""
    from .speech import SPOKEN_FILLERS
    words = sorted({w for phrase in (*d.vocabulary(), *OTHER_VERBS, *OTHER_NOUNS, *OTHER_WORDS,
                                     *(f for fillers in SPOKEN_FILLERS.values() for f in fillers))
                    for w in phrase.split()})
    def plain(word):          # a word's phonemes without stress marks
        return tuple(p.lstrip("',") for p in word)
    out = [u['text'] for u in said]
    for accent in sorted({u['voice'].partition('+')[0] for u in said}):
        sounds = {plain(ph[0]) for ph in phonemes(words, accent)}
        mine = [i for i, u in enumerate(said) if u['voice'].partition('+')[0] == accent
                and np.random.default_rng([seed, 17, i]).random() < share]
        for i, ph in zip(mine, phonemes([said[i]['text'] for i in mine], accent)):
            moved = shifted(ph, np.random.default_rng([seed, 19, i]), move)
            out[i] = spoken([new if plain(new) == plain(old) or plain(new) not in sounds else old
                             for old, new in zip(ph, moved)])
    return out


def training_set(d: Dictionary, count: int, seed: int, progress: bool = True, leave_out=(),
                 vowel_shift: float = 0.0, vowel_move: float = VOWEL_MOVE):
    """The features and class indices of ``training_utterances``: (list of arrays, verb tensor, noun tensor).
    ``progress``: a bar (True), none (False), or a function given a line of text when they are spoken."""
    from tqdm import tqdm

    from .speech import to_model_audio
    verbs, nouns = classes(d)
    feats, v, n = [], [], []
    said = list(training_utterances(d, count, seed, leave_out=leave_out))
    texts = accented(d, said, vowel_shift, seed, vowel_move) if vowel_shift else [u['text'] for u in said]
    start = time.time()
    for i, (u, text) in enumerate(tqdm(list(zip(said, texts)), desc='speaking', unit='utterance',
                                       disable=progress is not True, dynamic_ncols=True)):
        # Noise and room of their own: the bench's and the tuning's utterances draw their noise from seeds 0 on.
        audio = in_noise(to_model_audio(*speak(text, u['voice'], u['rate'], u['pitch'])), u['snr'],
                         seed=NOISE_SEEDS + seed * 1_000_003 + i,
                         pad_s=float(np.random.default_rng([seed, 13, i]).uniform(0.05, 0.5)))
        feats.append(log_mel(audio))
        v.append(verbs.index(u['verb']))
        n.append(nouns.index(u['noun']))
    if callable(progress):
        progress(f'spoke {count} utterances in {(time.time() - start) / 60:.1f} min')
    return feats, torch.tensor(v), torch.tensor(n)


# ---------------------------------------------------------------------------- training

MEL_CENTRES = _mel_edges()[1:-1]       # Hz, the bands' centres


def warped(feats: np.ndarray, freq: float, time: float) -> np.ndarray:
    """Log-mel features as another speaker would give them: the spectrum scaled by ``freq`` (vocal tract length
    perturbation: a formant at f Hz moves to freq * f) and the duration by ``time``."""
    out = feats
    if freq != 1.0:       # band k now shows what was at centre_k / freq
        source = np.interp(MEL_CENTRES / freq, MEL_CENTRES, np.arange(N_MELS))
        lo = np.clip(np.floor(source).astype(int), 0, N_MELS - 1)
        hi = np.minimum(lo + 1, N_MELS - 1)
        w = (source - lo).astype(np.float32)
        out = out[:, lo] * (1 - w) + out[:, hi] * w
    if time != 1.0:
        frames = max(1, int(round(len(out) * time)))
        source = np.linspace(0, len(out) - 1, frames)
        lo = np.floor(source).astype(int)
        hi = np.minimum(lo + 1, len(out) - 1)
        w = (source - lo).astype(np.float32)[:, None]
        out = out[lo] * (1 - w) + out[hi] * w
    return (out - out.mean(axis=0)).astype(np.float32)


def spec_augment(x: torch.Tensor, rng: torch.Generator) -> torch.Tensor:
    """Two frequency masks of up to 6 bands and two time masks of up to 8 frames per utterance."""
    x = x.clone()
    b, t, f = x.shape
    for _ in range(2):
        width = torch.randint(0, 7, (b,), generator=rng)
        start = (torch.rand(b, generator=rng) * (f - width)).long()
        band = torch.arange(f)[None, :]
        x.masked_fill_(((band >= start[:, None]) & (band < (start + width)[:, None]))[:, None, :], 0.0)
        width = torch.randint(0, 9, (b,), generator=rng)
        start = (torch.rand(b, generator=rng) * (t - width).clamp(min=1)).long()
        step = torch.arange(t)[None, :]
        x.masked_fill_(((step >= start[:, None]) & (step < (start + width)[:, None]))[:, :, None], 0.0)
    return x


def train(d: Dictionary, out: str | Path, config: ListenerConfig | None = None, progress: bool = True,
          data=None) -> dict:
    """Train a listener on ``d``'s commands and save it (atomically) to ``out``; returns its log. ``progress``:
    bars (True), nothing (False), or a function given a line of text per epoch (for a log file)."""
    from tqdm import tqdm
    config = config or ListenerConfig()
    config.verbs, config.nouns = classes(d)
    config.phrases = known_phrases(d)
    torch.manual_seed(config.seed)
    rng = torch.Generator().manual_seed(config.seed)
    start = time.time()
    feats, verbs, nouns = data or training_set(d, config.utterances, config.seed, progress, config.leave_out,
                                                config.vowel_shift, config.vowel_move)
    net = CommandNet(config)
    opt = torch.optim.AdamW(net.parameters(), lr=config.lr, weight_decay=1e-2)
    steps = config.epochs * math.ceil(len(feats) / config.batch)
    schedule = torch.optim.lr_scheduler.OneCycleLR(opt, config.lr, total_steps=steps, pct_start=0.1)
    sizes = np.array([len(f) for f in feats], np.float64)
    jitter = np.random.default_rng(config.seed)
    log = []
    bar = tqdm(total=steps, desc='training', unit='batch', disable=progress is not True, dynamic_ncols=True)
    for epoch in range(config.epochs):
        net.train()
        # Batches of similar length (padding wastes little), drawn anew each epoch: sorted by length give or
        # take 0.2 s, then shuffled.
        order = np.argsort(sizes + jitter.uniform(0, 20, len(sizes)))
        chunks = [order[i:i + config.batch] for i in range(0, len(order), config.batch)]
        total, heard = 0.0, 0
        for k in torch.randperm(len(chunks), generator=rng).tolist():
            idx = chunks[k]
            if config.warp or config.stretch:
                scale = 1 + (torch.rand(len(idx), 2, generator=rng) * 2 - 1) * torch.tensor([config.warp,
                                                                                            config.stretch])
                x, lengths = batch_of([warped(feats[i], float(f), float(t)) for i, (f, t) in zip(idx, scale)])
            else:
                x, lengths = batch_of([feats[i] for i in idx])
            _, loss = net(spec_augment(x, rng), lengths, (verbs[idx], nouns[idx]))
            opt.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(net.parameters(), 1.0)
            opt.step()
            schedule.step()
            total += loss.item() * len(idx)
            heard += len(idx)
            bar.update()
        log.append(dict(epoch=epoch + 1, loss=total / heard, utterances=heard, seconds=time.time() - start))
        bar.set_postfix(loss=f'{log[-1]["loss"]:.3f}')
        if callable(progress):
            progress(f'epoch {epoch + 1}/{config.epochs}: loss {log[-1]["loss"]:.3f} over {heard} utterances, '
                     f'{log[-1]["seconds"] / 60:.1f} min')
    bar.close()
    save(net, out, log)
    return {'log': log, 'seconds': time.time() - start}


def save(net: CommandNet, out: str | Path, log: list[dict]) -> None:
    """Write the network atomically: a reader sees the old file or the new one, never half of one."""
    import os
    import tempfile
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=out.name + '.', suffix='.tmp', dir=out.parent)
    try:
        with os.fdopen(fd, 'wb') as f:
            torch.save({'config': asdict(net.config), 'model': net.state_dict(), 'log': log}, f)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)          # mkstemp's 0600 would hide it from other users of an installed package
        os.replace(tmp, out)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
