"""The arms' velocity stage: what the robot finally plays is the best motion it can reach in time.

The limit-aware solver gives, per frame, the in-limit arm pose of least shape error (the *best*
pose). Consecutive best poses can be farther apart than the velocity limits allow: where the
person moves faster than the robot can, and where the best pose *flips branch* — ElbowYaw jumping
from one limit to the other (±119.5° on Pepper) when two poses of about the same error swap
order. A frame-by-frame rate limiter then slews through the unreachable middle and lags behind.

Here the arm is planned over a **window** around each stretch of violating frames (from
``LEAD_S`` before the first — or from the stretch's own start, where the arm may begin on either
branch, when that is at most ``FREE_START_S`` earlier — to ``LAG_S`` after the last, never across
a gap): a few candidate
plans are built and the one of least summed shape error over the window and its catch-up tail is
played. Candidates — each followed by the same causal rate limiter that starts from the frame
before the window, so every plan is within the velocity (and coupled position) limits:

- the per-frame best poses (what the rate limiter alone did before: one reference);
- the best poses on each ElbowYaw branch (``EY ≥ 0`` and ``EY ≤ 0``, solved within that half:
  the other reference — staying on a branch — and the target when switching to it);
- switching from the branch the arm is on to the other one at ``SWITCHES`` times spread over
  the window (moving early enough, or late), and never switching;
- each of those also through a zero-lag tracker first (the L-infinity-nearest trajectory within
  the velocity limits: the mean of the lower and upper Lipschitz envelopes, per joint), which
  starts a fast movement early instead of lagging behind it — the time-optimal tracking where
  the person is faster than the robot.

Because the two references are among the candidates, the played error over every window is
never above the better of them. A guard then walks the *regions* (from each stretch where the
best poses cannot be played to the next; stretches at most ``JOIN_S`` apart are one) and, where
its choice still lags the best poses after the stretch or costs much more than them, adds the
plans of a joint search over the arm's four joints in time
(:mod:`gesturedata.retarget._region_dp`) to the candidates. Deterministic: no
random numbers, fixed candidate order, ties keep the earlier candidate (the per-frame best poses
first).
"""

from __future__ import annotations

import bisect
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gesturedata.retarget import _armfk as fk
from gesturedata.retarget._gn import Problem, gauss_newton
from gesturedata.retarget._region_dp import pose_grid, region_plans
from gesturedata.robots import RobotModel
from gesturedata.types import F64, BoolArr

__all__ = ["LAG_S", "LEAD_S", "PLAN_MIN_DEG", "SWITCHES", "VelocityPlan", "plan_arm"]


LEAD_S = 0.6
"""Window start before the first violating frame, s (Pepper's ElbowYaw crosses its whole range in
about 0.6 s at its velocity limit)."""
FREE_START_S = 3.0
"""A window whose first violation comes this soon after its stretch starts (after a gap, or at
the recording's start) begins at that start, where the arm may begin on either branch, s."""
LAG_S = 0.6
"""Window end after the last violating frame, s."""
SWITCHES = 8
"""Branch-switch times tried per window (evenly spaced over it)."""
MAX_WINDOW_S = 3.0
"""Longest window: windows closer than their catch-up are merged up to this length."""
_TAIL_S = 1.0
"""Catch-up after a window counted in a candidate's cost, s."""
_BATCH = 64
"""Windows planned together (bounds the candidates' memory)."""
PLAN_MIN_DEG = 5.0
"""A window is planned around the frames where the rate limiter alone adds more than this much
shape error, degrees."""


@dataclass
class VelocityPlan:
    """What the velocity stage did to one arm: windows planned and the candidate chosen in each."""

    windows: list[tuple[int, int]]
    chosen: list[str]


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


def _limit(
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


def _zero_lag(target: F64, vmax: F64, dt: F64) -> F64:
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


def _errors(q: F64, u: F64, f: F64, g: fk.ArmGeometry) -> F64:
    """(N,) the larger of the upper-arm and forearm direction errors, degrees."""
    ru, rf = fk.directions(q, g)
    return np.degrees(
        np.maximum(fk.angle_between(ru, fk.as_vec(u)), fk.angle_between(rf, fk.as_vec(f)))
    )


def _half_candidates(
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
        return qx, _errors(qx, u[rows], f[rows], pb.g)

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


def _resolve_ties(c: F64, tie: BoolArr, prev: F64 | None) -> F64:
    """(N, 4) one pose a frame of ``c`` (S, N, 4) among its ties ``tie`` (S, N): where several
    starts fit equally well (a nearly straight elbow: ElbowYaw free), the one nearest the pose
    before (``prev``, then the previous frame's pick), so that the poses do not jump between
    equal ones; otherwise the first start's."""
    pick = np.argmax(tie, axis=0)
    n = c.shape[1]
    # ties that are other poses (starts that met in one minimum are not a choice)
    other = tie & (np.abs(c - c[pick, np.arange(n)]).max(axis=2) > _SAME_POSE_RAD)
    for i in np.flatnonzero(other.any(axis=0)):
        ref = prev if i == 0 else c[pick[i - 1], i - 1]
        if ref is None:
            continue
        opts = np.flatnonzero(tie[:, i])
        pick[i] = opts[int(np.argmin(np.abs(c[opts, i] - ref).sum(axis=1)))]
    out: F64 = c[pick, np.arange(n)]
    return out


def _branch_best(pb: Problem, q0: F64, u: F64, f: F64, positive: bool, max_iter: int) -> F64:
    """(N, 4) the best pose with ElbowYaw in one half of its range from one start, ElbowYaw at
    the half's limit (where the per-frame best of the other half flips to): the windows' plans
    (:func:`_half_candidates`)."""
    out: F64 = _half_candidates(pb, q0, u, f, positive, max_iter, (1.0,))[0][0]
    return out


_HalfRefs = tuple[npt.NDArray[np.int64], F64, BoolArr]
"""One ElbowYaw half's references: the frames solved, each start's poses on them (S, n, 4) and
whether each is a tie (S, n) (:func:`_half_candidates`)."""
_HALF_STARTS = (1.0, 0.0)
"""ElbowYaw starts of the guard's ElbowYaw-half references (:func:`_half_candidates`), as
fractions of the half's limit: where the per-frame best of the other half flips to, and the
boundary (tried only on the frames where the first start did not move, ``_STUCK_RAD``). One start
alone stays in a local minimum on a nearly straight or a folded elbow (13_26 at 30 Hz: up to 52°
above the oracle's best pose on the half)."""
_HALF_TIE_DEG = 0.5
"""Starts of :func:`_half_candidates` whose results fit within this of the best are ties,
degrees."""
_SAME_POSE_RAD = 0.02
"""Tied results closer than this on every joint are one pose, rad."""
_STUCK_RAD = 1e-6
"""A first start's ElbowYaw within this of where it started has not moved, rad."""
_STRAIGHT_ER_RAD = 0.17
"""An elbow bent less than this is nearly straight (ElbowYaw then hardly moves the hand), rad
(10°)."""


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


def _pinned(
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


def _windows(
    need: BoolArr,
    times: F64,
    stretch: npt.NDArray[np.int64],
    tail_s: float,
    spans: list[tuple[int, int]] | None = None,
) -> list[tuple[int, int, int]]:
    """Merged windows ``(a, b, c)`` around the frames in ``need``: planned frames ``[a, b)``
    (``LEAD_S`` before to ``LAG_S`` after, widened to hold every one of ``spans`` they meet),
    catch-up frames ``[b, c)`` counted in the cost, never across a change of stretch; windows
    whose spans ``[a, c)`` overlap are merged."""
    out: list[tuple[int, int, int]] = []
    idx = np.flatnonzero(need)
    if idx.size == 0:
        return out
    # runs of needing frames within one stretch
    cut = np.flatnonzero((np.diff(idx) > 1) | (np.diff(stretch[idx]) != 0)) + 1
    for run in np.split(idx, cut):
        t0, t1 = int(run[0]), int(run[-1])
        s = stretch[t0]
        first = int(np.searchsorted(stretch, s, side="left"))
        last = int(np.searchsorted(stretch, s, side="right"))
        a = max(first, int(np.searchsorted(times, times[t0] - LEAD_S, side="left")))
        if times[t0] - times[first] <= FREE_START_S:
            a = first  # from the stretch's free start: it may begin on the other branch
        b = min(last, int(np.searchsorted(times, times[t1] + LAG_S, side="right")))
        a, b = _widen(a, b, spans or [])
        c = min(last, int(np.searchsorted(times, times[b - 1] + tail_s, side="right")))
        if (
            out
            and a < out[-1][2]
            and stretch[out[-1][0]] == s
            and times[b - 1] - times[out[-1][0]] <= MAX_WINDOW_S
        ):
            pa, pb, pc = out[-1]
            out[-1] = (pa, max(pb, b), max(pc, c))
        else:
            out.append((a, b, c))
    return out


def _widen(a: int, b: int, spans: list[tuple[int, int]]) -> tuple[int, int]:
    """``[a, b)`` widened until it holds every span (``[s0, s1]``, sorted) it meets."""
    k = bisect.bisect_left(spans, (a, -1))
    k = max(k - 1, 0)
    while k < len(spans):
        s0, s1 = spans[k]
        if s0 >= b:
            break
        if s1 >= a:
            a, b = min(a, s0), max(b, s1 + 1)
        k += 1
    return a, b


def _continue(
    q_best: F64,
    out: F64,
    a: int,
    b: int,
    t: F64,
    new: BoolArr,
    robot: RobotModel,
    names: tuple[str, ...],
) -> F64:
    """The rate limiter on ``q_best[a:b]`` from the state ``out[a - 1]`` (none at a stretch's
    first frame)."""
    if a == 0 or new[a]:
        seg = np.cumsum(new[a:b]).astype(np.int32)
        y, _ = robot.enforce_limits(q_best[a:b], t[a:b], names, segments=seg)
        return y
    q = np.concatenate([out[a - 1 : a], q_best[a:b]])
    seg = np.cumsum(np.concatenate([[False], new[a:b]])).astype(np.int32)
    y, _ = robot.enforce_limits(q, t[a - 1 : b], names, segments=seg)
    return y[1:]


def _plan_batch(
    windows: list[tuple[int, int, int]],
    window_starts: list[F64 | None],
    q_best: F64,
    pos_q: F64,
    neg_q: F64,
    u_t: F64,
    f_t: F64,
    dt: F64,
    vmax: F64,
    robot: RobotModel,
    names: tuple[str, ...],
    g: fk.ArmGeometry,
    out: F64,
    plan: VelocityPlan,
    pins: tuple[list[tuple[int, int]], F64],
) -> None:
    """Plan a batch of windows at once (one loop over frames for every candidate of every
    window, padded to the longest); writes the chosen plans into ``out``. ``pins``: the
    :func:`feasible_spans` and the (T,) times, s, for the pinned candidate."""
    spans, t = pins
    bands: dict[int, tuple[F64, F64]] = {}  # candidate row -> its band (the pinned one)
    rows_t: list[F64] = []  # per candidate: (N_w, 4) plan over [a, b)
    rows_w: list[int] = []  # its window
    labels: list[str] = []
    starts: list[F64] = []
    for w, ((a, b, _), given) in enumerate(zip(windows, window_starts, strict=True)):
        ref = q_best[a] if given is None else given
        here, there = (pos_q, neg_q) if ref[2] >= 0 else (neg_q, pos_q)
        h, th = here[a:b], there[a:b]
        cands: list[tuple[str, F64]] = [
            ("per-frame best", q_best[a:b]),
            ("stay", h),
            ("switch at start", th),
        ]
        for k in np.unique(np.linspace(1, b - a - 1, SWITCHES).astype(int)).tolist():
            if 0 < k < b - a:
                cands.append((f"switch at +{k}", np.concatenate([h[:k], th[k:]])))
        pinned, lo, hi = _pinned(q_best, a, b, spans, t, vmax)
        bands[len(rows_t) + len(cands)] = (lo, hi)
        cands.append(("pinned per-frame best", pinned))
        for name, x in cands:
            rows_t.append(x)
            rows_w.append(w)
            labels.append(name)
            starts.append(x[0] if given is None else given)
    k_all = len(rows_t)
    n_win = max(b - a for a, b, _ in windows)
    n_all = max(c - a for a, _, c in windows)
    tw = np.empty((k_all, n_win, 4))
    dtw = np.zeros((k_all, n_win))
    full = np.empty((k_all, n_all, 4))
    dtf = np.zeros((k_all, n_all))
    uf = np.zeros((k_all, n_all, 3))
    ff = np.zeros((k_all, n_all, 3))
    mask = np.zeros((k_all, n_all), dtype=bool)
    for r, (x, w) in enumerate(zip(rows_t, rows_w, strict=True)):
        a, b, c = windows[w]
        nw, nf = b - a, c - a
        tw[r, :nw], tw[r, nw:] = x, x[-1]
        dtw[r, :nw] = dt[a:b]
        full[r, nw:nf] = q_best[b:c]
        full[r, nf:] = q_best[c - 1]
        dtf[r, :nf] = dt[a:c]
        uf[r, :nf], ff[r, :nf] = u_t[a:c], f_t[a:c]
        mask[r, :nf] = True
    zl = _zero_lag(tw, vmax, dtw)
    for r, (lo, hi) in bands.items():  # the pinned candidate's tracker stays in its band
        nw = lo.shape[0]
        zl[r, :nw] = np.minimum(np.maximum(zl[r, :nw], lo), hi)
    tgt = np.concatenate([full, full])
    for r, (x, w) in enumerate(zip(rows_t, rows_w, strict=True)):
        nw = windows[w][1] - windows[w][0]
        tgt[r, :nw] = x
        tgt[k_all + r, :nw] = zl[r, :nw]
    st = np.concatenate([np.stack(starts)] * 2)
    for r, w in enumerate(rows_w):  # a free start begins where its own plan begins
        if window_starts[w] is None:
            st[k_all + r] = zl[r, 0]
    y = _limit(tgt, st, vmax, np.concatenate([dtf, dtf]), robot, names)
    m2 = np.concatenate([mask, mask])
    err = _errors(y[m2], np.concatenate([uf, uf])[m2], np.concatenate([ff, ff])[m2], g)
    cost = np.zeros(2 * k_all)
    np.add.at(cost, np.nonzero(m2)[0], err)
    win_of = np.array(rows_w * 2)
    all_labels = [f"{x}, causal" for x in labels] + [f"{x}, zero-lag" for x in labels]
    for w, (a, b, c) in enumerate(windows):
        rows = np.flatnonzero(win_of == w)  # causal candidates first: ties keep them
        pick = int(rows[np.argmin(cost[rows])])
        out[a:c] = y[pick, : c - a]
        plan.windows.append((a, b))
        plan.chosen.append(all_labels[pick])


def plan_arm(
    q_best: F64,
    u_t: F64,
    f_t: F64,
    times: F64,
    segments: npt.NDArray[np.int32] | None,
    robot: RobotModel,
    side: str,
    pb: Problem,
    max_iter: int = 60,
) -> tuple[F64, VelocityPlan]:
    """The arm trajectory to play: within the velocity limits, of least shape error (module
    docstring).

    Parameters
    ----------
    q_best
        (T, 4) per-frame best poses (rad), inside the position limits (coupled included).
    u_t, f_t
        (T, 3) the person's unit upper-arm and forearm directions (body frame).
    times
        (T,) seconds, increasing.
    segments
        (T,) segment ids (no window crosses a change), or None.
    robot, side
        The robot model and ``"L"``/``"R"``.
    pb
        The solver's problem of this arm (limits, weights, box coordinates).
    max_iter
        Gauss–Newton steps for the branch-constrained poses.

    Returns
    -------
    q, plan
        (T, 4) the planned joints (equal to ``q_best`` outside the windows), and what was
        planned. Where the rate limiter alone costs no more than ``PLAN_MIN_DEG`` of shape, it
        is what is played (no window).
    """
    names = tuple(f"{side}{j}" for j in ("ShoulderPitch", "ShoulderRoll", "ElbowYaw", "ElbowRoll"))
    n = q_best.shape[0]
    plan = VelocityPlan([], [])
    if n < 2:
        return q_best.copy(), plan
    vmax = robot.limits(names)[2]
    t = np.asarray(times, dtype=np.float64)
    dt = np.diff(t, prepend=t[0])
    stretch = np.zeros(n, dtype=np.int64)
    if segments is not None:
        stretch = np.concatenate([[0], np.cumsum(np.diff(np.asarray(segments)) != 0)])
    new = np.concatenate([[True], np.diff(stretch) != 0])
    dt[new] = 0.0
    # the rate limiter alone, and where it costs shape
    seg32 = stretch.astype(np.int32)
    y0, moved = robot.enforce_limits(q_best, t, names, segments=seg32)
    if not moved.any():
        return q_best.copy(), plan
    g = fk.geometry(robot, side)
    e_best = _errors(q_best, u_t, f_t, g)
    need = np.zeros(n, dtype=bool)
    rows = np.flatnonzero(moved.any(axis=1))
    need[rows] = _errors(y0[rows], u_t[rows], f_t[rows], g) - e_best[rows] > PLAN_MIN_DEG
    out = y0.copy()
    spans = feasible_spans(q_best, t, stretch, vmax)
    solver = (pb, max_iter)
    if not need.any():
        _guard(
            out, (q_best, e_best), spans, stretch, (u_t, f_t), t, new, robot, names, g, solver, plan
        )
        return out, plan
    windows = _windows(need, t, stretch, _TAIL_S, spans)
    pins = (spans, t)
    # the best poses on each ElbowYaw half, where the per-frame best is on the other half
    inside = np.zeros(n, dtype=bool)
    for a, b, _ in windows:
        inside[a:b] = True
    pos_q, neg_q = q_best.copy(), q_best.copy()
    for positive, dest in ((True, pos_q), (False, neg_q)):
        other = inside & ((q_best[:, 2] < 0) if positive else (q_best[:, 2] > 0))
        idx = np.flatnonzero(other)
        if idx.size:
            dest[idx] = _branch_best(pb, q_best[idx], u_t[idx], f_t[idx], positive, max_iter)
    # every window planned at once from the rate limiter's state before it (speculative), then
    # in order: a window whose real start (after the windows before it and their catch-up)
    # differs is planned again from that start
    guess: list[F64 | None] = [None if new[a] else y0[a - 1] for a, _, _ in windows]
    spec_out = out.copy()
    spec_plan = VelocityPlan([], [])
    for lo in range(0, len(windows), _BATCH):
        part = slice(lo, lo + _BATCH)
        _plan_batch(windows[part], guess[part], q_best, pos_q, neg_q, u_t, f_t, dt, vmax,
                    robot, names, g, spec_out, spec_plan, pins)  # fmt: skip
    done = 0  # out[:done] is final
    for w, (a, b, c) in enumerate(windows):
        if a > done:  # the rate limiter up to the window, from the state before it
            out[done:a] = _continue(q_best, out, done, a, t, new, robot, names)
        start = None if new[a] else out[a - 1]  # None: a stretch's first frame, a free start
        g_w = guess[w]
        same = (start is None and g_w is None) or (
            start is not None and g_w is not None and np.array_equal(start, g_w)
        )
        if same:
            out[a:c] = spec_out[a:c]
            plan.windows.append(spec_plan.windows[w])
            plan.chosen.append(spec_plan.chosen[w])
        else:
            _plan_batch([(a, b, c)], [start], q_best, pos_q, neg_q, u_t, f_t, dt, vmax,
                        robot, names, g, out, plan, pins)  # fmt: skip
        done = c
    if done < n:
        out[done:] = _continue(q_best, out, done, n, t, new, robot, names)
    _guard(out, (q_best, e_best), spans, stretch, (u_t, f_t), t, new, robot, names, g, solver, plan)
    return out, plan


DP_TOLERANCES_DEG = (0.0, 5.0)
"""The guard's joint searches over a region (:func:`~gesturedata.retarget._region_dp.region_plans`):
after the span, the best poses only (0) and poses at most this much worse than them, degrees
(where neither exists, the arm starting too far away to meet them, one search admits any pose)."""
SEARCH_AFTER_DEG = 1.0
"""The guard searches the joints over a region whose chosen plan is more than this above the
best poses on a frame after the span, degrees ..."""
SEARCH_GAP_DEG = 2.0
"""... or more than this above them on average over the region, degrees a frame."""
PICK_LAG_DEG = 3.0
"""The guard's choice ranks plans by how much they leave the best poses after the span, but a
lag of at most this on every frame after it counts as none (then the least error wins), degrees:
a plan exactly on the best poses after the span at the price of far more error inside it is not
preferred (13_26's right arm at 15 Hz: 576 against 455 degree-frames over frames 128-177, with a
95° peak against 60°)."""
JOIN_S = 0.07
"""Spans that start at most this long after the last one ends are decided together, as one
region, s: too few frames between them to settle on the best poses (at 30 Hz a frame between
them; at 15 Hz spans that touch)."""
GUARD_SKIP_DEG = 0.1
"""The guard keeps the plan of a region within this of the best poses a frame on average over
it (and within ``SEARCH_AFTER_DEG`` of them after the span), degrees: no plan can be below the
best poses, so none is better by more than this a frame."""
GUARD_HOLD_S = 2.0
"""How long after a span the guard's ElbowYaw-half reference stays on its half, s (then it
returns to the per-frame best poses through the rate limiter)."""
_CHUNK = 32
"""Frames simulated at a time in :func:`_guard` before checking whether every candidate has
caught up with its target."""


def _guard(
    out: F64,
    best: tuple[F64, F64],
    spans: list[tuple[int, int]],
    stretch: npt.NDArray[np.int64],
    person: tuple[F64, F64],
    t: F64,
    new: BoolArr,
    robot: RobotModel,
    names: tuple[str, ...],
    g: fk.ArmGeometry,
    solver: tuple[Problem, int],
    plan: VelocityPlan,
) -> None:
    """Make every region no worse than the two references, in place.

    A region runs from a :func:`feasible_spans` span's first frame to the next span's (or its
    stretch's end); spans that start at most ``JOIN_S`` after the one before ends are one
    region, decided together (deciding the first alone can leave the arm where no plan reaches
    the best poses after the second: 131_01's right arm at 30 Hz, 25.7° after it). In order,
    from the state the played arm is in before it, candidates are played through the rate
    limiter: what was planned, the two references (the per-frame best poses, and the best poses
    on each ElbowYaw half up to ``GUARD_HOLD_S`` after the span, from ``_HALF_STARTS``, equal
    ones chosen nearest the state before the region) and the pinned per-frame best poses (kept,
    within the span, in the band from which its last best pose is reachable; causal and
    zero-lag). Of those whose summed shape error over the region is no more than the better
    reference's, the one that leaves the best poses least after the span is played (nothing,
    where it can), then the one of least error; ties keep the plan. Outside the spans the best
    poses are reachable from one frame to the next, so a plan that meets them stays on them.

    A region whose plan is within ``GUARD_SKIP_DEG`` a frame of the best poses (on average) and
    within ``SEARCH_AFTER_DEG`` of them after the span is kept without candidates, unless the
    region before changed the state it starts from; the other regions' candidates are tracked
    in one batch from the planned state (:func:`_track_many`), and again where that state
    changed. Where the choice is more than ``SEARCH_AFTER_DEG`` off the best poses after the
    span, or ``SEARCH_GAP_DEG`` a frame over the region, the joint search's plans
    (:func:`~gesturedata.retarget._region_dp.region_plans`) join the candidates and the choice
    is made again.
    """
    u_t, f_t = person
    q_best, e_best = best  # (T, 4) the per-frame best poses, (T,) their shape error (degrees)
    vmax = robot.limits(names)[2]
    lims = vmax[None, :]
    ends = np.searchsorted(stretch, stretch, side="right")  # each frame's stretch end
    groups: list[list[tuple[int, int]]] = []  # spans that touch are decided together
    for sp in spans:
        last = groups[-1][-1][1] if groups else -1
        if groups and stretch[sp[0]] == stretch[last] and t[sp[0]] - t[last] <= JOIN_S + 1e-9:
            groups[-1].append(sp)
        else:
            groups.append([sp])
    spans = [(gr[0][0], gr[-1][1]) for gr in groups]
    regions = [
        (s0, int(ends[s0]) if k + 1 == len(spans) else min(int(ends[s0]), spans[k + 1][0]))
        for k, (s0, _) in enumerate(spans)
    ]
    grid = pose_grid(robot.name, names[0][0], solver[0])
    planned = out.copy()
    e_planned = e_best.copy()  # the plan's shape error: the best poses' where it plays them
    off = np.flatnonzero((planned != q_best).any(axis=1))
    e_planned[off] = _errors(planned[off], u_t[off], f_t[off], g)
    extra_p = e_planned - e_best
    bounds = [(s0, r1) for (s0, _), (_, r1) in zip(spans, regions, strict=True)]
    # the frames each region's ElbowYaw-half references stay on their half: the span and
    # GUARD_HOLD_S after it (then the per-frame best again)
    a0 = np.array([s0 for s0, _ in spans], dtype=np.int64)
    a1 = np.array([s1 for _, s1 in spans], dtype=np.int64)
    b1 = np.array([r1 for _, r1 in regions], dtype=np.int64)
    holds = np.minimum(b1, np.searchsorted(t, t[a1] + GUARD_HOLD_S, side="right")).tolist()
    # no plan is below the best poses: a region planned within GUARD_SKIP_DEG a frame of them
    # (on average) and within SEARCH_AFTER_DEG of them after the span is kept as planned, unless
    # an earlier region changes the state before it
    csum = np.concatenate([[0.0], np.cumsum(extra_p)])
    mean_extra = (csum[b1] - csum[a0]) / np.maximum(b1 - a0, 1)
    late = np.zeros(len(spans))
    has_after = a1 + 1 < b1
    if has_after.any():  # the largest extra after each span (regions are disjoint and ordered)
        cut = np.stack([a1[has_after] + 1, b1[has_after]], axis=1).ravel()
        late[has_after] = np.maximum.reduceat(np.append(extra_p, 0.0), cut)[::2]
    fine = ((mean_extra <= GUARD_SKIP_DEG) & (late <= SEARCH_AFTER_DEG)).tolist()
    todo = [k for k, ok in enumerate(fine) if not ok]

    def half_refs(ks: list[int]) -> list[_HalfRefs]:
        """Both halves' candidates on the held frames of regions ``ks``, in one solve."""
        near = np.zeros(q_best.shape[0], dtype=bool)
        for k in ks:
            near[bounds[k][0] : holds[k]] = True
        idx = [np.flatnonzero(near & ((q_best[:, 2] < 0) if pos else (q_best[:, 2] > 0)))
               for pos in (True, False)]  # fmt: skip
        rows = np.concatenate(idx)
        positive = np.arange(rows.size) < idx[0].size
        c, tie = _half_candidates(
            solver[0], q_best[rows], u_t[rows], f_t[rows], positive, solver[1], _HALF_STARTS
        )
        m = idx[0].size
        return [(idx[0], c[:, :m], tie[:, :m]), (idx[1], c[:, m:], tie[:, m:])]

    def candidates_at(
        span: tuple[int, int], r1: int, group: list[tuple[int, int]], dt: F64,
        prev: F64 | None, halves: list[_HalfRefs],
    ) -> F64:  # fmt: skip
        """(5, N, 4) the references and pinned plans (targets of the limiter) of the region
        from ``span`` to ``r1`` holding the spans ``group``, from the state ``prev``."""
        s0, s1 = span
        pinned, lo, hi = _pinned(q_best, s0, r1, group, t, vmax)
        m = s1 + 1 - s0  # the span's frames: past them the pinned target is the best poses
        pin_zl = pinned.copy()
        pin_zl[:m] = np.minimum(
            np.maximum(_zero_lag(pinned[None, :m], vmax, dt[None, :m])[0], lo[:m]), hi[:m]
        )
        half_tg = [_region_half(h, q_best, s0, r1, prev) for h in halves]
        return np.stack([q_best[s0:r1], *half_tg, pinned, pin_zl])

    def candidates(k: int, prev: F64 | None, halves: list[_HalfRefs]) -> F64:
        """:func:`candidates_at` of region ``k``."""
        return candidates_at(spans[k], bounds[k][1], groups[k], dts[k], prev, halves)

    def with_search(
        group: list[tuple[int, int]], r1: int, prev: F64 | None, dt: F64,
        ys: F64, e: F64, pinned: F64,
    ) -> tuple[F64, F64, int]:  # fmt: skip
        """Where the joint search is needed (:func:`_search_needed`), its plans appended to the
        region's plans ``ys`` and errors ``e``; with the number appended."""
        s0, s1 = group[0][0], group[-1][1]
        pick = _pick(e, e_best[s1 + 1 : r1], s1 + 1 - s0)
        if not _search_needed(e[pick], e_best[s0:r1], s1 + 1 - s0):
            return ys, e, 0
        region = (group, r1)
        dps = region_plans(grid, q_best, e_best, person, t, region, prev, vmax, DP_TOLERANCES_DEG)
        if all(x is None for x in dps):  # too far from the best poses to meet them
            dps = region_plans(grid, q_best, e_best, person, t, region, prev, vmax, (np.inf,))
        extra = np.stack([pinned if x is None else x for x in dps])
        st = extra[:, 0] if prev is None else np.tile(prev, (len(extra), 1))
        y = _track(extra, st, np.tile(dt, (len(extra), 1)), lims, robot, names)
        e_y = _region_errors(y, u_t[s0:r1], f_t[s0:r1], g)
        return np.concatenate([ys, y]), np.concatenate([e, e_y]), len(dps)

    def one_by_one(
        group: list[tuple[int, int]], r1: int, prev: F64 | None, halves: list[_HalfRefs]
    ) -> F64:
        """(N, 4) the spans of a joined region decided one after another (each sub-region's
        references and pinned plans from the state the one before leaves, by :func:`_pick`)."""
        rows, state = [], prev
        for j, (a, b) in enumerate(group):
            rj = group[j + 1][0] if j + 1 < len(group) else r1
            dtj = _steps(t, a, rj, state is None)
            run = np.concatenate([planned[None, a:rj], candidates_at((a, b), rj, [(a, b)], dtj,
                                                                      state, halves)])  # fmt: skip
            st = run[:, 0] if state is None else np.tile(state, (len(run), 1))
            ys_j = _track(run, st, np.tile(dtj, (len(run), 1)), lims, robot, names)
            e_j = _region_errors(ys_j, u_t[a:rj], f_t[a:rj], g)
            ys_j, e_j, _ = with_search([(a, b)], rj, state, dtj, ys_j, e_j, run[4])
            rows.append(ys_j[_pick(e_j, e_best[b + 1 : rj], b + 1 - a)])
            state = rows[-1][-1]
        return np.concatenate(rows)

    dts = {k: _steps(t, bounds[k][0], bounds[k][1], bool(new[bounds[k][0]])) for k in todo}
    # the candidates of the regions to decide, from the planned state before each, tracked for
    # all of them at once (speculative: used where that state is still the planned one)
    halves = half_refs(todo)
    cands = [candidates(k, None if new[spans[k][0]] else planned[spans[k][0] - 1], halves)
             for k in todo]  # fmt: skip
    starts = [
        c[:, 0] if new[spans[k][0]] else np.tile(planned[spans[k][0] - 1], (c.shape[0], 1))
        for c, k in zip(cands, todo, strict=True)
    ]
    tracked = dict(zip(todo, _track_many(cands, starts, [dts[k] for k in todo], vmax, robot,
                                         names), strict=True))  # fmt: skip
    frames = [np.arange(*bounds[k]) for k in todo]
    e_spec = dict(zip(todo, _many_errors(list(tracked.values()), frames, person, g), strict=True))
    spec = dict(zip(todo, cands, strict=True))
    dirty = False  # whether the region before changed the state at its end
    for k, ((s0, s1), (_, r1), group) in enumerate(zip(spans, regions, groups, strict=True)):
        if fine[k] and not dirty:
            continue
        free = bool(new[s0])
        changed = not free and not np.array_equal(out[s0 - 1], planned[s0 - 1])
        dirty = False
        if fine[k] and not changed:
            continue
        if k not in dts:
            dts[k] = _steps(t, s0, r1, free)
        dt = dts[k]
        hv = halves if k in spec else half_refs([k])  # this region's ElbowYaw-half references
        if not changed:
            c = spec[k]
            ys = np.concatenate([planned[None, s0:r1], tracked[k]])
            e = np.concatenate([e_planned[None, s0:r1], e_spec[k]])
        else:  # an earlier region changed the state: its candidates again from that state
            c = candidates(k, out[s0 - 1], hv)
            run = np.concatenate([planned[None, s0:r1], c])
            start = np.tile(out[s0 - 1], (len(run), 1))
            ys = _track(run, start, np.tile(dt, (len(run), 1)), lims, robot, names)
            e = _region_errors(ys, u_t[s0:r1], f_t[s0:r1], g)
        labels = list(_REGION_LABELS[: len(ys)])
        if len(group) > 1:  # joined spans: deciding them one by one is a candidate too
            sep = one_by_one(group, r1, None if free else out[s0 - 1], hv)
            ys = np.concatenate([ys, sep[None]])
            e = np.concatenate([e, _region_errors(sep[None], u_t[s0:r1], f_t[s0:r1], g)])
            labels.append("the spans decided one by one (region)")
        ys, e, searched = with_search(group, r1, None if free else out[s0 - 1], dt, ys, e, c[3])
        labels.extend(_REGION_LABELS[6 : 6 + searched])  # c[3]: the pinned plan
        pick = _pick(e, e_best[s1 + 1 : r1], s1 + 1 - s0)
        if pick or changed:  # the plan itself, from a changed state, through the limiter
            out[s0:r1] = ys[pick]
        if pick:
            plan.windows.append((s0, r1))
            plan.chosen.append(labels[pick])
        dirty = not np.array_equal(out[r1 - 1], planned[r1 - 1])


def _track_many(
    targets: list[F64],
    starts: list[F64],
    dts: list[F64],
    vmax: F64,
    robot: RobotModel,
    names: tuple[str, ...],
) -> list[F64]:
    """:func:`_track` of many regions at once: ``targets`` (K_i, N_i, 4), ``starts`` (K_i, 4)
    and ``dts`` (N_i,) per region; every plan of every region is simulated in one batch of
    rows, ``_CHUNK`` frames at a time, and a row leaves the batch once it has reached its
    target with no jump beyond the velocity limits left in it (the rest is the target)."""
    if not targets:
        return []
    lens = np.concatenate([np.full(x.shape[0], x.shape[1]) for x in targets]).astype(np.int64)
    flat = np.concatenate([x.reshape(-1, 4) for x in targets])  # row after row
    flat_dt = np.concatenate([np.tile(d, x.shape[0]) for x, d in zip(targets, dts, strict=True)])
    offs = np.concatenate([[0], np.cumsum(lens)[:-1]])
    y = flat.copy()
    # each row's last frame entered by a jump its limiter cannot follow (-1: none)
    step = vmax[None, :] * flat_dt[1:, None]
    jump = (np.abs(np.diff(flat, axis=0)) > step * (1 + 1e-12) + 1e-15).any(axis=1)
    pos = np.arange(1, flat.shape[0])
    last_jump = np.full(lens.size, -1, dtype=np.int64)
    row_of = np.repeat(np.arange(lens.size), lens)
    inner = row_of[1:] == row_of[:-1]  # a frame and the one before it in the same row
    hits = pos[jump & inner]
    np.maximum.at(last_jump, row_of[hits], hits - offs[row_of[hits]])
    prev = np.concatenate(starts)
    active = np.arange(lens.size)
    lo = 0
    while active.size:
        idx = offs[active, None] + np.minimum(
            lo + np.arange(_CHUNK)[None, :], lens[active, None] - 1
        )
        valid = lo + np.arange(_CHUNK)[None, :] < lens[active, None]
        tg = flat[idx]
        dt = np.where(valid, flat_dt[idx], 0.0)  # past a row's end: hold
        out = _limit(tg, prev[active], vmax, dt, robot, names)
        y[idx[valid]] = out[valid]
        prev[active] = out[:, -1]
        hi = lo + _CHUNK
        caught = np.all(np.abs(out[:, -1] - tg[:, -1]) <= 1e-12, axis=1)
        done = (lens[active] <= hi) | (caught & (last_jump[active] < hi))
        for r in active[done & (lens[active] > hi)]:  # the rest is the target itself
            y[offs[r] + hi : offs[r] + lens[r]] = flat[offs[r] + hi : offs[r] + lens[r]]
        active = active[~done]
        lo = hi
    out_list, k = [], 0
    for x in targets:
        n_rows, n = x.shape[0], x.shape[1]
        out_list.append(y[offs[k] : offs[k] + n_rows * n].reshape(n_rows, n, 4) if n_rows else x)
        k += n_rows
    return out_list


def _many_errors(
    ys: list[F64], frames: list[npt.NDArray[np.int64]], person: tuple[F64, F64], g: fk.ArmGeometry
) -> list[F64]:
    """(K_i, N_i) shape errors (degrees) of many regions' plans ``ys`` (K_i, N_i, 4) on their
    ``frames`` (N_i,), in one call."""
    if not ys:
        return []
    rows = np.concatenate([np.tile(fr, y.shape[0]) for y, fr in zip(ys, frames, strict=True)])
    e = _errors(np.concatenate([y.reshape(-1, 4) for y in ys]), person[0][rows], person[1][rows], g)
    out, k = [], 0
    for y in ys:
        out.append(e[k : k + y.shape[0] * y.shape[1]].reshape(y.shape[0], y.shape[1]))
        k += y.shape[0] * y.shape[1]
    return out


def _region_half(
    half: _HalfRefs,
    q_best: F64,
    s0: int,
    r1: int,
    prev: F64 | None,
) -> F64:
    """(r1 - s0, 4) one ElbowYaw half's best poses over a region: the per-frame best poses where
    they are on that half, elsewhere the half's (``half``: frames solved, each start's poses and
    ties, :func:`_half_candidates`) with ties resolved from the state ``prev`` before the
    region."""
    idx, c, tie = half
    a, b = np.searchsorted(idx, [s0, r1])
    n = r1 - s0
    cs = np.repeat(q_best[None, s0:r1], c.shape[0], axis=0)
    ts = np.zeros((c.shape[0], n), dtype=bool)
    ts[0] = True
    cs[:, idx[a:b] - s0] = c[:, a:b]
    ts[:, idx[a:b] - s0] = tie[:, a:b]
    return _resolve_ties(cs, ts, prev)


def _region_errors(ys: F64, u: F64, f: F64, g: fk.ArmGeometry) -> F64:
    """(K, N) shape error (degrees) of K plans (K, N, 4) of one region's N frames."""
    k, n = ys.shape[:2]
    e = _errors(ys.reshape(-1, 4), np.tile(u, (k, 1)), np.tile(f, (k, 1)), g)
    return e.reshape(k, n)


def _pick(e: F64, e_best_after: F64, m: int) -> int:
    """The guard's choice among the plans of one region (rows of ``e``, (K, N) degrees; rows
    1-3 are the references; ``m`` frames of the span first, then ``e_best_after`` (N - m,) the
    best poses' error): of the plans no worse than the better reference, the one that leaves
    the best poses least after the span (a lag of at most ``PICK_LAG_DEG`` on every frame counts
    as none), then the one of least error; ties keep the first."""
    cost = e.sum(axis=1)
    lag = np.maximum(e[:, m:] - e_best_after, 0.0)
    # a lag after the span of at most PICK_LAG_DEG on every frame counts as none
    after = np.where(lag.max(axis=1, initial=0.0) <= PICK_LAG_DEG, 0.0, lag.sum(axis=1))
    fit = np.flatnonzero(cost <= cost[1:4].min() * (1 + 1e-12) + 1e-12)
    return int(fit[np.lexsort((cost[fit], np.round(after[fit], 6)))[0]])


def _search_needed(e: F64, e_best: F64, m: int) -> bool:
    """Whether the chosen plan (``e``: (N,) degrees over the region, ``m`` frames of span
    first) leaves room for the joint search: after the span more than ``SEARCH_AFTER_DEG``
    above the best poses on some frame, or over the region more than ``SEARCH_GAP_DEG`` a frame
    above them on average."""
    extra = e - e_best
    late = bool(extra[m:].size) and float(extra[m:].max()) > SEARCH_AFTER_DEG
    return late or float(extra.mean()) > SEARCH_GAP_DEG


_REGION_LABELS = (
    "",
    "per-frame best, through the rate limiter (region)",
    "ElbowYaw >= 0, through the rate limiter (region)",
    "ElbowYaw <= 0, through the rate limiter (region)",
    "pinned per-frame best, causal (region)",
    "pinned per-frame best, zero-lag (region)",
    "joint search, after the span the best poses only (region; or any pose where it cannot)",
    *(f"joint search, after the span within {tol:g} deg (region)" for tol in DP_TOLERANCES_DEG[1:]),
)


def _steps(t: F64, a: int, b: int, free: bool) -> F64:
    """(b - a,) the step into each frame of ``[a, b)``, s (0 into a free start)."""
    dt = np.diff(t[a - 1 : b]) if a > 0 else np.concatenate([[0.0], np.diff(t[:b])])
    if free:
        dt[0] = 0.0
    return dt


def _track(
    target: F64, start: F64, dt: F64, vmax: F64, robot: RobotModel, names: tuple[str, ...]
) -> F64:
    """:func:`_limit` of (K, N, 4) ``target`` from (K, 4) ``start``, in chunks: once every
    candidate has reached its target and the rest of each target is within the velocity limits
    from frame to frame, the rest is the target itself."""
    n = target.shape[1]
    step = vmax[None, :, :] * dt[:, 1:, None]
    jumps = (np.abs(np.diff(target, axis=1)) > step * (1 + 1e-12) + 1e-15).any(axis=2)  # (K, N-1)
    later = np.flip(np.cumsum(np.flip(jumps, axis=1), axis=1), axis=1) > 0  # a jump at or after
    y = np.empty_like(target)
    prev = start
    for lo in range(0, n, _CHUNK):
        hi = min(lo + _CHUNK, n)
        y[:, lo:hi] = _limit(target[:, lo:hi], prev, vmax[0], dt[:, lo:hi], robot, names)
        prev = y[:, hi - 1]
        if hi == n:
            break
        caught = np.all(np.abs(prev - target[:, hi - 1]) <= 1e-12, axis=1)
        if caught.all() and not later[:, hi - 1].any():
            y[:, hi:] = target[:, hi:]
            break
    return y
