from mtrnn_lang.demos.holdout import SETS_9X9, held_out
from mtrnn_lang.language import dictionary


def test_9x9_sets_match_the_paper_and_name_words():
    d = dictionary.load('9x9')
    assert [len(SETS_9X9[s]) for s in ('set1', 'set2', 'set3')] == [9, 18, 27]
    s1 = held_out('set1', d)
    assert ('slide left', 'tractor') in s1 and ('lift', 'spiky') in s1 and len(s1) == 9
    assert ('push', 'ball') in held_out('set2', d)          # (0.4, 0.2): the paper's test sequence 231
    assert len(held_out('set3', d)) == 27


def test_3x3_sets_index_their_own_dictionary():
    d = dictionary.load('3x3')
    assert held_out('set1', d) == {('slide left', 'tractor'), ('slide right', 'hammer'), ('touch', 'spiky')}
    assert held_out('set2', d) == {('slide left', 'spiky'), ('slide right', 'hammer'), ('touch', 'tractor')}


def test_each_9x9_set_has_validation_pairs_apart_from_it_every_verb_and_noun_once():
    from mtrnn_lang.demos.holdout import resolve_validation, validation
    d = dictionary.load('9x9')
    for name in ('set1', 'set2', 'set3'):
        pairs = validation(name, d)
        assert len(pairs) == 9 and not pairs & held_out(name, d)
        assert {v for v, _ in pairs} == set(d.verbs) and {n for _, n in pairs} == set(d.nouns)
        assert resolve_validation('auto', name, d) == pairs
    assert resolve_validation('none', 'set1', d) == set()
    assert validation('set1', dictionary.load('3x3')) == set()
    import pytest
    with pytest.raises(ValueError, match='no validation pairs'):
        resolve_validation('auto', 'none', d)
