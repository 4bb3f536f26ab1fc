"""Held-out verb-noun combinations (paper table "Some of the sequences ... were removed").

The one place that knows the generalisation test sets. 9x9 sets are given by
(verb value, noun value) of the 9x9 dictionary; the 3x3 sets by (verb, noun)
index into the 3x3 dictionary. Each combination removes all six locations.
"""
from __future__ import annotations

from ..language.dictionary import Dictionary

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
#: Validation combinations of each 9x9 set: disjoint from it, each verb and each noun once, also kept out of
#: training (`train --validation auto`); settings are chosen on them, and the held-out set is looked at once
#: per recipe. The 3x3 sets have none: three of their nine combinations are held out already.
VALIDATION_9X9 = {
    'set1': [(0.0, 0.1), (0.1, 0.2), (0.2, 0.3), (0.3, 0.4), (0.4, 0.5), (0.5, 0.6), (0.6, 0.7), (0.7, 0.8),
             (0.8, 0.0)],
    'set2': [(0.0, 0.1), (0.1, 0.2), (0.2, 0.0), (0.3, 0.4), (0.4, 0.3), (0.5, 0.8), (0.6, 0.5), (0.7, 0.6),
             (0.8, 0.7)],
    'set3': [(0.0, 0.1), (0.1, 0.2), (0.2, 0.4), (0.3, 0.0), (0.4, 0.5), (0.5, 0.8), (0.6, 0.3), (0.7, 0.6),
             (0.8, 0.7)],
}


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


def validation(name: str, dictionary: Dictionary) -> set[tuple[str, str]]:
    """The (verb word, noun word) validation pairs of held-out set ``name`` (none for 'none' and 3x3 sets)."""
    if name not in VALIDATION_9X9 or dictionary.name == '3x3':
        return set()
    return {(dictionary.verb_word(v), dictionary.noun_word(n)) for v, n in VALIDATION_9X9[name]}


def resolve_validation(spec: str, holdout: str, dictionary: Dictionary) -> set[tuple[str, str]]:
    """'none', 'auto' (the held-out set's own validation pairs), or a file of pairs (as ``from_file``)."""
    import os
    if spec == 'none':
        return set()
    if spec == 'auto':
        if holdout not in VALIDATION_9X9 or dictionary.name == '3x3':
            raise ValueError(f'--validation auto: the held-out set {holdout!r} has no validation pairs; give '
                             'a YAML/JSON file of [verb, noun] pairs or none')
        return validation(holdout, dictionary)
    if os.path.exists(spec):
        return from_file(spec, dictionary)
    raise ValueError(f'--validation {spec!r}: not none, auto or an existing YAML/JSON file')


def from_file(path, dictionary: Dictionary) -> set[tuple[str, str]]:
    """Pairs from a user's YAML or JSON list of [verb, noun], each given by word or by value."""
    from pathlib import Path

    import yaml
    doc = yaml.safe_load(Path(path).read_text())  # YAML is a superset of JSON
    if not isinstance(doc, list):
        raise ValueError(f'{path}: expected a list of [verb, noun] pairs')
    pairs = set()
    for item in doc:
        if not isinstance(item, (list, tuple)) or len(item) != 2:
            raise ValueError(f'{path}: {item!r} is not a [verb, noun] pair')
        verb, noun = (_word(x, table, kind, path) for x, table, kind in
                      ((item[0], dictionary.verbs, 'verb'), (item[1], dictionary.nouns, 'noun')))
        pairs.add((verb, noun))
    return pairs


def resolve(spec: str, dictionary: Dictionary) -> set[tuple[str, str]]:
    """'none', 'set1'..'set3', or a file path."""
    import os
    if spec == 'none' or spec in SETS_9X9 or spec in SETS_3X3:
        return held_out(spec, dictionary)
    if os.path.exists(spec):
        return from_file(spec, dictionary)
    raise ValueError(f'--holdout {spec!r}: not none, set1, set2, set3 or an existing YAML/JSON file')


def _word(x, table: dict, kind: str, path) -> str:
    if isinstance(x, str):
        if x not in table:
            raise ValueError(f'{path}: unknown {kind} {x!r}; {kind}s are {", ".join(table)}')
        return x
    for word, value in table.items():
        if abs(value - float(x)) < 1e-6:
            return word
    raise ValueError(f'{path}: no {kind} has value {x!r}')
