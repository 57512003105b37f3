"""The five gesture phases (Kendon; McNeill) inside detected gesture units, where the data allow.

Rest, Preparation, Stroke, Hold and Retraction, the labels of the UCI Gesture Phase Segmentation
dataset (Madeo, Peres, Lima 2013), from two per-frame signals the segmentation already has: the
hands' speed and their distance from the rest pose (the median pose of the frames outside every
unit). Inside a unit ``[i0, i1)``:

- **Preparation** — from the unit's start until the hands first come within ``reach`` of the
  farthest distance from rest they reach in the unit (they travel out into the gesture space);
- **Retraction** — after the last frame that far out, to the unit's end (they travel back);
- **Hold** — between the two, a run of at least ``min_hold_s`` of frames slower than the
  segmentation's leave level (still, but away from rest: this is what tells a hold from a rest);
- **Stroke** — the rest of the middle.

Frames outside every unit are Rest. This is a rule on two signals, not a model of meaning: a
stroke that is itself slow, or a preparation that overshoots, is labelled by where the hands are.
``docs/recognition.md`` gives the per-phase frame accuracy on the expert-labelled UCI recording.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from gesturedata.types import F64

__all__ = ["PHASES", "label_phases", "phase_runs"]


PHASES = ("Rest", "Preparation", "Stroke", "Hold", "Retraction")
"""Phase names, as the UCI Gesture Phase Segmentation labels spell them."""
REACH = 0.5
"""Fraction of a unit's largest distance from rest that ends the preparation / starts the
retraction."""
MIN_HOLD_S = 0.2
"""Shortest still run inside a unit's middle that is a hold, s."""


def label_phases(
    times: F64,
    speed: F64,
    distance: F64,
    units: list[tuple[int, int]],
    still_level: float,
    *,
    reach: float = REACH,
    min_hold_s: float = MIN_HOLD_S,
) -> npt.NDArray[np.str_]:
    """One phase name per frame.

    Parameters
    ----------
    times
        (T,) seconds, increasing.
    speed
        (T,) hand speed (units/s), smoothed as the segmentation uses it.
    distance
        (T,) distance of the hands from the rest pose (units).
    units
        Gesture units as half-open frame ranges ``[i0, i1)``.
    still_level
        Speed under which a frame is still (the segmentation's leave level), units/s.
    reach, min_hold_s
        See :data:`REACH` and :data:`MIN_HOLD_S`.

    Returns
    -------
    (T,) array of names from :data:`PHASES`.
    """
    t = np.asarray(times, dtype=np.float64)
    s = np.nan_to_num(np.asarray(speed, dtype=np.float64))
    d = np.nan_to_num(np.asarray(distance, dtype=np.float64))
    out = np.full(t.size, "Rest", dtype="<U11")
    for i0, i1 in units:
        if i1 <= i0:
            continue
        du = d[i0:i1]
        far = np.flatnonzero(du >= reach * float(du.max()))
        a, b = i0 + int(far[0]), i0 + int(far[-1]) + 1
        out[i0:a] = "Preparation"
        out[b:i1] = "Retraction"
        out[a:b] = "Stroke"
        still = s[a:b] < still_level
        k = 0
        while k < still.size:  # runs of still frames in the middle
            if not still[k]:
                k += 1
                continue
            e = k
            while e < still.size and still[e]:
                e += 1
            if t[a + e - 1] - t[a + k] >= min_hold_s - 1e-9:
                out[a + k : a + e] = "Hold"
            k = e
    return out


def phase_runs(times: F64, labels: npt.NDArray[np.str_]) -> list[dict[str, float | str]]:
    """Runs of one phase: ``{"phase", "start_s", "stop_s"}`` (half-open, the last run ends one
    median frame step after its last frame)."""
    t = np.asarray(times, dtype=np.float64)
    if t.size == 0:
        return []
    step = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    change = np.flatnonzero(labels[1:] != labels[:-1]) + 1
    starts = np.concatenate([[0], change])
    stops = np.concatenate([change, [t.size]])
    return [
        {
            "phase": str(labels[a]),
            "start_s": float(t[a]),
            "stop_s": float(t[b] if b < t.size else t[-1] + step),
        }
        for a, b in zip(starts.tolist(), stops.tolist(), strict=True)
    ]
