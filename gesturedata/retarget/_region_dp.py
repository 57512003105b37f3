"""A dynamic programme over a grid of arm poses for one region of the velocity stage.

Inside a span of :func:`gesturedata.retarget._armtrack.feasible_spans` no trajectory within the
velocity limits can play the best poses; the candidates of the stage's guard (references,
branch switches, pinned best poses) are built from per-frame targets and may lag behind after
the span, or cost more than needed inside it. Here the arm's four joints are searched jointly
over time. The states of a frame are the points of a grid over the joints' position limits
(ElbowRoll outside its coupled range at the point's ElbowYaw excluded) and the frame's best
pose itself; a step between frames is allowed when every joint moves at most its velocity limit
times the time step (on the grid: a box of whole grid steps, so the least value over the
predecessors is a separable minimum filter); a frame costs its shape error (the larger of the
upper-arm and forearm direction errors, degrees). The programme runs from the span's first
frame to ``HOLD_S`` after its last and ends on the best pose; after the span it admits only
poses at most ``tolerance_deg`` worse than the best pose (0: the best poses themselves). Past
its end the plan is the best poses.

Two passes: the whole grid at twice the step (``2 * GRID_STEP_RAD``), then the grid at
``GRID_STEP_RAD`` within ``REFINE_CELLS`` coarse cells of the first pass's poses. Frames are
taken every ``stride`` frames at rates above ``DP_RATE_HZ`` (linear in between). Deterministic
(no random numbers; ties take the best pose, then the lowest grid index).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import minimum_filter

from gesturedata.retarget import _armfk as fk
from gesturedata.retarget._gn import Problem
from gesturedata.types import F64

__all__ = ["DP_RATE_HZ", "GRID_STEP_RAD", "HOLD_S", "PoseGrid", "pose_grid", "region_plans"]

GRID_STEP_RAD = 0.08
"""Grid step of every arm joint in the second pass, rad (4.6°)."""
REFINE_CELLS = 2
"""The second pass searches within this many first-pass cells of the first pass's poses."""
HOLD_S = 0.6
"""How long after a span the programme may stay off the best poses, s."""
DP_RATE_HZ = 30.0
"""Rate of the programme's frames: above it, every ``round(rate / DP_RATE_HZ)``-th frame (15 Hz
was too coarse for 30 Hz mocap: the poses interpolated between its frames cost 13_26's left arm
13 degree-frames more than the better reference over frames 304-335)."""

F32 = np.float32
I64 = NDArray[np.int64]
Box = tuple[I64, I64]
"""Grid index ranges ``[lo, hi)`` per joint, (4,) each."""


@dataclass(frozen=True, eq=False)
class _Level:
    """One grid: per joint values (rad); the unit upper-arm and forearm directions of its
    points and whether each is excluded are computed for the boxes asked for (``pb``'s forward
    kinematics and coupled range), or sliced from ``stored`` (the whole grid, computed once)."""

    axes: tuple[F64, F64, F64, F64]
    step: float
    pb: Problem
    stored: tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.bool_]] | None = None

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(a) for a in self.axes)

    def points(
        self, box: Box
    ) -> tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.bool_]]:
        """Directions (box shape + (3,), float32) and exclusions (box shape) of a box."""
        sl = tuple(slice(int(a), int(b)) for a, b in zip(*box, strict=True))
        if self.stored is not None:
            ru, rf, ex = self.stored
            return ru[sl], rf[sl], ex[sl]
        return _directions(tuple(a[s] for a, s in zip(self.axes, sl, strict=True)), self.pb)

    def cost(self, box: Box, u: F64, f: F64) -> NDArray[np.float32]:
        """Shape error (degrees) of the grid points in ``box`` for one frame's (3,) person
        directions (inf where excluded)."""
        ru, rf, excluded = self.points(box)
        cu = np.clip(ru @ u.astype(F32), -1.0, 1.0)
        cf = np.clip(rf @ f.astype(F32), -1.0, 1.0)
        c: NDArray[np.float32] = np.degrees(np.arccos(np.minimum(cu, cf))).astype(F32)
        c[excluded] = np.inf
        return c

    def near(self, q: F64, reach: F64) -> Box:
        """Index ranges of the grid points within ``reach`` (4,) of pose ``q`` per joint."""
        lo = np.array([np.searchsorted(a, x - r - 1e-12, "left") for a, x, r in
                       zip(self.axes, q, reach, strict=True)], dtype=np.int64)  # fmt: skip
        hi = np.array([np.searchsorted(a, x + r + 1e-12, "right") for a, x, r in
                       zip(self.axes, q, reach, strict=True)], dtype=np.int64)  # fmt: skip
        return lo, np.maximum(lo, hi)

    def pose(self, index: I64) -> F64:
        """(4,) the grid pose at a 4-index, rad."""
        return np.array([a[int(i)] for a, i in zip(self.axes, index, strict=True)])

    def full(self) -> Box:
        return np.zeros(4, dtype=np.int64), np.array(self.shape, dtype=np.int64)


def _directions(
    axes: tuple[F64, ...], pb: Problem
) -> tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.bool_]]:
    """Unit directions (shape + (3,), float32) and exclusions (ElbowRoll outside its coupled
    range) of the grid spanned by four axes (rad)."""
    shape = tuple(len(a) for a in axes)
    q = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 4)
    lo, hi = pb.er_bounds(q[:, 2])
    excluded = ((q[:, 3] < lo - 1e-12) | (q[:, 3] > hi + 1e-12)).reshape(shape)
    ru, rf = fk.directions(q, pb.g)
    return (
        np.stack(ru, axis=1).astype(F32).reshape(*shape, 3),
        np.stack(rf, axis=1).astype(F32).reshape(*shape, 3),
        excluded,
    )


@dataclass(frozen=True, eq=False)
class PoseGrid:
    """The grids of one arm: ``coarse`` (twice the step, stored whole) and ``fine``."""

    coarse: _Level
    fine: _Level


_GRIDS: dict[tuple[str, str, float, bytes], PoseGrid] = {}


def pose_grid(robot_name: str, side: str, pb: Problem, step: float = GRID_STEP_RAD) -> PoseGrid:
    """The arm's :class:`PoseGrid` (the coarse one built once per robot, side, step and
    limits)."""
    key = (robot_name, side, float(step), np.concatenate([pb.lo, pb.hi]).tobytes())
    if key not in _GRIDS:
        a = tuple(np.arange(pb.lo[k], pb.hi[k] + 1e-9, step) for k in range(4))
        fine = _Level((a[0], a[1], a[2], a[3]), float(step), pb)
        c = (a[0][::2], a[1][::2], a[2][::2], a[3][::2])
        coarse = _Level(c, 2.0 * float(step), pb, _directions(c, pb))
        _GRIDS[key] = PoseGrid(coarse, fine)
    return _GRIDS[key]


@dataclass(frozen=True)
class _Programme:
    """What both passes share: the frames, their steps and weights, the best poses."""

    frames: list[int]
    steps: list[F64]  # (4,) rad into each next frame
    weights: F64  # frames each programme frame stands for
    q_best: F64
    e_best: F64
    person: tuple[F64, F64]
    admit: list[int]  # per programme frame: 0 the best pose only, 1 within the tolerance, 2 any
    start: F64 | None
    start_step: F64
    tolerance_deg: float


def _frames(s0: int, end: int, times: F64) -> list[int]:
    """The programme's frames in ``[s0, end]``: every ``stride``-th and ``end``."""
    rate = (end - s0) / max(float(times[end] - times[s0]), 1e-9) if end > s0 else DP_RATE_HZ
    stride = max(1, round(rate / DP_RATE_HZ))
    out = list(range(s0, end + 1, stride))
    if out[-1] != end:
        out.append(end)
    return out


def _slices(box: Box, within: Box) -> tuple[slice, ...]:
    """``box`` as slices of an array covering ``within``."""
    return tuple(slice(int(a - w), int(b - w)) for a, b, w in zip(*box, within[0], strict=True))


def _clip_box(box: Box, within: Box) -> Box:
    lo = np.clip(box[0], within[0], within[1])
    return lo, np.maximum(lo, np.clip(box[1], within[0], within[1]))


def _solve(
    level: _Level,
    pr: _Programme,
    boxes: list[Box],
    costs: dict[tuple[int, int, bytes], NDArray[np.float32]],
) -> list[F64] | None:
    """The least-cost path over ``level`` with frame ``i``'s grid points in ``boxes[i]``:
    (4,) poses per programme frame, or None. ``costs`` keeps the frames' grid costs (by level,
    frame and box) for the next programme of the same region."""
    n = len(pr.frames)
    u_t, f_t = pr.person
    inf = F32(np.inf)
    vg: list[NDArray[np.float32]] = [np.empty(0, dtype=F32)] * n
    vb = np.full(n, np.inf)
    for i in range(n - 1, -1, -1):
        fr, box = pr.frames[i], boxes[i]
        shape = tuple(int(x) for x in box[1] - box[0])
        if pr.admit[i] == 0:
            c = np.full(shape, inf, dtype=F32)
        else:
            key = (id(level), fr, np.concatenate(box).tobytes())
            if key not in costs:
                costs[key] = level.cost(box, u_t[fr], f_t[fr])
            c = costs[key].copy()
            if pr.admit[i] == 1:
                c[c > pr.e_best[fr] + pr.tolerance_deg] = inf
        c *= F32(pr.weights[i])
        cb = float(pr.e_best[fr]) * float(pr.weights[i])
        if i == n - 1:
            vg[i], vb[i] = c, cb
            continue
        fr1, st, nbox = pr.frames[i + 1], pr.steps[i], boxes[i + 1]
        k = np.floor(st / level.step + 1e-9).astype(np.int64)
        union = (np.minimum(box[0], nbox[0]), np.maximum(box[1], nbox[1]))
        arr = np.full(tuple(int(x) for x in union[1] - union[0]), inf, dtype=F32)
        arr[_slices(nbox, union)] = vg[i + 1]
        to_grid = minimum_filter(arr, size=tuple(int(2 * x + 1) for x in k), mode="constant",
                                 cval=np.inf)[_slices(box, union)]  # fmt: skip
        here = c + to_grid
        near_next = _clip_box(level.near(pr.q_best[fr1], st), box)
        sl = _slices(near_next, box)
        here[sl] = np.minimum(here[sl], c[sl] + F32(vb[i + 1]))
        vg[i] = here
        best_step_ok = bool(np.all(np.abs(pr.q_best[fr1] - pr.q_best[fr]) <= st + 1e-12))
        from_best = _clip_box(level.near(pr.q_best[fr], st), nbox)
        to_b = float(vg[i + 1][_slices(from_best, nbox)].min(initial=np.inf))
        vb[i] = cb + min(vb[i + 1] if best_step_ok else np.inf, to_b)
    # the first frame: reachable from the state before it
    first = vg[0]
    first_b = float(vb[0])
    if pr.start is not None:
        allowed = _clip_box(level.near(pr.start, pr.start_step), boxes[0])
        masked = np.full(first.shape, inf, dtype=F32)
        masked[_slices(allowed, boxes[0])] = first[_slices(allowed, boxes[0])]
        first = masked
        if not np.all(np.abs(pr.q_best[pr.frames[0]] - pr.start) <= pr.start_step + 1e-12):
            first_b = np.inf
    g_min = float(first.min(initial=np.inf))
    if not np.isfinite(min(g_min, first_b)):
        return None
    # forward: follow the least values
    idx: I64 | None = None
    if g_min < first_b:
        idx = boxes[0][0] + np.array(np.unravel_index(int(np.argmin(first)), first.shape))
    path = [pr.q_best[pr.frames[0]] if idx is None else level.pose(idx)]
    for i in range(n - 1):
        fr1, st, nbox = pr.frames[i + 1], pr.steps[i], boxes[i + 1]
        cur = path[-1]
        near = _clip_box(level.near(cur, st), nbox)
        sub = vg[i + 1][_slices(near, nbox)]
        g_val = float(sub.min(initial=np.inf))
        b_ok = bool(np.all(np.abs(pr.q_best[fr1] - cur) <= st + 1e-12))
        b_val = float(vb[i + 1]) if b_ok else np.inf
        if b_val <= g_val:
            idx = None
            path.append(pr.q_best[fr1])
        else:
            idx = near[0] + np.array(np.unravel_index(int(np.argmin(sub)), sub.shape))
            path.append(level.pose(idx))
    return path


def region_plans(
    grid: PoseGrid,
    q_best: F64,
    e_best: F64,
    person: tuple[F64, F64],
    times: F64,
    region: tuple[list[tuple[int, int]], int],
    start: F64 | None,
    vmax: F64,
    tolerances_deg: tuple[float, ...],
) -> list[F64 | None]:
    """The least-error plan of one region (module docstring) for each tolerance, or None where
    none exists.

    Parameters
    ----------
    grid
        The arm's :class:`PoseGrid`.
    q_best, e_best
        (T, 4) per-frame best poses (rad) and (T,) their shape error (degrees).
    person
        (T, 3) unit upper-arm and forearm directions of the person.
    times
        (T,) s.
    region
        The spans ``[(s0, s1), ...]`` (first and last frame of each, in order) the region holds,
        and its end (exclusive): the programme runs from the first span's first frame to
        ``HOLD_S`` after the last span's last frame (at most to the end).
    start
        (4,) the state before the first frame, or None for a free start (a stretch's first
        frame).
    vmax
        (4,) velocity limits, rad/s.
    tolerances_deg
        Outside the spans, poses at most this far above the best pose's error are admitted
        (one plan per tolerance; 0: the best poses only, and each span ends on its best pose).

    Returns
    -------
    list of (r1 - s0, 4) or None
        Each plan's poses from the first frame (rad); the best poses past the programme's end.
    """
    spans, r1 = region
    s0, s1 = spans[0][0], spans[-1][1]
    end = min(r1 - 1, int(np.searchsorted(times, times[s1] + HOLD_S, side="right")) - 1)
    end = max(end, s1)
    frames = _frames(s0, end, times)
    inside = np.zeros(end + 1 - s0, dtype=np.int64)  # 2 within a span, 1 at its last frame
    for a, b in spans:
        inside[a - s0 : b - s0] = 2
        inside[b - s0] = max(inside[b - s0], 1)
    costs: dict[tuple[int, int, bytes], NDArray[np.float32]] = {}
    out: list[F64 | None] = []
    for tol in tolerances_deg:
        admit = [
            0 if i == len(frames) - 1 else
            (2 if inside[fr - s0] == 2 or (inside[fr - s0] == 1 and tol > 0.0) else
             (1 if tol > 0.0 else 0))
            for i, fr in enumerate(frames)
        ]  # fmt: skip
        pr = _Programme(
            frames=frames,
            steps=[vmax * float(times[b] - times[a]) for a, b in itertools.pairwise(frames)],
            weights=np.append(np.diff(np.asarray(frames, dtype=np.float64)), 1.0),
            q_best=q_best,
            e_best=e_best,
            person=person,
            admit=admit,
            start=start,
            start_step=vmax * float(times[s0] - times[s0 - 1]) if start is not None else vmax,
            tolerance_deg=float(tol),
        )
        coarse = _solve(grid.coarse, pr, [grid.coarse.full()] * len(frames), costs)
        if coarse is None:
            out.append(None)
            continue
        margin = np.full(4, REFINE_CELLS * grid.coarse.step)
        boxes = [grid.fine.near(q, margin) for q in coarse]
        path = _solve(grid.fine, pr, boxes, costs) or coarse
        plan = q_best[s0:r1].copy()
        pts = np.stack(path)
        for j in range(4):
            plan[: end + 1 - s0, j] = np.interp(times[s0 : end + 1], times[frames], pts[:, j])
        out.append(plan)
    return out
