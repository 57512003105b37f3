"""Seeded timing of beat gestures: phrases, strokes, and the smooth curves built from them.

A talk is a sequence of gesture *phrases* (a few seconds in which one or both hands are raised into
the gesture space in front of the torso) separated by rests (hands down). Inside a phrase the raised
hands make *beats*: short down-up strokes of 0.5-1 s at the speaker's tempo, the rhythmic gesture
that accompanies speech (Zabala et al., section 2: beats are the most frequent gesture while
talking). Everything here is a pure function of the schedule and the query times, so any frame rate
can be sampled from the same motion.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

F64 = npt.NDArray[np.float64]

__all__ = ["Schedule", "Wobble", "envelopes", "make_schedule", "pulses", "smoothstep"]

_RAMP_IN_S = 0.45
_RAMP_OUT_S = 0.55


@dataclass(frozen=True, eq=False)
class Schedule:
    """Phrases and beats of one talk (times in seconds from the start, windows half-open).

    Attributes
    ----------
    phrase_start_s, phrase_stop_s
        (P,) float64 phrase windows ``[start, stop)``.
    phrase_hands
        (P, 2) bool, which hands (left, right) gesture in each phrase.
    beat_start_s, beat_duration_s
        (B,) float64 stroke onsets and durations (0.5-1 s).
    beat_hands
        (B, 2) bool, which hands (left, right) make each stroke.
    beat_amplitude
        (B, 2) float64 stroke strengths per hand, about 0.5-1.3.
    beat_nod
        (B,) float64 head-nod strength accompanying each stroke (0 for most).
    """

    phrase_start_s: F64
    phrase_stop_s: F64
    phrase_hands: npt.NDArray[np.bool_]
    beat_start_s: F64
    beat_duration_s: F64
    beat_hands: npt.NDArray[np.bool_]
    beat_amplitude: F64
    beat_nod: F64


def make_schedule(
    rng: np.random.Generator,
    duration_s: float,
    *,
    beat_interval_s: float,
    both_hands_p: float = 0.5,
    right_hand_p: float = 0.3,
) -> Schedule:
    """Draw a seeded schedule of phrases and beats covering ``[0, duration_s)``.

    Parameters
    ----------
    rng
        The random generator (all choices come from it).
    duration_s
        Length of the talk, seconds.
    beat_interval_s
        Mean time between beat onsets, seconds (the speaker's tempo); strokes last 0.5-1 s.
    both_hands_p, right_hand_p
        Probabilities that a phrase uses both hands or the right hand only (else the left only).
    """
    starts: list[float] = []
    stops: list[float] = []
    hands: list[tuple[bool, bool]] = []
    t = float(rng.uniform(0.6, 1.5))
    while t < duration_s - 2.0:
        length = float(rng.uniform(2.5, 7.0))
        stop = min(t + length, duration_s - 0.8)
        u = rng.uniform()
        both = u < both_hands_p
        right = both or u < both_hands_p + right_hand_p
        starts.append(t)
        stops.append(stop)
        hands.append((both or not right, right))
        t = stop + float(rng.uniform(1.1, 3.0))
    b_start: list[float] = []
    b_dur: list[float] = []
    b_hands: list[tuple[bool, bool]] = []
    for start, stop, (left, right) in zip(starts, stops, hands, strict=True):
        tb = start + _RAMP_IN_S * 0.6 + float(rng.uniform(0.0, 0.2))
        while True:
            dur = float(np.clip(rng.normal(0.72, 0.12), 0.5, 1.0))
            if tb + dur > stop - _RAMP_OUT_S * 0.5:
                break
            b_start.append(tb)
            b_dur.append(dur)
            # in a two-handed phrase a stroke is now and then made by one hand only
            one = left and right and rng.uniform() < 0.2
            side_right = rng.uniform() < 0.5
            b_hands.append(
                (left and not (one and side_right), right and not (one and not side_right))
            )
            tb += max(dur, beat_interval_s * float(rng.uniform(0.75, 1.35)))
    n_beats = len(b_start)
    amp = rng.uniform(0.55, 1.3, size=(n_beats, 2))
    nod = np.where(rng.uniform(size=n_beats) < 0.4, rng.uniform(0.6, 1.0, size=n_beats), 0.0)
    return Schedule(
        phrase_start_s=np.asarray(starts, dtype=np.float64),
        phrase_stop_s=np.asarray(stops, dtype=np.float64),
        phrase_hands=np.asarray(hands, dtype=bool).reshape(-1, 2),
        beat_start_s=np.asarray(b_start, dtype=np.float64),
        beat_duration_s=np.asarray(b_dur, dtype=np.float64),
        beat_hands=np.asarray(b_hands, dtype=bool).reshape(-1, 2),
        beat_amplitude=amp,
        beat_nod=nod,
    )


def smoothstep(x: F64) -> F64:
    """Cubic ease 3x^2 - 2x^3 of ``x`` clipped to [0, 1] (C1-continuous)."""
    c = np.clip(x, 0.0, 1.0)
    return c * c * (3.0 - 2.0 * c)


def envelopes(schedule: Schedule, times_s: F64) -> F64:
    """How far each hand is raised into the gesture space, per phrase.

    Returns
    -------
    (P, 2, T) float64 in [0, 1]: phrase p's raise of the left (0) and right (1) hand at each time.
    """
    t = np.asarray(times_s, dtype=np.float64)[None, :]
    start = schedule.phrase_start_s[:, None]
    stop = schedule.phrase_stop_s[:, None]
    ramp = smoothstep((t - start) / _RAMP_IN_S) * smoothstep((stop - t) / _RAMP_OUT_S)
    out: F64 = ramp[:, None, :] * schedule.phrase_hands[:, :, None]
    return out


def _stroke_shape(s: F64) -> F64:
    # a skewed bump on [0, 1): fast down-stroke (peak near s = 0.35), slower recovery; zero slope at
    # both ends, so strokes chain smoothly
    inside = (s >= 0.0) & (s < 1.0)
    w = s + 0.8 * np.sin(np.pi * s) / np.pi
    return np.where(inside, np.sin(np.pi * w) ** 2, 0.0)


def pulses(schedule: Schedule, times_s: F64) -> tuple[F64, F64]:
    """Stroke curves of the hands and the head.

    Returns
    -------
    hands
        (2, T) float64: summed stroke strength of the left and right hand (0 between strokes).
    nod
        (T,) float64: head-nod strength (0 between nods).
    """
    t = np.asarray(times_s, dtype=np.float64)
    s = (t[None, :] - schedule.beat_start_s[:, None]) / schedule.beat_duration_s[:, None]
    shape = _stroke_shape(s)  # (B, T)
    weight = schedule.beat_amplitude * schedule.beat_hands  # (B, 2)
    hands: F64 = np.einsum("bh,bt->ht", weight, shape)
    # the head nods a little later and shorter than the hand stroke
    s_nod = (t[None, :] - schedule.beat_start_s[:, None] - 0.05) / (
        0.85 * schedule.beat_duration_s[:, None]
    )
    nod: F64 = schedule.beat_nod @ _stroke_shape(s_nod)
    return hands, nod


@dataclass(frozen=True, eq=False)
class Wobble:
    """A smooth random curve: a sum of three sinusoids with seeded frequencies and phases.

    Drawn once (:meth:`draw`), evaluated at any times, so every frame rate samples the same curve.
    """

    amplitude: float
    freqs_hz: F64
    phases_rad: F64
    weights: F64

    @classmethod
    def draw(
        cls, rng: np.random.Generator, amplitude: float, freqs_hz: tuple[float, float]
    ) -> Wobble:
        """Draw a curve that stays within +-``amplitude``, components in ``freqs_hz`` (Hz)."""
        w = rng.uniform(0.5, 1.0, size=3)
        return cls(
            amplitude=amplitude,
            freqs_hz=rng.uniform(*freqs_hz, size=3),
            phases_rad=rng.uniform(0.0, 2.0 * np.pi, size=3),
            weights=w / w.sum(),
        )

    def __call__(self, times_s: F64) -> F64:
        """(T,) values of the curve at ``times_s`` (seconds)."""
        t = np.asarray(times_s, dtype=np.float64)
        arg = 2 * np.pi * self.freqs_hz[:, None] * t[None, :] + self.phases_rad[:, None]
        out: F64 = self.amplitude * (self.weights[:, None] * np.sin(arg)).sum(0)
        return out
