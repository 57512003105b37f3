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
(:mod:`gesturedata.retarget._region_dp`) to the candidates (:mod:`gesturedata.retarget._guard`).
Deterministic: no random numbers, fixed candidate order, ties keep the earlier candidate (the
per-frame best poses first).
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gesturedata.retarget import _armfk as fk
from gesturedata.retarget._armtrack import (
    feasible_spans,
    half_candidates,
    pinned_targets,
    rate_limit,
    shape_errors,
    zero_lag,
)
from gesturedata.retarget._gn import Problem
from gesturedata.retarget._guard import guard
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


def _branch_best(pb: Problem, q0: F64, u: F64, f: F64, positive: bool, max_iter: int) -> F64:
    """(N, 4) the best pose with ElbowYaw in one half of its range from one start, ElbowYaw at
    the half's limit (where the per-frame best of the other half flips to): the windows' plans
    (:func:`half_candidates`)."""
    out: F64 = half_candidates(pb, q0, u, f, positive, max_iter, (1.0,))[0][0]
    return out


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
        pinned, lo, hi = pinned_targets(q_best, a, b, spans, t, vmax)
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
    zl = zero_lag(tw, vmax, dtw)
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
    y = rate_limit(tgt, st, vmax, np.concatenate([dtf, dtf]), robot, names)
    m2 = np.concatenate([mask, mask])
    err = shape_errors(y[m2], np.concatenate([uf, uf])[m2], np.concatenate([ff, ff])[m2], g)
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
    e_best = shape_errors(q_best, u_t, f_t, g)
    need = np.zeros(n, dtype=bool)
    rows = np.flatnonzero(moved.any(axis=1))
    need[rows] = shape_errors(y0[rows], u_t[rows], f_t[rows], g) - e_best[rows] > PLAN_MIN_DEG
    out = y0.copy()
    spans = feasible_spans(q_best, t, stretch, vmax)
    solver = (pb, max_iter)
    if need.any():  # windows planned around the frames the rate limiter plays worse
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
    for window, label in guard(
        out, (q_best, e_best), spans, stretch, (u_t, f_t), t, new, robot, names, g, solver
    ):
        plan.windows.append(window)
        plan.chosen.append(label)
    return out, plan
