"""`mtrnn-lang demo` with the shipped checkpoint: the whole graph acts, and the simulator judges it."""

import pytest
from conftest import mtrnn_lang

from mtrnn_lang.cli.demo import DEMO_LOCATION, SHIPPED

pytestmark = pytest.mark.graph


def test_demo_runs_the_graph_and_reports_the_verdict_with_pictures(ros_env, tmp_path):
    assert SHIPPED.exists(), f'{SHIPPED} is missing: `make train` writes it'
    r = mtrnn_lang('demo', 'lift the ball', '--out', str(tmp_path), '--require-success', env=ros_env, timeout=120)
    assert r.returncode in (0, 1), r.stdout + r.stderr
    assert 'accepted: verb 0.8 (lift), noun 0.2 (ball)' in r.stdout, r.stdout
    verdict = next((line for line in r.stdout.splitlines() if line.startswith('result: ')), r.stdout + r.stderr)
    assert ('lift the ball: achieved' in verdict) == (r.returncode == 0), r.stdout
    for name in ('lift_ball_end.png', 'lift_ball_frames.png'):
        assert (tmp_path / name).exists(), r.stdout
        assert (tmp_path / name).read_bytes()[:4] == b'\x89PNG'


def test_the_shipped_network_lifts_the_ball_at_the_demo_location():
    # The demo's action performed in-process (as `evaluate --physics`): deterministic, unlike the graph's timing.
    from mtrnn_lang.control.physics import success_rates
    from mtrnn_lang.language.dictionary import load
    [outcome] = success_rates(SHIPPED, [('lift', 'ball')], load('9x9'), locations=[DEMO_LOCATION], progress=False)
    assert outcome.achieved, outcome.effect


def test_demo_rejects_a_bad_command_before_starting_anything(ros_env, tmp_path):
    r = mtrnn_lang('demo', 'fly kite', '--out', str(tmp_path), env=ros_env)
    assert r.returncode == 1 and 'unknown words' in r.stdout
    assert not (tmp_path / 'logs').exists()


def test_demo_names_a_missing_checkpoint(ros_env, tmp_path):
    r = mtrnn_lang('demo', '--checkpoint', str(tmp_path / 'none.pt'), '--out', str(tmp_path), env=ros_env)
    assert r.returncode == 1 and 'no checkpoint' in r.stdout and 'make train' in r.stdout
