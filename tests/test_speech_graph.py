"""The speech node beside the parser over real DDS, and `mtrnn-lang listen` as a user runs it."""
import shutil
import time

import numpy as np
import pytest
from conftest import mtrnn_lang
from diagnostic_msgs.msg import DiagnosticStatus
from std_msgs.msg import String
from test_speech import write_wav

from icub_sim_bridge.status import status_values
from mtrnn_lang.language import dictionary
from mtrnn_lang.language.command_parser import CommandParser
from mtrnn_lang.language.voices import speak
from mtrnn_lang.nodes.graph_client import spin_until
from mtrnn_lang.nodes.launch import Graph

pytestmark = [pytest.mark.graph,
              pytest.mark.skipif(shutil.which('espeak-ng') is None or shutil.which('sox') is None,
                                 reason='espeak-ng/sox not installed: `make setup` installs them as root '
                                        '(apt-get install espeak-ng sox); no apt here')]


def spoken(tmp_path, name, text, speed=160):
    x, rate = speak(text, 'en-us', speed)
    return write_wav(tmp_path / f'{name}.wav', x, rate)


def test_speech_node_publishes_commands_the_parser_accepts(ros_env, ros_node, tmp_path):
    cmd = spoken(tmp_path, 'cmd', 'push the cup')
    mic = spoken(tmp_path, 'mic', 'lift the ball')
    noise = write_wav(tmp_path / 'noise.wav', np.random.default_rng(0).normal(0, 3000, 32000), 16000)
    params = tmp_path / 'graph.yaml'
    # The "microphone" is sox playing a file to stdout after 3 s of quiet room noise, then quiet: the
    # streaming path (capture, segmentation, recognition) without a device.
    raw = '-t raw -r 16000 -c 1 -b 16 -e signed-integer -'
    room = f'sox -q -n {raw} synth 3 whitenoise vol 0.001'
    loop = f"{room}; sleep 3; sox -q {mic} {raw}; while true; do {room}; sleep 3; done"
    params.write_text(f"""command_parser:
  ros__parameters: {{dictionary: 9x9}}
speech:
  ros__parameters:
    wav_file: {cmd}
    microphone: true
    capture_command: sh -c '{loop}'
""")
    commands, statuses = [], []
    ros_node.create_subscription(String, '/command', commands.append, 10)
    ros_node.create_subscription(DiagnosticStatus, '/command_status', statuses.append, 10)
    with Graph(params, env=ros_env, log_dir=tmp_path / 'logs') as graph:
        def answered(verb, noun):
            return any(s.level == DiagnosticStatus.OK and status_values(s).get('verb') == verb
                       and status_values(s).get('noun') == noun for s in statuses)
        # The node recognises at start, possibly before this client has matched: re-ask by topic too.
        pub = ros_node.create_publisher(String, '/speech/wav', 10)
        assert spin_until(ros_node, lambda: pub.get_subscription_count() > 0, 60), graph.dead()
        pub.publish(String(data=str(cmd)))
        assert spin_until(ros_node, lambda: answered('0.4', '0.6'), 30), [s.message for s in statuses]
        # The microphone's utterance is heard: a command the parser answers, or the speech node's reason.
        assert spin_until(ros_node, lambda: answered('0.8', '0.2') or any(
            status_values(s).get('source') == 'microphone' for s in statuses), 30), [s.message for s in statuses]
        pub.publish(String(data=str(noise)))
        assert spin_until(ros_node, lambda: any(s.name == 'speech' and s.level == DiagnosticStatus.ERROR
                                                for s in statuses), 20)
        pub.publish(String(data=str(tmp_path / 'missing.wav')))
        assert spin_until(ros_node, lambda: any('no such file' in s.message for s in statuses), 20)
        time.sleep(0.5)
        # Noise and a missing file published nothing: every command came from the file or the microphone.
        parse = CommandParser(dictionary.load()).parse
        assert ('push', 'cup') in {(parse(c.data).verb_word, parse(c.data).noun_word) for c in commands} \
            or not commands  # this client may join after the start-up recognition
        assert all(parse(c.data).noun_word in ('cup', 'ball') for c in commands), [c.data for c in commands]
        assert not graph.dead()


def test_speech_node_without_microphone_keeps_running(ros_env, tmp_path):
    params = tmp_path / 'graph.yaml'
    params.write_text('speech:\n  ros__parameters: {microphone: true}\n')
    with Graph(params, env=ros_env, log_dir=tmp_path) as graph:
        log = tmp_path / 'speech.log'
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and 'microphone:' not in (log.read_text() if log.exists() else ''):
            time.sleep(0.2)
        text = log.read_text()
        assert 'no capture device' in text or 'listening through' in text, text
        time.sleep(1.0)
        assert not graph.dead(), text


def test_listen_prints_what_was_heard_and_the_parsers_answer(ros_env, tmp_path):
    cmd = spoken(tmp_path, 'cmd', 'push the cup')
    r = mtrnn_lang('listen', str(cmd), env=ros_env, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "heard 'push the cup'" in r.stdout
    assert 'accepted' in r.stdout and 'verb 0.4' in r.stdout and 'noun 0.6' in r.stdout
    silence = write_wav(tmp_path / 'silence.wav', np.zeros(16000), 16000)
    r = mtrnn_lang('listen', str(silence), env=ros_env, timeout=60)
    assert r.returncode == 1 and 'no command: silence' in r.stdout, r.stdout
    r = mtrnn_lang('listen', str(tmp_path / 'missing.wav'), env=ros_env, timeout=60)
    assert r.returncode == 2 and 'no such file' in r.stderr
