"""Recognise a spoken command (WAV file, or the microphone) and print what was heard and the parser's answer.

With FILE.wav it recognises once; without, it listens to the microphone until
Ctrl-C. Recognition runs here, offline (pocketsphinx, grammar from the
dictionary). What is heard with enough confidence is published on /command and
the command parser's answer printed, as `send` does; when no parser answers
within --wait seconds, listen starts one of its own for as long as it runs
(--no-parser: print what was heard only).

Exit status (file): 0 accepted, 1 not heard as a command or rejected, 2 no parser or unreadable file.
"""
from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path


def add_arguments(parser):
    from ..language.speech import DEFAULT_THRESHOLD, MIN_POSTERIOR
    parser.add_argument('file', nargs='?', type=Path, metavar='FILE.wav',
                        help='PCM WAV, any rate and channel count (default: the microphone)')
    parser.add_argument('--threshold', type=float, default=None,
                        help=f'confidence below which nothing is published (default: {DEFAULT_THRESHOLD})')
    parser.add_argument('--min-posterior', type=float, default=None,
                        help='how sure the verb and the noun must each be against their closest rival, 0-1 '
                             f'(default: {MIN_POSTERIOR}); lower accepts more and mishears more')
    parser.add_argument('--acoustic', default=None, metavar='MODEL',
                        help="acoustic model: adapted (the default: pocketsphinx's US English model adapted to "
                             "the commands), bundled (pocketsphinx's own), or a folder from `mtrnn-lang "
                             "adapt-speech` (your voice)")
    parser.add_argument('--dictionary', default='9x9', help='dictionary name (default: %(default)s)')
    parser.add_argument('--dictionary-file', default=None, help='your own dictionary YAML')
    parser.add_argument('--wait', type=float, default=3.0,
                        help='seconds to look for a running parser before starting one (default: %(default)s)')
    parser.add_argument('--timeout', type=float, default=30.0,
                        help='seconds to wait for the parser\'s answer (default: %(default)s)')
    parser.add_argument('--no-parser', action='store_true', help='only print what was heard')


def run(args) -> int:
    from ..language import acoustic, dictionary, speech

    try:
        recognizer = speech.Recognizer(dictionary.load(args.dictionary, args.dictionary_file),
                                       speech.DEFAULT_THRESHOLD if args.threshold is None else args.threshold,
                                       speech.MIN_POSTERIOR if args.min_posterior is None else args.min_posterior,
                                       args.acoustic or speech.DEFAULT_ACOUSTIC)
    except acoustic.AdaptationError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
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
