"""One arm's motion under the velocity limits, shared by the velocity planner
(:mod:`gesturedata.retarget._velocity`) and its guard (:mod:`gesturedata.retarget._guard`): the
causal rate limiter (ElbowRoll within its coupled range), the zero-lag tracker, the shape error of
arm poses, the best poses on one ElbowYaw half, the spans where the per-frame best poses cannot
be played one after another, and the pinned targets inside them."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from gesturedata.retarget import _armfk as fk
from gesturedata.retarget._gn import Problem, gauss_newton
from gesturedata.robots import RobotModel
from gesturedata.types import F64, BoolArr

__all__ = [
    "feasible_spans",
    "half_candidates",
    "pinned_targets",
    "rate_limit",
    "shape_errors",
    "zero_lag",
]


class _Coupled:
    """ElbowRoll's range as a function of ElbowYaw: the robot's coupled table intersected with
    ElbowRoll's own limits, sampled once on a fine grid (linear interpolation between the
    table's breakpoints is exact on a grid that contains them)."""

    def __init__(self, robot: RobotModel, joint: str, depends_on: str) -> None:
        lo_d, hi_d, _ = robot.limits([depends_on])
        pts = [float(lo_d[0]), float(hi_d[0])]
        for c in robot.coupled:
            if c.joint == joint:
                pts.extend(float(b) for b in c.breakpoints)
        self.x = np.unique(np.asarray(pts))
        self.lo, self.hi = robot.coupled_bounds(joint, self.x)

    def __call__(self, ey: F64) -> tuple[F64, F64]:
        return np.interp(ey, self.x, self.lo), np.interp(ey, self.x, self.hi)


def rate_limit(
    target: F64, start: F64, vmax: F64, dt: F64, robot: RobotModel, names: tuple[str, ...]
) -> F64:
    """Causal rate limiter of (K, N, 4) ``target`` (K plans at once) from the (K, 4) states
    ``start`` before them, with ElbowRoll clipped to its coupled range at the limited ElbowYaw
    first (as :meth:`RobotModel.enforce_limits` orders it). ``dt`` (K, N): the step into each
    frame, s (0 holds the previous value: padding)."""
    y = np.empty_like(target)
    prev = np.array(start, dtype=np.float64)
    bounds = _Coupled(robot, names[3], names[2])
    steps = vmax[None, None, :] * dt[:, :, None]  # (K, N, 4)
    for t in range(target.shape[1]):
        step = steps[:, t]
        cur = np.minimum(np.maximum(target[:, t], prev - step), prev + step)
        lo, hi = bounds(cur[:, 2])
        er = np.minimum(np.maximum(target[:, t, 3], lo), hi)
        cur[:, 3] = np.minimum(np.maximum(er, prev[:, 3] - step[:, 3]), prev[:, 3] + step[:, 3])
        y[:, t] = cur
        prev = cur
    return y


def zero_lag(target: F64, vmax: F64, dt: F64) -> F64:
    """(K, N, 4) per joint the trajectory within the velocity limits nearest ``target`` in the max
    norm: the mean of the largest Lipschitz minorant and the smallest majorant (two passes each).
    ``dt`` (K, N): the step into each frame, s."""
    n = target.shape[1]
    step = vmax[None, None, :] * dt[:, :, None]  # step[:, t]: allowed change from t-1 to t
    lo = target.copy()  # the largest function below target changing at most `step`
    hi = target.copy()  # the smallest one above it
    for t in range(1, n):
        np.minimum(lo[:, t], lo[:, t - 1] + step[:, t], out=lo[:, t])
        np.maximum(hi[:, t], hi[:, t - 1] - step[:, t], out=hi[:, t])
    for t in range(n - 2, -1, -1):
        np.minimum(lo[:, t], lo[:, t + 1] + step[:, t + 1], out=lo[:, t])
        np.maximum(hi[:, t], hi[:, t + 1] - step[:, t + 1], out=hi[:, t])
    out: F64 = 0.5 * (lo + hi)
    return out


def shape_errors(q: F64, u: F64, f: F64, g: fk.ArmGeometry) -> F64:
    """(N,) the larger of the upper-arm and forearm direction errors, degrees."""
    ru, rf = fk.directions(q, g)
    return np.degrees(
        np.maximum(fk.angle_between(ru, fk.as_vec(u)), fk.angle_between(rf, fk.as_vec(f)))
    )


def half_candidates(
    pb: Problem,
    q0: F64,
    u: F64,
    f: F64,
    positive: bool | BoolArr,
    max_iter: int,
    starts: tuple[float, ...],
) -> tuple[F64, BoolArr]:
    """The best poses with ElbowYaw in one half of its range (``EY ≥ 0`` where ``positive``,
    per frame or for all, else ``≤ 0``), from each of several starts: Gauss–Newton within that
    half from ``q0`` with ElbowYaw at each of ``starts`` (fractions of the half's limit).
    Returns (S, N, 4) poses and (S, N) whether each is within ``_HALF_TIE_DEG`` of the frame's
    least error."""
    n = q0.shape[0]
    pos = np.broadcast_to(np.asarray(positive, dtype=bool), (n,))
    lo = np.tile(pb.xlo, (n, 1))
    hi = np.tile(pb.xhi, (n, 1))
    lo[pos, 2] = 0.0
    hi[~pos, 2] = 0.0
    limit = np.where(pos, pb.xhi[2], pb.xlo[2])  # (N,)

    def solve(rows: npt.NDArray[np.int64], frac: float) -> tuple[F64, F64]:
        q = q0[rows].copy()
        q[:, 2] = frac * limit[rows]
        x0 = np.clip(pb.to_x(np.clip(q, *_q_box(pb, q))), lo[rows], hi[rows])
        uv, fv = fk.as_vec(u[rows]), fk.as_vec(f[rows])
        x, _, _, _ = gauss_newton(pb, x0, uv, fv, max_iter, (lo[rows], hi[rows]))
        qx = pb.to_q(x)
        return qx, shape_errors(qx, u[rows], f[rows], pb.g)

    first, e_first = solve(np.arange(n), starts[0])
    c = np.repeat(first[None], len(starts), axis=0)
    e = np.repeat(e_first[None], len(starts), axis=0)
    # the other starts where the first never left its ElbowYaw (no gradient there: a nearly
    # straight elbow, or a local minimum at the limit)
    stuck = np.flatnonzero(np.abs(first[:, 2] - starts[0] * limit) < _STUCK_RAD)
    for k, frac in enumerate(starts[1:], start=1):
        if stuck.size:
            c[k, stuck], e[k, stuck] = solve(stuck, frac)
    return c, e <= e.min(axis=0) + _HALF_TIE_DEG


_HALF_TIE_DEG = 0.5
"""Starts of :func:`half_candidates` whose results fit within this of the best are ties,
degrees."""


_STUCK_RAD = 1e-6
"""A first start's ElbowYaw within this of where it started has not moved, rad."""


def _q_box(pb: Problem, q: F64) -> tuple[F64, F64]:
    """Joint-space bounds of (N, 4) ``q``: the limits, ElbowRoll's coupled range at its EY."""
    lo = np.tile(pb.lo, (q.shape[0], 1))
    hi = np.tile(pb.hi, (q.shape[0], 1))
    elo, ehi = pb.er_bounds(np.clip(q[:, 2], pb.lo[2], pb.hi[2]))
    lo[:, 3], hi[:, 3] = elo, ehi
    return lo, hi


_GROW_BATCH = 8
"""Span lengths :func:`feasible_spans` tries for every violating pair at once."""


def _grow_short(
    bad: npt.NDArray[np.int64],
    first: npt.NDArray[np.int64],
    last: npt.NDArray[np.int64],
    reachable: Callable[[npt.NDArray[np.int64], npt.NDArray[np.int64]], BoolArr],
) -> dict[int, tuple[int, int]]:
    """The shortest reachable span ``[s0, s0 + length]`` (leftmost of equal length) around each
    violating pair ``(i, i + 1)`` of ``bad``, for lengths up to ``_GROW_BATCH``, in one check:
    ``{i: (s0, s1)}`` for the pairs that have one (``first``/``last``: each frame's stretch
    bounds)."""
    if bad.size == 0:
        return {}
    ii, ll, ss = [], [], []
    for length in range(1, _GROW_BATCH + 1):
        lo = np.maximum(first[bad], bad + 1 - length)
        hi = np.minimum(bad, last[bad + 1] - length)
        count = np.maximum(hi - lo + 1, 0)
        rows = np.repeat(np.arange(bad.size), count)
        offs = np.arange(rows.size) - np.repeat(np.cumsum(count) - count, count)
        ii.append(rows)
        ll.append(np.full(rows.size, length))
        ss.append(lo[rows] + offs)
    rows, lengths, starts = np.concatenate(ii), np.concatenate(ll), np.concatenate(ss)
    ok = reachable(starts, starts + lengths)
    order = np.lexsort((starts, lengths, rows))  # by pair, then length, then start
    hit = order[ok[order]]
    pair, at = np.unique(rows[hit], return_index=True)  # the first reachable one of each pair
    return {int(bad[p]): (int(starts[hit[a]]), int(starts[hit[a]] + lengths[hit[a]]))
            for p, a in zip(pair, at, strict=True)}  # fmt: skip


def feasible_spans(
    q_best: F64, times: F64, stretch: npt.NDArray[np.int64], vmax: F64
) -> list[tuple[int, int]]:
    """The shortest stretches ``[s0, s1]`` (frame indices, both included) around each pair of
    consecutive best poses farther apart than the velocity limits allow, such that the best
    pose at ``s1`` is reachable from the one at ``s0`` (per joint ``|Δq| ≤ v Δt``): outside
    them the best poses can be played exactly, inside them every plan has to leave them.

    ``q_best``: (T, 4) rad; ``times``: (T,) s; ``stretch``: (T,) ids (no span crosses a change);
    ``vmax``: (4,) rad/s. Overlapping spans are merged and grown again until reachable; a span
    that cannot be made reachable within its stretch runs to the stretch's ends.
    """
    n = q_best.shape[0]
    dt = np.diff(times)
    same = np.diff(stretch) == 0
    bad = np.flatnonzero(same & (np.abs(np.diff(q_best, axis=0)) > vmax * dt[:, None]).any(axis=1))
    first = np.searchsorted(stretch, stretch, side="left")
    last = np.searchsorted(stretch, stretch, side="right") - 1

    def reachable(a: npt.NDArray[np.int64], b: npt.NDArray[np.int64]) -> BoolArr:
        gap = np.abs(q_best[b] - q_best[a])
        return np.asarray((gap <= vmax * (times[b] - times[a])[:, None] + 1e-12).all(axis=1))

    def grow(a: int, b: int) -> tuple[int, int]:
        lo, hi = int(first[a]), int(last[b])
        for length in range(b - a, hi - lo + 1):
            starts = np.arange(max(lo, b - length), min(a, hi - length) + 1)
            if starts.size:
                ok = reachable(starts, starts + length)
                if ok.any():
                    s0 = int(starts[np.argmax(ok)])
                    return s0, s0 + length
        return lo, hi

    # grow(i, i + 1) of every violating pair at once for the lengths up to _GROW_BATCH (most
    # spans are that short); the rest, and merged spans, grow one at a time
    short = _grow_short(bad, first, last, reachable)

    spans: list[tuple[int, int]] = []
    for i in bad.tolist():
        if spans and spans[-1][0] <= i and i + 1 <= spans[-1][1]:
            continue  # inside the span before: already left to the plan
        s0, s1 = short.get(i) or grow(i, i + 1)
        while spans and s0 <= spans[-1][1]:  # meets the span before: merge (grow if apart)
            p0, p1 = spans.pop()
            s0, s1 = min(s0, p0), max(s1, p1)
            if not reachable(np.array([s0]), np.array([s1]))[0]:
                s0, s1 = grow(s0, s1)
        spans.append((s0, s1))
    assert all(s1 < n for _, s1 in spans)
    return spans


def pinned_targets(
    q_best: F64, a: int, b: int, spans: list[tuple[int, int]], t: F64, vmax: F64
) -> tuple[F64, F64, F64]:
    """The per-frame best poses of window ``[a, b)`` with each span inside it kept within the
    band from which its end pose is reachable and which its start pose reaches: (N, 4) target,
    and (N, 4) lower and upper bounds (±inf outside the spans)."""
    x = q_best[a:b].copy()
    lo = np.full_like(x, -np.inf)
    hi = np.full_like(x, np.inf)
    for s0, s1 in spans:
        if s0 < a or s1 >= b:
            continue
        tt = t[s0 : s1 + 1]
        up = vmax[None, :] * (tt - tt[0])[:, None]
        down = vmax[None, :] * (tt[-1] - tt)[:, None]
        blo = np.maximum(q_best[s0] - up, q_best[s1] - down)
        bhi = np.maximum(np.minimum(q_best[s0] + up, q_best[s1] + down), blo)
        lo[s0 - a : s1 + 1 - a], hi[s0 - a : s1 + 1 - a] = blo, bhi
    return np.minimum(np.maximum(x, lo), hi), lo, hi
