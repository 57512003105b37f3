"""Key-posture imitation (De Silva et al.): known keys found, spikes ignored, generator and CLI."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gesturedata.errors import DatasetError
from gesturedata.keypose import (
    imitate,
    learn_q,
    optimal_states,
    posture_dissimilarity,
    reward_matrix,
)
from gesturedata.metrics.motion import mean_jerk
from gesturedata.robots import get_robot
from gesturedata.types import JointTrajectory

FPS = 15.0
ROBOT = get_robot("pepper")
JOINTS = ROBOT.unit_joints


def _keyed_motion(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random key postures (each turning the motion by > 100°) joined by ease-in/out cubics."""
    rng = np.random.default_rng(seed)
    lo, hi, _ = ROBOT.limits(JOINTS)
    neutral = np.array([ROBOT.neutral[j] for j in JOINTS])
    keys = [neutral]
    while len(keys) < 8:
        cand = np.clip(neutral + rng.normal(0, 0.4, len(JOINTS)), lo + 0.05, hi - 0.05)
        if len(keys) >= 2 and np.corrcoef(keys[-1] - keys[-2], cand - keys[-1])[0, 1] > -0.2:
            continue
        keys.append(cand)
    frames = np.cumsum([0, *rng.integers(10, 20, len(keys) - 1)])
    q = np.zeros((frames[-1] + 1, len(JOINTS)))
    for a, b, ka, kb in zip(frames[:-1], frames[1:], keys[:-1], keys[1:], strict=True):
        s = (np.arange(a, b + 1) - a) / (b - a)
        q[a : b + 1] = ka + (3 * s**2 - 2 * s**3)[:, None] * (kb - ka)
    return np.arange(q.shape[0]) / FPS, q, frames


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "gesturedata", *args], capture_output=True, text=True, timeout=60
    )


def _traj(t: np.ndarray, q: np.ndarray) -> JointTrajectory:
    return JointTrajectory(times=t, q=q, joints=JOINTS, robot="pepper")


def test_eq1_is_one_minus_pearson_correlation() -> None:
    rng = np.random.default_rng(1)
    a, b = rng.normal(size=14), rng.normal(size=14)
    assert posture_dissimilarity(a, b) == pytest.approx(1 - np.corrcoef(a, b)[0, 1], abs=1e-12)
    assert posture_dissimilarity(a, a) == pytest.approx(0.0, abs=1e-12)
    assert posture_dissimilarity(a, -a) == pytest.approx(2.0, abs=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_true_key_postures_found_within_one_frame(seed: int) -> None:
    t, q, frames = _keyed_motion(seed)
    res = imitate(_traj(t, q), limits=False)
    assert res.keys.size == frames.size
    assert np.max(np.abs(res.keys - frames)) <= 1


def test_spikes_not_selected_and_jerk_drops() -> None:
    t, clean, frames = _keyed_motion(3)
    rng = np.random.default_rng(5)
    noisy = clean + rng.normal(0, 0.01, clean.shape)
    spikes = np.array([18, 33, 47, 66])
    noisy[spikes, rng.integers(0, len(JOINTS), spikes.size)] += 0.8
    res = imitate(_traj(t, noisy), limits=False)
    assert not set(res.keys.tolist()) & set(spikes.tolist())
    assert all(np.min(np.abs(res.keys - f)) <= 1 for f in frames)
    jerk_in, jerk_out = mean_jerk(noisy, FPS), mean_jerk(res.trajectory.q, FPS)
    assert res.jerk_before == pytest.approx(jerk_in)
    assert jerk_out < jerk_in / 10
    err = np.sqrt(np.mean((res.trajectory.q - clean) ** 2))
    assert err < 0.4 * clean.std(axis=0).mean()


def test_q_learning_keeps_reversals_and_skips_points_on_the_way() -> None:
    base = np.linspace(-1, 1, 14)
    bend = np.sin(np.arange(14.0))
    # 0 -> 1 -> 2 go one way, 3 comes back: 2 is a reversal, 1 lies on the way
    postures = np.stack([base, base + 0.5 * bend, base + bend, base + 0.1 * bend])
    q = learn_q(reward_matrix(postures))
    path = optimal_states(q, np.random.default_rng(0))
    assert path.tolist() == [0, 2, 3]
    assert np.isneginf(q[2, 1]) and np.isneginf(q[1, 1])  # forward only, never the same state


def test_too_short_and_bad_threshold() -> None:
    t, q, _ = _keyed_motion(0)
    with pytest.raises(DatasetError, match="too short for key postures"):
        imitate(_traj(t[:3], q[:3]))
    with pytest.raises(DatasetError, match="threshold"):
        imitate(_traj(t, q), threshold=2.5)


def _dataset(tmp_path: Path) -> Path:
    from gesturedata.dataset.folder import DatasetRecording, write_dataset

    recs = []
    for k in range(2):
        t, q, _ = _keyed_motion(10 + k)
        q = q + np.random.default_rng(k).normal(0, 0.005, q.shape)
        q, _ = ROBOT.clip(q, JOINTS)
        recs.append(DatasetRecording(name=f"rec{k}", speaker=f"s{k}", trajectory=_traj(t, q)))
    return write_dataset(tmp_path / "ds", recs, unit_length=4, stride=4)


def test_generator_through_train_and_generate(tmp_path: Path) -> None:
    from gesturedata.dataset.folder import read_dataset
    from gesturedata.generators.train import generate, train

    ds = _dataset(tmp_path)
    model = train(ds, "keypose", tmp_path / "model", seed=3)
    log = json.loads((model / "model.json").read_text())["training"]
    assert log["stretches"] == 2 and log["jerk_after_rad_s3"] < log["jerk_before_rad_s3"]
    out = generate(model, seconds=4.0, out=tmp_path / "gen", seed=1)
    units = read_dataset(out).units
    assert units.units.shape == (15, 4, 14)
    lo, hi, _ = ROBOT.limits(JOINTS)
    assert np.all(units.units >= lo - 1e-6) and np.all(units.units <= hi + 1e-6)
    again = generate(model, seconds=4.0, out=tmp_path / "gen2", seed=1)
    np.testing.assert_array_equal(read_dataset(again).units.units, units.units)


@pytest.mark.slow  # several seconds: the fuller target (make test-slow, CI)
def test_cli_on_dataset_and_trajectory(tmp_path: Path) -> None:
    from gesturedata.dataset.trajectory_io import read_trajectory, write_trajectory

    ds = _dataset(tmp_path)
    res = _cli("keypose", str(ds), "-o", str(tmp_path / "kp"), "--json")
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    assert set(doc["recordings"]) == {"rec0", "rec1"}
    t, q, frames = _keyed_motion(0)
    write_trajectory(_traj(t, q), tmp_path / "t.parquet")
    res = _cli("keypose", str(tmp_path / "t.parquet"), "-o", str(tmp_path / "o.parquet"), "--json")
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc["key_postures"] == frames.size and len(doc["rmse_per_joint_rad"]) == 14
    assert read_trajectory(tmp_path / "o.parquet").n_frames == q.shape[0]
    short = tmp_path / "short.parquet"
    write_trajectory(_traj(t[:3], q[:3]), short)
    res = _cli("keypose", str(short), "-o", str(tmp_path / "x.parquet"))
    assert res.returncode == 1 and "too short" in res.stderr and "Traceback" not in res.stderr
