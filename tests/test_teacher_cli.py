"""`mtrnn-lang teacher`: the teacher's success in fresh scenes, per verb and noun, as a user runs it."""
import json

from conftest import mtrnn_lang


def test_teacher_performs_each_combination_in_fresh_scenes_and_tallies_them(tmp_path, ros_env):
    out = tmp_path / 'teacher.json'
    r = mtrnn_lang('teacher', '--verbs', 'touch', 'lift', '--nouns', 'ball', '--locations', '1', '--scenes', '2',
                   '--workers', '1', '--json', str(out), env=ros_env, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    found = json.loads(out.read_text())
    outcomes = found['outcomes']
    # Two scenes of each verb, seeded apart from record's (a scene's index) and evaluate's (0).
    assert sorted((o['verb'], o['seed']) for o in outcomes) == [('lift', 100_000), ('lift', 100_001),
                                                                ('touch', 100_000), ('touch', 100_001)]
    assert all(o['noun'] == 'ball' and o['location'] == 1 for o in outcomes)
    for verb in ('touch', 'lift'):
        cell = found['tally'][verb]['ball']
        assert cell == {'achieved': sum(o['achieved'] for o in outcomes if o['verb'] == verb), 'total': 2}
    assert found['tally']['touch']['ball']['achieved'] == 2, outcomes   # the teacher's touch never fails
    assert 'all: ' in r.stdout


def test_teacher_names_an_unknown_noun(ros_env):
    r = mtrnn_lang('teacher', '--nouns', 'giraffe', env=ros_env, timeout=60)
    assert r.returncode == 2 and "'giraffe'" in r.stdout and 'nouns are' in r.stdout
