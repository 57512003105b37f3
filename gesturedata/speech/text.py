"""Input text with style tags, split into words (Ng-Thow-Hing et al. (2010), section III).

Tags: ``<excited>…</excited>``, ``<neutral>…</neutral>`` and ``<calm>…</calm>`` set the style of
the words they enclose (they may nest; the innermost wins; outside any tag the style is
neutral) and must be closed; ``<change>`` (or ``<change/>``) marks a change of topic before the
next word. Words are runs of letters and digits, with inner apostrophes or hyphens (``don't``,
``bye-bye``); punctuation is kept as the pause that follows a word.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from gesturedata.errors import GestureDataError

__all__ = ["STYLES", "SpeechError", "Word", "parse_text"]

STYLES = ("excited", "neutral", "calm")


class SpeechError(GestureDataError):
    """Bad text, tags, word timings or gesture parameters for the text-driven gestures."""


@dataclass(frozen=True)
class Word:
    """One spoken word.

    Attributes
    ----------
    text
        The word as written.
    norm
        Lower-case form used by the grammars and for matching a TextGrid.
    index
        Position in the text, 0-based.
    style
        ``"excited"``, ``"neutral"`` or ``"calm"``.
    topic
        Topic number: 0, incremented at each ``<change>``.
    pause
        Punctuation right after the word: ``""``, ``","`` (short pause) or ``"."`` (sentence end;
        also ``!``, ``?``, ``;``, ``:``).
    offset
        Character offset of the word in the input text.
    """

    text: str
    norm: str
    index: int
    style: str
    topic: int
    pause: str
    offset: int


_TOKEN = re.compile(
    r"(?P<tag></?\s*[A-Za-z_]*\s*/?>)"
    r"|(?P<open><)"
    r"|(?P<word>[^\W_]+(?:['’\-][^\W_]+)*)"
    r"|(?P<punct>[.!?;:,])",
    re.UNICODE,
)


def _norm(word: str) -> str:
    return word.lower().replace("’", "'")


def parse_text(text: str) -> list[Word]:
    """Split tagged text into words with their style, topic and following pause.

    Parameters
    ----------
    text
        The text to speak, with optional tags.

    Returns
    -------
    list of Word
        At least one word.

    Raises
    ------
    SpeechError
        For empty or punctuation-only text, an unknown tag, a closing tag that does not match,
        a tag left open at the end, or a ``<`` that starts no tag.
    """
    if not isinstance(text, str) or not text.strip():
        raise SpeechError("the text is empty; give some words to speak", field="text")
    words: list[Word] = []
    stack: list[tuple[str, int]] = []
    topic = 0
    pending_change = False
    for m in _TOKEN.finditer(text):
        kind = m.lastgroup
        if kind == "open":
            raise SpeechError(
                f"a '<' at character {m.start()} starts no tag (tags are <excited>, <neutral>, "
                f"<calm>, <change>); near {text[m.start() : m.start() + 20]!r}",
                field="text",
                value=m.start(),
            )
        if kind == "tag":
            raw = m.group("tag")
            name = raw.strip("<>/ \t").lower()
            closing = raw.lstrip("< \t").startswith("/")
            if name == "change":
                pending_change = True
                continue
            if name not in STYLES:
                raise SpeechError(
                    f"unknown tag {raw!r} at character {m.start()}; known tags: "
                    "<excited>, <neutral>, <calm> (closed by </...>) and <change>",
                    field="text",
                    value=raw,
                )
            if not closing:
                stack.append((name, m.start()))
                continue
            if not stack or stack[-1][0] != name:
                expected = f"</{stack[-1][0]}>" if stack else "no closing tag"
                raise SpeechError(
                    f"closing tag {raw!r} at character {m.start()} does not match (expected "
                    f"{expected}); close tags in the reverse order of opening",
                    field="text",
                    value=raw,
                )
            stack.pop()
            continue
        if kind == "punct":
            if words:
                mark = m.group("punct")
                last = words[-1]
                pause = "," if mark == "," else "."
                if last.pause != ".":
                    words[-1] = Word(
                        last.text, last.norm, last.index, last.style, last.topic, pause, last.offset
                    )
            continue
        if pending_change and words:
            topic += 1
        pending_change = False
        word = m.group("word")
        style = stack[-1][0] if stack else "neutral"
        words.append(Word(word, _norm(word), len(words), style, topic, "", m.start()))
    if stack:
        name, pos = stack[-1]
        raise SpeechError(
            f"tag <{name}> opened at character {pos} is never closed; add </{name}> where the "
            f"{name} style should end",
            field="text",
            value=f"<{name}>",
        )
    if not words:
        raise SpeechError(
            f"the text {text[:40]!r} holds no words (only punctuation or tags); give words to "
            "speak",
            field="text",
        )
    return words
