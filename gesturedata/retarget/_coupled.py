"""ElbowRoll's coupled range as a function of ElbowYaw, for the limit-aware solver's inner loop.

:class:`CoupledRange` gives the same values as :meth:`RobotModel.coupled_bounds` (the documented
table interpolated linearly, intersected with the joint's own limits) bit for bit, and the slopes
of that range, without ``np.interp``'s binary searches: the tables have a handful of breakpoints,
so the segment index is a sum of comparisons, and a table that is constant (Pepper's upper
ElbowRoll bound) is a constant.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from gesturedata.robots import RobotModel
from gesturedata.types import F64

IntArr = npt.NDArray[np.intp]


class _Table:
    """One bound of one coupled-limit table: breakpoints, values, and per-segment slopes."""

    def __init__(self, bp: F64, fp: F64) -> None:
        self.bp, self.fp = bp, fp
        self.const = float(fp[0]) if np.all(fp == fp[0]) else None
        # np.interp's slopes; a zero slope after the last breakpoint gives fp[-1] exactly there
        self.slope = np.r_[np.diff(fp) / np.diff(bp), 0.0]

    def __call__(self, xc: F64, j: IntArr) -> F64 | float:
        """``np.interp(x, bp, fp)`` from ``xc`` (``x`` clipped to the breakpoints) and the
        segment ``j`` of each ``xc`` (``bp[j] <= xc < bp[j + 1]``, the last index at the end)."""
        if self.const is not None:
            return self.const
        out: F64 = self.slope[j] * (xc - self.bp[j]) + self.fp[j]
        return out


class CoupledRange:
    """Range of one ElbowRoll joint at given ElbowYaw values (rad)."""

    def __init__(self, robot: RobotModel, joint: str) -> None:
        spec = robot.spec(joint)
        self.limits = (float(spec.lower), float(spec.upper))
        self.tables: list[tuple[F64, _Table, _Table]] = []
        for c in robot.coupled:
            if c.joint == joint:
                bp = np.asarray(c.breakpoints, dtype=np.float64)
                lo = np.asarray(c.lower, dtype=np.float64)
                hi = np.asarray(c.upper, dtype=np.float64)
                self.tables.append((bp, _Table(bp, lo), _Table(bp, hi)))
        # slopes of the combined range between the first table's breakpoints, 0 outside
        self.slope_bp = self.tables[0][0] if self.tables else np.zeros(0)
        self.slope_lo = np.zeros(self.slope_bp.size + 1)
        self.slope_hi = np.zeros(self.slope_bp.size + 1)
        if self.slope_bp.size >= 2:
            lo_b, hi_b = robot.coupled_bounds(joint, self.slope_bp)
            self.slope_lo[1:-1] = np.diff(lo_b) / np.diff(self.slope_bp)
            self.slope_hi[1:-1] = np.diff(hi_b) / np.diff(self.slope_bp)

    def bounds(self, ey: F64) -> tuple[F64, F64]:
        """(N,) lower and upper ElbowRoll bound at ElbowYaw ``ey`` (rad)."""
        lo: F64 | float = self.limits[0]
        hi: F64 | float = self.limits[1]
        for bp, t_lo, t_hi in self.tables:
            xc = np.clip(ey, bp[0], bp[-1])
            j = _segment(xc, bp[1:])
            lo = np.maximum(lo, t_lo(xc, j))
            hi = np.minimum(hi, t_hi(xc, j))
        return _full(lo, ey), _full(hi, ey)

    def slopes(self, ey: F64) -> tuple[F64, F64]:
        """d lo / d EY and d hi / d EY of the range (0 outside the first table's breakpoints)."""
        if self.slope_bp.size < 2:
            return np.zeros_like(ey), np.zeros_like(ey)
        k = _segment(ey, self.slope_bp)
        return self.slope_lo[k], self.slope_hi[k]


def _segment(x: F64, edges: F64) -> IntArr:
    """(N,) number of ``edges`` at or below each ``x`` (few edges: one comparison each, counted
    in int8, which numpy adds fastest)."""
    j = np.zeros(x.shape, dtype=np.int8)
    for e in edges:
        j += (x >= e).view(np.int8)
    return j.astype(np.intp)


def _full(v: F64 | float, like: F64) -> F64:
    if isinstance(v, float):
        return np.full(like.shape, v)
    return v
