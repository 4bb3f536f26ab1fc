"""speech node: audio (WAV file or microphone) -> /command (String), or a rejection on /command_status.

A WAV file is recognised at start (parameter ``wav_file``), whenever that
parameter is set (`ros2 param set /speech wav_file cmd.wav`, a SetParameters
service call) and for each path published on ``~/wav`` (std_msgs/String). With
``microphone: true`` it listens continuously through ``capture_command``; no
capture device is a log line, and the node keeps serving files.
"""
from __future__ import annotations

import shlex
import subprocess
import threading
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.node import Node
from std_msgs.msg import String

from icub_sim_bridge.names import Key, Topic
from icub_sim_bridge.node_main import declare, guarded, spin
from icub_sim_bridge.status import make_status

from ..language import dictionary, speech

CAPTURE = 'sox -q -d -t raw -r 16000 -c 1 -b 16 -e signed-integer -'


def capture_devices() -> list[str]:
    """ALSA capture devices ('cardC-devD'), from /proc/asound/pcm; empty when there are none."""
    try:
        lines = Path('/proc/asound/pcm').read_text().splitlines()
    except OSError:
        return []
    return [line.split(':')[0].strip() for line in lines if 'capture' in line]


class SpeechNode(Node):
    """Recognises utterances and publishes confident ones as commands."""

    def __init__(self):
        super().__init__('speech')
        name = declare(self, 'dictionary', '9x9', 'dictionary whose commands are recognised', read_only=True)
        path = declare(self, 'dictionary_file', '', "'' = the bundled dictionary; or your own YAML", read_only=True)
        own = ' (-1.0: the listener\'s own, net {} / grammar {})'
        threshold = float(declare(self, 'confidence_threshold', -1.0, 'publish only recognitions at least this '
                                  'confident' + own.format(speech.NET_THRESHOLD, speech.DEFAULT_THRESHOLD),
                                  read_only=True, low=-1.0, high=1.0))
        sure = float(declare(self, 'min_posterior', -1.0, 'publish only commands whose verb and noun each have this '
                             'posterior (the network\'s; the grammar\'s: against the closest rival)'
                             + own.format(speech.NET_MIN_POSTERIOR, speech.MIN_POSTERIOR),
                             read_only=True, low=-1.0, high=1.0))
        model = declare(self, 'acoustic_model', speech.DEFAULT_ACOUSTIC, "adapted (pocketsphinx's model adapted to "
                        "the commands), bundled, or a folder from `mtrnn-lang adapt-speech`", read_only=True)
        if model == 'adapted':
            self.get_logger().info('acoustic model: the adapted one (built once into the cache if missing, about '
                                   'a minute; `make setup` builds it)')
        listener = declare(self, 'listener', speech.DEFAULT_LISTENER, "which command was said: net (the shipped "
                           "listener network), grammar (the grammar's rival searches), or a network file from "
                           "`mtrnn-lang train-listener`", read_only=True)
        self.recognizer = speech.Recognizer(dictionary.load(name, path or None), None if threshold < 0 else threshold,
                                            None if sure < 0 else sure, model, listener=listener)
        self.command_pub = self.create_publisher(String, Topic.COMMAND, 10)
        self.status_pub = self.create_publisher(DiagnosticStatus, Topic.COMMAND_STATUS, 10)
        self.create_subscription(String, '~/wav', guarded(self, lambda msg: self.recognise_file(msg.data),
                                                          self._reject), 10)
        self._lock = threading.Lock()
        wav = declare(self, 'wav_file', '', 'a WAV file to recognise, now and whenever this is set')
        self.add_post_set_parameters_callback(self._on_parameters)
        r = self.recognizer
        self.get_logger().info(f'listening for the {name} dictionary (listener {r.listener_name}, confidence '
                               f'threshold {r.threshold:.2f}, min posterior {r.min_posterior:.2f}); WAV paths on '
                               f'{self.resolve_topic_name("~/wav")} or parameter wav_file')
        if wav:
            self.recognise_file(wav)
        self._capture = None
        if declare(self, 'microphone', False, 'listen continuously through capture_command', read_only=True):
            self._start_microphone(declare(self, 'capture_command', CAPTURE, 'command that writes 16 kHz mono '
                                           's16le audio to its standard output', read_only=True))

    def _on_parameters(self, params) -> None:
        for p in params:
            if p.name == 'wav_file' and p.value:
                self.recognise_file(p.value)

    def recognise_file(self, path: str) -> None:
        try:
            audio = speech.load_wav(path)
        except speech.AudioError as exc:
            self.get_logger().error(str(exc))
            self._reject(f'cannot read audio: {exc}', **{Key.FILE: path})
            return
        self.publish_result(self.recognise(audio), **{Key.FILE: path})

    def recognise(self, audio: np.ndarray) -> speech.Recognition:
        with self._lock:  # one decoder, used from the executor and the microphone thread
            return self.recognizer.recognise(audio)

    def publish_result(self, result: speech.Recognition, **where) -> None:
        if result.accepted:
            self.get_logger().info(f'{result.reason}; publishing on {Topic.COMMAND}')
            self.command_pub.publish(String(data=result.text))
        else:
            self.get_logger().warning(f'no command: {result.reason}')
            self._reject(result.reason, **{Key.HEARD: result.heard, Key.CONFIDENCE: f'{result.confidence:.2f}'},
                         **where)

    def _reject(self, message: str, **values) -> None:
        self.status_pub.publish(make_status(self.get_name(), False, message, **values))

    def _start_microphone(self, command: str) -> None:
        if command == CAPTURE and not capture_devices():
            self.get_logger().warning('microphone: no capture device (/proc/asound/pcm lists none); '
                                      'recognising WAV files only')
            return
        try:
            self._capture = subprocess.Popen(shlex.split(command), stdout=subprocess.PIPE,
                                             stderr=subprocess.DEVNULL)
        except OSError as exc:
            self.get_logger().warning(f'microphone: cannot start {command!r} ({exc}); recognising WAV files only')
            return
        self.get_logger().info(f'microphone: listening through {command!r}')
        threading.Thread(target=self._listen, daemon=True).start()

    def _listen(self) -> None:
        stream = self._capture.stdout
        for utterance in speech.utterances(_until_empty(stream)):
            self.publish_result(self.recognise(utterance), **{Key.SOURCE: 'microphone'})
        self.get_logger().info('microphone: capture ended')

    def destroy_node(self):
        if self._capture is not None and self._capture.poll() is None:
            self._capture.terminate()
        return super().destroy_node()


def _until_empty(stream, size: int = 3200):
    while True:
        data = stream.read(size)
        if not data:
            return
        yield np.frombuffer(data[:len(data) // 2 * 2], np.int16)


def main(args=None):
    spin(SpeechNode, args)


if __name__ == '__main__':
    main()
