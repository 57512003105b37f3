"""Independent oracle of the limit-aware arm solver (imported by the tests).

For one frame's person directions it searches the four arm joints of the robot within the
position limits (the coupled ElbowRoll range included) for the least weighted squared-chord
error ``w_u |u − u*|² + w_f |f − f*|²``: a dense grid, then ``scipy.optimize.minimize``
(SLSQP with bounds) from the best grid points. Directions come from the robot's URDF-checked
forward kinematics (``RobotModel.forward_kinematics``), not from the solver's own code.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize

from gesturedata.robots import RobotModel

ARM = ("ShoulderPitch", "ShoulderRoll", "ElbowYaw", "ElbowRoll")


class Oracle:
    """Dense search + bounded refinement for one arm of one robot."""

    def __init__(self, model: RobotModel, side: str, n_grid: tuple[int, ...] = (31, 17, 31, 11)):
        self.model, self.side = model, side
        self.names = tuple(f"{side}{j}" for j in ARM)
        self.lo, self.hi, _ = model.limits(self.names)
        axes = [np.linspace(self.lo[k], self.hi[k], n_grid[k]) for k in range(3)]
        axes.append(np.linspace(0.0, 1.0, n_grid[3]))
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 4)
        self.grid_x = grid
        self.grid_u, self.grid_f = self.directions(self.to_q(grid))

    def to_q(self, x: np.ndarray) -> np.ndarray:
        lo, hi = self.model.coupled_bounds(self.names[3], x[:, 2])
        q = x.copy()
        q[:, 3] = lo + x[:, 3] * (hi - lo)
        return q

    def directions(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Unit (N, 3) upper-arm and forearm directions from the model's forward kinematics."""
        fk = self.model.forward_kinematics(q, self.names)
        s, e, w = (fk[f"{self.side}{p}"] for p in ("Shoulder", "Elbow", "Wrist"))
        u, f = e - s, w - e
        return (
            u / np.linalg.norm(u, axis=1, keepdims=True),
            f / np.linalg.norm(f, axis=1, keepdims=True),
        )

    def solve(self, u_t: np.ndarray, f_t: np.ndarray, starts: int = 2) -> np.ndarray:
        """(4,) joints (rad) of least cost for one frame's (3,) target directions."""
        c = np.sum((self.grid_u - u_t) ** 2, 1) + np.sum((self.grid_f - f_t) ** 2, 1)
        picked: list[np.ndarray] = []
        far = np.ones(c.shape[0], dtype=bool)  # grid points away from every start picked
        while len(picked) < starts and far.any():
            i = int(np.flatnonzero(far)[np.argmin(c[far])])
            picked.append(self.grid_x[i])
            far &= np.abs(self.grid_x - self.grid_x[i]).max(axis=1) > 0.3

        h = 1e-7
        probe = np.vstack([np.zeros(4), h * np.eye(4)])

        def cost_grad(x: np.ndarray) -> tuple[float, np.ndarray]:
            # cost at x and at x + h e_k in one batched FK call: forward-difference gradient
            u, f = self.directions(self.to_q(x[None, :] + probe))
            c = np.sum((u - u_t) ** 2, 1) + np.sum((f - f_t) ** 2, 1)
            return float(c[0]), (c[1:] - c[0]) / h

        bounds = [(self.lo[k], self.hi[k]) for k in range(3)] + [(0.0, 1.0)]
        best, best_c = picked[0], cost_grad(picked[0])[0]
        for x0 in picked:
            r = minimize(
                cost_grad,
                x0,
                jac=True,
                method="SLSQP",
                bounds=bounds,
                options={"ftol": 1e-13, "maxiter": 200},
            )
            if r.fun < best_c:
                best, best_c = r.x, float(r.fun)
        out: np.ndarray = self.to_q(best[None, :])[0]
        return out

    def errors_deg(self, q: np.ndarray, u_t: np.ndarray, f_t: np.ndarray) -> np.ndarray:
        """(N, 2) upper-arm and forearm angle errors (deg) of (N, 4) joints, by the model's FK."""
        u, f = self.directions(q)
        eu = np.degrees(np.arccos(np.clip(np.sum(u * u_t, 1), -1, 1)))
        ef = np.degrees(np.arccos(np.clip(np.sum(f * f_t, 1), -1, 1)))
        return np.stack([eu, ef], 1)
