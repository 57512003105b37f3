"""Batched projected Gauss–Newton of the limit-aware arm solver (see
:mod:`gesturedata.retarget.limit_aware` for the problem and the cost).

``_Problem`` holds one arm's bounds and weights and gives the cost, the box parametrisation
``x = (SP, SR, EY, s)`` (ElbowRoll = lo(EY) + s (hi(EY) − lo(EY))) and the Gauss–Newton normal
equations; :func:`gauss_newton` iterates every frame at once, dropping converged frames.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from gesturedata.retarget import _armfk as fk
from gesturedata.robots import RobotModel

F64 = npt.NDArray[np.float64]
BoolArr = npt.NDArray[np.bool_]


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

        coupled = [c for c in robot.coupled if c.joint == self.er_name]
        spec = robot.spec(self.er_name)
        self._er_lim = (float(spec.lower), float(spec.upper))
        self._er_tabs = [
            tuple(np.asarray(a, dtype=np.float64) for a in (c.breakpoints, c.lower, c.upper))
            for c in coupled
        ]
        self.bp = np.asarray(coupled[0].breakpoints) if coupled else np.zeros(0)
        if coupled:
            lo_b, hi_b = robot.coupled_bounds(self.er_name, self.bp)
            self.slope_lo = np.diff(lo_b) / np.diff(self.bp)
            self.slope_hi = np.diff(hi_b) / np.diff(self.bp)

    # ------------------------------------------------------------------ parametrisation
    def er_bounds(self, ey: F64) -> tuple[F64, F64]:
        """(N,) coupled ElbowRoll range at ElbowYaw ``ey`` (rad); the same values as
        :meth:`RobotModel.coupled_bounds`, without its per-call allocations."""
        lo: F64 = np.full(ey.shape, self._er_lim[0])
        hi: F64 = np.full(ey.shape, self._er_lim[1])
        for bp, tlo, thi in self._er_tabs:
            np.maximum(lo, np.interp(ey, bp, tlo), out=lo)
            np.minimum(hi, np.interp(ey, bp, thi), out=hi)
        return lo, hi

    def er_slopes(self, ey: F64) -> tuple[F64, F64]:
        """d lo / d EY and d hi / d EY of the coupled ElbowRoll range (0 outside it)."""
        if self.bp.size < 2:
            return np.zeros_like(ey), np.zeros_like(ey)
        k = np.searchsorted(self.bp, ey) - 1
        inside = (k >= 0) & (k < self.bp.size - 1)
        k = np.clip(k, 0, self.bp.size - 2)
        return np.where(inside, self.slope_lo[k], 0.0), np.where(inside, self.slope_hi[k], 0.0)

    def to_q(self, x: F64) -> F64:
        lo, hi = self.er_bounds(x[:, 2])
        q = x.copy()
        q[:, 3] = lo + x[:, 3] * (hi - lo)
        return q

    def to_x(self, q: F64) -> F64:
        lo, hi = self.er_bounds(q[:, 2])
        x = q.copy()
        x[:, 3] = np.clip((q[:, 3] - lo) / (hi - lo), 0.0, 1.0)
        return x

    # ------------------------------------------------------------------ cost and Jacobian
    def cost(self, x: F64, ut: fk.Vec, ft: fk.Vec) -> F64:
        u, f = fk.directions(self.to_q(x), self.g)
        du = [u[i] - ut[i] for i in range(3)]
        df = [f[i] - ft[i] for i in range(3)]
        c = self.wu**2 * (du[0] ** 2 + du[1] ** 2 + du[2] ** 2)
        c = c + self.wf**2 * (df[0] ** 2 + df[1] ** 2 + df[2] ** 2)
        if self.wh:
            c = c + self.wh**2 * sum(
                (self.hu * a + self.hf * b) ** 2 for a, b in zip(du, df, strict=True)
            )
        out: F64 = c
        return out

    def normal_equations(self, x: F64, ut: fk.Vec, ft: fk.Vec) -> tuple[list[list[F64]], list[F64]]:
        """Gauss–Newton matrix ``JᵀJ`` (4×4 lists of (N,)) and gradient ``Jᵀr`` in ``x``."""
        lo, hi = self.er_bounds(x[:, 2])
        q = x.copy()
        q[:, 3] = lo + x[:, 3] * (hi - lo)
        u, f, du, df = fk.jacobian(q, self.g)
        n = x.shape[0]
        zero = np.zeros(n)
        z3: fk.Vec = (zero, zero, zero)
        du4 = [du[0], du[1], z3, z3]
        res = [self.wu * (u[i] - ut[i]) for i in range(3)]
        res += [self.wf * (f[i] - ft[i]) for i in range(3)]
        cols = [
            [self.wu * du4[k][i] for i in range(3)] + [self.wf * df[k][i] for i in range(3)]
            for k in range(4)
        ]
        if self.wh:
            res += [
                self.wh * (self.hu * (u[i] - ut[i]) + self.hf * (f[i] - ft[i])) for i in range(3)
            ]
            for k in range(4):
                cols[k] += [self.wh * (self.hu * du4[k][i] + self.hf * df[k][i]) for i in range(3)]
        # chain rule through ElbowRoll = lo(EY) + s (hi(EY) - lo(EY))
        dlo, dhi = self.er_slopes(x[:, 2])
        d_ey = dlo + x[:, 3] * (dhi - dlo)
        cols[2] = [a + b * d_ey for a, b in zip(cols[2], cols[3], strict=True)]
        cols[3] = [b * (hi - lo) for b in cols[3]]
        # symmetric: the upper triangle is the lower one (the products commute exactly)
        hess: list[list[F64]] = [[zero] * 4 for _ in range(4)]
        for k in range(4):
            for m in range(k + 1):
                hess[k][m] = hess[m][k] = _dot(cols[k], cols[m])
        grad = [_dot(cols[k], res) for k in range(4)]
        return hess, grad


def _dot(a: list[F64], b: list[F64]) -> F64:
    """Per-frame dot product of two lists of (N,) components."""
    out = a[0] * b[0]
    for x, y in zip(a[1:], b[1:], strict=True):
        out = out + x * y
    return out


def _solve4(h: list[list[F64]], g: list[F64]) -> list[F64]:
    """Solve the symmetric positive definite 4×4 systems ``h x = g`` (Cholesky, per frame)."""
    ell: list[list[F64]] = [[np.zeros(0)] * 4 for _ in range(4)]
    for j in range(4):
        s = h[j][j] - sum((ell[j][k] ** 2 for k in range(j)), np.zeros_like(g[0]))
        ell[j][j] = np.sqrt(np.maximum(s, 1e-300))
        for i in range(j + 1, 4):
            acc = h[i][j] - sum((ell[i][k] * ell[j][k] for k in range(j)), np.zeros_like(g[0]))
            ell[i][j] = acc / ell[j][j]
    y: list[F64] = []
    for i in range(4):
        y.append(
            (g[i] - sum((ell[i][k] * y[k] for k in range(i)), np.zeros_like(g[0]))) / ell[i][i]
        )
    out: list[F64] = [np.zeros(0)] * 4
    for i in (3, 2, 1, 0):
        acc = y[i] - sum((ell[k][i] * out[k] for k in range(i + 1, 4)), np.zeros_like(g[0]))
        out[i] = acc / ell[i][i]
    return out


def gauss_newton(
    pb: Problem,
    x0: F64,
    ut: fk.Vec,
    ft: fk.Vec,
    max_iter: int,
    box: tuple[F64, F64] | None = None,
    cost0: F64 | None = None,
) -> tuple[F64, F64, BoolArr, int]:
    """Projected damped Gauss–Newton from (N, 4) box starts ``x0``; returns x, cost, converged.

    ``box``: optional per-frame (N, 4) lower and upper bounds of ``x`` (inside the limits);
    default the limits. ``cost0``: the (N,) cost of ``x0`` where the caller has it already
    (``x0`` must then be inside the box).
    """
    xlo = np.broadcast_to(pb.xlo, x0.shape) if box is None else box[0]
    xhi = np.broadcast_to(pb.xhi, x0.shape) if box is None else box[1]
    x = np.clip(x0, xlo, xhi)
    cost = pb.cost(x, ut, ft) if cost0 is None else cost0.copy()
    n = x.shape[0]
    converged = np.zeros(n, dtype=bool)
    act = np.arange(n)
    steps = 0
    for _ in range(max_iter):
        if act.size == 0:
            break
        steps += 1
        xa, lo_a, hi_a = x[act], xlo[act], xhi[act]
        uta: fk.Vec = (ut[0][act], ut[1][act], ut[2][act])
        fta: fk.Vec = (ft[0][act], ft[1][act], ft[2][act])
        hess, grad = pb.normal_equations(xa, uta, fta)
        free = [
            ~(
                ((xa[:, k] <= lo_a[:, k] + 1e-12) & (grad[k] > 0))
                | ((xa[:, k] >= hi_a[:, k] - 1e-12) & (grad[k] < 0))
            )
            for k in range(4)
        ]
        fr = [m.astype(np.float64) for m in free]
        # _solve4 reads the lower triangle only
        h = [
            [hess[k][m] * fr[k] * fr[m] if m <= k else hess[k][m] for m in range(4)]
            for k in range(4)
        ]
        for k in range(4):
            h[k][k] = h[k][k] * 1.001 + 1e-9 + (1.0 - fr[k])
        dx = _solve4(h, [-grad[k] * fr[k] for k in range(4)])
        step = np.stack(dx, axis=1)
        best_x, best_c = xa.copy(), cost[act].copy()
        todo = np.arange(act.size)
        for a in (1.0, 0.5, 0.2, 0.05):
            xt = np.clip(xa[todo] + a * step[todo], lo_a[todo], hi_a[todo])
            ct = pb.cost(xt, take(uta, todo), take(fta, todo))
            better = ct < best_c[todo]
            best_x[todo[better]] = xt[better]
            best_c[todo[better]] = ct[better]
            todo = todo[~better]
            if todo.size == 0:
                break
        moved = np.abs(best_x - xa).max(axis=1)
        gain = cost[act] - best_c
        x[act], cost[act] = best_x, best_c
        done = (moved < 1e-6) | (gain <= 1e-12 + 1e-8 * best_c)
        converged[act[done]] = True
        act = act[~done]
    return x, cost, converged, steps


def take(v: fk.Vec, idx: npt.NDArray[np.intp]) -> fk.Vec:
    """The frames ``idx`` of a component-tuple vector."""
    return v[0][idx], v[1][idx], v[2][idx]
