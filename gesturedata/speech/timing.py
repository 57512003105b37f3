"""Word timings: from a Praat TextGrid (a forced alignment) or estimated from syllable counts.

TextGrid: Praat's long ("ooTextFile" with ``xmin = …`` lines) and short text formats, UTF-8 or
UTF-16, parsed and validated by :mod:`praatio` (Praat's binary format is refused with a message:
praatio reads text TextGrids only).
The word tier is the interval tier named ``words`` (or ``word``), or the only interval tier.
Intervals with an empty label or a silence marker (``sil``, ``sp``, ``spn``, ``<sil>``, ``#``,
``<p:>``) are pauses; the others must be the text's words, in order.

Estimate: each word lasts its syllables divided by the speaking rate (syllables per second);
a comma adds a short pause and a sentence end a longer one.

References
----------
Ng-Thow-Hing et al. (2010), "Synchronized gesture and speech production for humanoid robots",
section III (word timings from the text-to-speech engine).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from praatio.data_classes.interval_tier import IntervalTier
from praatio.data_classes.textgrid import Textgrid
from praatio.utilities import errors as praatio_errors
from praatio.utilities import textgrid_io

from gesturedata.speech.text import SpeechError, Word
from gesturedata.types import F64

__all__ = [
    "WordTiming",
    "count_syllables",
    "estimate_timings",
    "match_textgrid",
    "read_textgrid",
]

_SILENCE = {"", "sil", "sp", "spn", "<sil>", "#", "<p:>", "<s>", "</s>", "{sil}", "silence"}
_VOWELS = re.compile(r"[aeiouy]+")


@dataclass(frozen=True)
class WordTiming:
    """Start and end of every word, s from the start of speech.

    Attributes
    ----------
    starts, ends
        (W,) float64 seconds; ``starts[i] < ends[i] <= starts[i + 1]``.
    source
        ``"textgrid:PATH"`` or ``"estimate"``.
    """

    starts: F64
    ends: F64
    source: str


def count_syllables(word: str) -> int:
    """Syllables of an English word by vowel groups (silent final e dropped), at least 1."""
    w = word.lower()
    if any(ch.isdigit() for ch in w):
        return max(1, 2 * sum(ch.isdigit() for ch in w))
    w = re.sub(r"[^a-z]", "", w)
    if not w:
        return 1
    n = len(_VOWELS.findall(w))
    if w.endswith("e") and not w.endswith(("le", "ee", "ye")) and n > 1:
        n -= 1
    return max(1, n)


def estimate_timings(
    words: list[Word],
    *,
    syllables_per_s: float = 4.5,
    lead_s: float = 0.4,
    comma_pause_s: float = 0.2,
    sentence_pause_s: float = 0.45,
) -> WordTiming:
    """Word timings estimated from syllable counts at a speaking rate.

    Parameters
    ----------
    words
        Parsed words.
    syllables_per_s
        Speaking rate, syllables per second (> 0; conversational English is about 4–5).
    lead_s
        Silence before the first word, s (room for the first preparation).
    comma_pause_s, sentence_pause_s
        Pauses after a comma and after a sentence end, s.
    """
    if not (np.isfinite(syllables_per_s) and syllables_per_s > 0):
        raise SpeechError(
            f"speaking rate must be a positive number of syllables per second, got "
            f"{syllables_per_s}",
            field="rate",
            value=syllables_per_s,
        )
    dur = np.array([count_syllables(w.text) for w in words], dtype=np.float64) / syllables_per_s
    pause = np.array(
        [comma_pause_s if w.pause == "," else sentence_pause_s if w.pause == "." else 0.0
         for w in words]
    )  # fmt: skip
    starts = lead_s + np.concatenate([[0.0], np.cumsum(dur + pause)[:-1]])
    return WordTiming(starts=starts, ends=starts + dur, source="estimate")


def _decode(path: Path) -> str:
    raw = path.read_bytes()
    for bom, enc in (
        (b"\xff\xfe", "utf-16"),
        (b"\xfe\xff", "utf-16"),
        (b"\xef\xbb\xbf", "utf-8-sig"),
    ):
        if raw.startswith(bom):
            return raw.decode(enc)
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


def _check_tiling(
    items: list[tuple[float, float, str]], xmin: float, xmax: float, name: str
) -> None:
    """Praat's interval tiers tile their domain: the first interval starts at ``xmin``, each ends
    where the next starts, the last ends at ``xmax``. A file cut short breaks this (praatio reads
    the intervals it finds and does not compare them with the declared count)."""
    bounds = [xmin, *(b for it in items for b in it[:2]), xmax]
    gaps = [abs(a - b) for a, b in zip(bounds[::2], bounds[1::2], strict=True)]
    if not items or max(gaps) > 1e-6:
        raise ValueError(
            f"interval tier {name!r} does not cover {xmin:g}-{xmax:g} s without gaps "
            f"({len(items)} intervals read)"
        )


def read_textgrid(path: str | Path) -> dict[str, list[tuple[float, float, str]]]:
    """Interval tiers of a Praat TextGrid (long or short text format), parsed and validated by
    :mod:`praatio`.

    Returns
    -------
    dict
        Tier name -> list of (xmin s, xmax s, label), empty labels (silences) included. Point
        tiers are skipped.

    Raises
    ------
    SpeechError
        When the file is missing, binary (praatio reads text TextGrids only), not a TextGrid,
        truncated, or invalid (an interval that ends before it starts, overlaps the next, or lies
        outside the grid; intervals that do not tile their tier, as Praat writes them; two tiers
        of one name).
    """
    path = Path(path)
    try:
        text = _decode(path)
    except OSError as err:
        raise SpeechError(f"cannot read TextGrid {path}: {err}", path=path) from err
    if text.startswith("ooBinaryFile"):
        raise SpeechError(
            f"{path} is a binary Praat TextGrid; save it from Praat as a text file "
            "(Save as text file / short text file)",
            path=path,
        )
    if "ooTextFile" not in text[:200] or "TextGrid" not in text[:200]:
        raise SpeechError(
            f"{path} is not a Praat TextGrid in text format (no 'ooTextFile' / 'TextGrid' "
            "header); save it from Praat as a text file",
            path=path,
        )
    tiers: dict[str, list[tuple[float, float, str]]] = {}
    try:
        doc = textgrid_io.parseTextgridStr(text, includeEmptyIntervals=True)
        grid = Textgrid(float(doc["xmin"]), float(doc["xmax"]))
        for tier in doc["tiers"]:
            if tier["class"] != "IntervalTier":
                continue
            if tier["name"] in tiers:
                raise praatio_errors.DuplicateTierName(f"two tiers are named {tier['name']!r}")
            entries = [(float(e.start), float(e.end), str(e.label)) for e in tier["entries"]]
            parsed = IntervalTier(tier["name"], entries, float(tier["xmin"]), float(tier["xmax"]))
            grid.addTier(parsed, reportingMode="error")
            got = [(e.start, e.end, e.label) for e in parsed.entries]
            _check_tiling(got, float(tier["xmin"]), float(tier["xmax"]), tier["name"])
            tiers[tier["name"]] = got
    except (praatio_errors.PraatioException, IndexError, KeyError, ValueError, TypeError) as err:
        raise SpeechError(
            f"{path} is a truncated, malformed or invalid TextGrid ({type(err).__name__}: {err}); "
            "export it again from Praat",
            path=path,
        ) from err
    return tiers


def _word_tier(
    tiers: dict[str, list[tuple[float, float, str]]], path: Path
) -> tuple[str, list[tuple[float, float, str]]]:
    for name in tiers:
        if name.strip().lower() in ("words", "word"):
            return name, tiers[name]
    if len(tiers) == 1:
        name = next(iter(tiers))
        return name, tiers[name]
    raise SpeechError(
        f"{path} has no interval tier named 'words'; its interval tiers are "
        f"{', '.join(repr(t) for t in tiers) or 'none'}; rename the word tier to 'words'",
        path=path,
        field="tier",
    )


def _clean(label: str) -> str:
    return re.sub(r"[^\w'\-]", "", label.strip().lower().replace("’", "'"))


def match_textgrid(words: list[Word], path: str | Path) -> WordTiming:
    """Word timings from a TextGrid whose word tier holds the text's words in order.

    Raises
    ------
    SpeechError
        Naming the first word that differs (its position in the text, the interval and its time),
        or saying which side has words left over.
    """
    path = Path(path)
    name, items = _word_tier(read_textgrid(path), path)
    spoken = [(i, a, b, lab) for i, (a, b, lab) in enumerate(items) if _clean(lab) not in _SILENCE]
    for w, (i, a, b, lab) in zip(words, spoken, strict=False):
        if _clean(lab) != _clean(w.norm):
            raise SpeechError(
                f"{path}: word {w.index + 1} of the text is {w.text!r} but interval {i + 1} of "
                f"tier {name!r} ({a:.3f}-{b:.3f} s) says {lab!r}; the TextGrid must align the "
                "same text",
                path=path,
                field="words",
                value=w.text,
            )
    if len(spoken) != len(words):
        if len(spoken) < len(words):
            rest = words[len(spoken)]
            where = f"the text goes on with {rest.text!r} (word {rest.index + 1})"
        else:
            i, a, b, lab = spoken[len(words)]
            where = f"tier {name!r} goes on with {lab!r} at {a:.3f} s (interval {i + 1})"
        raise SpeechError(
            f"{path}: the text has {len(words)} words but tier {name!r} has {len(spoken)}; "
            f"after the common part, {where}",
            path=path,
            field="words",
        )
    starts = np.array([a for _, a, _, _ in spoken], dtype=np.float64)
    ends = np.array([b for _, _, b, _ in spoken], dtype=np.float64)
    if np.any(ends <= starts) or np.any(starts[1:] < ends[:-1] - 1e-9):
        raise SpeechError(
            f"{path}: tier {name!r} has intervals out of order or of zero length",
            path=path,
            field="words",
        )
    return WordTiming(starts=starts, ends=ends, source=f"textgrid:{path}")
