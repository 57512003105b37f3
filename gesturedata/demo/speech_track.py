"""The demo speakers' speech: an amplitude envelope consistent with their beat gestures.

Co-speech beats land on stressed syllables (the stroke's apex, where the hand turns and its speed
is least, coincides with the syllable's onset). Each beat of a speaker's schedule
(:mod:`._schedule`) gets a syllable whose onset is at the stroke's middle (the apex of its
down-up curve), of a seeded loudness; between them the voice stays at a low level while the
speaker talks (inside a phrase) and is silent otherwise. The envelope is written at
:data:`ENVELOPE_HZ` as ``<recording>.envelope.csv`` (``time_s,envelope``), the sidecar name
``convert`` looks for beside a recording.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.typing as npt

from gesturedata.demo._rosfiles import make_readable
from gesturedata.demo._schedule import Schedule
from gesturedata.util.files import atomic_file

__all__ = ["ENVELOPE_HZ", "speech_envelope", "write_speech_envelope"]

F64 = npt.NDArray[np.float64]

ENVELOPE_HZ = 100.0
"""Rate of the demo envelopes, Hz."""
_RISE_S = 0.03
"""A syllable's rise, s."""
_DECAY_S = 0.12
"""Its decay time constant, s."""
_VOICE = 0.06
"""The voice's level between stressed syllables while talking (stressed syllables: 0.6-1)."""


def speech_envelope(schedule: Schedule, duration_s: float, rng: np.random.Generator) -> F64:
    """(N, 2) times (s) and envelope values of a talk at :data:`ENVELOPE_HZ`.

    Parameters
    ----------
    schedule
        The speaker's beats and phrases.
    duration_s
        Length, s.
    rng
        Draws the syllables' loudness.
    """
    t = np.arange(int(np.floor(duration_s * ENVELOPE_HZ)) + 1) / ENVELOPE_HZ
    talking = (
        (t[None, :] >= schedule.phrase_start_s[:, None])
        & (t[None, :] < schedule.phrase_stop_s[:, None])
    ).any(axis=0)
    env = np.where(talking, _VOICE, 0.0)
    onsets = schedule.beat_start_s + 0.5 * schedule.beat_duration_s
    loud = rng.uniform(0.6, 1.0, size=onsets.shape)
    for at, a in zip(onsets, loud, strict=True):
        lo, hi = np.searchsorted(t, [at, at + _RISE_S + 6 * _DECAY_S])
        d = t[lo:hi] - at
        shape = np.where(d < _RISE_S, d / _RISE_S, np.exp(-(d - _RISE_S) / _DECAY_S))
        env[lo:hi] = np.maximum(env[lo:hi], a * shape)
    return np.stack([t, env], axis=1)


def write_speech_envelope(path: Path, schedule: Schedule, duration_s: float, seed: int) -> Path:
    """Write :func:`speech_envelope` as ``path`` (CSV with a header; atomically)."""
    rows = speech_envelope(schedule, duration_s, np.random.default_rng(seed))
    text = "time_s,envelope\n" + "".join(f"{a:.2f},{b:.4f}\n" for a, b in rows)
    with atomic_file(path) as tmp:
        tmp.write_text(text)
        make_readable(tmp)
    return path
