"""HeadYaw and HeadPitch from body-frame face points.

Two variants:

``"3d"`` (default; needs no calibration): ``h = Nose − mid(LEar, REar)`` in the body frame,
``HeadYaw = atan2(h_y, h_x)`` (> 0 turns left), ``HeadPitch = atan2(−h_z, |h_xy|) − neutral``
(> 0 looks down), with ``neutral`` the speaker's median pitch (the nose sits lower than the ears
when one looks straight ahead) or a given angle. A frame with one ear only counts as missing (the
previous value is held) when other frames show both ears, since a single ear sits several cm to
the side of the midpoint; only a speaker never seen with both ears uses the one ear there is.

``"seed"`` (Zabala et al. (2022) eqs. 1–2, calibrated per speaker): ``NN = Nose − Neck``; HeadPitch
is ``rangeConv(|NN|)`` onto ``pitch_range`` inverted (a shorter nose–neck distance means looking
down); HeadYaw is ``rangeConv(asin(n_y))`` with ``n = NN / |NN|`` onto ``yaw_range``. The seed
writes ``−asin(NN_x)`` with image x; in the body frame the lateral axis is Y (to the person's
left), so ``asin(n_y)`` gives HeadYaw > 0 for a turn to the left as the robot convention wants.

References
----------
Zabala et al. (2022), section 3.2.2, eqs. 1 and 2; docs/retarget.md, "Head" and "Hands".
"""

from __future__ import annotations

import numpy as np

from gesturedata.retarget._fill import finite_rows, norm_rows, range_conv
from gesturedata.types import F64, BoolArr

__all__ = ["head_angles_3d", "head_angles_seed"]


def head_angles_3d(
    nose: F64, lear: F64, rear: F64, *, neutral_pitch: float | None = None
) -> tuple[F64, F64, BoolArr]:
    """HeadYaw and HeadPitch (T,) rad from nose and ear points (T, 3) in the body frame.

    Parameters
    ----------
    nose, lear, rear
        (T, 3) body-frame points (m), NaN where missing.
    neutral_pitch
        Pitch (rad) of ``h`` when looking straight ahead; None: the speaker's median.

    Returns
    -------
    yaw, pitch, valid
        (T,) radians (NaN where not valid) and (T,) bool.
    """
    both = finite_rows(lear) & finite_rows(rear)
    mid = np.where(both[:, None], 0.5 * (lear + rear), np.where(np.isfinite(lear), lear, rear))
    h = nose - mid
    valid = finite_rows(h)
    valid &= np.where(valid, norm_rows(h), 0.0) > 1e-6
    if both.any():
        # one ear alone is ~7 cm off the ears' midpoint sideways: the yaw would jump by ~35°,
        # so such frames count as missing (held) whenever the speaker shows both ears elsewhere
        valid &= both
    yaw = np.where(valid, np.arctan2(h[:, 1], h[:, 0]), np.nan)
    raw_pitch = np.where(valid, np.arctan2(-h[:, 2], np.hypot(h[:, 0], h[:, 1])), np.nan)
    if neutral_pitch is None:
        ref = valid & both if (valid & both).any() else valid
        neutral_pitch = float(np.median(raw_pitch[ref])) if ref.any() else 0.0
    return yaw, raw_pitch - neutral_pitch, valid


def head_angles_seed(
    nose: F64,
    neck: F64,
    *,
    yaw_range: tuple[float, float],
    pitch_range: tuple[float, float],
    percentiles: tuple[float, float] = (5.0, 95.0),
) -> tuple[F64, F64, BoolArr]:
    """HeadYaw and HeadPitch (T,) rad by Zabala et al. (2022) eqs. 1–2 with per-speaker range
    conversion.

    Parameters
    ----------
    nose, neck
        (T, 3) body-frame points (m), NaN where missing.
    yaw_range, pitch_range
        Robot ranges (rad) that the speaker's robust range maps onto.
    percentiles
        Robust range of the speaker's measures (see :func:`range_conv`).

    Returns
    -------
    yaw, pitch, valid
        (T,) radians (NaN where not valid) and (T,) bool.
    """
    nn = nose - neck
    dist = norm_rows(nn)
    valid = np.isfinite(dist) & (dist > 1e-6)
    with np.errstate(invalid="ignore", divide="ignore"):
        lateral = np.where(valid, np.arcsin(np.clip(nn[:, 1] / dist, -1, 1)), np.nan)
    d = np.where(valid, dist, np.nan)
    pitch = range_conv(d, (pitch_range[1], pitch_range[0]), percentiles=percentiles)
    yaw = range_conv(lateral, yaw_range, percentiles=percentiles)
    return yaw, pitch, valid
