"""Removing depth spikes from keypoints lifted with a depth camera.

A keypoint's depth is read from the depth image around its pixel. Near a silhouette's edge (a
wrist against the background, a hand's fingers, an ear at the side of the head) the window
catches the wall behind or a neighbouring limb for a frame or two, and the point jumps along its
ray by decimetres to metres; low-pass filtering later spreads such a jump over neighbouring
frames instead of removing it. On the demo's RealSense-style speaker ``speaker_a`` the
frame-to-frame change of the right hand's wrist point's depth error was 281 mm RMS, and 21 mm
once the spikes were replaced (99th percentile of the depth error about its median: 1,874 mm,
and 66 mm).

The filter is a Hampel filter on each point's depth along time: where a depth departs from the
median of the surrounding ``window_s`` seconds by more than ``threshold_m`` *and* by more than
``mad_k`` robust standard deviations of that window (1.4826 × its median absolute deviation),
the point is moved along its ray to the median depth. The robust-deviation test keeps real fast
motion towards the camera, whose window has a wide spread; a monotone approach is never touched,
since the running median of a monotone stretch is its centre value. Image positions are not
changed: only the depth, which is what the camera gets wrong at edges.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from gesturedata.errors import NormalizeError
from gesturedata.normalize.lift import _window_median
from gesturedata.types import F64, KeypointSequence

__all__ = ["DESPIKE_MAD_K", "DESPIKE_THRESHOLD_M", "DESPIKE_WINDOW_S", "despike_depth"]

DESPIKE_WINDOW_S = 0.2
"""Length of the running window, s (7 frames at 30 Hz): a spike of one or two frames is a
minority of it, and a hand pushed 30 cm towards the camera and back in 0.3 s is not clipped
(tests/normalize/test_depth_despike.py); 0.17 to 0.5 s remove the demo's spikes alike."""
DESPIKE_THRESHOLD_M = 0.03
"""Smallest departure from the window's median depth that counts as a spike, m (a RealSense
D435's depth noise at 2 m is about 1-2 cm)."""
DESPIKE_MAD_K = 3.0
"""A spike also departs from the median by more than this many robust standard deviations of
the window."""

_CHUNK = 4096  # frames filtered at once (bounds the (window, chunk, K) buffer)


def _running_median_and_mad(z: F64, half: int) -> tuple[F64, F64]:
    """Running median and median absolute deviation along axis 0 over ``2 * half + 1`` frames,
    ignoring NaN (NaN where a window has no finite value); the ends use the frames there are."""
    t = z.shape[0]
    padded = np.pad(z, ((half, half), (0, 0)), constant_values=np.nan)
    med = np.full(z.shape, np.nan)
    mad = np.full(z.shape, np.nan)
    offsets = np.arange(2 * half + 1)
    for lo in range(0, t, _CHUNK):
        hi = min(lo + _CHUNK, t)
        # (n, K, W): the frames of each window on the last axis, NaN where missing
        win = padded[lo + np.arange(hi - lo)[:, None] + offsets[None, :]].transpose(0, 2, 1)
        with np.errstate(invalid="ignore"):
            m = _window_median(win)
            d = _window_median(np.abs(win - m[..., None]))
        med[lo:hi] = m
        mad[lo:hi] = d
    return med, mad


def despike_depth(
    seq: KeypointSequence,
    *,
    window_s: float = DESPIKE_WINDOW_S,
    threshold_m: float = DESPIKE_THRESHOLD_M,
    mad_k: float = DESPIKE_MAD_K,
) -> KeypointSequence:
    """Move points whose depth spikes back to the local median depth along their rays.

    Parameters
    ----------
    seq
        (T, K, 3) metric points in a camera optical frame (z along the optical axis, m), as
        :func:`gesturedata.normalize.lift_to_3d` returns them; NaN where missing.
    window_s
        Running window, s; in frames ``2 * round(window_s / 2 * rate) + 1`` with the rate from
        the median step of ``seq.times`` (at least 3 frames).
    threshold_m, mad_k
        A depth is a spike when it departs from the window's median by more than ``threshold_m``
        and by more than ``mad_k`` × 1.4826 × the window's median absolute deviation.

    Returns
    -------
    KeypointSequence
        The same points with spiking depths replaced (x and y scaled along the ray, so the
        image position is kept), and a ``despike_depth`` provenance step with the window in
        frames, the thresholds and the number of points moved.
    """
    if seq.points.ndim != 3 or seq.points.shape[2] != 3 or seq.space != "metric":
        raise NormalizeError(
            f"{seq.provenance.file or 'the keypoint sequence'}: depth despiking needs (T, K, 3) "
            f"metric points in the camera frame, got {seq.space} {seq.points.shape}",
            field="space",
            value=seq.space,
        )
    if not (np.isfinite(window_s) and window_s > 0 and threshold_m >= 0 and mad_k >= 0):
        raise NormalizeError(
            f"depth despiking needs window_s > 0, threshold_m >= 0 and mad_k >= 0, got "
            f"{window_s!r}, {threshold_m!r}, {mad_k!r}",
            field="window_s",
            value=window_s,
        )
    steps = np.diff(seq.times)
    steps = steps[steps > 0]
    rate = 1.0 / float(np.median(steps)) if steps.size else 1.0
    half = max(1, round(window_s * rate / 2.0))
    p = seq.points.astype(np.float64)
    z = np.where(np.isfinite(p).all(axis=2) & (p[..., 2] > 0), p[..., 2], np.nan)
    med, mad = _running_median_and_mad(z, half)
    with np.errstate(invalid="ignore"):
        dev = np.abs(z - med)
        spike = (dev > threshold_m) & (dev > mad_k * 1.4826 * mad) & np.isfinite(med)
    scale = np.where(spike, med / np.where(spike, z, 1.0), 1.0)
    out = p * scale[..., None]
    return replace(
        seq,
        points=out.astype(seq.points.dtype),
        provenance=seq.provenance.with_step(
            "despike_depth",
            window_frames=int(2 * half + 1),
            rate_hz=round(rate, 6),
            threshold_m=float(threshold_m),
            mad_k=float(mad_k),
            points_moved=int(spike.sum()),
        ),
    )
