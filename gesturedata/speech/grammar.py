"""One grammar per gesture type: candidate gestures for each word of tagged text.

Each grammar reads the words and their part-of-speech tags and proposes candidates, a lexeme of
:data:`~gesturedata.speech.lexicon.LEXICON` on a span of words; every word also has the candidate
of no gesture. Rules, after the seed's examples:

- emblem: *goodbye, bye, bye-bye, hello, hi, hey, welcome* → ``wave``; *thanks, thank* →
  ``thanks``; *stop, wait* → ``stop``.
- iconic: *big, large, huge, enormous, giant, vast, wide* → ``apart`` (hands held apart);
  *small, little, tiny, narrow* → ``close``; *up, rise, high, grow, raise, above* → ``rise``;
  *between X … and Y* → ``orient_between`` (body orientation changes) spanning the phrase.
- metaphoric: *circle, around, round, cycle* → ``circle``; *idea, concept, think, imagine,
  believe, dream, thought* → ``offer``; *however, other, either, whether, versus, compare* →
  ``weigh``; progressive verbs (``VBG``) → ``cyclic``; other verbs → ``erupt`` (outward).
- deictic: *I, me, my, myself, we, us, our* → ``self``; *you, your, yours* → ``you``; *this, that,
  there, these, those* → ``there``; *here* → ``here``.
- beat: every noun, verb, adjective, adverb, number and interjection that no other grammar
  claims → a beat, one-handed or two-handed by topic (the catchment changes at ``<change>``).
  Beats as the default where no other type is suggested is the rule of the BEAT toolkit the seed
  builds on; it keeps the meaningful types likely on their key words.

References
----------
Ng-Thow-Hing et al. (2010), "Synchronized gesture and speech production for humanoid robots",
sections III and IV-C.
"""

from __future__ import annotations

from dataclasses import dataclass

from gesturedata.speech.text import Word

__all__ = ["Candidate", "candidates"]


@dataclass(frozen=True)
class Candidate:
    """A candidate gesture: type, lexeme and its words ``first`` … ``last`` (inclusive)."""

    gtype: str
    lexeme: str
    first: int
    last: int


_EMBLEM = {
    **dict.fromkeys(("goodbye", "bye", "bye-bye", "hello", "hi", "hey", "welcome"), "wave"),
    **dict.fromkeys(("thanks", "thank"), "thanks"),
    **dict.fromkeys(("stop", "wait"), "stop"),
}
_ICONIC = {
    **dict.fromkeys(("big", "large", "huge", "enormous", "giant", "vast", "wide"), "apart"),
    **dict.fromkeys(("small", "little", "tiny", "narrow"), "close"),
    **dict.fromkeys(("up", "rise", "high", "grow", "raise", "above"), "rise"),
}
_METAPHORIC = {
    **dict.fromkeys(("circle", "around", "round", "cycle"), "circle"),
    **dict.fromkeys(
        ("idea", "concept", "think", "imagine", "believe", "dream", "thought"), "offer"
    ),
    **dict.fromkeys(("however", "other", "either", "whether", "versus", "compare"), "weigh"),
}
_DEICTIC = {
    **dict.fromkeys(("i", "me", "my", "myself", "we", "us", "our"), "self"),
    **dict.fromkeys(("you", "your", "yours"), "you"),
    **dict.fromkeys(("this", "that", "there", "these", "those"), "there"),
    "here": "here",
}
_BEAT_TAGS = {"NOUN", "VERB", "VBG", "ADJ", "ADV", "NUM", "INTJ"}
_BETWEEN_REACH = 6  # words after "between" in which "and" is looked for


def _emblem(words: list[Word], tags: list[str]) -> list[Candidate]:
    return [
        Candidate("emblem", _EMBLEM[w.norm], i, i) for i, w in enumerate(words) if w.norm in _EMBLEM
    ]


def _iconic(words: list[Word], tags: list[str]) -> list[Candidate]:
    out = [
        Candidate("iconic", _ICONIC[w.norm], i, i) for i, w in enumerate(words) if w.norm in _ICONIC
    ]
    for i, w in enumerate(words):
        if w.norm != "between":
            continue
        for j in range(i + 2, min(i + 2 + _BETWEEN_REACH, len(words) - 1)):
            if words[j].norm == "and" and words[j - 1].pause != ".":
                out.append(Candidate("iconic", "orient_between", i, j + 1))
                break
    return out


def _metaphoric(words: list[Word], tags: list[str]) -> list[Candidate]:
    out = []
    for i, (w, tag) in enumerate(zip(words, tags, strict=True)):
        if w.norm in _METAPHORIC:
            out.append(Candidate("metaphoric", _METAPHORIC[w.norm], i, i))
        elif tag == "VBG":
            out.append(Candidate("metaphoric", "cyclic", i, i))
        elif tag == "VERB":
            out.append(Candidate("metaphoric", "erupt", i, i))
    return out


def _deictic(words: list[Word], tags: list[str]) -> list[Candidate]:
    return [
        Candidate("deictic", _DEICTIC[w.norm], i, i)
        for i, w in enumerate(words)
        if w.norm in _DEICTIC
    ]


def _beat(words: list[Word], tags: list[str]) -> list[Candidate]:
    hands = ("beat_right", "beat_both", "beat_left")
    return [
        Candidate("beat", hands[w.topic % 3], i, i)
        for i, (w, tag) in enumerate(zip(words, tags, strict=True))
        if tag in _BEAT_TAGS
    ]


GRAMMARS = (_emblem, _iconic, _metaphoric, _deictic, _beat)


def candidates(words: list[Word], tags: list[str]) -> list[list[Candidate]]:
    """Candidates starting at each word (no-gesture included), from every grammar.

    Parameters
    ----------
    words
        Parsed words.
    tags
        One part-of-speech tag per word.

    Returns
    -------
    list
        For word i, the candidates whose span starts at i; the last is always
        ``Candidate("none", "none", i, i)``.
    """
    per: list[list[Candidate]] = [[] for _ in words]
    covered = [False] * len(words)
    for grammar in GRAMMARS[:-1]:
        for c in grammar(words, tags):
            per[c.first].append(c)
            covered[c.first] = True
    for c in _beat(words, tags):
        if not covered[c.first]:
            per[c.first].append(c)
    for i, lst in enumerate(per):
        lst.append(Candidate("none", "none", i, i))
    return per
