"""Adapt the speech recogniser's acoustic model to recordings of your own voice, microphone and room.

FOLDER holds the recordings: NAME.wav (any rate and channel count), each with
the words spoken in NAME.txt beside it (e.g. "please lift the ball"), every
verb and noun at least once (the default model learnt from 1944 utterances).
The words are trusted, not checked against the audio. The bundled US English
model is MAP-adapted to them (SphinxTrain's bw and map_adapt, from the pstrain
package) and written to --out; use it with `mtrnn-lang listen --acoustic DIR`
or the speech node's acoustic_model parameter.

Without FOLDER: build the recogniser's default model ('adapted': the bundled
model adapted to the commands in espeak-ng's tuning voices) into the cache if
it is not there yet (`make setup` does), and print where it is.
"""
from __future__ import annotations

import sys
from pathlib import Path


def add_arguments(parser):
    parser.add_argument('folder', nargs='?', type=Path, metavar='FOLDER',
                        help='recordings: NAME.wav with the words in NAME.txt (default: build the default model)')
    parser.add_argument('--out', type=Path, default=None,
                        help='the adapted model folder to write (needed with FOLDER; must not exist yet)')


def run(args) -> int:
    from ..language import acoustic, speech
    try:
        if args.folder is None:
            print(acoustic.default_adapted(progress=sys.stderr.isatty()))
            return 0
        if args.out is None:
            print('error: give --out DIR, the folder for the adapted model', file=sys.stderr)
            return 2
        if str(args.out) in acoustic.NAMED:
            print(f'error: {args.out} names a model the recogniser knows (--acoustic {args.out}); choose another '
                  f'folder name', file=sys.stderr)
            return 2
        recordings = list(acoustic.recordings_in(args.folder))
        model = acoustic.adapt(recordings, args.out, log=lambda m: print(m, file=sys.stderr)).resolve()
    except (acoustic.AdaptationError, speech.AudioError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    print(f'{model}: the bundled model adapted to {len(recordings)} recordings; '
          f'mtrnn-lang listen --acoustic {model}')
    return 0
