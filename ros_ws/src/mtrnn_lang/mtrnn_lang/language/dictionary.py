"""Verb and noun dictionaries (paper table "Dictionaries of verbs and nouns").

The one place that knows which word means which semantic-command value. The
data lives in ``data/dictionary.yaml``; a user may pass their own file.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from .. import DATA

FORMAT = 1
DEFAULT_FILE = DATA / 'dictionary.yaml'
WORD_RE = re.compile(r'^[a-z]+( [a-z]+)*$')


class DictionaryError(ValueError):
    """The dictionary file is malformed; the message says where and how to fix it."""


@dataclass(frozen=True)
class Dictionary:
    """One verb and one noun dictionary, plus synonyms and filler words."""

    name: str
    verbs: dict[str, float]
    nouns: dict[str, float]
    synonyms: dict[str, str] = field(default_factory=dict)
    fillers: frozenset[str] = frozenset()

    def verb_word(self, value: float) -> str:
        """The verb whose value is closest to ``value`` (inverse of ``verbs``)."""
        return _nearest(self.verbs, value)

    def noun_word(self, value: float) -> str:
        """The noun whose value is closest to ``value`` (inverse of ``nouns``)."""
        return _nearest(self.nouns, value)

    def vocabulary(self) -> list[str]:
        """Every word or phrase a command may use, for grammars and help."""
        return sorted({*self.verbs, *self.nouns, *self.synonyms, *self.fillers})


def _nearest(table: dict[str, float], value: float) -> str:
    return min(table, key=lambda w: abs(table[w] - value))


def load(name: str = '9x9', path: str | Path | None = None) -> Dictionary:
    """Load dictionary ``name`` ('9x9' or '3x3', or one the file adds) from ``path``.

    Raises DictionaryError naming the offending entry when the file is invalid.
    """
    source = Path(path) if path else DEFAULT_FILE
    where = str(source)
    try:
        doc = yaml.safe_load(source.read_text(encoding='utf-8'))
    except OSError as exc:
        raise DictionaryError(f'{where}: cannot read dictionary file: {exc}') from exc
    except yaml.YAMLError as exc:
        raise DictionaryError(f'{where}: not valid YAML: {exc}') from exc
    if not isinstance(doc, dict) or doc.get('format') != FORMAT:
        raise DictionaryError(f'{where}: expected a mapping with "format: {FORMAT}"')
    tables = doc.get('dictionaries')
    if not isinstance(tables, dict) or name not in tables:
        known = ', '.join(tables) if isinstance(tables, dict) else 'none'
        raise DictionaryError(f'{where}: no dictionary {name!r} (has: {known})')
    entry = tables[name]
    if not isinstance(entry, dict):
        raise DictionaryError(f'{where}: dictionaries.{name} must be a mapping')
    verbs = _table(entry.get('verbs'), f'{where}: dictionaries.{name}.verbs')
    nouns = _table(entry.get('nouns'), f'{where}: dictionaries.{name}.nouns')
    both = sorted(set(verbs) & set(nouns))
    if both:
        raise DictionaryError(f'{where}: {both} listed as both verb and noun')
    everywhere = {w for t in tables.values() if isinstance(t, dict)
                  for part in ('verbs', 'nouns') if isinstance(t.get(part), dict) for w in t[part]}
    synonyms = _synonyms(doc.get('synonyms') or {}, {**verbs, **nouns}, everywhere, f'{where}: synonyms')
    fillers = doc.get('fillers') or []
    if not isinstance(fillers, list):
        raise DictionaryError(f'{where}: fillers must be a list of lowercase words')
    for w in fillers:
        if not isinstance(w, str) or not WORD_RE.match(w):
            raise DictionaryError(f'{where}: filler {w!r} must be a lowercase word '
                                  f'(quote YAML keywords such as \'on\' or \'no\')')
    clash = sorted(set(fillers) & ({*verbs, *nouns, *synonyms}))
    if clash:
        raise DictionaryError(f'{where}: fillers {clash} are also dictionary words')
    return Dictionary(name, verbs, nouns, synonyms, frozenset(fillers))


def _table(raw, where: str) -> dict[str, float]:
    if not isinstance(raw, dict) or not raw:
        raise DictionaryError(f'{where}: must be a non-empty mapping of word: value')
    table: dict[str, float] = {}
    for word, value in raw.items():
        if not isinstance(word, str) or not WORD_RE.match(word):
            raise DictionaryError(f'{where}: {word!r} must be lowercase words separated by single spaces')
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                or not 0.0 <= value <= 1.0:
            raise DictionaryError(f'{where}.{word}: value {value!r} must be a number in [0, 1]')
        table[word] = float(value)
    seen: dict[float, str] = {}
    for word, value in table.items():
        if value in seen:
            raise DictionaryError(f'{where}: {seen[value]!r} and {word!r} share value {value}')
        seen[value] = word
    return table


def _synonyms(raw, words: dict[str, float], everywhere: set[str], where: str) -> dict[str, str]:
    if not isinstance(raw, dict):
        raise DictionaryError(f'{where}: must be a mapping of synonym: word')
    out: dict[str, str] = {}
    for syn, word in raw.items():
        if not isinstance(syn, str) or not WORD_RE.match(syn):
            raise DictionaryError(f'{where}: {syn!r} must be lowercase words separated by single spaces')
        if syn in words:
            raise DictionaryError(f'{where}: {syn!r} is already a dictionary word')
        if not isinstance(word, str) or word not in everywhere:
            raise DictionaryError(f'{where}.{syn}: {word!r} is not a verb or noun of any dictionary')
        # A synonym of a word this dictionary lacks (e.g. "cube" in 3x3) is dropped.
        if word in words:
            out[syn] = word
    return out
