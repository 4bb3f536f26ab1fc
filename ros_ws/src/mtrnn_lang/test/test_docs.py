"""`make docs` writes the README's numbers from the results it measured, and only between its markers."""
from mtrnn_lang.cli.docs import BEGIN, END, rewrite_block, where_it_stands
from mtrnn_lang.demos.recording import teacher_summary

VERBS = ['slide left', 'slide right', 'touch', 'reach', 'push', 'pull', 'point', 'grasp', 'lift']


def _results():
    rows = [{'verb': 'push', 'achieved': True, 'held': False, 'criteria_met': ['push', 'slide left']},
            {'verb': 'push', 'achieved': False, 'held': False, 'criteria_met': []},
            {'verb': 'lift', 'achieved': True, 'held': True, 'criteria_met': ['lift']}]
    group = {'achieved': 7, 'total': 12, 'by_verb': {'lift': {'achieved': 3, 'total': 6},
                                                    'push': {'achieved': 4, 'total': 6}},
             'confusion': {'lift': {v: int(v == 'lift') * 3 for v in VERBS}, 'push': {v: 0 for v in VERBS}},
             'assist_off': {'lift': {'achieved': 1, 'total': 6}}}
    return {'checkpoint': 'ck.pt', 'data': 'demos', 'teacher': teacher_summary(rows),
            'teacher_no_assist': {'lift': {'achieved': 0, 'total': 1, 'held': 0, 'criteria_met': {}}},
            'network': {'holdout': 'set1', 'epoch': 850,
                        'rms': {'held_out': {'all': 0.0612, 'ranges': [0.01, 0.02, 0.03, 0.04, 0.05]}},
                        'physics': {'held_out': group}},
            'pictures': {'lift_ball.png': {'verb': 'lift', 'noun': 'ball', 'location': 4, 'achieved': True,
                                           'effect': 'held True, raised 6.0 cm'}},
            'claims': [{'claim': 'verbs dominate Cs', 'measure': 'R2', 'value': 'verb 0.80', 'held': True}]}


def test_the_teacher_summary_counts_per_verb():
    t = _results()['teacher']
    assert (t['achieved'], t['total']) == (2, 3)
    assert t['by_verb']['push'] == {'achieved': 1, 'total': 2, 'held': 0,
                                    'criteria_met': {v: int(v in ('push', 'slide left')) for v in VERBS}}


def test_the_block_carries_the_measured_numbers():
    block = where_it_stands(_results())
    assert '2/3 (67%)' in block                                   # the teacher
    assert '| push | 1/2 | 0 | slide left 1 |' in block           # per verb, and what else it met
    assert 'lift 0/1 (with it 1)' in block                        # the teacher without the assist
    assert '| held-out | 0.0612 | 0.0100 0.0200 0.0300 0.0400 0.0500 |' in block
    assert '| held-out | 7/12 (58%) |' in block and 'held-out: lift 1/6' in block
    assert '| lift | 0 | 0 | 0 | 0 | 0 | 0 | 0 | 0 | 3 |' in block  # the confusion row
    assert '(docs/lift_ball.png)' in block and '| verbs dominate Cs | R2 | verb 0.80 | held |' in block


def test_the_block_tabulates_the_recipe_with_other_sets_held_out():
    groups = {g: {'achieved': a, 'total': 54 if g != 'trained' else 324, 'failures': {
        'wrong verb': 3, 'wrong place': 2, 'near miss': 1}} for g, a in (('trained', 300), ('validation', 40),
                                                                        ('held_out', 27))}
    others = {'set2': {'epoch': 800, 'physics': groups, 'rms': {'held_out': {'all': 0.0512}},
                       'training': {'epochs': 800, 'seconds': 3000.0,
                                    'machine': {'cpu': 'AMD EPYC', 'torch_threads': 1, 'gpu': None}}}}
    assert 'another paper set held out' not in where_it_stands(_results())
    block = where_it_stands(_results(), others)
    row = next(line for line in block.splitlines() if line.startswith('| set2 |'))
    assert row.startswith('| set2 | 800, 50 min on AMD EPYC, 1 thread | 300/324 (93%) | 40/54 (74%) | 27/54 (50%) '
                          '| 0.0512 | 3 / 2 / 1 |'), row
    assert '(docs/other_sets/set2_confusion_held_out.png)' in row


def test_other_sets_need_the_recipe(tmp_path, capsys):
    from mtrnn_lang.cli import docs, options
    (tmp_path / 'manifest.jsonl').write_text('')
    assert docs.run(options(docs, data=tmp_path, other_sets=['set2'], recipe=tmp_path / 'none.yaml')) == 2
    assert 'give --recipe' in capsys.readouterr().out


def test_only_the_marked_block_is_rewritten():
    text = f'intro\n{BEGIN}\nold numbers\n{END}\noutro\n'
    new = rewrite_block(text, 'new numbers\n')
    assert new == f'intro\n{BEGIN}\nnew numbers\n{END}\noutro\n'
    assert rewrite_block(new, 'again\n').count(BEGIN) == 1


def test_a_command_called_from_python_gets_every_option_at_its_default():
    """docs and levers call record, train and evaluate in-process through cli.options: each option the command
    has, at its command-line default, so a new option cannot break them; a wrong or missing name is refused."""
    import pytest

    from mtrnn_lang.cli import evaluate, options, record
    args = options(evaluate, run='r', data='d', physics='validation')
    assert (args.physics, args.feedback, args.no_held_out, args.decode, args.json) == ('validation', False, False,
                                                                                     None, None)
    assert options(record, out='o').repeats == 1
    with pytest.raises(TypeError, match='no option nosuch'):
        options(evaluate, run='r', data='d', nosuch=1)
    with pytest.raises(TypeError, match='needs'):
        options(evaluate, run='r')
