"""Text in, synchronised robot gestures out: the whole seed-002 pipeline in one call."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from gesturedata.robots import get_robot
from gesturedata.speech.grammar import candidates
from gesturedata.speech.pos import tagger as make_tagger
from gesturedata.speech.schedule import GestureSpan, look_at_hands, render
from gesturedata.speech.select import check_expressivity, select_gestures
from gesturedata.speech.text import SpeechError, Word, parse_text
from gesturedata.speech.timing import WordTiming, estimate_timings, match_textgrid
from gesturedata.types import DEFAULT_RATE_HZ, JointTrajectory, Provenance

__all__ = ["SpeakOptions", "SpeechGestures", "speak"]


@dataclass(frozen=True)
class SpeakOptions:
    """How :func:`speak` times the words, tags them and picks the gesture types.

    Attributes
    ----------
    syllables_per_s
        Speaking rate of the timing estimate, syllables per second (ignored with a TextGrid).
    tagger
        ``"builtin"`` (default) or ``"spacy"`` (the optional extra; only when named).
    selection
        ``"most_likely"`` (default: per word the gesture type of highest eq.-2 probability) or
        ``"sample"`` (types drawn with eq. 2's probabilities, seeded).
    """

    syllables_per_s: float = 4.5
    tagger: str = "builtin"
    selection: str = "most_likely"


@dataclass(frozen=True, eq=False)
class SpeechGestures:
    """Result of :func:`speak`.

    Attributes
    ----------
    trajectory
        Joint motion at the requested rate within the robot's limits (``clipped`` mask set).
    words, tags, timing
        Parsed words, their part-of-speech tags and start/end times (s).
    chosen
        Per selected span: (type, lexeme, first word, last word); ``none`` included.
    spans
        The gestures performed, with their times and style parameters.
    keys
        The TCB key frames (``times``, ``values``, ``tension``, ``continuity``, ``bias``).
    """

    trajectory: JointTrajectory
    words: list[Word]
    tags: list[str]
    timing: WordTiming
    chosen: list[tuple[str, str, int, int]]
    spans: list[GestureSpan]
    keys: dict[str, npt.NDArray[np.float64]]

    def summary(self) -> dict[str, Any]:
        """JSON-ready: words with times and tags, and the gesture chosen for every span."""
        st, en = self.timing.starts, self.timing.ends
        performed = {s.first_word: s for s in self.spans}
        out_spans = []
        for gtype, lexeme, a, b in self.chosen:
            doc: dict[str, Any] = {
                "type": gtype,
                "lexeme": lexeme,
                "words": [w.text for w in self.words[a : b + 1]],
                "first_word": a,
                "last_word": b,
                "start_s": float(st[a]),
                "end_s": float(en[b]),
            }
            s = performed.get(a)
            if s is not None and gtype != "none":
                doc.update(
                    prep_start_s=s.prep_start_s,
                    stroke_start_s=s.stroke_start_s,
                    stroke_end_s=s.stroke_end_s,
                    hands=s.hands,
                    style=vars(s.style),
                )
            out_spans.append(doc)
        return {
            "words": [
                {"word": w.text, "start_s": float(st[i]), "end_s": float(en[i]), "tag": t,
                 "style": w.style, "topic": w.topic}
                for i, (w, t) in enumerate(zip(self.words, self.tags, strict=True))
            ],
            "timing": self.timing.source,
            "spans": out_spans,
            "frames": self.trajectory.n_frames,
            "duration_s": float(self.trajectory.times[-1]),
            "clipped_values": int(np.count_nonzero(self.trajectory.clipped))
            if self.trajectory.clipped is not None
            else 0,
        }  # fmt: skip


def speak(
    text: str,
    options: SpeakOptions | None = None,
    *,
    textgrid: str | Path | None = None,
    expressivity: float = 0.5,
    rate_hz: float = DEFAULT_RATE_HZ,
    seed: int | np.random.Generator = 0,
    robot: str = "pepper",
) -> SpeechGestures:
    """Gestures for spoken text, synchronised with its words.

    Parameters
    ----------
    text
        Text with optional style tags (:func:`gesturedata.speech.text.parse_text`).
    options
        Speaking rate of the timing estimate (syllables/s), tagger and type selection
        (:class:`SpeakOptions`; default its defaults).
    textgrid
        Praat TextGrid with the words' times; without one they are estimated.
    expressivity
        x in [0, 1] of the type selection (eqs. 1–2).
    rate_hz
        Output frame rate, Hz.
    seed
        Seed (or generator) of every random choice: types, lexemes, α, offsets.
    robot
        Robot whose forward kinematics and limits apply (Pepper's joint names).

    Raises
    ------
    SpeechError
        For bad text, tags, TextGrid, expressivity or rate.
    """
    opts = options if options is not None else SpeakOptions()
    syllables_per_s, tagger, selection = opts.syllables_per_s, opts.tagger, opts.selection
    x = check_expressivity(expressivity)
    if not (isinstance(rate_hz, (int, float)) and np.isfinite(rate_hz) and rate_hz > 0):
        raise SpeechError(
            f"frame rate must be > 0 Hz, got {rate_hz!r}", field="rate", value=rate_hz
        )
    words = parse_text(text)
    timing = (
        match_textgrid(words, textgrid)
        if textgrid is not None
        else estimate_timings(words, syllables_per_s=syllables_per_s)
    )
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    tg = make_tagger(tagger)
    tags = tg.tag([w.norm for w in words])
    chosen = select_gestures(candidates(words, tags), x, rng, selection=selection)
    model = get_robot(robot)
    joints = tuple(model.unit_joints)
    performed = [
        (c.gtype, c.lexeme, c.first, c.last, words[c.first].style)
        for c in chosen
        if c.gtype != "none"
    ]
    times, q, spans, keys = render(
        performed, timing.starts, timing.ends, rate_hz=float(rate_hz), joints=joints, rng=rng
    )
    q = look_at_hands(times, q, joints, spans, robot)
    q, clipped = model.enforce_limits(q, times, joints)
    prov = Provenance(file=str(textgrid) if textgrid is not None else "").with_step(
        "speak",
        expressivity=x,
        rate_hz=float(rate_hz),
        seed=seed if isinstance(seed, int) else None,
        timing=timing.source,
        tagger=tg.name,
        words=len(words),
        gestures=len(spans),
    )
    traj = JointTrajectory(
        times=times,
        q=q,
        joints=joints,
        robot=robot,
        segments=np.zeros(times.shape[0], dtype=np.int32),
        clipped=clipped,
        provenance=prov,
    )
    return SpeechGestures(
        trajectory=traj,
        words=words,
        tags=tags,
        timing=timing,
        chosen=[(c.gtype, c.lexeme, c.first, c.last) for c in chosen],
        spans=spans,
        keys=keys,
    )
