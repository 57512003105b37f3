"""Part-of-speech tags good enough for the gesture grammars.

The built-in tagger looks words up in a lexicon of closed-class words (pronouns, determiners,
prepositions, conjunctions, auxiliaries, interjections, common adverbs) and tags the rest by suffix
rules, with one look-back rule (a word after a determiner or adjective-like word is not a verb).
Tags are coarse universal ones: ``NOUN VERB ADJ ADV PRON DET ADP CONJ AUX NUM PART INTJ``, and
``VBG`` marks a verb in progressive form (``-ing``), which the grammars treat as cyclic.
:func:`tagger` returns the built-in tagger unless spaCy is asked for by name (``"spacy"``, the
optional extra ``gesturedata[spacy]`` with its ``en_core_web_sm`` model); an installed spaCy is
never picked silently. Both have the :class:`Tagger` interface.

References
----------
Ng-Thow-Hing et al. (2010), "Synchronized gesture and speech production for humanoid robots",
section IV-C (the paper uses the Stanford log-linear tagger).
"""

from __future__ import annotations

import importlib.util
from collections.abc import Sequence
from typing import Any, Protocol

from gesturedata.speech.text import SpeechError

__all__ = ["TAGGERS", "BuiltinTagger", "Tagger", "tagger"]

_CLOSED: dict[str, str] = {}
for _tag, _words in {
    "PRON": "i me my mine myself we us our ours ourselves you your yours yourself yourselves he "
    "him his himself she her hers herself it its itself they them their theirs themselves who "
    "whom whose what which something anything nothing everything someone anyone everyone nobody",
    "DET": "the a an this that these those every each some any no all both either neither "
    "another such",
    "ADP": "of in on at by for with about against between into through during before after above "
    "below to from up down out over under again near across behind beyond around without within "
    "along among toward towards upon",
    "CONJ": "and or but nor so yet because although though while if unless since whereas",
    "AUX": "is am are was were be been being have has had having do does did will would shall "
    "should can could may might must 's 're 've 'm 'll 'd isn't aren't wasn't weren't don't "
    "doesn't didn't won't can't couldn't shouldn't wouldn't",
    "ADV": "not very too also just only even still already here there now then always never "
    "often sometimes maybe perhaps really quite almost soon today tomorrow yesterday together "
    "away back ever once twice how why when where",
    "INTJ": "hello hi hey goodbye bye bye-bye yes no oh ah wow thanks okay ok please welcome",
    "NUM": "one two three four five six seven eight nine ten hundred thousand million first "
    "second third",
    "PART": "to",
}.items():
    for _w in _words.split():
        _CLOSED.setdefault(_w, _tag)

_COMMON_VERBS = set(
    [
        "go",
        "come",
        "make",
        "take",
        "give",
        "get",
        "see",
        "know",
        "think",
        "say",
        "tell",
        "show",
        "build",
        "grow",
        "start",
        "stop",
        "try",
        "want",
        "need",
        "feel",
        "find",
        "keep",
        "begin",
        "bring",
        "turn",
        "move",
        "explode",
        "erupt",
        "open",
        "close",
        "change",
        "learn",
        "teach",
        "work",
        "run",
        "walk",
        "talk",
        "speak",
        "help",
        "play",
        "rise",
        "fall",
        "push",
        "pull",
        "throw",
        "break",
        "win",
        "lose",
        "believe",
        "remember",
        "forget",
        "imagine",
        "create",
        "invent",
        "discover",
        "travel",
        "live",
        "love",
        "like",
        "look",
        "meet",
        "share",
        "join",
        "leave",
        "send",
    ]
)
_ADJ_SUFFIX = ("ous", "ful", "ive", "able", "ible", "al", "ic", "less", "ish", "est", "ary")
_NOUN_SUFFIX = ("tion", "sion", "ment", "ness", "ity", "ship", "ance", "ence", "ism", "ist", "er")
_ADJ_WORDS = set(
    [
        "big",
        "large",
        "huge",
        "enormous",
        "great",
        "small",
        "little",
        "tiny",
        "good",
        "bad",
        "new",
        "old",
        "high",
        "low",
        "long",
        "short",
        "happy",
        "sad",
        "important",
        "different",
        "same",
        "whole",
        "simple",
        "hard",
        "easy",
        "strong",
        "wide",
        "narrow",
        "deep",
    ]
)


class Tagger(Protocol):
    """Tags a sequence of words (lower case, as spoken)."""

    name: str

    def tag(self, words: Sequence[str]) -> list[str]:
        """One coarse tag per word (see the module docstring)."""
        ...


class BuiltinTagger:
    """Closed-class lexicon + suffix rules; deterministic and dependency-free."""

    name = "builtin"

    def tag(self, words: Sequence[str]) -> list[str]:
        """One coarse tag per word (see the module docstring)."""
        tags: list[str] = []
        for i, raw in enumerate(words):
            w = raw.lower()
            prev = tags[i - 1] if i else ""
            if w in _CLOSED:
                tag = _CLOSED[w]
                if w == "to" and i + 1 < len(words) and words[i + 1].lower() in _COMMON_VERBS:
                    tag = "PART"
                elif w == "to":
                    tag = "ADP"
            elif w[:1].isdigit():
                tag = "NUM"
            elif w in _ADJ_WORDS:
                tag = "ADJ"
            elif w.endswith("ing") and len(w) > 4:
                tag = "NOUN" if prev in ("DET", "ADJ") else "VBG"
            elif w.endswith("ly") and len(w) > 4:
                tag = "ADV"
            elif w in _COMMON_VERBS or (w.endswith("ed") and len(w) > 4):
                tag = "NOUN" if prev in ("DET", "ADJ") else "VERB"
            elif prev in ("PART", "PRON", "AUX") and not w.endswith(_NOUN_SUFFIX):
                tag = "VERB"
            elif w.endswith(_ADJ_SUFFIX) and len(w) > 5:
                tag = "ADJ"
            else:
                tag = "NOUN"
            tags.append(tag)
        return tags


class _SpacyTagger:
    """spaCy's tagger mapped to the coarse tags (``VBG`` from the fine tag)."""

    name = "spacy"

    def __init__(self, nlp: Any) -> None:
        self._nlp = nlp

    def tag(self, words: Sequence[str]) -> list[str]:
        from spacy.tokens import Doc

        doc = self._nlp(Doc(self._nlp.vocab, words=list(words)))
        out = []
        for tok in doc:
            pos = {"CCONJ": "CONJ", "SCONJ": "CONJ", "PROPN": "NOUN"}.get(tok.pos_, tok.pos_)
            out.append("VBG" if tok.tag_ == "VBG" else pos)
        return out


TAGGERS: tuple[str, ...] = ("builtin", "spacy")
"""The taggers one can choose; ``"builtin"`` is the default everywhere."""


def tagger(name: str = "builtin") -> Tagger:
    """The tagger named ``name``: ``"builtin"`` (the default) or ``"spacy"``.

    The choice is explicit: an installed spaCy is never used unless asked for, so the rules
    generator's output does not depend on what else the machine has installed.

    Raises
    ------
    SpeechError
        An unknown name; ``"spacy"`` without spaCy (``pip install 'gesturedata[spacy]'``) or
        without its ``en_core_web_sm`` model.
    """
    if name == "builtin":
        return BuiltinTagger()
    if name != "spacy":
        raise SpeechError(
            f"unknown tagger {name!r}; choose one of {', '.join(TAGGERS)} (default builtin)",
            field="tagger",
            value=name,
        )
    if importlib.util.find_spec("spacy") is None:
        raise SpeechError(
            "tagger 'spacy' needs spaCy: pip install 'gesturedata[spacy]' and "
            "python -m spacy download en_core_web_sm (or use the built-in tagger)",
            field="tagger",
            value=name,
        )
    import spacy

    try:
        return _SpacyTagger(spacy.load("en_core_web_sm"))
    except OSError as err:
        raise SpeechError(
            "tagger 'spacy' needs its English model: python -m spacy download en_core_web_sm "
            f"({err})",
            field="tagger",
            value=name,
        ) from err
