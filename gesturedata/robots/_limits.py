"""Position clipping (with coupled limits) and a forward velocity limiter, over (T, J) arrays."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from gesturedata.robots.model import RobotModel

F64 = npt.NDArray[np.float64]
BoolArr = npt.NDArray[np.bool_]


def clip(
    robot: RobotModel, q: F64, joints: tuple[str, ...], lower: F64, upper: F64
) -> tuple[F64, BoolArr]:
    """Clip (T, J) ``q`` to plain then coupled limits; see :meth:`RobotModel.clip`."""
    if q.ndim != 2 or q.shape[1] != len(joints):
        from gesturedata.errors import RetargetError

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
    for j in range(q.shape[1]):
        step = vmax[j] * dt  # (T-1,) largest change allowed from frame t-1 to t
        x = q[:, j]
        yj = y[:, j]
        # where the output equals the input at t-1, frame t violates iff the raw step does
        violations = np.flatnonzero((np.abs(np.diff(x)) > step * (1 + 1e-12)) & ~new_segment) + 1
        k = 0
        t = 0
        while k < len(violations):
            t = int(violations[k])
            # step through the lagging stretch until the output meets the input again
            while t < n:
                if new_segment[t - 1]:
                    break
                d = x[t] - yj[t - 1]
                s = step[t - 1]
                if abs(d) <= s:
                    yj[t] = x[t]
                    break
                yj[t] = yj[t - 1] + (s if d > 0 else -s)
                t += 1
            k = int(np.searchsorted(violations, t, side="right"))
    return y, y != q
