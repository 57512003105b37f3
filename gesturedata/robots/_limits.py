"""Position clipping (with coupled limits) and a forward velocity limiter, over (T, J) arrays."""

from __future__ import annotations

import bisect
from typing import Protocol

import numpy as np
import numpy.typing as npt

from gesturedata.errors import RetargetError
from gesturedata.robots._joint_tables import CoupledLimit
from gesturedata.types import F64, BoolArr


class _CoupledRobot(Protocol):
    """What the clipper needs of a robot (:class:`gesturedata.robots.model.RobotModel` is one):
    its coupled limits and their bounds. A protocol, so this module does not import the model
    that imports it."""

    @property
    def coupled(self) -> tuple[CoupledLimit, ...]: ...

    def coupled_bounds(self, joint: str, depends_value: F64) -> tuple[F64, F64]: ...


def clip(
    robot: _CoupledRobot, q: F64, joints: tuple[str, ...], lower: F64, upper: F64
) -> tuple[F64, BoolArr]:
    """Clip (T, J) ``q`` to plain then coupled limits; see :meth:`RobotModel.clip`."""
    if q.ndim != 2 or q.shape[1] != len(joints):
        raise RetargetError(
            f"joint values have shape {q.shape}; expected (frames, {len(joints)})",
            field="q",
            value=q.shape,
        )
    out = np.clip(q, lower, upper)
    col = {j: i for i, j in enumerate(joints)}
    for c in robot.coupled:
        if c.joint in col and c.depends_on in col:
            lo, hi = robot.coupled_bounds(c.joint, out[:, col[c.depends_on]])
            i = col[c.joint]
            out[:, i] = np.clip(out[:, i], lo, hi)
    mask = out != q
    # NaN input stays NaN (callers must not pass NaN); mark it as not clipped
    return out, mask & ~np.isnan(q)


def limit_velocity(
    q: F64, times: F64, vmax: F64, segments: npt.NDArray[np.int32] | None
) -> tuple[F64, BoolArr]:
    """Forward rate limiter of (T, J) ``q``; see :meth:`RobotModel.limit_velocity`."""
    q = np.asarray(q, dtype=np.float64)
    y = q.copy()
    n = q.shape[0]
    if n < 2:
        return y, np.zeros(q.shape, dtype=bool)
    dt = np.diff(np.asarray(times, dtype=np.float64))
    new_segment = np.zeros(n - 1, dtype=bool)
    if segments is not None:
        new_segment = np.diff(np.asarray(segments)) != 0
    # where the output equals the input at t-1, frame t violates iff the raw step does
    allowed = vmax[None, :] * dt[:, None]  # (T-1, J) largest change from frame t-1 to t
    violates = (np.abs(np.diff(q, axis=0)) > allowed * (1 + 1e-12)) & ~new_segment[:, None]
    dt_list: list[float] | None = None
    new_list: list[bool] | None = None
    for j in np.flatnonzero(violates.any(axis=0)):
        if dt_list is None or new_list is None:
            dt_list, new_list = dt.tolist(), new_segment.tolist()
        viol = (np.flatnonzero(violates[:, j]) + 1).tolist()
        y[:, j] = _lagging_stretches(q[:, j].tolist(), float(vmax[j]), dt_list, new_list, viol)
    return y, y != q


def _lagging_stretches(
    xs: list[float], vmax: float, dt: list[float], new_segment: list[bool], violations: list[int]
) -> list[float]:
    """Step the rate limiter through each stretch that starts at a violation until it catches up.

    Plain Python floats: the stretches are short and scalar numpy indexing would dominate.
    """
    ys = list(xs)
    n = len(xs)
    k = 0
    while k < len(violations):
        t = violations[k]
        while t < n and not new_segment[t - 1]:
            d = xs[t] - ys[t - 1]
            s = vmax * dt[t - 1]
            if -s <= d <= s:
                break  # caught up: ys[t] == xs[t] already
            ys[t] = ys[t - 1] + (s if d > 0 else -s)
            t += 1
        k = bisect.bisect_right(violations, t, lo=k)
    return ys
