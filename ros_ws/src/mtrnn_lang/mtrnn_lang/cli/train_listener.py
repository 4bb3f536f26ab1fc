"""Train the speech recogniser's listener network: the verb and noun of a spoken command, from espeak-ng voices.

The network (``language/command_net.py``: log-mel features, a convolution, a
bidirectional GRU and an attention-pooled head each for the verb and the noun,
with an 'other' class) learns from --utterances commands spoken by espeak-ng in
the tuning accents with every voice variant that neither the validation nor the
bench's unseen voices use, at 120-234 words/min, pitches 20-79, clean and in pink
noise at 30 to 5 dB SNR; a share of them has a word the dictionary lacks in place
of the verb or the noun, or is no command at all; with --vowel-shift, a share
is said with some vowels moved, as another accent would say them. To see how a
recipe copes with an accent it never heard, train with --leave-out-accent ACCENT
and measure with `mtrnn-lang listen --voices validation --accent ACCENT
--listener FILE`. Without --out it writes the
network the recogniser uses by default (mtrnn_lang/data/listener.pt, which the
project ships); `mtrnn-lang listen --listener FILE` and the speech node's
``listener`` parameter take another. About 40 minutes on one core (41 here, speaking
and training, beside another training and the tests on the machine's two cores).
"""
from __future__ import annotations

import sys
from pathlib import Path


def add_arguments(parser):
    from ..language.command_net import SHIPPED, ListenerConfig
    from ..language.voices import VOICE_GROUPS
    c = ListenerConfig()
    parser.add_argument('--out', type=Path, default=None,
                        help=f'the network file to write (default, for the bundled 9x9 dictionary only: {SHIPPED}, '
                             f'the shipped one)')
    parser.add_argument('--dictionary', default='9x9', help='dictionary name (default: %(default)s)')
    parser.add_argument('--dictionary-file', default=None, help='your own dictionary YAML')
    parser.add_argument('--utterances', type=int, default=c.utterances,
                        help='spoken commands to learn from (default: %(default)s)')
    parser.add_argument('--epochs', type=int, default=c.epochs, help='passes over them (default: %(default)s)')
    parser.add_argument('--seed', type=int, default=c.seed, help='the draw of voices and words (default: %(default)s)')
    parser.add_argument('--warp', type=float, default=c.warp,
                        help="scale each utterance's frequencies by up to 1 +- this, anew each epoch (another "
                             "speaker's vocal tract; default: %(default)s)")
    parser.add_argument('--stretch', type=float, default=c.stretch,
                        help="and its duration by up to 1 +- this (default: %(default)s)")
    parser.add_argument('--vowel-shift', type=float, default=c.vowel_shift,
                        help='share of the utterances said with some vowels moved to a neighbour, as another accent '
                             'would say them (default: %(default)s)')
    parser.add_argument('--vowel-move', type=float, default=c.vowel_move,
                        help="in the utterances --vowel-shift picks, each vowel's chance of moving "
                             "(default: %(default)s)")
    parser.add_argument('--leave-out-accent', action='append', default=[], metavar='ACCENT',
                        choices=VOICE_GROUPS['tuning'][0],
                        help='never hear this tuning accent (repeatable), to measure on it how the listener '
                             'copes with an accent it never heard: `mtrnn-lang listen --voices validation '
                             '--accent ACCENT --listener FILE`; needs --out')
    parser.add_argument('--threads', type=int, default=None, help='PyTorch threads (default: PyTorch\'s)')


def run(args) -> int:
    import shutil

    import torch

    from ..language import command_net, dictionary
    if shutil.which('espeak-ng') is None:
        print('error: the training speaks its commands with espeak-ng: apt-get install espeak-ng (`make setup` '
              'does it as root)', file=sys.stderr)
        return 2
    if args.threads:
        torch.set_num_threads(args.threads)
    d = dictionary.load(args.dictionary, args.dictionary_file)
    if args.out is None:
        if args.dictionary != '9x9' or args.dictionary_file or args.leave_out_accent:
            print('error: give --out FILE: only a listener for the bundled 9x9 dictionary that heard every tuning '
                  'accent replaces the shipped one', file=sys.stderr)
            return 2
        args.out = command_net.SHIPPED
    config = command_net.ListenerConfig(utterances=args.utterances, epochs=args.epochs, seed=args.seed,
                                        warp=args.warp, stretch=args.stretch, vowel_shift=args.vowel_shift,
                                        vowel_move=args.vowel_move,
                                        leave_out=args.leave_out_accent)
    # Bars on a terminal; in a log file (nohup, CI) a line per stage and epoch instead.
    result = command_net.train(d, args.out, config,
                               progress=True if sys.stderr.isatty() else lambda line: print(line, flush=True))
    print(f'{args.out}: trained on {config.utterances} utterances for {config.epochs} epochs in '
          f'{result["seconds"] / 60:.1f} min (loss {result["log"][-1]["loss"]:.3f}); '
          f'mtrnn-lang listen --listener {args.out}')
    return 0
