"""The limit-aware arm solver where limits bind often: real MediaPipe arm directions, one hour.

The real FLESH trials of ``../shared/data`` (skipped when absent) hit Pepper's limits in most
frames, unlike the synthetic in-limit motion of ``bench_retarget``/``bench_normalize``. Their
left-arm directions, tiled to 108,000 frames with 0.1° of noise, go through
:func:`gesturedata.retarget.limit_aware.solve_arm`; the same-run baseline is the closed-form
inverse :func:`gesturedata.retarget.arms.arm_angles` plus clipping on the same frames. Prints the
constrained fraction, the seconds spent in the constrained frames and the ratio. No target: the
issue's 3 s target is for the pipeline benchmark (``bench_normalize``); this one says what the
solver costs when most frames are constrained.
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path

import numpy as np

FRAMES = 108_000
SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data"


def _directions() -> tuple[np.ndarray, np.ndarray] | None:
    from gesturedata import layouts
    from gesturedata.ingest import read
    from gesturedata.normalize import normalize

    files = sorted((SHARED / "keypoints" / "mediapipe_flesh").glob("*_body_world.csv"))
    if not files:
        return None
    us, fs = [], []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for path in files:
            seq = normalize(read(path))
            p = seq.points.astype(np.float64)
            s, e, w = (
                p[:, layouts.index(seq.layout, n)] for n in ("LShoulder", "LElbow", "LWrist")
            )
            ok = np.isfinite(e - s).all(1) & np.isfinite(w - e).all(1)
            us.append((e - s)[ok])
            fs.append((w - e)[ok])
    rng = np.random.default_rng(0)
    reps = -(-FRAMES // sum(len(u) for u in us))
    u = np.tile(np.concatenate(us), (reps, 1))[:FRAMES] + rng.normal(0, 0.0017, (FRAMES, 3))
    f = np.tile(np.concatenate(fs), (reps, 1))[:FRAMES] + rng.normal(0, 0.0017, (FRAMES, 3))
    return (
        u / np.linalg.norm(u, axis=1, keepdims=True),
        f / np.linalg.norm(f, axis=1, keepdims=True),
    )


def main() -> bool:
    from gesturedata.retarget.arms import arm_angles
    from gesturedata.retarget.limit_aware import solve_arm
    from gesturedata.robots import get_robot

    dirs = _directions()
    if dirs is None:
        print(f"   skipped: {SHARED} has no MediaPipe world trials")
        return True
    u, f = dirs
    model = get_robot("pepper")
    names = ("LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll")
    zero = np.zeros((FRAMES, 3))
    t0 = time.perf_counter()
    clipped, _ = model.clip(arm_angles(zero, u, u + f, side="L", robot=model), names)
    t_cf = time.perf_counter() - t0
    t0 = time.perf_counter()
    q, info = solve_arm(u, f, model, "L", clipped)
    t_la = time.perf_counter() - t0
    print(
        f"   {FRAMES:,} frames of one arm, {info.constrained.mean():.0%} constrained; "
        f"limit-aware {t_la:.2f} s ({info.constrained_s:.2f} s in the constrained frames, "
        f"{info.not_converged} not converged, {info.fallback} fallbacks) vs closed form + clip "
        f"{t_cf:.2f} s: ratio {t_la / t_cf:.1f}x"
    )
    return bool(np.isfinite(q).all())
