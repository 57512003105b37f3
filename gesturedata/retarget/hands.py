"""WristYaw, hand opening and palm/back side from body-frame hand points (Zabala et al. (2022) eqs.
3–7).

The seed works in the image of a camera facing the speaker. In the body frame (X forward, Y to
the person's left, Z up) that image plane is the frontal plane seen from the front, with
coordinates ``(a, b) = (Y, Z)`` (a to the viewer's right, b up).

- Side (eqs. 3–5): fingertips relative to the thumb tip, rotated so the pinky tip lies on the
  positive a axis; the index, middle and ring tips above that line are counted. For the right
  hand two or more above means the back of the hand is shown, otherwise the palm; the left hand
  the opposite (the seed's rule; with ``b`` up rather than the image's y down).
- WristYaw (eq. 6): the thumb–pinky tip distance in the frontal plane (largest when the hand
  faces the viewer), signed +1 for palm and −1 for back, then ``rangeConv`` over the speaker's
  robust range onto ``±wrist_yaw_max`` for the left hand; the right hand is the mirror image
  (negated: WristYaw turns about the forearm axis, which the sagittal mirror flips). Where the
  wrist is low (below the neck by more than half the torso length: in front of the chest tablet)
  the range is narrowed by ``low_scale``. The seed states the mapping but not its sign or how the
  side enters it; this signed reading is ours.
- Opening (eq. 7): the 3-D distance from the hand's wrist point to the middle fingertip,
  ``rangeConv`` onto the robot hand's range (0.02 … 0.98 on Pepper).

References
----------
Zabala et al. (2022), section 3.2.3, eqs. 3–7; docs/retarget.md, "Head" and "Hands".
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from gesturedata.retarget._fill import finite_rows, norm_rows, range_conv
from gesturedata.types import F64, BoolArr

__all__ = ["HandRanges", "hand_side", "hand_values"]

Side = Literal["L", "R"]


@dataclass(frozen=True)
class HandRanges:
    """The ranges :func:`hand_values` maps a speaker's hand onto.

    Attributes
    ----------
    wrist_yaw_max
        Half range of WristYaw (rad) the speaker's range maps onto.
    hand_range
        (closed, open) robot hand values (0 … 1).
    low_scale
        Factor on the WristYaw range while the wrist is low, dimensionless.
    percentiles
        Robust per-speaker range (lower, upper), percent (see
        :func:`~gesturedata.retarget._fill.range_conv`).
    """

    wrist_yaw_max: float
    hand_range: tuple[float, float]
    low_scale: float = 0.5
    percentiles: tuple[float, float] = (5.0, 95.0)


def _frontal(p: F64) -> F64:
    return p[:, 1:3]


def hand_side(thumb: F64, index: F64, middle: F64, ring: F64, pinky: F64, *, side: Side) -> F64:
    """+1 where the palm is shown to a viewer in front, −1 for the back, NaN where unknown.

    Parameters
    ----------
    thumb, index, middle, ring, pinky
        (T, 3) fingertip points in the body frame (m), NaN where missing.
    side
        ``"L"`` or ``"R"``: whose hand.
    """
    t = _frontal(thumb)
    line = _frontal(pinky) - t
    count = np.zeros(t.shape[0])
    valid = finite_rows(line) & (np.hypot(line[:, 0], line[:, 1]) > 1e-9)
    for tip in (index, middle, ring):
        rel = _frontal(tip) - t
        above = line[:, 0] * rel[:, 1] - line[:, 1] * rel[:, 0] > 0  # y' > 0 after the rotation
        count += above
        valid &= finite_rows(rel)
    back_if_up = side == "R"
    up = count >= 2
    palm = ~up if back_if_up else up
    return np.where(valid, np.where(palm, 1.0, -1.0), np.nan)


def hand_values(
    tips: dict[str, F64],
    hand_wrist: F64,
    body_wrist_z: F64,
    torso_length_m: float,
    *,
    side: Side,
    ranges: HandRanges,
) -> tuple[F64, F64, BoolArr, BoolArr]:
    """WristYaw (rad) and hand opening (0 … 1) of one hand, NaN where not measurable.

    Parameters
    ----------
    tips
        ``"Thumb", "Index", "Middle", "Ring", "Pinky"`` → (T, 3) fingertips, body frame, m.
    hand_wrist
        (T, 3) the hand layout's wrist point (m).
    body_wrist_z
        (T,) height of the wrist (m, body frame: 0 at the neck), for the low-wrist narrowing.
    torso_length_m
        Neck–hip distance of the speaker (m).
    side
        ``"L"`` or ``"R"``.
    ranges
        The WristYaw half range, the robot hand's range, the low-wrist factor and the robust
        percentiles (:class:`HandRanges`).

    Returns
    -------
    wrist_yaw, opening, yaw_valid, open_valid
        (T,) values and (T,) bool masks of frames where they were measured.
    """
    sgn = hand_side(tips["Thumb"], tips["Index"], tips["Middle"], tips["Ring"], tips["Pinky"],
                    side=side)  # fmt: skip
    tp_vec = _frontal(tips["Pinky"]) - _frontal(tips["Thumb"])
    tp = np.hypot(tp_vec[:, 0], tp_vec[:, 1])
    signed = sgn * tp
    yaw_valid = np.isfinite(signed)
    percentiles = ranges.percentiles
    unit = range_conv(signed, (-1.0, 1.0), percentiles=percentiles)
    low = np.nan_to_num(body_wrist_z, nan=0.0) < -0.5 * torso_length_m
    half = np.where(low, ranges.low_scale * ranges.wrist_yaw_max, ranges.wrist_yaw_max)
    wrist_yaw = unit * half * (1.0 if side == "L" else -1.0)
    mw = norm_rows(tips["Middle"] - hand_wrist)
    open_valid = np.isfinite(mw)
    opening = range_conv(mw, ranges.hand_range, percentiles=percentiles)
    return wrist_yaw, opening, yaw_valid, open_valid
