"""Turn command text ("Lift the ball!") into a semantic command [verb, noun].

Plain logic, no ROS: the parser node is a thin adapter around ``parse``.
"""
from __future__ import annotations

import re
import unicodedata
from dataclasses import dataclass

from .dictionary import Dictionary

MAX_LENGTH = 200  # characters; longer text is rejected, not truncated
TOKEN_RE = re.compile(r"[^\s.,!?;:\"'()\[\]\-]+")


@dataclass(frozen=True)
class ParseResult:
    """Outcome of parsing one command; ``message`` says why when rejected."""

    text: str
    accepted: bool
    message: str
    verb_word: str = ''
    noun_word: str = ''
    verb: float = float('nan')
    noun: float = float('nan')


class CommandParser:
    """Greedy longest-phrase matcher over a verb/noun dictionary."""

    def __init__(self, dictionary: Dictionary):
        self.dictionary = dictionary
        d = dictionary
        # phrase (tuple of words) -> (kind, canonical word)
        self._phrases: dict[tuple[str, ...], tuple[str, str]] = {}
        for word in d.fillers:
            self._phrases[tuple(word.split())] = ('filler', word)
        for syn, word in d.synonyms.items():
            self._phrases[tuple(syn.split())] = ('verb' if word in d.verbs else 'noun', word)
        for word in d.verbs:
            self._phrases[tuple(word.split())] = ('verb', word)
        for word in d.nouns:
            self._phrases[tuple(word.split())] = ('noun', word)
        self._longest = max(len(p) for p in self._phrases)

    def parse(self, text: object) -> ParseResult:
        """Parse ``text``; never raises, whatever it is given."""
        if not isinstance(text, str):
            return ParseResult(repr(text)[:MAX_LENGTH], False, 'command must be text')
        bad = _first_control_character(text.strip())
        if len(text) > MAX_LENGTH:
            return self._reject(text, f'command is {len(text)} characters long; the limit is {MAX_LENGTH}')
        if bad is not None:
            pos, ch = bad
            return self._reject(text, f'command contains a control or binary character '
                                      f'(U+{ord(ch):04X} at position {pos})')
        tokens = TOKEN_RE.findall(text.lower())
        if not tokens:
            return self._reject(text, 'command is empty; say a verb and a noun, e.g. "lift the ball"')
        verbs, nouns, unknown = self._match(tokens)
        if unknown:
            words = ', '.join(repr(w) for w in unknown)
            return self._reject(text, f'unknown word{"s" if len(unknown) > 1 else ""} {words}; '
                                      f'verbs are {_listing(self.dictionary.verbs)}; '
                                      f'nouns are {_listing(self.dictionary.nouns)}')
        for kind, found, table in (('verb', verbs, self.dictionary.verbs),
                                   ('noun', nouns, self.dictionary.nouns)):
            if not found:
                return self._reject(text, f'no {kind} in command; {kind}s are {_listing(table)}')
            if len(found) > 1:
                return self._reject(text, f'{len(found)} {kind}s ({", ".join(map(repr, found))}); '
                                          f'give exactly one')
        verb, noun = verbs[0], nouns[0]
        dv, dn = self.dictionary.verbs[verb], self.dictionary.nouns[noun]
        return ParseResult(text, True, f'{verb} {noun}: verb {dv:.1f}, noun {dn:.1f}',
                           verb, noun, dv, dn)

    def _match(self, tokens: list[str]) -> tuple[list[str], list[str], list[str]]:
        verbs, nouns, unknown = [], [], []
        i = 0
        while i < len(tokens):
            for n in range(min(self._longest, len(tokens) - i), 0, -1):
                hit = self._phrases.get(tuple(tokens[i:i + n]))
                if hit:
                    kind, word = hit
                    if kind == 'verb':
                        verbs.append(word)
                    elif kind == 'noun':
                        nouns.append(word)
                    i += n
                    break
            else:
                unknown.append(tokens[i])
                i += 1
        return verbs, nouns, unknown

    @staticmethod
    def _reject(text: str, message: str) -> ParseResult:
        return ParseResult(text[:MAX_LENGTH], False, message)


def _first_control_character(text: str) -> tuple[int, str] | None:
    for pos, ch in enumerate(text):
        # Categories Cc, Cf, Cs, Co, Cn: control, format, surrogate, private, unassigned.
        if unicodedata.category(ch).startswith('C'):
            return pos, ch
    return None


def _listing(table: dict[str, float]) -> str:
    return ', '.join(sorted(table, key=table.get))
