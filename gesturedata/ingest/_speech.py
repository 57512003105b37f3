"""Speech beside motion: a recording's speech sidecar read as timing the metrics can use.

A sidecar is a WAV file (any PCM or float sample format, the ``WAVE_FORMAT_EXTENSIBLE`` header
included — read by :func:`scipy.io.wavfile.read`, which Python's :mod:`wave` is not), an
amplitude-envelope CSV (``time,value`` rows, seconds and any non-negative unit, a header line
allowed) or a Praat TextGrid of words (its first interval tier whose name says words, else its
first tier; :func:`gesturedata.speech.timing.read_textgrid`). :func:`find_speech` finds one by
name next to a recording (``talk.mcap`` → ``talk.wav``, ``talk.envelope.csv``, ``talk.TextGrid``,
and the same for a MediaPipe trial's or an OpenPose folder's stem).

A WAV becomes an envelope: the RMS of the mono signal over 25 ms windows every 10 ms
(:data:`ENVELOPE_HZ`), scaled to a maximum of 1. Times are seconds from the start of the file,
aligned with the motion by start (:func:`check_alignment` warns when the durations differ).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from gesturedata.errors import GestureDataWarning, IngestError
from gesturedata.types import F64

__all__ = [
    "ENVELOPE_HZ",
    "SPEECH_SUFFIXES",
    "SpeechTrack",
    "check_alignment",
    "find_speech",
    "read_speech",
]


ENVELOPE_HZ = 100.0
"""Rate of the envelope computed from a WAV, Hz (10 ms hops)."""
_WINDOW_S = 0.025
"""RMS window of that envelope, s."""
SPEECH_SUFFIXES = (".wav", ".envelope.csv", ".TextGrid", ".textgrid")
"""Sidecar names tried next to a recording, in this order."""
_ALIGN_TOLERANCE_S = 0.5
"""Speech and motion durations further apart than this are warned about, s."""


@dataclass(frozen=True, eq=False)
class SpeechTrack:
    """Speech timing of one recording.

    Attributes
    ----------
    path
        The sidecar file.
    kind
        ``"wav"``, ``"envelope"`` or ``"textgrid"``.
    times, envelope
        (N,) seconds from the file's start and the amplitude envelope at them (max 1 for a WAV;
        as given for a CSV); empty for a TextGrid.
    words
        ``(start s, stop s, word)`` of the non-empty intervals of a TextGrid; empty otherwise.
    duration_s
        How long the speech lasts, s (the WAV's length, the CSV's last time, the grid's end).
    """

    path: str
    kind: str
    times: F64
    envelope: F64
    words: tuple[tuple[float, float, str], ...]
    duration_s: float

    def envelope_at(self, times_s: npt.ArrayLike) -> F64:
        """(T,) the envelope linearly interpolated at ``times_s``; NaN outside its span or
        without an envelope (a TextGrid)."""
        t = np.asarray(times_s, dtype=np.float64)
        if self.times.size < 2:
            return np.full(t.shape, np.nan)
        out: F64 = np.interp(t, self.times, self.envelope, left=np.nan, right=np.nan)
        return out

    def onsets_s(self) -> F64:
        """(K,) word onsets of a TextGrid, s; empty otherwise (use the envelope's onsets)."""
        return np.array([w[0] for w in self.words], dtype=np.float64)


def find_speech(recording: str | Path) -> Path | None:
    """The speech sidecar next to a recording, or None: same stem (a MediaPipe trial's stem
    without ``_body``/``_body_world``), one of :data:`SPEECH_SUFFIXES`."""
    p = Path(recording)
    stem = p.name if p.is_dir() else p.stem
    for tail in ("_body_world", "_body", "_hands_world", "_hands"):
        if stem.endswith(tail):
            stem = stem[: -len(tail)]
            break
    for suffix in SPEECH_SUFFIXES:
        cand = p.parent / f"{stem}{suffix}"
        if cand.is_file():
            return cand
    return None


def read_speech(path: str | Path) -> SpeechTrack:
    """Read a speech sidecar (module docstring).

    Raises
    ------
    IngestError
        A file that is missing, unreadable, of another kind, or holds no speech (an empty WAV, an
        envelope CSV with a bad line, a TextGrid without intervals); the message names the file.
    """
    p = Path(path)
    if not p.is_file():
        raise IngestError(f"speech file {p} does not exist or is not a file", path=p)
    name = p.name.lower()
    if name.endswith(".wav"):
        return _wav(p)
    if name.endswith(".csv"):
        return _envelope_csv(p)
    if name.endswith(".textgrid"):
        return _textgrid(p)
    raise IngestError(
        f"{p}: not a speech file gesturedata reads; give a .wav, an envelope .csv (time,value) "
        "or a Praat .TextGrid",
        path=p,
    )


def _wav(p: Path) -> SpeechTrack:
    from scipy.io import wavfile

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # scipy warns about chunks it skips (LIST, ...)
            rate, data = wavfile.read(p)
    except Exception as err:  # scipy's parser fails in many ways on a damaged file
        raise IngestError(
            f"{p}: not a readable WAV file ({type(err).__name__}: {err}); export it again as PCM "
            "or float WAV",
            path=p,
        ) from err
    x = np.asarray(data)
    if x.ndim == 2:
        x = x.astype(np.float64).mean(axis=1)
    x = x.astype(np.float64)
    if data.dtype.kind in "iu":
        info = np.iinfo(data.dtype)
        x = (x - (info.max + info.min + 1) / 2) / max(abs(info.min), info.max)
    if x.size == 0 or not rate > 0:
        raise IngestError(f"{p}: the WAV file holds no samples", path=p)
    hop = max(1, round(rate / ENVELOPE_HZ))
    win = max(1, round(rate * _WINDOW_S))
    sq = np.concatenate([[0.0], np.cumsum(x * x)])
    centres = np.arange(0, x.size, hop)
    lo = np.clip(centres - win // 2, 0, x.size)
    hi = np.clip(centres + win // 2 + 1, 0, x.size)
    env = np.sqrt(np.maximum(sq[hi] - sq[lo], 0.0) / np.maximum(hi - lo, 1))
    peak = float(env.max())
    if peak > 0:
        env = env / peak
    return SpeechTrack(str(p), "wav", centres / float(rate), env, (), x.size / float(rate))


def _envelope_csv(p: Path) -> SpeechTrack:
    try:
        lines = p.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as err:
        raise IngestError(f"cannot read the envelope CSV {p}: {err}", path=p) from err
    times: list[float] = []
    values: list[float] = []
    for i, line in enumerate(lines, start=1):
        cells = [c.strip() for c in line.split(",")]
        if not line.strip():
            continue
        if i == 1 and not _is_number(cells[0]):
            continue  # a header line
        if len(cells) < 2 or not (_is_number(cells[0]) and _is_number(cells[1])):
            raise IngestError(
                f"{p}, line {i}: {line!r} is not 'time,value' (two numbers: seconds and the "
                "envelope)",
                path=p,
                field=f"line {i}",
                value=line,
            )
        t, v = float(cells[0]), float(cells[1])
        if not (np.isfinite(t) and np.isfinite(v) and v >= 0):
            raise IngestError(
                f"{p}, line {i}: time {cells[0]} and value {cells[1]} must be finite, the value "
                ">= 0",
                path=p,
                field=f"line {i}",
                value=line,
            )
        if times and t <= times[-1]:
            raise IngestError(
                f"{p}, line {i}: time {t:g} s does not come after {times[-1]:g} s; sort the rows",
                path=p,
                field=f"line {i}",
                value=t,
            )
        times.append(t)
        values.append(v)
    if len(times) < 2:
        raise IngestError(f"{p}: an envelope needs at least two rows of time,value", path=p)
    t_arr, v_arr = np.asarray(times), np.asarray(values)
    return SpeechTrack(str(p), "envelope", t_arr - t_arr[0], v_arr, (), float(t_arr[-1] - t_arr[0]))


def _textgrid(p: Path) -> SpeechTrack:
    from gesturedata.speech.text import SpeechError
    from gesturedata.speech.timing import read_textgrid

    try:
        tiers = read_textgrid(p)
    except SpeechError as err:
        raise IngestError(str(err), path=p) from err
    if not tiers:
        raise IngestError(f"{p}: the TextGrid has no interval tier", path=p)
    name = next((n for n in tiers if "word" in n.lower()), next(iter(tiers)))
    intervals = tiers[name]
    words = tuple((float(a), float(b), s) for a, b, s in intervals if s.strip())
    if not words:
        raise IngestError(f"{p}: tier {name!r} has no labelled interval (no words)", path=p)
    end = max(float(b) for _, b, _ in intervals)
    empty = np.zeros(0)
    return SpeechTrack(str(p), "textgrid", empty, empty, words, end)


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def check_alignment(track: SpeechTrack, motion_duration_s: float, recording: str) -> None:
    """Warn when the speech and the motion last differently (aligned by their starts)."""
    if abs(track.duration_s - motion_duration_s) > _ALIGN_TOLERANCE_S:
        warnings.warn(
            f"{recording}: the speech in {track.path} lasts {track.duration_s:.2f} s and the "
            f"motion {motion_duration_s:.2f} s; they are aligned by their starts",
            GestureDataWarning,
            stacklevel=2,
        )
