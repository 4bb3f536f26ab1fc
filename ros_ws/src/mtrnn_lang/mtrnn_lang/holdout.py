"""Held-out verb-noun combinations (paper table "Some of the sequences ... were removed").

The one place that knows the generalisation test sets. 9x9 sets are given by
(verb value, noun value) of the 9x9 dictionary; the 3x3 sets by (verb, noun)
index into the 3x3 dictionary. Each combination removes all six locations.
"""
from __future__ import annotations

from .dictionary import Dictionary

SETS_9X9 = {
    'set1': [(0.0, 0.0), (0.1, 0.1), (0.2, 0.2), (0.3, 0.3), (0.4, 0.4), (0.5, 0.5), (0.6, 0.6), (0.7, 0.7),
             (0.8, 0.8)],
    'set2': [(0.0, 0.0), (0.0, 0.5), (0.1, 0.0), (0.1, 0.5), (0.2, 0.1), (0.2, 0.6), (0.3, 0.1), (0.3, 0.6),
             (0.4, 0.2), (0.4, 0.7), (0.5, 0.2), (0.5, 0.7), (0.6, 0.3), (0.6, 0.8), (0.7, 0.3), (0.7, 0.8),
             (0.8, 0.4), (0.8, 0.8)],
    'set3': [(0.0, 0.0), (0.0, 0.3), (0.0, 0.6), (0.1, 0.0), (0.1, 0.3), (0.1, 0.6), (0.2, 0.0), (0.2, 0.3),
             (0.2, 0.6), (0.3, 0.1), (0.3, 0.4), (0.3, 0.7), (0.4, 0.1), (0.4, 0.4), (0.4, 0.7), (0.5, 0.1),
             (0.5, 0.4), (0.5, 0.7), (0.6, 0.2), (0.6, 0.5), (0.6, 0.8), (0.7, 0.2), (0.7, 0.5), (0.7, 0.8),
             (0.8, 0.2), (0.8, 0.5), (0.8, 0.8)],
}
SETS_3X3 = {'set1': [(0, 0), (1, 1), (2, 2)], 'set2': [(0, 2), (1, 1), (2, 0)]}


def held_out(name: str, dictionary: Dictionary) -> set[tuple[str, str]]:
    """The (verb word, noun word) pairs that held-out set ``name`` removes, in ``dictionary`` ('none': none)."""
    if name == 'none':
        return set()
    verbs = sorted(dictionary.verbs, key=dictionary.verbs.get)
    nouns = sorted(dictionary.nouns, key=dictionary.nouns.get)
    if dictionary.name == '3x3':
        sets = SETS_3X3
        if name not in sets:
            raise ValueError(f'no held-out set {name!r} for the 3x3 dictionary; sets are {", ".join(sets)}')
        return {(verbs[v], nouns[n]) for v, n in sets[name]}
    if name not in SETS_9X9:
        raise ValueError(f'no held-out set {name!r}; sets are {", ".join(SETS_9X9)}')
    return {(dictionary.verb_word(v), dictionary.noun_word(n)) for v, n in SETS_9X9[name]}
