"""Choregraphe key curves: cubic Bézier segments between keys, sampled exactly.

A curve is a list of keys ``(frame, value)``; each key may carry a left and a right tangent,
offsets ``(d_frame, d_value)`` relative to the key (abscissa in frames — negative on the left —,
ordinate in the curve's unit). Between keys ``k`` and ``k + 1`` the curve is the cubic Bézier with
control points ``P0 = (f_k, v_k)``, ``P1 = P0 + right_k``, ``P2 = P3 + left_{k+1}``,
``P3 = (f_{k+1}, v_{k+1})``; its value at a frame ``f`` is ``y(u)`` where ``x(u) = f`` (solved by
bisection to machine precision, so the curve passes exactly through its keys). Tangent abscissas
are clamped to the segment (``0 <= d <= f_{k+1} - f_k``), which makes ``x(u)`` monotone.

A missing tangent (files often give the first key only a right tangent and the last only a
left one, and can omit one elsewhere) is computed with Choregraphe's automatic ("bezier_auto")
rule: abscissa one third of the neighbouring interval, slope ``(v_next - v_prev) / (f_next -
f_prev)`` when the key lies strictly between its neighbours' values and 0 at a local extremum, the
slope scaled down where the tangent would overshoot a neighbour's value.

Before the first key a curve holds its first value, after the last key its last value.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from gesturedata.errors import IngestError
from gesturedata.ingest._reader_limits import MAX_KEYFRAME
from gesturedata.types import F64, JointTrajectory, Provenance
from gesturedata.util.files import sha256_path

__all__ = ["Curve", "auto_tangent", "fill_tangents", "sample_curve", "trajectory_from_curves"]


@dataclass(frozen=True, eq=False)
class Curve:
    """One actuator's key curve.

    Attributes
    ----------
    actuator
        Joint name.
    frames
        (K,) strictly increasing key positions, frames (or seconds for the Python export).
    values
        (K,) key values in the curve's unit.
    left, right
        (K, 2) tangent offsets ``(d_frame, d_value)``; NaN rows where the file gave none.
    scale
        Factor to the output unit (π/180 for degrees, 1 for radians and hands).
    """

    actuator: str
    frames: F64
    values: F64
    left: F64
    right: F64
    scale: float


def auto_tangent(frames: F64, values: F64, k: int, side: str) -> tuple[float, float]:
    """Choregraphe's automatic tangent of key ``k`` on ``side`` (``"left"`` or ``"right"``)."""
    n = frames.size
    lo, hi = max(k - 1, 0), min(k + 1, n - 1)
    f, v = frames[k], values[k]
    slope = 0.0
    if 0 < k < n - 1:
        vl, vr = values[lo], values[hi]
        if min(vl, vr) < v < max(vl, vr):
            slope = (vr - vl) / (frames[hi] - frames[lo])
            # anti-overshoot: the tangent's height may not pass a neighbour's value
            h = slope * (frames[hi] - f) / 3.0
            if abs(h) > abs(vr - v):
                slope *= (vr - v) / h
            h = slope * (f - frames[lo]) / 3.0
            if abs(h) > abs(v - vl):
                slope *= (v - vl) / h
    dx = -(f - frames[lo]) / 3.0 if side == "left" else (frames[hi] - f) / 3.0
    return float(dx), float(dx * slope)


def fill_tangents(frames: F64, values: F64, left: F64, right: F64) -> tuple[F64, F64]:
    """Copies of ``left`` and ``right`` with NaN rows replaced by automatic tangents."""
    left, right = left.copy(), right.copy()
    for k in range(frames.size):
        if np.isnan(left[k]).any():
            left[k] = auto_tangent(frames, values, k, "left")
        if np.isnan(right[k]).any():
            right[k] = auto_tangent(frames, values, k, "right")
    return left, right


def sample_curve(curve: Curve, at: F64) -> F64:
    """Values of ``curve`` at positions ``at`` (same unit as ``curve.frames``), times ``scale``.

    Parameters
    ----------
    curve
        The key curve.
    at
        (N,) positions, frames (or seconds for the Python export).

    Returns
    -------
    numpy.ndarray
        (N,) float64 values in the output unit (radians, or hand opening).
    """
    f, v = curve.frames, curve.values
    at = np.asarray(at, dtype=np.float64)
    out = np.empty(at.shape, dtype=np.float64)
    out[at <= f[0]] = v[0]
    out[at >= f[-1]] = v[-1]
    inside = (at > f[0]) & (at < f[-1])
    if f.size >= 2 and inside.any():
        left, right = fill_tangents(f, v, curve.left, curve.right)
        x = at[inside]
        i = np.clip(np.searchsorted(f, x, side="right") - 1, 0, f.size - 2)
        x0, x3 = f[i], f[i + 1]
        span = x3 - x0
        x1 = x0 + np.clip(right[i, 0], 0.0, span)
        x2 = x3 + np.clip(left[i + 1, 0], -span, 0.0)
        y0, y3 = v[i], v[i + 1]
        y1 = y0 + right[i, 1]
        y2 = y3 + left[i + 1, 1]
        lo = np.zeros_like(x)
        hi = np.ones_like(x)
        for _ in range(60):  # bisection on the monotone x(u): 2**-60 < float64 resolution
            mid = 0.5 * (lo + hi)
            xm = _bezier(x0, x1, x2, x3, mid)
            below = xm < x
            lo = np.where(below, mid, lo)
            hi = np.where(below, hi, mid)
        u = 0.5 * (lo + hi)
        u = np.where(x == x0, 0.0, u)
        out[inside] = _bezier(y0, y1, y2, y3, u)
    return out * curve.scale


def _bezier(p0: F64, p1: F64, p2: F64, p3: F64, u: F64) -> F64:
    w = 1.0 - u
    return w * w * w * p0 + 3.0 * w * w * u * p1 + 3.0 * w * u * u * p2 + u * u * u * p3


def trajectory_from_curves(
    curves: list[Curve],
    *,
    step: float,
    rate_hz: float,
    path: str,
    fmt: str,
    robot: str,
    **details: object,
) -> JointTrajectory:
    """Sample curves on one grid into a :class:`~gesturedata.types.JointTrajectory`.

    Parameters
    ----------
    curves
        Key curves of distinct actuators.
    step
        Grid spacing in the curves' abscissa unit (1 frame, or ``1 / rate_hz`` seconds).
    rate_hz
        Frame rate of the grid, Hz.
    path, fmt, robot
        Source file, format name and robot name (for provenance and errors).
    details
        Extra parameters recorded in the provenance step.

    Returns
    -------
    JointTrajectory
        From the earliest key to the latest (times start at 0), one column per curve.
    """
    start = min(float(c.frames[0]) for c in curves)
    stop = max(float(c.frames[-1]) for c in curves)
    span = (stop - start) / step
    # the grid is as long as the key frames say: bounded before anything is allocated, by a
    # fixed limit on samples (frames x curves) and by the file (100 frames per byte of file)
    limit = min(MAX_KEYFRAME // len(curves), max(100_000, 100 * _file_size(path)))
    if not np.isfinite(span) or span > limit:
        raise IngestError(
            f"{path}: key frames span {stop - start:g} ({span:.3g} samples at rate {rate_hz:g}); "
            f"gesturedata samples at most {limit} frames from a file of this size: a key time "
            "is wrong",
            path=path,
            field="frame",
            value=stop,
        )
    n = int(np.floor(span + 1e-9)) + 1
    grid = start + step * np.arange(n, dtype=np.float64)
    q = np.stack([sample_curve(c, grid) for c in curves], axis=1)
    prov = Provenance(file=path, sha256=sha256_path(path), time_source="file").with_step(
        "read_animation",
        format=fmt,
        rate_hz=float(rate_hz),
        first_key=start,
        last_key=stop,
        **details,
    )
    return JointTrajectory(
        times=(grid - start) / (step * rate_hz),
        q=q,
        joints=tuple(c.actuator for c in curves),
        robot=robot,
        provenance=prov,
    )


def _file_size(path: str) -> int:
    try:
        return os.stat(path).st_size
    except OSError:
        return 0
