"""Speech–gesture synchrony: the beat alignment score and the lag of hand speed behind speech.

The gesture-generation literature scores how gesture beats fall on speech beats with the *beat
alignment score* (introduced for dance by Li et al., "AI Choreographer", ICCV 2021, and used for
co-speech gesture by Liu et al., BEAT, ECCV 2022): kinematic beats are the local minima of the
hand speed (the moments a stroke stops), speech beats are the onsets of the speech envelope (or of
words or syllables), and

    BA = (1 / |B_g|) Σ_{b ∈ B_g} exp(−min_{s ∈ B_s} (b − s)² / (2 σ²))

the mean, over kinematic beats, of a Gaussian of the distance to the nearest speech beat.
σ = :data:`SIGMA_S` (0.1 s: a beat within about a syllable's length counts as aligned; Li et al.
use 3 frames at 60 fps, 0.05 s, for dance, whose beats are sharper). Beside it,
:func:`speech_lag` gives the lag (s) at which the normalised cross-correlation of hand speed with
the speech envelope peaks: positive when the hands follow the speech.
"""

from __future__ import annotations

from typing import Final

import numpy as np
import numpy.typing as npt

from gesturedata.errors import MetricsError
from gesturedata.types import F64

__all__ = [
    "MIN_PROMINENCE",
    "ONSET_GAP_S",
    "SIGMA_S",
    "beat_alignment",
    "envelope_onsets",
    "kinematic_beats",
    "speech_lag",
]


SIGMA_S: Final = 0.1
"""Width σ of the beat alignment score's Gaussian, s."""
MIN_PROMINENCE: Final = 0.1
"""A speed minimum counts as a beat when its prominence is at least this fraction of the speed's
range (5th to 95th percentile), and an envelope onset when its rise is at least this fraction of
the largest rise: tracker jitter and microphone noise are not beats."""
ONSET_GAP_S: Final = 0.1
"""Shortest time between two speech onsets, s (a syllable is longer)."""


def _check(x: npt.ArrayLike, rate_hz: float, what: str) -> F64:
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim != 1 or arr.size < 3 or not np.isfinite(arr).all():
        raise MetricsError(
            f"{what} must be a 1-D array of at least 3 finite values, got shape {arr.shape}",
            field=what,
        )
    if not (rate_hz > 0 and np.isfinite(rate_hz)):
        raise MetricsError(f"the rate of {what} must be positive, got {rate_hz}", field="rate_hz")
    return arr


def _prominent(x: F64) -> float:
    lo, hi = np.percentile(x, [5.0, 95.0])
    return MIN_PROMINENCE * float(hi - lo)


def kinematic_beats(speed: npt.ArrayLike, rate_hz: float) -> F64:
    """Times (s, from the first sample) of the prominent local minima of a hand's speed.

    Parameters
    ----------
    speed
        (T,) hand speed (any unit, e.g. m/s), sampled at ``rate_hz``.
    rate_hz
        Sample rate, Hz.
    """
    from scipy.signal import find_peaks

    v = _check(speed, rate_hz, "speed")
    idx, _ = find_peaks(-v, prominence=max(_prominent(v), 1e-12))
    out: F64 = idx.astype(np.float64) / float(rate_hz)
    return out


def envelope_onsets(envelope: npt.ArrayLike, rate_hz: float) -> F64:
    """Times (s) of the onsets of a speech amplitude envelope: the peaks of its rise that reach
    :data:`MIN_PROMINENCE` of the largest, :data:`ONSET_GAP_S` apart at least.

    Parameters
    ----------
    envelope
        (N,) amplitude envelope (any unit), sampled at ``rate_hz``.
    rate_hz
        Sample rate, Hz.
    """
    from scipy.signal import find_peaks

    e = _check(envelope, rate_hz, "envelope")
    rise = np.maximum(np.diff(e), 0.0)
    # onsets are rare: a fraction of the largest rise, not of a percentile range, sets the bar;
    # two onsets are at least ONSET_GAP_S apart
    idx, _ = find_peaks(
        rise,
        height=max(MIN_PROMINENCE * float(rise.max()), 1e-12),
        distance=max(1, round(ONSET_GAP_S * rate_hz)),
    )
    # the rise between samples i and i+1 is placed at i + 0.5
    out: F64 = (idx.astype(np.float64) + 0.5) / float(rate_hz)
    return out


def beat_alignment(
    motion_beats_s: npt.ArrayLike, speech_beats_s: npt.ArrayLike, sigma_s: float = SIGMA_S
) -> float:
    """The beat alignment score (module docstring), in [0, 1]; NaN without kinematic beats.

    Parameters
    ----------
    motion_beats_s, speech_beats_s
        Beat times, s, on one clock.
    sigma_s
        σ of the Gaussian, s.

    Raises
    ------
    MetricsError
        No speech beats (the score is undefined), or σ not positive.
    """
    g = np.asarray(motion_beats_s, dtype=np.float64).ravel()
    s = np.sort(np.asarray(speech_beats_s, dtype=np.float64).ravel())
    if not sigma_s > 0:
        raise MetricsError(f"sigma must be positive, got {sigma_s}", field="sigma_s")
    if s.size == 0:
        raise MetricsError("no speech beats: the beat alignment score needs some", field="speech")
    if g.size == 0:
        return float("nan")
    j = np.clip(np.searchsorted(s, g), 1, max(s.size - 1, 1))
    near = np.minimum(np.abs(g - s[j - 1]), np.abs(g - s[np.minimum(j, s.size - 1)]))
    return float(np.mean(np.exp(-(near**2) / (2.0 * sigma_s**2))))


def speech_lag(
    speed: npt.ArrayLike, envelope: npt.ArrayLike, rate_hz: float, max_lag_s: float = 1.0
) -> tuple[float, float]:
    """Lag (s) and value of the peak normalised cross-correlation of hand speed with the speech
    envelope, both sampled at ``rate_hz`` on one clock; positive: the hands follow the speech.

    Raises
    ------
    MetricsError
        Signals of different lengths, constant signals, or a non-positive ``max_lag_s``.
    """
    v = _check(speed, rate_hz, "speed")
    e = _check(envelope, rate_hz, "envelope")
    if v.size != e.size:
        raise MetricsError(
            f"speed ({v.size} samples) and envelope ({e.size}) must cover the same frames",
            field="envelope",
        )
    if not max_lag_s > 0:
        raise MetricsError(f"max_lag_s must be positive, got {max_lag_s}", field="max_lag_s")
    v, e = v - v.mean(), e - e.mean()
    if not (v.std() > 0 and e.std() > 0):
        raise MetricsError("a constant signal has no cross-correlation peak", field="speed")
    m = min(round(max_lag_s * rate_hz), v.size - 2)
    lags = np.arange(-m, m + 1)
    corr = np.empty(lags.size)
    for i, k in enumerate(lags):  # at most 2 max_lag_s · rate + 1 dot products
        a, b = (v[k:], e[: v.size - k]) if k >= 0 else (v[:k], e[-k:])
        corr[i] = float(np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b) + 1e-300))
    best = int(np.argmax(corr))
    return float(lags[best] / rate_hz), float(corr[best])
