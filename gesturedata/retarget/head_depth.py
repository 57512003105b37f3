"""HeadYaw and HeadPitch from face points lifted with a depth camera.

The ``"3d"`` head (:func:`gesturedata.retarget.head.head_angles_3d`) takes the angles of
``h = Nose − mid(LEar, REar)``, whose forward component is a few centimetres of depth between the
nose and the ears. From a depth camera that component is the least reliable number of the
skeleton: the ears lie at the head's silhouette edge, where the depth window catches the side of
the head, the hair or the wall. On the demo's RealSense-style speaker the ears' depth error had a
robust spread of 21-23 mm and a bias of 8-10 cm towards the camera, which shrank ``h``'s forward
component to a third and made HeadYaw move at 1.7 rad/s RMS against 0.15 rad/s for the true
motion.

Here the angles use only what a depth camera measures well, the face points' lateral and
vertical positions (from the image), and replace the forward component by an anthropometric
constant: ``r = NOSE_DEPTH_RATIO ×`` the speaker's ear span. Then

``HeadYaw = asin(h_y / r)`` and ``HeadPitch = atan2(−h_z, r cos(HeadYaw)) − neutral``

(body frame: x forward, y to the person's left, z up; ``neutral`` the speaker's median pitch).
The ratio is measured on real people: MediaPipe world landmarks of the 7 FLESH trials
(``../shared/data/keypoints/mediapipe_flesh``) give a horizontal nose-to-ear-midpoint distance
of 0.757-0.811 (median 0.775) of the ear-to-ear distance; anthropometric tables (nose tip to
tragion about 11 cm, bitragion breadth about 14.5 cm) agree.
"""

from __future__ import annotations

import numpy as np

from gesturedata.retarget._fill import finite_rows
from gesturedata.types import F64, BoolArr

__all__ = ["NOSE_DEPTH_RATIO", "SPAN_PERCENTILE", "head_angles_lateral"]

NOSE_DEPTH_RATIO = 0.775
"""Horizontal distance from the ears' midpoint to the nose over the ear-to-ear distance."""
SPAN_PERCENTILE = 90.0
"""The ear span is this percentile of the lateral ear distance over frames: a head turned by
``θ`` shows ``cos θ`` of its span sideways, and the speaker faces the camera most of the time."""


def head_angles_lateral(
    nose: F64, lear: F64, rear: F64, *, neutral_pitch: float | None = None
) -> tuple[F64, F64, BoolArr]:
    """HeadYaw and HeadPitch (T,) rad from the face points' lateral and vertical offsets.

    Parameters
    ----------
    nose, lear, rear
        (T, 3) body-frame points (m), NaN where missing; from a depth-camera lift.
    neutral_pitch
        Raw pitch (rad) of looking straight ahead; None: the speaker's median.

    Returns
    -------
    yaw, pitch, valid
        (T,) radians (NaN where not valid) and (T,) bool: frames with the nose and both ears
        (a frame with one ear is held by the caller, as for the ``"3d"`` head). With no such
        frame, or an ear span of zero, nothing is valid.
    """
    both = finite_rows(lear) & finite_rows(rear)
    valid = both & finite_rows(nose)
    n = nose.shape[0]
    if not valid.any():
        return np.full(n, np.nan), np.full(n, np.nan), valid
    span = np.abs(lear[valid, 1] - rear[valid, 1])
    r = NOSE_DEPTH_RATIO * float(np.percentile(span, SPAN_PERCENTILE))
    if not r > 1e-6:
        return np.full(n, np.nan), np.full(n, np.nan), np.zeros(n, dtype=bool)
    h = np.where(valid[:, None], nose - 0.5 * (lear + rear), 0.0)
    yaw = np.where(valid, np.arcsin(np.clip(h[:, 1] / r, -1.0, 1.0)), np.nan)
    raw_pitch = np.where(valid, np.arctan2(-h[:, 2], r * np.cos(np.nan_to_num(yaw))), np.nan)
    if neutral_pitch is None:
        neutral_pitch = float(np.median(raw_pitch[valid]))
    return yaw, raw_pitch - neutral_pitch, valid
