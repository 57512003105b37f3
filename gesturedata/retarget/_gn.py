"""Batched projected Gauss–Newton of the limit-aware arm solver (see
:mod:`gesturedata.retarget.limit_aware` for the problem and the cost).

:class:`Problem` holds one arm's bounds and weights and gives the cost, the box parametrisation
``x = (SP, SR, EY, s)`` (ElbowRoll = lo(EY) + s (hi(EY) − lo(EY))) and the Gauss–Newton normal
equations; :func:`gauss_newton` iterates every frame at once, dropping converged frames.

Everything is computed in the frame after the two shoulder joints, ``A = R_y(SP) R_z(SR)``:
there the upper arm is the constant ``d̂``, the targets are ``Aᵀ u*`` and ``Aᵀ f*``, and the
joint axes are ``Aᵀ ŷ = (sin SR, cos SR, 0)``, ``ẑ``, ``R_y(τ) x̂`` and ``R_y(τ) R_x(EY) ẑ``;
the derivative of a direction ``v`` with respect to joint ``k`` is ``ω_k × v`` (lengths and dot
products do not depend on the frame). Inside the iteration the frames' values are kept as
rows (one contiguous (N,) array per joint or component), the layout numpy is fastest on.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from gesturedata.retarget import _armfk as fk
from gesturedata.retarget._coupled import CoupledRange
from gesturedata.robots import RobotModel
from gesturedata.types import F64, BoolArr

Rows = tuple[F64, F64, F64, F64]  # SP, SR, EY, s (or their steps, bounds, gradient), (N,) each
V3 = tuple[F64 | float, F64 | float, F64 | float]  # a 3-vector, components (N,) or constant

REJOIN = 1e-4
"""An iterate this close (largest coordinate difference, rad or fraction of the ElbowRoll range)
to a solution found before is taken to converge to it (:func:`gauss_newton`'s ``known``)."""


class _Local(NamedTuple):
    """One evaluation at ``x``: residual directions and trig terms in the shoulder frame."""

    eu: fk.Vec  # d̂ − Aᵀ u*
    ef: fk.Vec  # f' − Aᵀ f*
    fl: fk.Vec  # f' = R_y(τ) R_x(EY) R_z(ER) x̂
    csr: F64
    ssr: F64
    cey: F64
    sey: F64
    lo: F64  # ElbowRoll range at EY
    hi: F64


class Problem:
    """Bounds, weights and targets of one arm's constrained problem."""

    def __init__(self, robot: RobotModel, side: str, p: dict[str, Any]) -> None:
        self.g = fk.geometry(robot, side)
        self.robot = robot
        self.er_name = f"{side}ElbowRoll"
        names = [f"{side}{j}" for j in ("ShoulderPitch", "ShoulderRoll", "ElbowYaw", "ElbowRoll")]
        self.lo, self.hi, _ = robot.limits(names)
        self.xlo = np.array([self.lo[0], self.lo[1], self.lo[2], 0.0])
        self.xhi = np.array([self.hi[0], self.hi[1], self.hi[2], 1.0])
        lu = float(np.linalg.norm(self.g.d))
        lf = float(np.linalg.norm(robot.spec(f"{side}WristYaw").xyz))
        self.wu = float(np.sqrt(p["upper_arm_weight"]))
        self.wf = float(np.sqrt(p["forearm_weight"]))
        self.wh = float(np.sqrt(p["hand_weight"]))
        self.hu, self.hf = lu / (lu + lf), lf / (lu + lf)
        self.range = CoupledRange(robot, self.er_name)
        self.dhat = tuple(float(c) for c in self.g.dhat)
        self.ct, self.st = float(np.cos(self.g.tau)), float(np.sin(self.g.tau))

    # ------------------------------------------------------------------ parametrisation
    def er_bounds(self, ey: F64) -> tuple[F64, F64]:
        """(N,) coupled ElbowRoll range at ElbowYaw ``ey`` (rad); the same values as
        :meth:`RobotModel.coupled_bounds` (:class:`~gesturedata.retarget._coupled.CoupledRange`)."""
        return self.range.bounds(ey)

    def to_q(self, x: F64) -> F64:
        """(N, 4) joints (rad) of (N, 4) box coordinates."""
        lo, hi = self.er_bounds(x[:, 2])
        q = x.copy()
        q[:, 3] = lo + x[:, 3] * (hi - lo)
        return q

    def to_x(self, q: F64) -> F64:
        """(N, 4) box coordinates of (N, 4) joints (rad), ``s`` clipped to [0, 1]."""
        lo, hi = self.er_bounds(q[:, 2])
        x = q.copy()
        x[:, 3] = np.clip((q[:, 3] - lo) / (hi - lo), 0.0, 1.0)
        return x

    # ------------------------------------------------------------------ cost and Jacobian
    def cost(self, x: F64, ut: fk.Vec, ft: fk.Vec) -> F64:
        """(N,) cost of (N, 4) box coordinates for the (N,) component targets."""
        return self.cost_rows(_rows(x), ut, ft)

    def cost_rows(self, x: Rows, ut: fk.Vec, ft: fk.Vec) -> F64:
        """(N,) cost of box coordinates given as rows."""
        return self._cost(self._local(x, ut, ft))

    def _local(self, x: Rows, ut: fk.Vec, ft: fk.Vec) -> _Local:
        csp, ssp = fk.cos_sin(x[0])
        csr, ssr = fk.cos_sin(x[1])
        cey, sey = fk.cos_sin(x[2])
        lo, hi = self.er_bounds(x[2])
        cer, ser = fk.cos_sin(lo + x[3] * (hi - lo))
        fl = fk.forearm_local(cey, sey, cer, ser, self.g)
        dx, dy, dz = self.dhat
        # Aᵀ v = R_z(−SR) R_y(−SP) v for both targets
        eu: list[F64] = []
        ef: list[F64] = []
        for v, base, out in ((ut, (dx, dy, dz), eu), (ft, fl, ef)):
            a = csp * v[0] - ssp * v[2]
            out.append(base[0] - (csr * a + ssr * v[1]))
            out.append(base[1] - (csr * v[1] - ssr * a))
            out.append(base[2] - (ssp * v[0] + csp * v[2]))
        return _Local((eu[0], eu[1], eu[2]), (ef[0], ef[1], ef[2]), fl, csr, ssr, cey, sey, lo, hi)

    def _cost(self, loc: _Local) -> F64:
        eu, ef = loc.eu, loc.ef
        c: F64 = self.wu**2 * (eu[0] ** 2 + eu[1] ** 2 + eu[2] ** 2)
        c += self.wf**2 * (ef[0] ** 2 + ef[1] ** 2 + ef[2] ** 2)
        if self.wh:
            c += self.wh**2 * sum(
                ((self.hu * a + self.hf * b) ** 2 for a, b in zip(eu, ef, strict=True)),
                np.zeros_like(c),
            )
        return c

    def normal_equations(self, x: Rows, ut: fk.Vec, ft: fk.Vec) -> tuple[list[list[F64]], Rows]:
        """Gauss–Newton matrix ``JᵀJ`` (4×4 nested lists of (N,), symmetric) and gradient
        ``Jᵀr`` in the box coordinates ``x`` (rows)."""
        loc = self._local(x, ut, ft)
        h, g = self._gram(loc) if not self.wh else self._columns(loc)
        # chain rule through ElbowRoll = lo(EY) + s (hi(EY) − lo(EY)): the EY column gains
        # d · (ER column), the s column is e · (ER column)
        dlo, dhi = self.range.slopes(x[2])
        d = dlo + x[3] * (dhi - dlo)
        e = loc.hi - loc.lo
        h22 = h[2][2] + d * (2.0 * h[3][2] + d * h[3][3])
        h[3][2] = e * (h[3][2] + d * h[3][3])
        h[3][3] = e * e * h[3][3]
        h[2][2] = h22
        for k in range(2):
            h[2][k] = h[2][k] + d * h[3][k]
            h[3][k] = e * h[3][k]
        g[2] = g[2] + d * g[3]
        g[3] = e * g[3]
        full = [[h[k][m] if m <= k else h[m][k] for m in range(4)] for k in range(4)]
        return full, (g[0], g[1], g[2], g[3])

    def _axes(self, loc: _Local) -> list[V3]:
        """The joint axes ``ω_k`` in the shoulder frame."""
        ct, st = self.ct, self.st
        return [
            (loc.ssr, loc.csr, 0.0),
            (0.0, 0.0, 1.0),
            (ct, 0.0, -st),
            (st * loc.cey, -loc.sey, ct * loc.cey),
        ]

    def _gram(self, loc: _Local) -> tuple[list[list[F64]], list[F64]]:
        """Lower triangle of ``JᵀJ`` and ``Jᵀr`` in the joints, without the hand term, from the
        identities ``(ω_k × v)·(ω_m × v) = ω_k·ω_m − (ω_k·v)(ω_m·v)`` for a unit ``v`` and
        ``(ω_k × v)·(v − v*) = ω_k·(v × (v − v*))``; the ElbowRoll axis is normal to the
        forearm, the ElbowYaw and ElbowRoll axes to each other."""
        dx, dy, dz = self.dhat
        (fx, fy, fz), w = loc.fl, self._axes(loc)
        wu2, wf2 = self.wu**2, self.wf**2
        # ω_k · d̂ (shoulder joints) and ω_k · f'
        a0 = loc.ssr * dx + loc.csr * dy
        b0 = loc.ssr * fx + loc.csr * fy
        b1 = fz
        b2 = self.ct * fx - self.st * fz
        g02 = loc.ssr * self.ct  # ω_0 · ω_2; ω_0 · ω_1 = ω_2 · ω_3 = 0
        g03 = loc.ssr * w[3][0] + loc.csr * w[3][1]
        h00 = wu2 * (1.0 - a0 * a0) + wf2 * (1.0 - b0 * b0)
        h10 = -(wu2 * (a0 * dz) + wf2 * (b0 * b1))
        h11 = wu2 * (1.0 - dz * dz) + wf2 * (1.0 - b1 * b1)
        h20 = wf2 * (g02 - b0 * b2)
        h21 = wf2 * (-self.st - b1 * b2)
        h22 = wf2 * (1.0 - b2 * b2)
        h30 = wf2 * g03
        h31 = wf2 * (self.ct * loc.cey)  # ω_1 · ω_3
        zero = np.zeros_like(h00)
        h: list[list[F64]] = [[h00], [h10, h11], [h20, h21, h22], [h30, h31, zero, zero + wf2]]
        eu, ef = loc.eu, loc.ef
        cu = (dy * eu[2] - dz * eu[1], dz * eu[0] - dx * eu[2], dx * eu[1] - dy * eu[0])
        cf = (fy * ef[2] - fz * ef[1], fz * ef[0] - fx * ef[2], fx * ef[1] - fy * ef[0])
        g = [
            wu2 * _dot(w[0], cu) + wf2 * _dot(w[0], cf),
            wu2 * cu[2] + wf2 * cf[2],
            wf2 * (self.ct * cf[0] - self.st * cf[2]),
            wf2 * _dot(w[3], cf),
        ]
        return h, g

    def _columns(self, loc: _Local) -> tuple[list[list[F64]], list[F64]]:
        """Lower triangle of ``JᵀJ`` and ``Jᵀr`` in the joints from the Jacobian's columns
        ``ω_k × d̂`` and ``ω_k × f'`` (any weights, the hand term included)."""
        dx, dy, dz = self.dhat
        ct, st = self.ct, self.st
        csr, ssr, (fx, fy, fz) = loc.csr, loc.ssr, loc.fl
        # ω_k × d̂ (upper arm: shoulder joints only) and ω_k × f' (forearm: all four)
        du: list[V3] = [(csr * dz, -ssr * dz, ssr * dy - csr * dx), (-dy, dx, 0.0)]
        ex, ey, ez = st * loc.cey, -loc.sey, ct * loc.cey
        df: list[V3] = [
            (csr * fz, -ssr * fz, ssr * fy - csr * fx),
            (-fy, fx, 0.0),
            (st * fy, -st * fx - ct * fz, ct * fy),
            (ey * fz - ez * fy, ez * fx - ex * fz, ex * fy - ey * fx),
        ]
        wu2, wf2 = self.wu**2, self.wf**2
        h = [[_dot(df[k], df[m]) * wf2 for m in range(k + 1)] for k in range(4)]
        g = [_dot(df[k], loc.ef) * wf2 for k in range(4)]
        for k in range(2):
            g[k] = g[k] + _dot(du[k], loc.eu) * wu2
            for m in range(k + 1):
                h[k][m] = h[k][m] + _dot(du[k], du[m]) * wu2
        if self.wh:
            wh2, hu, hf = self.wh**2, self.hu, self.hf
            cols: list[V3] = [_comb(hu, du[k], hf, df[k]) for k in (0, 1)]
            cols += [(hf * df[k][0], hf * df[k][1], hf * df[k][2]) for k in (2, 3)]
            eh = _comb(hu, loc.eu, hf, loc.ef)
            for k in range(4):
                g[k] = g[k] + wh2 * _dot(cols[k], eh)
                for m in range(k + 1):
                    h[k][m] = h[k][m] + wh2 * _dot(cols[k], cols[m])
        return h, g


def _dot(a: V3, b: V3) -> F64:
    """Per-frame dot product of two 3-vectors of (N,) components (constants allowed)."""
    out: F64 = np.asarray(a[0] * b[0] + a[1] * b[1] + a[2] * b[2])
    return out


def _comb(p: float, a: V3, r: float, b: V3) -> V3:
    """``p a + r b`` of two 3-vectors."""
    return p * a[0] + r * b[0], p * a[1] + r * b[1], p * a[2] + r * b[2]


def _solve4(h: list[list[F64]], g: list[F64]) -> list[F64]:
    """Solve the symmetric positive definite 4×4 systems ``h x = g`` (Cholesky, per frame;
    reads the lower triangle)."""
    ell: list[list[F64]] = [[np.zeros(0)] * 4 for _ in range(4)]
    for j in range(4):
        s = h[j][j]
        for k in range(j):
            s = s - ell[j][k] ** 2
        ell[j][j] = np.sqrt(np.maximum(s, 1e-300))
        inv = 1.0 / ell[j][j]
        for i in range(j + 1, 4):
            acc = h[i][j]
            for k in range(j):
                acc = acc - ell[i][k] * ell[j][k]
            ell[i][j] = acc * inv
    y: list[F64] = []
    for i in range(4):
        acc = g[i]
        for k in range(i):
            acc = acc - ell[i][k] * y[k]
        y.append(acc / ell[i][i])
    out: list[F64] = [np.zeros(0)] * 4
    for i in (3, 2, 1, 0):
        acc = y[i]
        for k in range(i + 1, 4):
            acc = acc - ell[k][i] * out[k]
        out[i] = acc / ell[i][i]
    return out


def _rows(x: F64) -> Rows:
    """(N, 4) → four contiguous (N,) rows."""
    t = np.ascontiguousarray(x.T)
    return t[0], t[1], t[2], t[3]


def _take(v: F64 | float, idx: npt.NDArray[np.intp]) -> F64 | float:
    """The frames ``idx`` of per-frame values; a constant stays a constant."""
    return v if isinstance(v, float) else v[idx]


def gauss_newton(
    pb: Problem,
    x0: F64,
    ut: fk.Vec,
    ft: fk.Vec,
    max_iter: int,
    box: tuple[F64, F64] | None = None,
    cost0: F64 | None = None,
    known: tuple[F64, F64] | None = None,
) -> tuple[F64, F64, BoolArr, int]:
    """Projected damped Gauss–Newton from (N, 4) box starts ``x0``; returns x, cost, converged.

    ``box``: optional per-frame (N, 4) lower and upper bounds of ``x`` (inside the limits);
    default the limits. ``cost0``: the (N,) cost of ``x0`` where the caller has it already
    (``x0`` must then be inside the box). ``known``: (N, 4) solutions found before and their
    (N,) costs; a frame whose iterate comes within ``REJOIN`` of its known solution has found
    that solution again and stops there (returned as the known point and cost, converged).
    """
    n = x0.shape[0]
    # bounds per joint: a constant (the limits) or (N,) per-frame values (a box)
    xlo: list[F64 | float] = [float(v) for v in pb.xlo]
    xhi: list[F64 | float] = [float(v) for v in pb.xhi]
    if box is not None:
        xlo, xhi = list(_rows(box[0])), list(_rows(box[1]))
    x = np.clip(x0, box[0], box[1]) if box is not None else np.clip(x0, pb.xlo, pb.xhi)
    xr = np.ascontiguousarray(x.T)  # (4, N), updated in place
    cost = pb.cost_rows((xr[0], xr[1], xr[2], xr[3]), ut, ft) if cost0 is None else cost0.copy()
    converged = np.zeros(n, dtype=bool)
    known_x = None if known is None else np.ascontiguousarray(known[0].T)
    act = np.arange(n)
    steps = 0
    for _ in range(max_iter):
        if act.size == 0:
            break
        steps += 1
        whole = act.size == n
        xa = xr if whole else xr[:, act]
        xrow: Rows = (xa[0], xa[1], xa[2], xa[3])
        lo_a = xlo if whole else [_take(v, act) for v in xlo]
        hi_a = xhi if whole else [_take(v, act) for v in xhi]
        uta = ut if whole else (ut[0][act], ut[1][act], ut[2][act])
        fta = ft if whole else (ft[0][act], ft[1][act], ft[2][act])
        cost_a = cost if whole else cost[act]
        hess, grad = pb.normal_equations(xrow, uta, fta)
        # a joint at a bound whose gradient points outward is held for this step
        fr = [
            1.0
            - (
                ((xrow[k] <= lo_a[k] + 1e-12) & (grad[k] > 0))
                | ((xrow[k] >= hi_a[k] - 1e-12) & (grad[k] < 0))
            )
            for k in range(4)
        ]
        h = [[hess[k][m] * (fr[k] * fr[m]) for m in range(k)] for k in range(4)]
        for k in range(4):
            h[k].append(hess[k][k] * fr[k] * 1.001 + 1e-9 + (1.0 - fr[k]))
        step = _solve4(h, [-grad[k] * fr[k] for k in range(4)])
        best_x, best_c = _line_search(pb, xa, step, lo_a, hi_a, uta, fta, cost_a)
        moved = _max_abs_diff(best_x, xa)
        gain = cost_a - best_c
        done = (moved < 1e-6) | (gain <= 1e-12 + 1e-8 * best_c)
        if known is not None and known_x is not None:
            kx = known_x if whole else known_x[:, act]
            back = _max_abs_diff(best_x, kx) < REJOIN
            np.copyto(best_x, kx, where=back)
            np.copyto(best_c, known[1] if whole else known[1][act], where=back)
            done |= back
        if whole:
            xr[...] = best_x
            cost[...] = best_c
        else:
            xr[:, act] = best_x
            cost[act] = best_c
        converged[act[done]] = True
        act = act[~done]
    return np.ascontiguousarray(xr.T), cost, converged, steps


def _line_search(
    pb: Problem,
    xa: F64,
    step: list[F64],
    lo: list[F64 | float],
    hi: list[F64 | float],
    ut: fk.Vec,
    ft: fk.Vec,
    cost: F64,
) -> tuple[F64, F64]:
    """Backtracking along the projected step from the (4, N) points ``xa`` of (N,) ``cost``:
    each frame takes the first of the step fractions 1, 0.5, 0.2, 0.05 that lowers its cost
    (clipped to its bounds), or stays. Returns the (4, N) points and their costs."""
    xrow = (xa[0], xa[1], xa[2], xa[3])
    best_x, best_c = xa.copy(), cost.copy()
    # a step below the convergence tolerance is not tried: the frame has converged
    size = np.maximum(np.maximum(np.abs(step[0]), np.abs(step[1])), np.abs(step[2]))
    tiny = np.maximum(size, np.abs(step[3])) < 1e-6
    todo: npt.NDArray[np.intp] | None = np.flatnonzero(~tiny) if tiny.any() else None
    for a in (1.0, 0.5, 0.2, 0.05):
        if todo is None:  # every frame, without gathering
            xt = np.stack([np.clip(xrow[k] + a * step[k], lo[k], hi[k]) for k in range(4)])
            ct = pb.cost_rows((xt[0], xt[1], xt[2], xt[3]), ut, ft)
            better = ct < best_c
            np.copyto(best_x, xt, where=better)
            np.copyto(best_c, ct, where=better)
            todo = np.flatnonzero(~better)
        elif todo.size:
            xt = np.stack(
                [
                    np.clip(
                        xrow[k][todo] + a * step[k][todo], _take(lo[k], todo), _take(hi[k], todo)
                    )
                    for k in range(4)
                ]
            )
            ct = pb.cost_rows((xt[0], xt[1], xt[2], xt[3]), take(ut, todo), take(ft, todo))
            better = ct < best_c[todo]
            best_x[:, todo[better]] = xt[:, better]
            best_c[todo[better]] = ct[better]
            todo = todo[~better]
    return best_x, best_c


def _max_abs_diff(a: F64, b: F64) -> F64:
    """(N,) largest absolute difference over the four rows of two (4, N) arrays."""
    d = np.abs(a - b)
    out: F64 = np.maximum(np.maximum(d[0], d[1]), np.maximum(d[2], d[3]))
    return out


def take(v: fk.Vec, idx: npt.NDArray[np.intp]) -> fk.Vec:
    """The frames ``idx`` of a component-tuple vector."""
    return v[0][idx], v[1][idx], v[2][idx]
