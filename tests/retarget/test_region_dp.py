"""The velocity stage's joint search over a region (``_region_dp``) against a brute-force search.

On a small grid of arm poses every sequence of states (grid poses and each frame's best pose)
is enumerated, the steps beyond the velocity limits and the states the programme does not admit
are thrown out, and each sequence is costed with the robot's URDF-checked forward kinematics
(``RobotModel.forward_kinematics``, not the stage's closed form). The programme's path must be
admissible and cost the brute-force minimum.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from gesturedata.retarget._gn import Problem
from gesturedata.retarget._region_dp import _directions, _Level, _Programme, _solve
from gesturedata.retarget.limit_aware import SOLVER_DEFAULTS
from gesturedata.robots import get_robot

ARM = ("ShoulderPitch", "ShoulderRoll", "ElbowYaw", "ElbowRoll")


def _errors_deg(model, side: str, q: np.ndarray, u: np.ndarray, f: np.ndarray) -> np.ndarray:  # type: ignore[no-untyped-def]
    """(N,) the larger of the upper-arm and forearm angle errors, degrees, by the model's FK."""
    names = [f"{side}{j}" for j in ARM]
    fk = model.forward_kinematics(q, names)
    s, e, w = (fk[f"{side}{p}"] for p in ("Shoulder", "Elbow", "Wrist"))
    ru = (e - s) / np.linalg.norm(e - s, axis=1, keepdims=True)
    rf = (w - e) / np.linalg.norm(w - e, axis=1, keepdims=True)
    eu = np.degrees(np.arccos(np.clip(ru @ u, -1.0, 1.0)))
    ef = np.degrees(np.arccos(np.clip(rf @ f, -1.0, 1.0)))
    return np.maximum(eu, ef)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


@pytest.mark.parametrize(
    ("seed", "tolerance", "free"),
    [
        (0, 0.0, False),
        (1, 5.0, False),
        (2, 30.0, True),
        (3, 0.0, True),
        (4, 5.0, True),
        (5, float("inf"), False),
    ],
)
def test_the_programme_finds_the_least_cost_path_of_a_brute_force_search(
    seed: int, tolerance: float, free: bool
) -> None:
    rng = np.random.default_rng(seed)
    model = get_robot("pepper")
    side = "R"
    pb = Problem(model, side, dict(SOLVER_DEFAULTS))
    h = 0.15
    centre = np.array([0.6, -0.6, 0.5, 0.7])
    axes = (
        centre[0] + h * np.arange(-1, 2),
        centre[1] + h * np.arange(0, 2),
        centre[2] + h * np.arange(0, 2),
        centre[3] + h * np.arange(0, 2),
    )
    level = _Level(axes, h, pb)
    grid_q = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 4)
    _, _, excluded = _directions(axes, pb)
    n_frames, s1 = 4, 1
    q_best = centre + rng.uniform(-0.2, 0.35, (n_frames, 4))
    u = np.stack([_unit(rng.normal(size=3)) for _ in range(n_frames)])
    f = np.stack([_unit(rng.normal(size=3)) for _ in range(n_frames)])
    e_best = _errors_deg(model, side, q_best, u.T, f.T).diagonal().copy()
    # a step of one grid cell (and a little) per frame
    step = np.full(4, 1.05 * h)
    start = None if free else grid_q[int(rng.integers(grid_q.shape[0]))] + 0.01
    pr = _Programme(
        frames=list(range(n_frames)),
        steps=[step] * (n_frames - 1),
        weights=np.ones(n_frames),
        q_best=q_best,
        e_best=e_best,
        person=(u, f),
        admit=[
            0 if t == n_frames - 1 or (t >= s1 and tolerance <= 0.0) else (1 if t > s1 else 2)
            for t in range(n_frames)
        ],
        start=start,
        start_step=step,
        tolerance_deg=tolerance,
    )
    full = (np.zeros(4, dtype=np.int64), np.array([len(a) for a in axes], dtype=np.int64))
    path = _solve(level, pr, [full] * n_frames, {})

    # brute force: state m < M is grid pose m, state M the frame's best pose
    m_grid = grid_q.shape[0]
    pose = [np.vstack([grid_q, q_best[t][None]]) for t in range(n_frames)]
    cost = []
    for t in range(n_frames):
        c = _errors_deg(model, side, pose[t], u[t], f[t])
        c[:m_grid][excluded.ravel()] = np.inf
        if t == n_frames - 1 or (t >= s1 and tolerance <= 0.0):
            c[:m_grid] = np.inf  # the last frame, and the pinned frames, on the best pose
        elif t > s1:
            c[:m_grid][c[:m_grid] > e_best[t] + tolerance] = np.inf
        c[m_grid] = e_best[t]
        cost.append(c)
    best_total, best_path = np.inf, None
    for states in itertools.product(range(m_grid + 1), repeat=n_frames):
        total = sum(cost[t][s] for t, s in enumerate(states))
        if not np.isfinite(total) or total >= best_total:
            continue
        qs = [pose[t][s] for t, s in enumerate(states)]
        if start is not None and np.any(np.abs(qs[0] - start) > step + 1e-12):
            continue
        if any(np.any(np.abs(b - a) > step + 1e-12) for a, b in itertools.pairwise(qs)):
            continue
        best_total, best_path = total, qs
    if best_path is None:
        assert path is None
        return
    assert path is not None
    got = np.stack(path)
    if start is not None:
        assert np.all(np.abs(got[0] - start) <= step + 1e-12)
    assert np.all(np.abs(np.diff(got, axis=0)) <= step + 1e-12)
    np.testing.assert_allclose(got[-1], q_best[-1])
    got_cost = _errors_deg(model, side, got, u.T, f.T).diagonal()
    assert got_cost.sum() == pytest.approx(best_total, abs=1e-3 * n_frames)
