import textwrap

import pytest

from mtrnn_lang.language import dictionary
from mtrnn_lang.language.dictionary import DictionaryError


def test_bundled_9x9_matches_the_paper_table():
    d = dictionary.load('9x9')
    assert d.verbs == {'slide left': 0.0, 'slide right': 0.1, 'touch': 0.2, 'reach': 0.3, 'push': 0.4,
                       'pull': 0.5, 'point': 0.6, 'grasp': 0.7, 'lift': 0.8}
    assert list(d.nouns) == ['tractor', 'hammer', 'ball', 'bus', 'modi', 'car', 'cup', 'cubes', 'spiky']
    assert [d.nouns[n] for n in d.nouns] == pytest.approx([i / 10 for i in range(9)])
    assert d.noun_word(0.2) == 'ball' and d.verb_word(0.79) == 'lift'


def test_bundled_3x3_has_its_own_values():
    d = dictionary.load('3x3')
    assert d.verbs == {'slide left': 0.1, 'slide right': 0.2, 'touch': 0.3}
    assert d.nouns == {'tractor': 0.1, 'hammer': 0.2, 'spiky': 0.3}
    assert 'cube' not in d.synonyms  # its noun 'cubes' is not in this dictionary


def _write(tmp_path, body):
    p = tmp_path / 'dict.yaml'
    p.write_text(textwrap.dedent(body))
    return p


GOOD = """\
format: 1
dictionaries:
  mine:
    verbs: {lift: 0.8, wave: 0.9}
    nouns: {ball: 0.2, duck: 0.9}
synonyms: {raise: lift}
fillers: [the]
"""


def test_user_file_extends_the_vocabulary(tmp_path):
    d = dictionary.load('mine', _write(tmp_path, GOOD))
    assert d.verbs['wave'] == 0.9 and d.nouns['duck'] == 0.9
    assert d.synonyms == {'raise': 'lift'}


@pytest.mark.parametrize('change, fragment', [
    (('wave: 0.9', 'wave: 1.5'), 'must be a number in [0, 1]'),
    (('wave: 0.9', 'wave: .nan'), 'must be a number in [0, 1]'),
    (('wave: 0.9', 'wave: yes'), 'must be a number in [0, 1]'),
    (('wave: 0.9', 'wave: 0.8'), "share value 0.8"),
    (('duck: 0.9', 'lift: 0.9'), 'both verb and noun'),
    (('wave: 0.9', 'Wave: 0.9'), 'lowercase words'),
    (('raise: lift', 'raise: fly'), "'fly' is not a verb or noun"),
    (('raise: lift', 'ball: lift'), 'already a dictionary word'),
    (('format: 1', 'format: 2'), 'format: 1'),
    (('[the]', '[the, on]'), "quote YAML keywords"),
    (('[the]', '[the, ball]'), 'also dictionary words'),
])
def test_invalid_files_fail_with_a_clear_error(tmp_path, change, fragment):
    path = _write(tmp_path, GOOD.replace(*change))
    with pytest.raises(DictionaryError, match=None) as err:
        dictionary.load('mine', path)
    assert fragment in str(err.value) and str(path) in str(err.value)


def test_missing_dictionary_and_file(tmp_path):
    with pytest.raises(DictionaryError, match="no dictionary '7x7'"):
        dictionary.load('7x7')
    with pytest.raises(DictionaryError, match='cannot read'):
        dictionary.load('9x9', tmp_path / 'absent.yaml')
    with pytest.raises(DictionaryError, match='not valid YAML'):
        dictionary.load('9x9', _write(tmp_path, 'format: [1'))
