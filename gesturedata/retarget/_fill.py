"""Small array helpers of the retarget stage: hold-last-valid filling and the seed's rangeConv."""

from __future__ import annotations

import numpy as np

from gesturedata.types import F64, BoolArr


def hold_last(values: F64, valid: BoolArr, default: F64 | float) -> F64:
    """Fill invalid frames with the last valid frame before them (the first valid one at the start).

    Parameters
    ----------
    values
        (T,) or (T, C) array.
    valid
        (T,) bool, True where a frame's values are usable.
    default
        Value for every frame when no frame is valid (scalar or (C,)).
    """
    n = values.shape[0]
    if n == 0 or valid.all():
        return values.copy()
    if not valid.any():
        return np.broadcast_to(np.asarray(default, dtype=np.float64), values.shape).copy()
    idx = np.maximum.accumulate(np.where(valid, np.arange(n), -1))
    idx[idx < 0] = int(np.argmax(valid))
    return values[idx]


def range_conv(
    value: F64,
    robot_range: tuple[float, float],
    *,
    percentiles: tuple[float, float] = (5.0, 95.0),
) -> F64:
    """Zabala et al.'s ``rangeConv``: map a per-speaker range of a measure onto a robot joint range.

    The source range is the robust ``percentiles`` (default 5th and 95th) of the finite values of
    this sequence (one speaker): it maps linearly onto ``robot_range`` and the result is clipped
    to it. A measure that does not vary maps to the middle of the range. NaN stays NaN.

    Parameters
    ----------
    value
        (T,) measure (a distance in metres or an angle in radians).
    robot_range
        (low, high) target values; low may exceed high to invert the mapping.

    References
    ----------
    Zabala et al. (2022), section 3.2, eqs. 1, 2, 6 and 7.
    """
    lo_out, hi_out = robot_range
    finite = np.isfinite(value)
    out = np.full(value.shape, np.nan)
    if not finite.any():
        return out
    p_lo, p_hi = np.percentile(value[finite], percentiles)
    if not p_hi - p_lo > 1e-12:
        out[finite] = 0.5 * (lo_out + hi_out)
        return out
    frac = np.clip((value[finite] - p_lo) / (p_hi - p_lo), 0.0, 1.0)
    out[finite] = lo_out + frac * (hi_out - lo_out)
    return out


def norm_rows(v: F64) -> F64:
    """(T,) Euclidean norms of (T, 3) rows (faster than ``np.linalg.norm(v, axis=1)``)."""
    out: F64 = np.sqrt(v[:, 0] * v[:, 0] + v[:, 1] * v[:, 1] + v[:, 2] * v[:, 2])
    return out


def finite_rows(v: F64) -> BoolArr:
    """(T,) True where every component of a (T, C) row is finite (NaN and ±inf propagate)."""
    total = v[:, 0].copy()
    for k in range(1, v.shape[1]):
        total += v[:, k]
    out: BoolArr = np.isfinite(total)
    return out
