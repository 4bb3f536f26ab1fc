"""`mtrnn-lang teacher`: the teacher's success in fresh scenes, per verb and noun, as a user runs it."""
import json

from conftest import mtrnn_lang


def test_teacher_performs_each_combination_in_fresh_scenes_and_tallies_them(tmp_path, ros_env):
    out = tmp_path / 'teacher.json'
    r = mtrnn_lang('teacher', '--verbs', 'touch', 'lift', '--nouns', 'ball', '--locations', '1', '--scenes', '2',
                   '--workers', '1', '--json', str(out), env=ros_env, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    found = json.loads(out.read_text())
    # Two scenes of each verb, seeded apart from record's (a scene's index) and evaluate's (0).
    assert (found['scenes'], found['scene_seed'], found['total']) == (2, 100_000, 4)
    assert found['tally']['touch']['ball'] == {'achieved': 2, 'total': 2}   # the teacher's touch never fails
    lift = found['tally']['lift']['ball']
    failed = [(o['verb'], o['noun'], o['location']) for o in found['failed']]
    assert lift['total'] == 2 and failed == [('lift', 'ball', 1)] * (2 - lift['achieved'])
    assert found['achieved'] == 2 + lift['achieved'] and all(o['seed'] in (100_000, 100_001) for o in found['failed'])
    assert 'all: ' in r.stdout


def test_teacher_names_an_unknown_noun(ros_env):
    r = mtrnn_lang('teacher', '--nouns', 'giraffe', env=ros_env, timeout=60)
    assert r.returncode == 2 and "'giraffe'" in r.stderr and 'nouns are' in r.stderr
