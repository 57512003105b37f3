"""The velocity stage's guard: every region no worse than the two references.

A *region* runs from a stretch where the per-frame best poses cannot be played one after another
(a :func:`~gesturedata.retarget._armtrack.feasible_spans` span; spans at most ``JOIN_S`` apart are
one) to the next. The guard plays, per region and in order, the best of what was planned, the
references (the per-frame best poses and the best poses on each ElbowYaw half), the pinned
per-frame best poses and, where the choice still lags the best poses after the span or costs much
more than them, the plans of a joint search over the arm's four joints in time
(:mod:`gesturedata.retarget._region_dp`). See :func:`guard`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gesturedata.retarget import _armfk as fk
from gesturedata.retarget._armtrack import (
    half_candidates,
    pinned_targets,
    rate_limit,
    shape_errors,
    zero_lag,
)
from gesturedata.retarget._gn import Problem
from gesturedata.retarget._region_dp import pose_grid, region_plans
from gesturedata.robots import RobotModel
from gesturedata.types import F64, BoolArr

__all__ = [
    "DP_TOLERANCES_DEG",
    "GUARD_HOLD_S",
    "GUARD_SKIP_DEG",
    "JOIN_S",
    "PICK_LAG_DEG",
    "SEARCH_AFTER_DEG",
    "SEARCH_GAP_DEG",
    "guard",
]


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
"""Frames simulated at a time in :func:`guard` before checking whether every candidate has
caught up with its target."""


_HalfRefs = tuple[npt.NDArray[np.int64], F64, BoolArr]
"""One ElbowYaw half's references: the frames solved, each start's poses on them (S, n, 4) and
whether each is a tie (S, n) (:func:`half_candidates`)."""


_HALF_STARTS = (1.0, 0.0)
"""ElbowYaw starts of the guard's ElbowYaw-half references (:func:`half_candidates`), as
fractions of the half's limit: where the per-frame best of the other half flips to, and the
boundary (tried only on the frames where the first start did not move, ``_STUCK_RAD`` of
:mod:`._armtrack`). One start alone stays in a local minimum on a nearly straight or a folded
elbow (13_26 at 30 Hz: up to 52° above the oracle's best pose on the half)."""


_SAME_POSE_RAD = 0.02
"""Tied results closer than this on every joint are one pose, rad."""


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


def guard(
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
) -> list[tuple[tuple[int, int], str]]:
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

    Returns
    -------
    list of ((int, int), str)
        Each region ``[s0, r1)`` (frames) where something other than the plan is played, with
        what (one of ``_REGION_LABELS``), in order.
    """
    ctx = _Guard(out.copy(), best, person, t, new, robot, names, g, solver)
    regions = _Regions.of(spans, stretch, t)
    fine = regions.fine(ctx.extra_planned())
    todo = [k for k, ok in enumerate(fine) if not ok]
    spec = ctx.speculate(regions, todo)
    chosen: list[tuple[tuple[int, int], str]] = []  # (the region, what was played) off the plan
    dirty = False  # whether the region before changed the state at its end
    for k, ((s0, s1), (_, r1)) in enumerate(zip(regions.spans, regions.bounds, strict=True)):
        if fine[k] and not dirty:
            continue
        free = bool(new[s0])
        changed = not free and not np.array_equal(out[s0 - 1], ctx.planned[s0 - 1])
        dirty = False
        if fine[k] and not changed:
            continue
        ys, e, labels = ctx.decide(regions, k, None if free else out[s0 - 1], spec, changed)
        pick = _pick(e, ctx.e_best[s1 + 1 : r1], s1 + 1 - s0)
        if pick or changed:  # the plan itself, from a changed state, through the limiter
            out[s0:r1] = ys[pick]
        if pick:
            chosen.append(((s0, r1), labels[pick]))
        dirty = not np.array_equal(out[r1 - 1], ctx.planned[r1 - 1])
    return chosen


@dataclass(frozen=True)
class _Regions:
    """The guard's regions of one arm, in order.

    Attributes
    ----------
    groups
        The spans decided together in each region (those at most ``JOIN_S`` apart).
    spans
        Each region's span: its first span's first frame to its last span's last.
    bounds
        Each region's frames ``[s0, r1)``: its span's first frame to the next span's (or its
        stretch's end).
    holds
        The frame each region's ElbowYaw-half references stay on their half up to: its span and
        ``GUARD_HOLD_S`` after it (then the per-frame best again), at most ``r1``.
    """

    groups: list[list[tuple[int, int]]]
    spans: list[tuple[int, int]]
    bounds: list[tuple[int, int]]
    holds: list[int]

    @classmethod
    def of(cls, spans: list[tuple[int, int]], stretch: npt.NDArray[np.int64], t: F64) -> _Regions:
        """The regions of :func:`~gesturedata.retarget._armtrack.feasible_spans` ``spans`` on
        frames of (T,) stretch ids ``stretch`` at (T,) times ``t``, s."""
        ends = np.searchsorted(stretch, stretch, side="right")  # each frame's stretch end
        groups: list[list[tuple[int, int]]] = []  # spans that touch are decided together
        for sp in spans:
            last = groups[-1][-1][1] if groups else -1
            if groups and stretch[sp[0]] == stretch[last] and t[sp[0]] - t[last] <= JOIN_S + 1e-9:
                groups[-1].append(sp)
            else:
                groups.append([sp])
        joined = [(gr[0][0], gr[-1][1]) for gr in groups]
        r1s = [
            int(ends[s0]) if k + 1 == len(joined) else min(int(ends[s0]), joined[k + 1][0])
            for k, (s0, _) in enumerate(joined)
        ]
        a1 = np.array([s1 for _, s1 in joined], dtype=np.int64)
        b1 = np.array(r1s, dtype=np.int64)
        holds = np.minimum(b1, np.searchsorted(t, t[a1] + GUARD_HOLD_S, side="right")).tolist()
        bounds = [(s0, r1) for (s0, _), r1 in zip(joined, r1s, strict=True)]
        return cls(groups, joined, bounds, holds)

    def fine(self, extra: F64) -> list[bool]:
        """Whether each region's plan may be kept without candidates: within ``GUARD_SKIP_DEG``
        a frame of the best poses on average and within ``SEARCH_AFTER_DEG`` of them after the
        span, by (T,) ``extra``, the plan's shape error above the best poses', degrees (no plan
        is below the best poses)."""
        a0 = np.array([s0 for s0, _ in self.spans], dtype=np.int64)
        a1 = np.array([s1 for _, s1 in self.spans], dtype=np.int64)
        b1 = np.array([r1 for _, r1 in self.bounds], dtype=np.int64)
        csum = np.concatenate([[0.0], np.cumsum(extra)])
        mean_extra = (csum[b1] - csum[a0]) / np.maximum(b1 - a0, 1)
        late = np.zeros(len(self.spans))
        has_after = a1 + 1 < b1
        if has_after.any():  # the largest extra after each span (regions are disjoint, ordered)
            cut = np.stack([a1[has_after] + 1, b1[has_after]], axis=1).ravel()
            late[has_after] = np.maximum.reduceat(np.append(extra, 0.0), cut)[::2]
        ok: list[bool] = ((mean_extra <= GUARD_SKIP_DEG) & (late <= SEARCH_AFTER_DEG)).tolist()
        return ok


@dataclass(frozen=True, eq=False)
class _Speculated:
    """The candidates of the regions to decide, from the planned state before each, tracked for
    all of them at once (used where that state is still the planned one).

    Attributes
    ----------
    halves
        The ElbowYaw-half references on the held frames of every region to decide.
    targets, tracked, errors
        Region index → its (5, N, 4) candidates (targets of the rate limiter), what the limiter
        plays of them, and (5, N) their shape errors, degrees.
    dts
        Region index → (N,) the step into each of its frames, s.
    """

    halves: list[_HalfRefs]
    targets: dict[int, F64]
    tracked: dict[int, F64]
    errors: dict[int, F64]
    dts: dict[int, F64]


class _Guard:
    """What the guard of one arm works with: the best poses and their errors, the person's
    segments, the plan as it was, the robot's limits and the solver; and the candidates built
    from them."""

    def __init__(
        self,
        planned: F64,
        best: tuple[F64, F64],
        person: tuple[F64, F64],
        t: F64,
        new: BoolArr,
        robot: RobotModel,
        names: tuple[str, ...],
        g: fk.ArmGeometry,
        solver: tuple[Problem, int],
    ) -> None:
        self.planned = planned
        self.q_best, self.e_best = best  # (T, 4) the per-frame best poses, (T,) their errors, deg
        self.person = person
        self.t, self.new = t, new
        self.robot, self.names, self.g, self.solver = robot, names, g, solver
        self.vmax = robot.limits(names)[2]
        self.lims = self.vmax[None, :]
        self.grid = pose_grid(robot.name, names[0][0], solver[0])
        u_t, f_t = person
        # the plan's shape error: the best poses' where it plays them
        self.e_planned = self.e_best.copy()
        off = np.flatnonzero((planned != self.q_best).any(axis=1))
        self.e_planned[off] = shape_errors(planned[off], u_t[off], f_t[off], g)

    def extra_planned(self) -> F64:
        """(T,) the plan's shape error above the best poses', degrees."""
        out: F64 = self.e_planned - self.e_best
        return out

    def region_errors(self, ys: F64, s0: int, r1: int) -> F64:
        """(K, r1 - s0) the per-frame shape errors of (K, r1 - s0, 4) plans of frames ``[s0, r1)``,
        degrees."""
        return _region_errors(ys, self.person[0][s0:r1], self.person[1][s0:r1], self.g)

    def track(self, targets: F64, prev: F64 | None, dt: F64) -> F64:
        """(K, N, 4) the rate limiter's play of (K, N, 4) ``targets`` from the state ``prev``
        (None: each from its own first frame), with (N,) steps ``dt``, s."""
        start = targets[:, 0] if prev is None else np.tile(prev, (len(targets), 1))
        steps = np.tile(dt, (len(targets), 1))
        return _track(targets, start, steps, self.lims, self.robot, self.names)

    def half_refs(self, regions: _Regions, ks: list[int]) -> list[_HalfRefs]:
        """Both halves' candidates on the held frames of regions ``ks``, in one solve."""
        q_best, (u_t, f_t) = self.q_best, self.person
        near = np.zeros(q_best.shape[0], dtype=bool)
        for k in ks:
            near[regions.bounds[k][0] : regions.holds[k]] = True
        idx = [np.flatnonzero(near & ((q_best[:, 2] < 0) if pos else (q_best[:, 2] > 0)))
               for pos in (True, False)]  # fmt: skip
        rows = np.concatenate(idx)
        positive = np.arange(rows.size) < idx[0].size
        pb, max_iter = self.solver
        c, tie = half_candidates(
            pb, q_best[rows], u_t[rows], f_t[rows], positive, max_iter, _HALF_STARTS
        )
        m = idx[0].size
        return [(idx[0], c[:, :m], tie[:, :m]), (idx[1], c[:, m:], tie[:, m:])]

    def candidates(
        self, span: tuple[int, int], r1: int, group: list[tuple[int, int]], dt: F64,
        prev: F64 | None, halves: list[_HalfRefs],
    ) -> F64:  # fmt: skip
        """(5, N, 4) the references and pinned plans (targets of the limiter) of the region
        from ``span`` to ``r1`` holding the spans ``group``, from the state ``prev``: the
        per-frame best, the two ElbowYaw halves, the pinned best (causal, at ``_PINNED``) and
        the pinned best through the zero-lag tracker."""
        q_best, vmax = self.q_best, self.vmax
        s0, s1 = span
        pinned, lo, hi = pinned_targets(q_best, s0, r1, group, self.t, vmax)
        m = s1 + 1 - s0  # the span's frames: past them the pinned target is the best poses
        pin_zl = pinned.copy()
        pin_zl[:m] = np.minimum(
            np.maximum(zero_lag(pinned[None, :m], vmax, dt[None, :m])[0], lo[:m]), hi[:m]
        )
        half_tg = [_region_half(h, q_best, s0, r1, prev) for h in halves]
        return np.stack([q_best[s0:r1], *half_tg, pinned, pin_zl])

    def speculate(self, regions: _Regions, todo: list[int]) -> _Speculated:
        """The candidates of regions ``todo`` from the planned state before each, tracked at once
        (:func:`_track_many`)."""
        planned, new = self.planned, self.new
        dts = {k: _steps(self.t, *regions.bounds[k], bool(new[regions.bounds[k][0]])) for k in todo}
        halves = self.half_refs(regions, todo)
        prevs = [
            None if new[regions.spans[k][0]] else planned[regions.spans[k][0] - 1] for k in todo
        ]
        cands = [
            self.candidates(
                regions.spans[k], regions.bounds[k][1], regions.groups[k], dts[k], prev, halves
            )
            for k, prev in zip(todo, prevs, strict=True)
        ]
        starts = [
            c[:, 0] if prev is None else np.tile(prev, (c.shape[0], 1))
            for c, prev in zip(cands, prevs, strict=True)
        ]
        tracked = _track_many(
            cands, starts, [dts[k] for k in todo], self.vmax, self.robot, self.names
        )
        frames = [np.arange(*regions.bounds[k]) for k in todo]
        errors = _many_errors(tracked, frames, self.person, self.g)
        return _Speculated(
            halves,
            dict(zip(todo, cands, strict=True)),
            dict(zip(todo, tracked, strict=True)),
            dict(zip(todo, errors, strict=True)),
            dts,
        )

    def decide(
        self, regions: _Regions, k: int, prev: F64 | None, spec: _Speculated, changed: bool
    ) -> tuple[F64, F64, list[str]]:
        """(K, N, 4) what the limiter plays of region ``k``'s plan and candidates from the state
        ``prev`` (the speculated ones where the state is the planned one: not ``changed``) and
        the joint search's plans where needed; (K, N) their shape errors, degrees; each one's
        label."""
        (s0, _), (_, r1), group = regions.spans[k], regions.bounds[k], regions.groups[k]
        dt = spec.dts[k] if k in spec.dts else _steps(self.t, s0, r1, prev is None)
        hv = spec.halves if k in spec.targets else self.half_refs(regions, [k])
        if not changed:
            c = spec.targets[k]
            ys = np.concatenate([self.planned[None, s0:r1], spec.tracked[k]])
            e = np.concatenate([self.e_planned[None, s0:r1], spec.errors[k]])
        else:  # an earlier region changed the state: its candidates again from that state
            c = self.candidates(regions.spans[k], r1, group, dt, prev, hv)
            ys = self.track(np.concatenate([self.planned[None, s0:r1], c]), prev, dt)
            e = self.region_errors(ys, s0, r1)
        labels = list(_REGION_LABELS[: len(ys)])
        if len(group) > 1:  # joined spans: deciding them one by one is a candidate too
            sep = self.one_by_one(group, r1, prev, hv)
            ys = np.concatenate([ys, sep[None]])
            e = np.concatenate([e, self.region_errors(sep[None], s0, r1)])
            labels.append("the spans decided one by one (region)")
        ys, e, searched = self.with_search(group, r1, prev, dt, ys, e, c[_PINNED])
        labels.extend(_REGION_LABELS[6 : 6 + searched])
        return ys, e, labels

    def with_search(
        self, group: list[tuple[int, int]], r1: int, prev: F64 | None, dt: F64,
        ys: F64, e: F64, pinned: F64,
    ) -> tuple[F64, F64, int]:  # fmt: skip
        """Where the joint search is needed (:func:`_search_needed`), its plans appended to the
        region's plans ``ys`` and errors ``e``; with the number appended."""
        e_best = self.e_best
        s0, s1 = group[0][0], group[-1][1]
        pick = _pick(e, e_best[s1 + 1 : r1], s1 + 1 - s0)
        if not _search_needed(e[pick], e_best[s0:r1], s1 + 1 - s0):
            return ys, e, 0
        region = (group, r1)
        args = (self.grid, self.q_best, e_best, self.person, self.t, region, prev, self.vmax)
        dps = region_plans(*args, DP_TOLERANCES_DEG)
        if all(x is None for x in dps):  # too far from the best poses to meet them
            dps = region_plans(*args, (np.inf,))
        extra = np.stack([pinned if x is None else x for x in dps])
        y = self.track(extra, prev, dt)
        e_y = self.region_errors(y, s0, r1)
        return np.concatenate([ys, y]), np.concatenate([e, e_y]), len(dps)

    def one_by_one(
        self, group: list[tuple[int, int]], r1: int, prev: F64 | None, halves: list[_HalfRefs]
    ) -> F64:
        """(N, 4) the spans of a joined region decided one after another (each sub-region's
        references and pinned plans from the state the one before leaves, by :func:`_pick`)."""
        rows, state = [], prev
        for j, (a, b) in enumerate(group):
            rj = group[j + 1][0] if j + 1 < len(group) else r1
            dtj = _steps(self.t, a, rj, state is None)
            cands = self.candidates((a, b), rj, [(a, b)], dtj, state, halves)
            run = np.concatenate([self.planned[None, a:rj], cands])
            ys_j = self.track(run, state, dtj)
            e_j = self.region_errors(ys_j, a, rj)
            ys_j, e_j, _ = self.with_search([(a, b)], rj, state, dtj, ys_j, e_j, cands[_PINNED])
            rows.append(ys_j[_pick(e_j, self.e_best[b + 1 : rj], b + 1 - a)])
            state = rows[-1][-1]
        return np.concatenate(rows)


_PINNED = 3
"""Index of the pinned per-frame best poses (causal) among a region's candidates
(:meth:`_Guard.candidates`)."""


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
        out = rate_limit(tg, prev[active], vmax, dt, robot, names)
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
    e = shape_errors(
        np.concatenate([y.reshape(-1, 4) for y in ys]), person[0][rows], person[1][rows], g
    )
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
    ties, :func:`half_candidates`) with ties resolved from the state ``prev`` before the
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
    e = shape_errors(ys.reshape(-1, 4), np.tile(u, (k, 1)), np.tile(f, (k, 1)), g)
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
    """:func:`rate_limit` of (K, N, 4) ``target`` from (K, 4) ``start``, in chunks: once every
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
        y[:, lo:hi] = rate_limit(target[:, lo:hi], prev, vmax[0], dt[:, lo:hi], robot, names)
        prev = y[:, hi - 1]
        if hi == n:
            break
        caught = np.all(np.abs(prev - target[:, hi - 1]) <= 1e-12, axis=1)
        if caught.all() and not later[:, hi - 1].any():
            y[:, hi:] = target[:, hi:]
            break
    return y
