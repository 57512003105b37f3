"""Limit-aware arm inverse: the in-limit joint vector that best reproduces the person's arm shape.

Per frame, with ``u*`` and ``f*`` the person's unit upper-arm and forearm directions (body
frame) and ``u(q)``, ``f(q)`` the robot's (:mod:`gesturedata.retarget._armfk`), the solver returns
the joint vector ``q = (ShoulderPitch, ShoulderRoll, ElbowYaw, ElbowRoll)`` inside the position
limits, Pepper's coupled ElbowRoll(ElbowYaw) limit included, that minimises

    ``E(q) = w_u |u(q) − u*|² + w_f |f(q) − f*|² + w_h |h(q) − h*|²``

with ``|a − b|² = 2 − 2 cos ∠(a, b)`` the squared chord between two directions and
``h = (l_u u + l_f f) / (l_u + l_f)`` the hand point on the robot's own link lengths (shoulder at
the origin, so ``|h − h*|`` is a fraction of the arm's length). Defaults (:data:`SOLVER_DEFAULTS`):
``w_u = w_f = 1``, ``w_h = 0``: upper arm and forearm count the same, the hand point not at all.

How:

1. **Closed form, whole arm.** Both shoulder branches of the closed-form inverse
   (:mod:`gesturedata.retarget.arms`) are completed with their exact elbow; a branch is feasible
   when all four joints, ElbowRoll's coupled range included, are inside the limits. A feasible
   branch reproduces the arm exactly (``E = 0``), so the frame is done; where both are, the one
   whose ShoulderPitch is nearer the previous decided frame's is kept.
2. **Constrained frames** (no feasible branch): a batched projected Gauss–Newton (damped, with
   backtracking) on the four joints, over all such frames at once. The coupled limit becomes a
   box by solving for ``s ∈ [0, 1]`` with ``ElbowRoll = lo(EY) + s (hi(EY) − lo(EY))``; joints at a
   bound whose gradient points outward are held for the step. Starts: each branch with its
   shoulder clipped and the elbow solved again for the clipped shoulder, and the best of a coarse
   ShoulderPitch grid (ShoulderRoll and elbow fitted for each value), so the global minimum is
   found where the closed-form branch is the wrong one (arm raised sideways, forearm up).
3. **Warm start.** Sweeps (vectorised; repeated on the frames after a changed one, at most 50)
   start each constrained frame that jumps (more than 0.25 rad summed over the joints) from the
   previous frame's solution; it replaces the frame's solution when it is lower, or within
   ``tie_cost`` (0.005, about 4° on one segment) and nearer the previous frame (hysteresis).
   A warm start that comes back to the frame's own solution (within
   :data:`~gesturedata.retarget._gn.REJOIN`) stops there and changes nothing. Opt-in
   (``reach_sweeps`` > 0 and frame times given): a frame whose solution still moves faster than
   the velocity limits allow is solved again inside the box the robot can reach from the
   previous frame, for up to ``reach_sweeps`` sweeps.
4. **Fallback.** A frame still iterating after ``max_iter`` steps counts as not converged; if its
   cost is not below the clipped closed form's, the clipped closed form is used. Never NaN.

Cost: a few hundred vector operations per Gauss–Newton step on the frames still iterating
(normal equations from dot-product identities in the shoulder frame, one 4×4 Cholesky solve and a
backtracking line search per frame; :mod:`gesturedata.retarget._gn`); converged frames drop
out. Timings are returned in :class:`SolveInfo`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from gesturedata.retarget import _armfk as fk
from gesturedata.retarget._fill import hold_last
from gesturedata.retarget._gn import Problem, gauss_newton, take
from gesturedata.robots import RobotModel
from gesturedata.types import F64, BoolArr

__all__ = ["SOLVER_DEFAULTS", "SolveInfo", "solve_arm"]


SOLVER_DEFAULTS: dict[str, float] = {
    "upper_arm_weight": 1.0,  # w_u
    "forearm_weight": 1.0,  # w_f
    "hand_weight": 0.0,  # w_h
    "max_iter": 60,  # Gauss–Newton steps
    "grid_step_deg": 30.0,  # ShoulderPitch grid of the third start
    "grid_cost": 0.02,  # ... tried where both branch starts cost more (about 8° of one segment)
    "reach_sweeps": 0,  # > 0: re-solve frames that move too fast within reach (sweeps, opt-in)
    "tie_cost": 0.005,  # warm start kept if within this cost (about 4°) and nearer
}
"""Parameters of the limit-aware solver and their defaults (recorded in provenance)."""


OTHER_BASIN_COST = 0.3
"""Constrained frames fitting worse than this cost (about 13° on one segment) also descend from
the best start in the other half of ElbowYaw's range."""
RELEASE_RAD = 0.1
"""How far inside the box (rad) a constrained frame whose shoulder ended on a bound starts its
second descent."""


@dataclass
class SolveInfo:
    """What one :func:`solve_arm` call did: counts (frames) and timings (s)."""

    constrained: BoolArr
    not_converged: int = 0
    fallback: int = 0
    constrained_s: float = 0.0
    iterations: int = 0


def _elbow_exact(sp: F64, sr: F64, f: fk.Vec, pb: Problem, left: bool) -> tuple[F64, F64]:
    """ElbowYaw, ElbowRoll (unclipped) that reproduce ``f`` exactly for the given shoulder."""
    fp = _after_shoulder(sp, sr, f, pb)
    er = np.arccos(np.clip(fp[0], -1.0, 1.0))
    if left:
        return np.arctan2(-fp[2], -fp[1]), -er
    return np.arctan2(fp[2], fp[1]), er


def _after_shoulder(sp: F64, sr: F64, f: fk.Vec, pb: Problem) -> fk.Vec:
    """``f`` in the frame after the shoulder joints and the fixed pitch ``τ``."""
    return fk.rot_y(-pb.g.tau, fk.rot_z(-sr, fk.rot_y(-sp, f)))


def _project(
    sp: F64,
    sr: F64,
    f: fk.Vec,
    pb: Problem,
    left: bool,
    ey_range: tuple[float, float] | None = None,
) -> F64:
    """(N, 4) box start: clipped shoulder, the elbow solved again for it, clipped (EY to
    ``ey_range`` when given, else its limits; then ER)."""
    sp = np.clip(_wrap(sp), pb.lo[0], pb.hi[0])
    sr = np.clip(sr, pb.lo[1], pb.hi[1])
    fp = _after_shoulder(sp, sr, f, pb)
    ey = np.arctan2(-fp[2], -fp[1]) if left else np.arctan2(fp[2], fp[1])
    ey = np.clip(ey, *(ey_range or (pb.lo[2], pb.hi[2])))
    fe = fk.rot_x(-ey, fp)
    er = np.arctan2(fe[1], fe[0])
    lo, hi = pb.er_bounds(ey)
    return pb.to_x(np.stack([sp, sr, ey, np.clip(er, lo, hi)], axis=1))


def _wrap(a: F64) -> F64:
    return (a + np.pi) % (2 * np.pi) - np.pi


def _branches(u: fk.Vec, pb: Problem) -> list[tuple[F64, F64]]:
    """The two closed-form shoulder solutions (ShoulderPitch wrapped, ShoulderRoll), rad."""
    g = pb.g
    s = np.clip(u[1] * np.linalg.norm(g.d) / g.r, -1.0, 1.0)
    a1 = np.arcsin(s)
    a2 = np.where(s >= 0, np.pi, -np.pi) - a1
    phi = np.arctan2(-u[2], u[0])
    return [(_wrap(phi - np.arctan2(-g.d[2], g.r * np.cos(a))), a - g.delta) for a in (a1, a2)]


def _feasible(q: F64, pb: Problem) -> BoolArr:
    lo, hi = pb.er_bounds(q[:, 2])
    eps = 1e-12
    out: BoolArr = (q[:, 3] >= lo - eps) & (q[:, 3] <= hi + eps)
    for k in range(3):
        out &= (q[:, k] >= pb.lo[k] - eps) & (q[:, k] <= pb.hi[k] + eps)
    return out


def _grid_start(
    u: fk.Vec,
    f: fk.Vec,
    pb: Problem,
    left: bool,
    step_deg: float,
    ey_range: tuple[float, float] | None = None,
) -> tuple[F64, F64]:
    """Best (N, 4) box start over a ShoulderPitch grid, ShoulderRoll and elbow fitted to each
    (ElbowYaw within ``ey_range`` when given), and its (N,) cost."""
    n = u[0].shape[0]
    best_x, best_c = np.zeros((n, 4)), np.full(n, np.inf)
    # both limits included: the best pose of a folded arm often has ShoulderPitch at one of them
    n_sp = int(np.ceil((pb.hi[0] - pb.lo[0]) / np.radians(step_deg) - 1e-9)) + 1
    for sp0 in np.linspace(pb.lo[0], pb.hi[0], n_sp):
        sp = np.full(n, sp0)
        ul = fk.rot_y(-sp, u)
        sr = np.arctan2(ul[1], ul[0]) - pb.g.delta
        x = _project(sp, sr, f, pb, left, ey_range)
        c = pb.cost(x, u, f)
        better = c < best_c
        best_x[better], best_c[better] = x[better], c[better]
    return best_x, best_c


def solve_arm(
    u_t: F64,
    f_t: F64,
    robot: RobotModel,
    side: str,
    fallback_q: F64 | None = None,
    params: dict[str, Any] | None = None,
    times: F64 | None = None,
) -> tuple[F64, SolveInfo]:
    """In-limit arm joints minimising the weighted direction error (module docstring), per frame.

    Parameters
    ----------
    u_t, f_t
        (T, 3) unit upper-arm and forearm directions of the person, body frame, finite.
    robot, side
        Robot model and ``"L"``/``"R"``.
    fallback_q
        (T, 4) clipped joints (rad) used where the solver does not converge to something better;
        default: the closed-form branch the upper arm alone selects (the one nearer the
        ShoulderRoll and ShoulderPitch limits, as in :func:`gesturedata.retarget.arms.arm_angles`)
        with its exact elbow, each joint clipped (coupled limit included).
    params
        Overrides of :data:`SOLVER_DEFAULTS`.
    times
        (T,) seconds of the frames: with them, a constrained frame whose solution moves faster
        than the velocity limits allow from the previous frame's is solved again within reach.

    Returns
    -------
    q, info
        (T, 4) rad ShoulderPitch, ShoulderRoll, ElbowYaw, ElbowRoll inside the position limits
        (coupled included), and a :class:`SolveInfo`.
    """
    p = {**SOLVER_DEFAULTS, **(params or {})}
    pb = Problem(robot, side, p)
    left = side == "L"
    u, f = fk.as_vec(u_t), fk.as_vec(f_t)
    cands, feas = [], []
    for sp, sr in _branches(u, pb):
        ey, er = _elbow_exact(sp, sr, f, pb, left)
        q = np.stack([sp, sr, _wrap(ey), er], axis=1)
        cands.append(q)
        feas.append(_feasible(q, pb))
    both = feas[0] & feas[1]
    constrained = ~(feas[0] | feas[1])
    # provisional choice; ambiguous frames follow the nearest decided ShoulderPitch
    pick2 = feas[1] & ~feas[0]
    out = np.where(pick2[:, None], cands[1], cands[0])
    neutral_sp = float(robot.neutral.get(f"{side}ShoulderPitch", 0.0))
    info = SolveInfo(constrained=constrained)
    t0 = time.perf_counter()
    idx = np.flatnonzero(constrained)
    if idx.size:
        uc, fc = take(u, idx), take(f, idx)
        starts = [_project(q[idx, 0], q[idx, 1], fc, pb, left) for q in cands]
        # the ShoulderPitch grid only where both branch starts are poor (> grid_cost)
        sc = [pb.cost(x, uc, fc) for x in starts]
        grid = np.flatnonzero(np.minimum(*sc) > float(p["grid_cost"]))
        gs, gc = starts[0].copy(), sc[0].copy()
        if grid.size:
            gs[grid], gc[grid] = _grid_start(
                take(uc, grid),
                take(fc, grid),
                pb,
                left,
                float(p["grid_step_deg"]),
            )
        starts.append(gs)
        m = idx.size
        # the start of least cost per frame (costs computed once), then Gauss–Newton
        costs = np.stack([*sc, gc])
        k = np.argmin(costs, axis=0)
        x0 = np.stack(starts)[k, np.arange(m)]
        xc, cc, convc, it2 = gauss_newton(
            pb, x0, uc, fc, int(p["max_iter"]), cost0=costs[k, np.arange(m)]
        )
        info.iterations += it2
        # a descent again from inside the box where the shoulder ended on a bound: a folded
        # arm's cost is nearly flat there, and the best pose may lie a few degrees inside
        on = (np.abs(xc[:, :2] - pb.xlo[:2]) < 1e-9) | (np.abs(xc[:, :2] - pb.xhi[:2]) < 1e-9)
        edge = np.flatnonzero(on.any(axis=1) & (cc > OTHER_BASIN_COST))
        if edge.size:
            x1 = xc[edge].copy()
            inward = np.where(np.abs(x1[:, :2] - pb.xlo[:2]) < 1e-9, RELEASE_RAD, -RELEASE_RAD)
            x1[:, :2] = np.where(on[edge], x1[:, :2] + inward, x1[:, :2])
            x2, c2, conv2, it3 = gauss_newton(
                pb, x1, take(uc, edge), take(fc, edge), int(p["max_iter"])
            )
            info.iterations += it3
            better = c2 < cc[edge] - 1e-12
            sel = edge[better]
            xc[sel], cc[sel], convc[sel] = x2[better], c2[better], conv2[better]
        _other_basin(pb, xc, cc, convc, uc, fc, left, float(p["grid_step_deg"]), p, info)
        out[idx] = pb.to_q(xc)
        reach = None
        n_reach = int(p["reach_sweeps"])
        if n_reach and times is not None and times.shape[0] == out.shape[0] > 1:
            names = [f"{side}{j}" for j in ("ShoulderPitch", "ShoulderRoll", "ElbowYaw")]
            vmax = robot.limits(names)[2]
            dt = np.diff(np.asarray(times, dtype=np.float64), prepend=-np.inf)
            reach = np.minimum(vmax[None, :] * dt[:, None], 4 * np.pi)
        fr = _Frames(idx, xc, cc, convc, uc, fc)
        tie = float(p["tie_cost"])
        _warm_sweeps(pb, out, fr, int(p["max_iter"]), tie, info)
        if reach is not None:
            _warm_sweeps(pb, out, fr, int(p["max_iter"]), tie, info, reach, sweeps=n_reach)
        xc, cc, convc = fr.x, fr.cost, fr.conv
        # fallback: a start that did not converge and is no better than the clipped closed form
        fb = _clipped_closed_form(cands, idx, pb) if fallback_q is None else fallback_q[idx]
        fb_cost = pb.cost(pb.to_x(fb), uc, fc)
        bad = (~convc & (cc >= fb_cost)) | ~np.isfinite(cc)
        info.not_converged = int((~convc).sum())
        info.fallback = int(bad.sum())
        qc = pb.to_q(xc)
        qc[bad] = fb[bad]
        out[idx] = qc
    info.constrained_s = time.perf_counter() - t0
    if both.any():
        decided = ~both
        ref = hold_last(out[:, 0], decided, neutral_sp)
        closer2 = np.abs(_wrap(cands[1][:, 0] - ref)) < np.abs(_wrap(cands[0][:, 0] - ref))
        out[both] = np.where(closer2[both, None], cands[1][both], cands[0][both])
    return out, info


def _other_basin(
    pb: Problem,
    xc: F64,
    cc: F64,
    convc: BoolArr,
    uc: fk.Vec,
    fc: fk.Vec,
    left: bool,
    step_deg: float,
    p: dict[str, Any],
    info: SolveInfo,
) -> None:
    """A descent in the other half of ElbowYaw's range where the solution fits poorly (cost over
    ``OTHER_BASIN_COST``): a nearly folded arm has two basins of about the same depth, ElbowYaw
    near one limit or the other with very different shoulders; keeps the lower (in place)."""
    poor = np.flatnonzero(cc > OTHER_BASIN_COST)
    if poor.size == 0:
        return
    ey = xc[poor, 2]
    up, fp = take(uc, poor), take(fc, poor)
    x0 = np.empty((poor.size, 4))
    c0 = np.empty(poor.size)
    for positive in (True, False):
        sel = np.flatnonzero((ey < 0) if positive else (ey >= 0))
        if sel.size == 0:
            continue
        half = (0.0, float(pb.hi[2])) if positive else (float(pb.lo[2]), 0.0)
        x0[sel], c0[sel] = _grid_start(take(up, sel), take(fp, sel), pb, left, step_deg, half)
    x2, c2, conv2, it = gauss_newton(pb, x0, up, fp, int(p["max_iter"]), cost0=c0)
    info.iterations += it
    better = c2 < cc[poor] - 1e-12
    sel = poor[better]
    xc[sel], cc[sel], convc[sel] = x2[better], c2[better], conv2[better]


def _clipped_closed_form(cands: list[F64], idx: npt.NDArray[np.intp], pb: Problem) -> F64:
    """The clipped closed form on frames ``idx``: the branch whose shoulder is nearer its limits
    (distance outside them, 0 inside; ties: the first), each joint clipped, ElbowRoll to its
    coupled range at the clipped ElbowYaw."""
    viol = []
    for c in cands:
        sh = c[idx, :2]
        d = np.abs(sh - np.clip(sh, pb.lo[:2], pb.hi[:2]))  # distance outside the limits
        viol.append(d[:, 0] + d[:, 1])
    q = np.where((viol[1] < viol[0])[:, None], cands[1][idx], cands[0][idx])
    q[:, :3] = np.clip(q[:, :3], pb.lo[:3], pb.hi[:3])
    lo, hi = pb.er_bounds(q[:, 2])
    q[:, 3] = np.clip(q[:, 3], lo, hi)
    return q


@dataclass
class _Frames:
    """The constrained frames during the sweeps: their indices ``idx`` (M,) into the output,
    box coordinates ``x`` (M, 4), costs, converged flags and the person's directions."""

    idx: npt.NDArray[np.intp]
    x: F64
    cost: F64
    conv: BoolArr
    u: fk.Vec
    f: fk.Vec


def _warm_sweeps(
    pb: Problem,
    out: F64,
    fr: _Frames,
    max_iter: int,
    tie: float,
    info: SolveInfo,
    reach: F64 | None = None,
    sweeps: int = 50,
    jump: float = 0.25,
) -> None:
    """Continuity of the constrained frames, in sweeps (each vectorised over frames); updates
    ``out`` (T, 4) and ``fr`` in place.

    Without ``reach``: a frame that jumps more than ``jump`` rad (summed) from the previous
    frame's solution starts again from that solution; the result is kept if lower, or within
    ``tie`` and nearer (a start that finds the frame's own solution again stops there, see
    :func:`~gesturedata.retarget._gn.gauss_newton`'s ``known``). With ``reach`` ((T, 3) largest
    ShoulderPitch, ShoulderRoll, ElbowYaw change from frame t−1 to t, rad: velocity limit × Δt),
    a frame whose solution moves further is solved again inside that box around the previous
    frame's solution (the best pose the robot can reach in time, not a rate-limited copy of an
    unreachable one). Sweeps repeat on the frames after a changed one, at most ``sweeps`` times.
    """
    idx = fr.idx
    prev = np.maximum(idx - 1, 0)
    moved = np.ones(out.shape[0], dtype=bool)  # frames whose solution changed last sweep
    for _ in range(sweeps):
        cand = np.flatnonzero((idx > 0) & moved[prev])  # after a changed frame
        step = np.abs(_wrap(out[idx[cand]] - out[prev[cand]]))
        if reach is None:
            far = step.sum(axis=1) > jump
        else:
            far = np.any(step[:, :3] > reach[idx[cand], :3] * (1 + 1e-9), axis=1)
        sub = cand[far]
        step = step[far]
        if sub.size == 0:
            break
        prev_q = out[idx[sub] - 1]
        box = None
        known = None
        if reach is not None:
            lo = np.tile(pb.xlo, (sub.size, 1))
            hi = np.tile(pb.xhi, (sub.size, 1))
            r = reach[idx[sub], :3]
            lo[:, :3] = np.maximum(lo[:, :3], prev_q[:, :3] - r)
            hi[:, :3] = np.minimum(hi[:, :3], prev_q[:, :3] + r)
            box = (lo, hi)
        else:
            known = (fr.x[sub], fr.cost[sub])
        x, c, conv, it = gauss_newton(
            pb, pb.to_x(prev_q), take(fr.u, sub), take(fr.f, sub), max_iter, box, known=known
        )
        info.iterations += it
        q_new = pb.to_q(x)
        if reach is None:
            d_new = np.abs(_wrap(q_new - prev_q)).sum(axis=1)
            d_old = step.sum(axis=1)
            keep = (c < fr.cost[sub] - tie) | ((c <= fr.cost[sub] + tie) & (d_new < d_old - 1e-9))
        else:
            keep = np.ones(sub.size, dtype=bool)
        if not keep.any():
            break
        t = sub[keep]
        fr.x[t], fr.cost[t], fr.conv[t] = x[keep], c[keep], conv[keep]
        out[idx[t]] = q_new[keep]
        moved[:] = False
        moved[idx[t]] = True
