"""The limit-aware arm solver against an independent oracle (dense search + bounded refinement)."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from limit_oracle import ARM, Oracle
from retarget_helpers import body_points_from_q, build_seq, sample_in_limits

from gesturedata.errors import GestureDataWarning
from gesturedata.ingest import read
from gesturedata.normalize import normalize
from gesturedata.retarget import _armfk, retarget
from gesturedata.retarget.limit_aware import solve_arm
from gesturedata.robots import get_robot

ORACLES: dict[tuple[str, str], Oracle] = {}


def _oracle(robot: str, side: str) -> Oracle:
    if (robot, side) not in ORACLES:
        ORACLES[(robot, side)] = Oracle(get_robot(robot), side)
    return ORACLES[(robot, side)]


def _combined(e: np.ndarray) -> np.ndarray:
    """Per frame RMS of the upper-arm and forearm errors (deg)."""
    return np.sqrt(np.mean(e**2, axis=1))


def _solve(u: np.ndarray, f: np.ndarray, robot: str, side: str) -> np.ndarray:
    model = get_robot(robot)
    q, _ = solve_arm(
        u, f, model, side, np.tile([model.neutral[f"{side}{j}"] for j in ARM], (u.shape[0], 1))
    )
    assert np.isfinite(q).all()
    return q


def test_directions_match_the_model_forward_kinematics() -> None:
    for robot in ("pepper", "nao"):
        model = get_robot(robot)
        q = sample_in_limits(model, 300, np.random.default_rng(3))
        for side in "LR":
            cols = [model.unit_joints.index(f"{side}{j}") for j in ARM]
            u, f = _armfk.directions(q[:, cols], _armfk.geometry(model, side))
            ou, of = _oracle(robot, side).directions(q[:, cols])
            assert np.abs(np.stack(u, 1) - ou).max() < 1e-12
            assert np.abs(np.stack(f, 1) - of).max() < 1e-12


def _constructed() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Left-arm (u, f) of the issue's poses (body frame: X forward, Y left, Z up)."""
    poses = {}
    for below in (0, 5, 10, 20):
        b = np.radians(below)
        poses[f"side raise, forearm up, upper arm {below} deg down"] = (
            np.array([0.0, np.cos(b), -np.sin(b)]),
            np.array([0.0, 0.0, 1.0]),
        )
    poses["forearm straight outward"] = (np.array([0.0, 1.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    c = np.radians(45)
    d = np.array([np.cos(c), np.sin(c), 0.0])
    poses["forward-outward 45 deg"] = (d, d)
    h = np.radians(10)
    poses["hanging arm bent 10 deg"] = (
        np.array([0.0, 0.0, -1.0]),
        np.array([np.sin(h), 0.0, -np.cos(h)]),
    )
    return poses


@pytest.mark.parametrize("side", ["L", "R"])
def test_constructed_poses_match_the_oracle(side: str) -> None:
    oracle = _oracle("pepper", side)
    mirror = np.array([1.0, 1.0 if side == "L" else -1.0, 1.0])
    for name, (u, f) in _constructed().items():
        u, f = u * mirror, f * mirror
        q = _solve(u[None], f[None], "pepper", side)
        got = oracle.errors_deg(q, u, f)[0]
        ref = oracle.errors_deg(oracle.solve(u, f, starts=4)[None], u, f)[0]
        assert _combined(got[None])[0] <= _combined(ref[None])[0] + 1.0, (side, name, got, ref)
        assert np.all(got <= ref + 1.0), (side, name, got, ref)
    # the side raise with the forearm up has an exact in-limit pose: no forearm error
    u, f = _constructed()["side raise, forearm up, upper arm 0 deg down"]
    q = _solve((u * mirror)[None], (f * mirror)[None], "pepper", side)
    assert np.all(oracle.errors_deg(q, u * mirror, f * mirror)[0] < 0.1)


def _real_directions(shared_data: Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    files = sorted((shared_data / "keypoints" / "mediapipe_flesh").glob("*_body_world.csv"))
    assert files
    out: dict[str, list[np.ndarray]] = {f"{s}{k}": [] for s in "LR" for k in "uf"}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GestureDataWarning)
        for path in files:
            seq = normalize(read(path))
            from gesturedata import layouts

            p = seq.points.astype(np.float64)
            for s in "LR":
                sh, el, wr = (
                    p[:, layouts.index(seq.layout, f"{s}{n}")]
                    for n in ("Shoulder", "Elbow", "Wrist")
                )
                u, f = el - sh, wr - el
                ok = np.isfinite(u).all(1) & np.isfinite(f).all(1)
                out[f"{s}u"].append(u[ok] / np.linalg.norm(u[ok], axis=1, keepdims=True))
                out[f"{s}f"].append(f[ok] / np.linalg.norm(f[ok], axis=1, keepdims=True))
    return {s: (np.concatenate(out[f"{s}u"]), np.concatenate(out[f"{s}f"])) for s in "LR"}


@pytest.mark.slow  # several seconds: the fuller target (make test-slow, CI)
def test_real_trials_match_the_oracle_on_frames_at_a_limit(shared_data: Path) -> None:
    dirs = _real_directions(shared_data)
    rng = np.random.default_rng(12)
    model = get_robot("pepper")
    for side in "LR":
        u, f = dirs[side]
        q = _solve(u, f, "pepper", side)
        from gesturedata.retarget.shape import at_limit

        limited = np.flatnonzero(at_limit(q, model, side))
        assert limited.size > 50, side
        sample = rng.choice(limited, size=30, replace=False)
        oracle = _oracle("pepper", side)
        ref_q = np.stack([oracle.solve(u[i], f[i]) for i in sample])
        got = oracle.errors_deg(q[sample], u[sample], f[sample])
        ref = oracle.errors_deg(ref_q, u[sample], f[sample])
        # per frame, and the 95th percentiles of each segment's error
        assert np.percentile(_combined(got) - _combined(ref), 95) <= 0.5, side
        for k in range(2):
            assert np.percentile(got[:, k], 95) <= np.percentile(ref[:, k], 95) + 0.5, (side, k)


@pytest.mark.parametrize("robot", ["pepper", "nao"])
def test_in_limit_round_trip_is_exact_including_large_shoulder_roll(robot: str) -> None:
    model = get_robot(robot)
    rng = np.random.default_rng(21)
    q = sample_in_limits(model, 3000, rng)
    joints = model.unit_joints
    # half of the poses with |ShoulderRoll| > 81° where the robot allows it
    for side in "LR":
        j = joints.index(f"{side}ShoulderRoll")
        lo, hi, _ = model.limits((f"{side}ShoulderRoll",))
        edge = hi[0] if side == "L" else lo[0]
        if abs(edge) > np.radians(81.5):
            q[::2, j] = np.sign(edge) * rng.uniform(np.radians(81.0), abs(edge), q[::2].shape[0])
    for c in model.coupled:  # keep the coupled limits satisfied
        blo, bhi = model.coupled_bounds(c.joint, q[:, joints.index(c.depends_on)])
        col = joints.index(c.joint)
        q[:, col] = np.clip(q[:, col], blo, bhi)
    pts = body_points_from_q(model, q)
    traj = retarget(
        build_seq(pts, times=np.arange(q.shape[0]) * 10.0), robot=robot, head_neutral_pitch=0.0
    )
    for side in "LR":
        cols = [joints.index(f"{side}{j}") for j in ARM]
        s, e, w = (pts[f"{side}{p}"] for p in ("Shoulder", "Elbow", "Wrist"))
        ut = (e - s) / np.linalg.norm(e - s, axis=1, keepdims=True)
        ft = (w - e) / np.linalg.norm(w - e, axis=1, keepdims=True)
        err = _oracle(robot, side).errors_deg(traj.q[:, cols], ut, ft)
        assert err.max() < 0.01, (robot, side, err.max())
        step = traj.provenance.steps[-1]
        assert step["shape_error"][side]["upper_arm_deg"]["p95"] < 0.01
        assert step["solver_counts"][side]["constrained_frames"] == 0


@pytest.mark.parametrize("hand_weight", [0.0, 0.5])
@pytest.mark.parametrize("side", ["L", "R"])
def test_normal_equations_match_finite_differences(side: str, hand_weight: float) -> None:
    """The solver's analytic ``JᵀJ`` and ``Jᵀr`` (shoulder frame, ElbowRoll range chain rule)
    against central differences of the body-frame residuals of the model's directions."""
    from gesturedata.retarget._gn import Problem
    from gesturedata.retarget.limit_aware import SOLVER_DEFAULTS

    model = get_robot("pepper")
    pb = Problem(model, side, {**SOLVER_DEFAULTS, "hand_weight": hand_weight})
    rng = np.random.default_rng(4)
    n = 200
    x = rng.uniform(pb.xlo + 0.05, pb.xhi - 0.05, (n, 4))
    ut = rng.normal(size=(n, 3))
    ft = rng.normal(size=(n, 3))
    ut /= np.linalg.norm(ut, axis=1, keepdims=True)
    ft /= np.linalg.norm(ft, axis=1, keepdims=True)

    def residual(xx: np.ndarray) -> np.ndarray:
        u, f = _armfk.directions(pb.to_q(xx), pb.g)
        du, df = np.stack(u, 1) - ut, np.stack(f, 1) - ft
        return np.concatenate([pb.wu * du, pb.wf * df, pb.wh * (pb.hu * du + pb.hf * df)], 1)

    h = 1e-6
    jac = np.stack(
        [
            (residual(x + h * np.eye(4)[k]) - residual(x - h * np.eye(4)[k])) / (2 * h)
            for k in range(4)
        ],
        axis=2,
    )  # (N, 9, 4)
    r = residual(x)
    hess, grad = pb.normal_equations(
        tuple(np.ascontiguousarray(x.T)), _armfk.as_vec(ut), _armfk.as_vec(ft)
    )
    np.testing.assert_allclose(np.stack(grad, 1), np.einsum("nik,ni->nk", jac, r), atol=1e-7)
    got = np.stack([np.stack(row, 1) for row in hess], 1)
    np.testing.assert_allclose(got, np.einsum("nik,nim->nkm", jac, jac), atol=1e-7)
    cost = pb.cost(x, _armfk.as_vec(ut), _armfk.as_vec(ft))
    np.testing.assert_allclose(cost, np.sum(r**2, axis=1), rtol=1e-12, atol=1e-15)
