"""Recognise a spoken command (WAV file, or the microphone) and print what was heard and the parser's answer.

With FILE.wav it recognises once; without, it listens to the microphone until
Ctrl-C. Recognition runs here, offline (pocketsphinx, grammar from the
dictionary). What is heard with enough confidence is published on /command and
the command parser's answer printed, as `send` does; when no parser answers
within --wait seconds, listen starts one of its own for as long as it runs
(--no-parser: print what was heard only).

With --voices GROUP it tunes instead: the 81 commands, clean and in noise at 20 and
10 dB, spoken in that group's espeak-ng voices (VOICE_GROUPS: tuning, validation,
adaptation), and commands with a word the dictionary lacks ("push the chair"),
recognised and counted (exact, wrong, rejected; the near commands accepted). The
recogniser's settings are chosen on these; the unseen voices are the bench's
(`mtrnn-lang bench --only speech`) and not offered here.

Exit status (file): 0 accepted, 1 not heard as a command or rejected, 2 no parser or unreadable file.
"""
from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path


def add_arguments(parser):
    from ..language import speech
    from ..language.speech import DEFAULT_THRESHOLD, MIN_POSTERIOR, NET_MIN_POSTERIOR, NET_THRESHOLD
    parser.add_argument('file', nargs='?', type=Path, metavar='FILE.wav',
                        help='PCM WAV, any rate and channel count (default: the microphone)')
    parser.add_argument('--threshold', type=float, default=None,
                        help='confidence (the grammar\'s acoustic score against a free phone loop\'s) below '
                             f'which nothing is published (default: {NET_THRESHOLD} with the listener network, '
                             f'{DEFAULT_THRESHOLD} with the grammar\'s rivals)')
    parser.add_argument('--min-posterior', type=float, default=None,
                        help='how sure the verb and the noun must each be, 0-1 (the listener network\'s posterior; '
                             'the grammar\'s: against the closest rival) '
                             f'(default: {NET_MIN_POSTERIOR} with the listener network, {MIN_POSTERIOR} with the '
                             f'grammar\'s rivals); lower accepts more and mishears more')
    parser.add_argument('--acoustic', default=None, metavar='MODEL',
                        help="acoustic model: adapted (the default: pocketsphinx's US English model adapted to "
                             "the commands), bundled (pocketsphinx's own), or a folder from `mtrnn-lang "
                             "adapt-speech` (your voice)")
    parser.add_argument('--listener', default=None, metavar='NET',
                        help="which command was said: net (the default: the listener network the project ships, "
                             "verb and noun posteriors), grammar (the grammar's rival searches), or a network "
                             "file from `mtrnn-lang train-listener`")
    parser.add_argument('--dictionary', default='9x9', help='dictionary name (default: %(default)s)')
    parser.add_argument('--dictionary-file', default=None, help='your own dictionary YAML')
    parser.add_argument('--wait', type=float, default=3.0,
                        help='seconds to look for a running parser before starting one (default: %(default)s)')
    parser.add_argument('--timeout', type=float, default=30.0,
                        help='seconds to wait for the parser\'s answer (default: %(default)s)')
    parser.add_argument('--no-parser', action='store_true', help='only print what was heard')
    parser.add_argument('--accent-variants', action='store_true', default=speech.ACCENT_VARIANTS,
                        help="also the pronunciations of England's accents that CMUdict (US English) lacks "
                             "(car K AA, grasp G R AA S P); measured on the validation voices, not adopted")
    parser.add_argument('--voices', choices=TUNING_GROUPS, default=None,
                        help='count the commands spoken in these espeak-ng voices (needs espeak-ng) instead of '
                             'listening')
    parser.add_argument('--accent', default=None, metavar='ACCENT',
                        help="with --voices: the group's voice variants in this one of its accents only (e.g. the "
                             "accent a listener was trained without: `mtrnn-lang train-listener "
                             "--leave-out-accent`)")
    parser.add_argument('--sweep', type=float, nargs='+', default=None, metavar='P',
                        help='with --voices: count at each of these least posteriors too, from one pass (it '
                             'recognises at the least of them; what is accepted at a higher one is what has both '
                             'posteriors at least that), for choosing --min-posterior')
    parser.add_argument('--json', type=Path, default=None, metavar='OUT.json',
                        help='with --voices: also write the counts and every utterance\'s outcome here')


#: The voice groups settings may be chosen on (``voices.VOICE_GROUPS`` less the bench's 'unseen').
TUNING_GROUPS = ('tuning', 'validation', 'adaptation')


def run(args) -> int:
    from ..language import acoustic, dictionary, speech
    from ..language.voices import VOICE_GROUPS
    if args.accent and (not args.voices or args.accent not in VOICE_GROUPS[args.voices][0]):
        print(f'error: --accent takes one of the accents of --voices GROUP (tuning, validation and adaptation: '
              f'{", ".join(VOICE_GROUPS["tuning"][0])})', file=sys.stderr)
        return 2
    if args.sweep and not args.voices:
        print('error: --sweep counts the voices of --voices GROUP; give a group', file=sys.stderr)
        return 2
    try:          # a sweep recognises at the least of its posteriors and counts the others from that pass
        recognizer = speech.Recognizer(dictionary.load(args.dictionary, args.dictionary_file), args.threshold,
                                       min(args.sweep) if args.sweep else args.min_posterior,
                                       args.acoustic or speech.DEFAULT_ACOUSTIC,
                                       variants=args.accent_variants,
                                       listener=args.listener or speech.DEFAULT_LISTENER)
    except (acoustic.AdaptationError, FileNotFoundError, ValueError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    if args.voices:
        return _voices(recognizer, args.voices, args.json, args.accent, args.sweep or ())
    if args.file is not None:
        try:
            results = [recognizer.recognise_file(args.file)]
        except speech.AudioError as exc:
            print(f'error: {exc}', file=sys.stderr)
            return 2
    else:
        results = _microphone(recognizer)
        if results is None:
            return 2
    if args.no_parser:
        code = 1
        for r in results:
            print(_heard(r), flush=True)
            code = 0 if r.accepted else 1
        return code
    return _with_parser(args, results)


def _voices(recognizer, group: str, out: Path | None, accent: str | None = None, sweep=()) -> int:
    import json
    import shutil

    from ..bench.speech import counted, heard_commands, near_commands, near_heard, said_as, tally, tuning_non_commands
    from ..language.command_parser import CommandParser
    from ..language.voices import VOICE_GROUPS, spoken_commands
    if shutil.which('espeak-ng') is None:
        print('error: --voices needs espeak-ng (apt-get install espeak-ng; `make setup` does it as root)',
              file=sys.stderr)
        return 2
    accents, variants = VOICE_GROUPS[group]
    accents = (accent,) if accent else accents
    print(f'{group} voices: {", ".join(accents)} with variants {", ".join(v or "(own)" for v in variants)}; '
          f'acoustic model {recognizer.acoustic}; listener {recognizer.listener_name}', flush=True)
    results = heard_commands(recognizer, CommandParser(recognizer.dictionary), spoken_commands(group, accent=accent),
                             progress=True)
    counts = tally(results)
    for level, c in counts.items():
        print(f'  {counted(level, c)}')
    for r in results:
        if r['outcome'] != 'exact':
            print(f'  {r["outcome"]}: {r["text"]!r} ({r["voice"]}, {r["rate"]} wpm, {r["snr"] or "clean"}): '
                  f'{r["heard"]}')
    near = near_heard(recognizer, near_commands(group=group, accent=accent))
    print(f'  near commands accepted: {len(near)}' + ''.join(f'\n    {said_as(n)}' for n in near))
    said = list(tuning_non_commands(group, accent=accent))
    non = near_heard(recognizer, said)
    print(f'  sentences that are no command accepted: {len(non)} of {len(said)}'
          + ''.join(f'\n    {said_as(n)}' for n in non))
    swept = swept_counts(results, near, non, sweep)
    for row in swept:
        print(f'  least posterior {row["posterior"]:.2f}: exact {row["exact"]}/{len(results)}, wrong {row["wrong"]}, '
              f'near commands accepted {row["near"]}, no command accepted {row["non_commands"]}')
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps({'group': group, 'accent': accent, 'acoustic': str(recognizer.acoustic),
                                   'listener': recognizer.listener_name, 'counts': counts,
                                   'min_posterior': recognizer.min_posterior, 'sweep': swept,
                                   'near_accepted': near, 'non_commands_accepted': non, 'utterances': results},
                                  indent=1) + '\n')
    return 0


def swept_counts(results: list[dict], near: list[dict], non: list[dict], sweep) -> list[dict]:
    """For each least posterior of ``sweep``, what a recogniser that needs it would have counted of the utterances
    one at a lower least posterior heard (``heard_commands``' results, the near commands and the sentences that
    are no command it accepted): exact, wrong, near and non_commands. An utterance's checks before the
    posteriors do not depend on the least posterior, so it is accepted at p when both its posteriors reach p."""
    return [{'posterior': p,
             **{k: sum(r['outcome'] == k and min(r['posteriors']) >= p for r in results) for k in ('exact', 'wrong')},
             'near': sum(n['posterior'] >= p for n in near), 'non_commands': sum(n['posterior'] >= p for n in non)}
            for p in sorted(sweep)]


def _heard(r) -> str:
    return f'heard {r.text!r} (confidence {r.confidence:.2f})' if r.accepted else f'no command: {r.reason}'


def _microphone(recognizer):
    import shlex
    import subprocess

    from ..language.speech import utterances
    from ..nodes.speech_node import CAPTURE, _until_empty, capture_devices
    if not capture_devices():
        print('error: no microphone (no capture device in /proc/asound/pcm); give a FILE.wav', file=sys.stderr)
        return None
    proc = subprocess.Popen(shlex.split(CAPTURE), stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
    print('listening; Ctrl-C to stop', flush=True)

    def results():
        try:
            for utterance in utterances(_until_empty(proc.stdout)):
                yield recognizer.recognise(utterance)
        finally:
            proc.terminate()
    return results()


def _with_parser(args, results) -> int:
    import rclpy

    from ..nodes.graph_client import CommandClient
    from ..nodes.launch import DEFAULT_PARAMS, Graph

    rclpy.init()
    node = rclpy.create_node(f'mtrnn_lang_listen_{os.getpid()}')
    own = None
    logs = tempfile.TemporaryDirectory(prefix='mtrnn_lang_listen_')
    try:
        client = CommandClient(node)
        looked = False
        code = 1
        for r in results:
            print(_heard(r), flush=True)
            if not r.accepted:
                code = 1
                continue
            if not looked and not client.wait_for_parser(args.wait):
                print('no command parser running; starting one', flush=True)
                own = Graph(DEFAULT_PARAMS, log_dir=Path(logs.name)).start(['command_parser'])
            looked = True
            code = client.ask(r.text, args.timeout)
            if own is not None and own.dead():
                print(f'the command parser died; its log:\n{(Path(logs.name) / "command_parser.log").read_text()}')
                return 2
        return code
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        if own is not None:
            own.stop()
        logs.cleanup()
