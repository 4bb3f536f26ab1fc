"""`mtrnn-lang bringup` and `send` as a user runs them, in separate processes."""
import signal
import subprocess
import sys
import time

import pytest
from conftest import mtrnn_lang

pytestmark = pytest.mark.graph


def _bringup(env, *args):
    return subprocess.Popen([sys.executable, '-m', 'mtrnn_lang.cli', 'bringup', *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _wait_for_line(proc, fragment, timeout=60):
    deadline = time.monotonic() + timeout
    lines = []
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
        if fragment in line:
            return lines
    raise AssertionError(f'{fragment!r} not seen; bringup printed:\n{"".join(lines)}')


def test_send_accepts_rejects_and_parser_stays_up(ros_env):
    proc = _bringup(ros_env)
    try:
        _wait_for_line(proc, 'graph up')
        # The default graph acts: the shipped network lifts the ball, and the simulator's verdict comes back.
        ok = mtrnn_lang('send', 'lift the ball', env=ros_env)
        assert ok.returncode == 0, ok.stdout
        assert 'verb 0.8' in ok.stdout and 'noun 0.2' in ok.stdout and 'accepted' in ok.stdout
        assert 'the controller: done' in ok.stdout and 'result: lift the ball: ' in ok.stdout, ok.stdout
        bad = mtrnn_lang('send', 'fly kite', env=ros_env)
        assert bad.returncode == 1
        assert 'rejected' in bad.stdout and "'fly'" in bad.stdout and "'kite'" in bad.stdout
        again = mtrnn_lang('send', 'Push the car!', '--no-wait', env=ros_env)
        assert again.returncode == 0 and 'verb 0.4' in again.stdout and 'noun 0.5' in again.stdout
    finally:
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 0, out
    assert 'stopped: command_parser (0)' in out


def test_send_without_a_parser_exits_2(ros_env):
    r = mtrnn_lang('send', 'lift the ball', '--timeout', '2', env=ros_env)
    assert r.returncode == 2 and 'no command parser answered' in r.stdout


def test_bringup_reports_a_node_that_dies(ros_env, tmp_path):
    params = tmp_path / 'graph.yaml'
    params.write_text('command_parser:\n  ros__parameters:\n    dictionary: 7x7\n')
    proc = _bringup(ros_env, '--params', str(params))
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 1
    assert 'node command_parser died' in out
    assert "no dictionary '7x7'" in out  # the node's own error reaches the user


def test_bringup_rejects_unknown_nodes(ros_env, tmp_path):
    params = tmp_path / 'graph.yaml'
    params.write_text('warp_drive:\n  ros__parameters: {}\n')
    r = mtrnn_lang('bringup', '--params', str(params), env=ros_env)
    assert r.returncode == 2 and "unknown node(s) ['warp_drive']" in r.stdout
