import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mtrnn_lang.language import dictionary
from mtrnn_lang.language.command_parser import MAX_LENGTH, CommandParser

P9 = CommandParser(dictionary.load('9x9'))
P3 = CommandParser(dictionary.load('3x3'))


@pytest.mark.parametrize('text, verb, noun', [
    ('lift ball', 0.8, 0.2),
    ('Lift the ball.', 0.8, 0.2),
    ('LIFT THE BALL!', 0.8, 0.2),
    ('slide left the tractor', 0.0, 0.0),
    ('please grasp the cubes', 0.7, 0.7),
    ('  push   the car  ', 0.4, 0.5),
    ('point at the spiky ball', 0.6, 0.8),
    ('reach for the cup', 0.3, 0.6),
    ('pick up the hammer', 0.8, 0.1),
])
def test_natural_variants_are_accepted(text, verb, noun):
    r = P9.parse(text)
    assert r.accepted, r.message
    assert (r.verb, r.noun) == (verb, noun)


def test_3x3_dictionary_values():
    r = P3.parse('slide right the spiky')
    assert r.accepted and (r.verb, r.noun) == (0.2, 0.3)
    assert not P3.parse('lift the ball').accepted


@pytest.mark.parametrize('text, fragment', [
    ('fly kite', "unknown words 'fly', 'kite'"),
    ('lift the kite', "unknown word 'kite'"),
    ('the ball', 'no verb'),
    ('lift', 'no noun'),
    ('lift push ball', "2 verbs ('lift', 'push')"),
    ('lift ball cup', "2 nouns ('ball', 'cup')"),
    ('', 'empty'),
    ('   ...  ', 'empty'),
    ('lift ' + 'the ' * 60 + 'ball', f'the limit is {MAX_LENGTH}'),
    ('lift\x00 ball', 'control or binary character (U+0000'),
    ('lift\tball', 'control or binary character (U+0009'),
    ('lift \u202eball', 'control or binary character'),
])
def test_bad_commands_are_rejected_with_a_reason(text, fragment):
    r = P9.parse(text)
    assert not r.accepted
    assert fragment in r.message


def test_non_text_is_rejected():
    assert not P9.parse(b'lift ball').accepted
    assert not P9.parse(None).accepted


@settings(max_examples=400, deadline=None)
@given(st.one_of(st.text(max_size=300), st.binary(max_size=50).map(lambda b: b.decode('latin-1')),
                 st.lists(st.sampled_from(sorted(P9.dictionary.vocabulary()) + ['xyz', '!', '\n']),
                          max_size=8).map(' '.join)))
def test_no_string_crashes_or_yields_a_value_outside_the_dictionary(text):
    r = P9.parse(text)
    if r.accepted:
        assert r.verb in P9.dictionary.verbs.values()
        assert r.noun in P9.dictionary.nouns.values()
        assert P9.dictionary.verbs[r.verb_word] == r.verb
    else:
        assert r.message and math.isnan(r.verb) and math.isnan(r.noun)
