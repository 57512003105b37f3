"""Key-posture imitation: pick the key postures of a joint trajectory and regenerate the motion.

Per segment of the trajectory: remove single-frame spikes (:func:`~.dissimilarity.despike`), select
candidates with eq. 1 on consecutive posture changes above a threshold, pick the optimal key
postures among them by Q-learning (eq. 2), apply the Q-learning again to the postures between
each pair of selected keys (the seed's second pass over "the rest of the unlearned postures"),
then regenerate every joint separately with a natural cubic spline through the key postures (eqs.
3–5, S'' = 0 at both ends) and apply the robot's position and velocity limits.

References
----------
De Silva P. R. S. et al. "The extraction of symbolic postures to transfer social cues into robot",
sections 3–4, eqs. 1–5 (De Silva et al.).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.interpolate import CubicSpline

from gesturedata.errors import DatasetError
from gesturedata.keypose.dissimilarity import (
    candidate_postures,
    consecutive_dissimilarity,
    despike,
    turning_dissimilarity,
)
from gesturedata.keypose.qlearning import learn_q, optimal_states, reward_matrix
from gesturedata.types import F64, I64, JointTrajectory

__all__ = ["MIN_FRAMES", "KeyPoseResult", "imitate", "key_postures", "regenerate"]


MIN_FRAMES = 4
"""Fewest frames a trajectory segment needs for key postures (three changes of posture)."""
_CHUNK = 400  # states per Q matrix; longer candidate lists are solved window by window


@dataclass(frozen=True, eq=False)
class KeyPoseResult:
    """Key postures of a trajectory and the motion regenerated from them.

    Attributes
    ----------
    keys
        (K,) sorted frame indices of the key postures in the input trajectory.
    candidates
        Number of candidate postures the threshold selected (before Q-learning).
    trajectory
        The regenerated trajectory: same frames, times, joints and segments as the input.
    keys_per_second
        K divided by the summed segment durations, 1/s.
    rmse_per_joint_rad
        Joint name -> root-mean-square difference between regenerated and input values (rad;
        hands in their 0..1 unit).
    jerk_before, jerk_after
        Mean jerk norm of the joint values (:func:`gesturedata.metrics.motion.mean_jerk`), rad/s³,
        input and regenerated, averaged over segments weighted by their frames.
    params
        threshold, epsilon, seed, min_change used.
    """

    keys: I64
    candidates: int
    trajectory: JointTrajectory
    keys_per_second: float
    rmse_per_joint_rad: dict[str, float]
    jerk_before: float
    jerk_after: float
    params: dict[str, Any]

    def summary(self) -> dict[str, Any]:
        """JSON-ready numbers (the key frames and their times included)."""
        t = self.trajectory
        return {
            "frames": t.n_frames,
            "key_postures": int(self.keys.size),
            "candidates": self.candidates,
            "key_frames": self.keys.tolist(),
            "key_times_s": t.times[self.keys].tolist(),
            "keys_per_second": self.keys_per_second,
            "rmse_per_joint_rad": self.rmse_per_joint_rad,
            "jerk_before_rad_s3": self.jerk_before,
            "jerk_after_rad_s3": self.jerk_after,
            "params": dict(self.params),
        }


def _solve(postures: F64, rng: np.random.Generator, epsilon: float, min_change: float) -> I64:
    """Q-learning over states in time order (window by window when long); chosen state indices."""
    n = postures.shape[0]
    chosen = [0]
    start = 0
    while start < n - 1:
        stop = min(start + _CHUNK, n) - 1
        q = learn_q(reward_matrix(postures[start : stop + 1], min_change=min_change))
        path = optimal_states(q, rng, epsilon=epsilon) + start
        chosen.extend(int(p) for p in path[1:])
        start = stop
    return np.asarray(chosen, dtype=np.int64)


def key_postures(
    q: npt.ArrayLike,
    *,
    threshold: float = 0.8,
    rng: np.random.Generator,
    epsilon: float = 0.0,
    min_change: float | None = None,
) -> tuple[I64, int]:
    """Key postures of one continuous (T, J) stretch of motion.

    Parameters
    ----------
    q
        (T, J) joint values (rad; hands 0..1) at a uniform rate, T >= :data:`MIN_FRAMES`.
    threshold
        Candidate threshold on eq. 1 over consecutive posture changes (see
        :mod:`gesturedata.keypose.dissimilarity`).
    rng
        Seeded generator for the ε-greedy read-out.
    epsilon
        Exploration probability of the read-out.
    min_change
        Smallest eq.-1 dissimilarity between two consecutive key postures; default: the mean
        dissimilarity of consecutive frames, so keys differ by more than a typical frame step
        (tracking noise in slow stretches is never a key).

    Returns
    -------
    keys, candidates
        Sorted frame indices (first and last frame included) and the number of candidates.
    """
    clean = despike(q)
    n = clean.shape[0]
    if min_change is None:
        min_change = float(np.mean(consecutive_dissimilarity(clean)))
    cand = candidate_postures(turning_dissimilarity(clean), threshold)
    states = np.unique(np.concatenate([[0], cand, [n - 1]]))
    first = states[_solve(clean[states], rng, epsilon, min_change)]
    keys = set(int(k) for k in first)
    # second pass: the postures between consecutive selected keys
    for a, b in itertools.pairwise(first):
        if b - a >= 3:
            inner = _solve(clean[a : b + 1], rng, epsilon, min_change) + a
            keys.update(int(k) for k in inner)
    return np.asarray(sorted(keys), dtype=np.int64), int(cand.size)


def regenerate(times: npt.ArrayLike, q: npt.ArrayLike, keys: npt.ArrayLike) -> F64:
    """Natural cubic spline through the key postures, each joint separately (eqs. 3–5).

    Parameters
    ----------
    times
        (T,) frame times, s, increasing.
    q
        (T, J) joint values; the values at ``keys`` are the spline's knots.
    keys
        (K,) frame indices, K >= 2, sorted.

    Returns
    -------
    ndarray
        (T, J) spline values at ``times`` (S'' = 0 at the first and last key; linear for K = 2).
    """
    t = np.asarray(times, dtype=np.float64)
    arr = np.asarray(q, dtype=np.float64)
    k = np.asarray(keys, dtype=np.int64)
    spline = CubicSpline(t[k], arr[k], axis=0, bc_type="natural")
    return np.asarray(spline(t), dtype=np.float64)


def _check(traj: JointTrajectory, threshold: float, epsilon: float) -> list[tuple[int, int]]:
    where = traj.provenance.file or "the trajectory"
    if not (np.isfinite(threshold) and 0.0 <= threshold < 2.0):
        raise DatasetError(
            f"key-posture threshold must be in [0, 2) (eq. 1 ranges over [0, 2]), got {threshold}",
            field="threshold",
            value=threshold,
        )
    if not (0.0 <= epsilon < 1.0):
        raise DatasetError(
            f"epsilon must be in [0, 1), got {epsilon}", field="epsilon", value=epsilon
        )
    if not np.all(np.isfinite(traj.q)):
        raise DatasetError(
            f"{where} holds NaN or infinite joint values; fill or drop those frames first",
            path=traj.provenance.file or None,
            field="q",
        )
    seg = traj.segment_ids()
    cuts = np.flatnonzero(np.diff(seg) != 0) + 1
    bounds = list(zip(np.r_[0, cuts].tolist(), np.r_[cuts, traj.n_frames].tolist(), strict=True))
    if traj.n_frames < MIN_FRAMES or max((b - a for a, b in bounds), default=0) < MIN_FRAMES:
        raise DatasetError(
            f"{where} is too short for key postures: its longest segment has "
            f"{max((b - a for a, b in bounds), default=0)} frames, at least {MIN_FRAMES} are "
            "needed; pass a longer recording",
            path=traj.provenance.file or None,
            field="frames",
            value=traj.n_frames,
        )
    return [(int(a), int(b)) for a, b in bounds]


def imitate(
    traj: JointTrajectory,
    *,
    threshold: float = 0.8,
    seed: int = 0,
    epsilon: float = 0.0,
    min_change: float | None = None,
    limits: bool = True,
) -> KeyPoseResult:
    """Key postures of a joint trajectory and the motion regenerated through them.

    Parameters
    ----------
    traj
        (T, J) joint trajectory at a uniform rate; each segment is treated separately and
        segments shorter than :data:`MIN_FRAMES` frames are kept as they are.
    threshold, epsilon, min_change
        See :func:`key_postures`.
    seed
        Seed of the read-out's ``numpy.random.Generator`` (recorded in the provenance).
    limits
        Apply the robot's position and velocity limits to the regenerated motion.

    Raises
    ------
    DatasetError
        For a trajectory too short for key postures, non-finite values or bad parameters.
    """
    from gesturedata.metrics.motion import mean_jerk
    from gesturedata.robots import get_robot

    bounds = _check(traj, threshold, epsilon)
    rng = np.random.default_rng(seed)
    out = traj.q.copy()
    keys: list[I64] = []
    n_cand = 0
    jerk_in: list[tuple[float, int]] = []
    jerk_out: list[tuple[float, int]] = []
    duration = 0.0
    fps = traj.rate_hz()
    for a, b in bounds:
        if b - a < MIN_FRAMES:
            keys.append(np.arange(a, b, dtype=np.int64))
            continue
        k, c = key_postures(
            traj.q[a:b], threshold=threshold, rng=rng, epsilon=epsilon, min_change=min_change
        )
        n_cand += c
        out[a:b] = regenerate(traj.times[a:b], despike(traj.q[a:b]), k)
        keys.append(k + a)
        duration += float(traj.times[b - 1] - traj.times[a])
    clipped = traj.clipped
    if limits:
        out, mask = get_robot(traj.robot).enforce_limits(
            out, traj.times, traj.joints, segments=traj.segments
        )
        clipped = mask
    for a, b in bounds:
        if b - a >= MIN_FRAMES:
            jerk_in.append((mean_jerk(traj.q[a:b], fps), b - a))
            jerk_out.append((mean_jerk(out[a:b], fps), b - a))
    all_keys = np.concatenate(keys)
    params = {
        "threshold": float(threshold),
        "epsilon": float(epsilon),
        "seed": int(seed),
        "min_change": None if min_change is None else float(min_change),
        "limits": bool(limits),
    }
    regenerated = replace(
        traj,
        q=out,
        clipped=clipped,
        provenance=traj.provenance.with_step("keypose", keys=int(all_keys.size), **params),
    )
    rmse = np.sqrt(np.mean((out - traj.q) ** 2, axis=0))
    return KeyPoseResult(
        keys=all_keys,
        candidates=n_cand,
        trajectory=regenerated,
        keys_per_second=float(all_keys.size / duration) if duration > 0 else float("nan"),
        rmse_per_joint_rad={j: float(v) for j, v in zip(traj.joints, rmse, strict=True)},
        jerk_before=_weighted(jerk_in),
        jerk_after=_weighted(jerk_out),
        params=params,
    )


def _weighted(values: list[tuple[float, int]]) -> float:
    if not values:
        return float("nan")
    v = np.array([x for x, _ in values])
    w = np.array([n for _, n in values], dtype=np.float64)
    return float(np.sum(v * w) / np.sum(w))
