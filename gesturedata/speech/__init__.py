"""Text-driven gestures (Ng-Thow-Hing et al., 2010): words in, synchronised rule-based robot
gestures out.

Text with optional style tags is split into words (:mod:`.text`), timed from a Praat TextGrid
or from syllable counts (:mod:`.timing`) and tagged with parts of speech (:mod:`.pos`); one
grammar per gesture type proposes candidates per word (:mod:`.grammar`); the expressivity picks a
type per word with Gaussian weights (:mod:`.select`, eqs. 1–2); each gesture's template
(:mod:`.lexicon`) is shaped by the style's parameters and joined to the others by
Kochanek–Bartels splines with strokes on word boundaries (:mod:`.schedule`, :mod:`.tcb`), the
head looking at the active hands. :func:`speak` runs it all.

Public names: ``speak``, ``SpeakOptions``, ``SpeechGestures``, ``SpeechError``, ``Word``,
``parse_text``,
``WordTiming``, ``estimate_timings``, ``read_textgrid``, ``match_textgrid``, ``count_syllables``,
``tagger``, ``BuiltinTagger``, ``Candidate``, ``candidates``, ``TYPE_WEIGHTS``, ``type_weight``,
``type_probabilities``, ``select_gestures``, ``LEXICON``, ``REST``, ``GESTURE_TYPES``,
``Template``, ``tcb_evaluate``, ``tcb_tangents``, ``STYLE_RANGES``, ``style_params``,
``GestureSpan``.
"""

from __future__ import annotations

from gesturedata.speech.grammar import Candidate, candidates
from gesturedata.speech.lexicon import GESTURE_TYPES, LEXICON, REST, Template
from gesturedata.speech.pos import BuiltinTagger, tagger
from gesturedata.speech.schedule import STYLE_RANGES, GestureSpan, style_params
from gesturedata.speech.select import TYPE_WEIGHTS, select_gestures, type_probabilities, type_weight
from gesturedata.speech.speak import SpeakOptions, SpeechGestures, speak
from gesturedata.speech.tcb import tcb_evaluate, tcb_tangents
from gesturedata.speech.text import SpeechError, Word, parse_text
from gesturedata.speech.timing import (
    WordTiming,
    count_syllables,
    estimate_timings,
    match_textgrid,
    read_textgrid,
)

__all__ = [
    "GESTURE_TYPES",
    "LEXICON",
    "REST",
    "STYLE_RANGES",
    "TYPE_WEIGHTS",
    "BuiltinTagger",
    "Candidate",
    "GestureSpan",
    "SpeakOptions",
    "SpeechError",
    "SpeechGestures",
    "Template",
    "Word",
    "WordTiming",
    "candidates",
    "count_syllables",
    "estimate_timings",
    "match_textgrid",
    "parse_text",
    "read_textgrid",
    "select_gestures",
    "speak",
    "style_params",
    "tagger",
    "tcb_evaluate",
    "tcb_tangents",
    "type_probabilities",
    "type_weight",
]
