"""Retarget + forward kinematics of one hour at 30 Hz (108,000 frames of BODY_25+HANDS).

Target (issue 3): normalise + retarget + FK under 3 s on the 2-core machine; this benchmark covers
retarget + FK and fails above 1.5 s (the normalise share is measured by ``bench_normalize``). As
a same-run baseline it also times one float64 copy of the keypoint array and prints the ratio.
"""

from __future__ import annotations

import os
import time

import numpy as np

from gesturedata import layouts
from gesturedata.retarget import retarget
from gesturedata.robots import get_robot
from gesturedata.types import KeypointSequence, Provenance

RATE_HZ = 30.0
N_FRAMES = 108_000
TARGET_S = 1.5
LAYOUT = "BODY_25+HANDS"


def _synthetic(seed: int = 0) -> KeypointSequence:
    """Smooth random arm/head motion posed on Pepper, turned into body-frame keypoints + hands."""
    rng = np.random.default_rng(seed)
    model = get_robot("pepper")
    lo, hi, _ = model.limits()
    t = np.arange(N_FRAMES) / RATE_HZ
    phase = rng.uniform(0, 2 * np.pi, 14)
    freq = rng.uniform(0.1, 0.7, 14)
    q = (lo + hi) / 2 + (hi - lo) / 2 * 0.6 * np.sin(2 * np.pi * freq * t[:, None] + phase)
    q, _ = model.clip(q)
    fk = model.forward_kinematics(q)
    neck = 0.5 * (fk["LShoulder"] + fk["RShoulder"])
    pts = np.full((N_FRAMES, layouts.n_points(LAYOUT), 3), np.nan, dtype=np.float32)

    def put(name: str, p: np.ndarray) -> None:
        pts[:, layouts.index(LAYOUT, name)] = p

    for side in "LR":
        for name in ("Shoulder", "Elbow", "Wrist"):
            put(f"{side}{name}", fk[f"{side}{name}"] - neck)
        wrist = fk[f"{side}Wrist"] - neck
        put(f"{side}Hand.Wrist", wrist)
        # an open hand, fingers up, opening and closing slowly
        opening = (0.75 + 0.25 * np.sin(2 * np.pi * 0.3 * t))[:, None]
        for k, finger in enumerate(("Thumb", "Index", "Middle", "Ring", "Pinky")):
            up = 0.05 if finger == "Thumb" else 0.08 + 0.01 * (finger == "Middle")
            put(f"{side}Hand.{finger}Tip", wrist + opening * [0.02, 0.04 - 0.02 * k, up])
    put("Neck", np.zeros((N_FRAMES, 3)))
    put("MidHip", np.tile([0.0, 0.0, -0.45], (N_FRAMES, 1)))
    yaw = 0.3 * np.sin(2 * np.pi * 0.2 * t)
    put("Nose", np.stack([0.1 * np.cos(yaw), 0.1 * np.sin(yaw), np.full(N_FRAMES, 0.18)], 1))
    put("LEar", np.stack([-0.07 * np.sin(yaw), 0.07 * np.cos(yaw), np.full(N_FRAMES, 0.2)], 1))
    put("REar", np.stack([0.07 * np.sin(yaw), -0.07 * np.cos(yaw), np.full(N_FRAMES, 0.2)], 1))
    # 1 mm keypoint noise: what is left after normalise's low-pass filter
    pts += rng.normal(0, 0.001, pts.shape).astype(np.float32)
    return KeypointSequence(
        times=t,
        start_ns=0,
        points=pts,
        confidence=np.ones(pts.shape[:2], dtype=np.float32),
        layout=LAYOUT,
        space="metric",
        frame_id="body",
        provenance=Provenance(file="synthetic", steps=({"step": "synthetic", "seed": seed},)),
    )


def main() -> bool:
    seq = _synthetic()
    model = get_robot("pepper")
    t0 = time.perf_counter()
    _ = np.array(seq.points, dtype=np.float64)
    baseline = time.perf_counter() - t0
    best_rt, best_fk = np.inf, np.inf
    for _ in range(3):  # best of three: the machine is shared
        t0 = time.perf_counter()
        timings: dict[str, float] = {}
        traj = retarget(seq, timings=timings)
        t1 = time.perf_counter()
        fk = model.forward_kinematics(traj.q, traj.joints)
        t2 = time.perf_counter()
        best_rt, best_fk = min(best_rt, t1 - t0), min(best_fk, t2 - t1)
    total = best_rt + best_fk
    best_cf = np.inf  # same-run baseline: the closed-form solver (each joint clipped alone)
    for _ in range(3):
        t0 = time.perf_counter()
        retarget(seq, solver="closed_form")
        best_cf = min(best_cf, time.perf_counter() - t0)
    counts = traj.provenance.steps[-1]["solver_counts"]
    if not (np.isfinite(traj.q).all() and np.isfinite(fk["LHand"]).all()):
        print("   non-finite joint values or FK positions")
        return False
    clipped = sum(traj.provenance.steps[-1]["clipped_frames"].values())
    print(f"   frames: {N_FRAMES:,} ({N_FRAMES / RATE_HZ / 3600:.1f} h at {RATE_HZ:g} Hz)")
    print(f"   retarget: {best_rt:.3f} s ({N_FRAMES / best_rt:,.0f} frames/s)")
    print(f"   forward kinematics: {best_fk:.3f} s ({N_FRAMES / best_fk:,.0f} frames/s)")
    print(
        f"   retarget + FK: {total:.3f} s ({N_FRAMES / total:,.0f} frames/s); target < {TARGET_S} s"
    )
    print(
        f"   baseline (float64 copy of the keypoints): {baseline:.4f} s; "
        f"ratio {total / baseline:.0f}×"
    )
    print(
        f"   retarget limit-aware {best_rt:.3f} s vs closed form {best_cf:.3f} s "
        f"(ratio {best_rt / best_cf:.2f}); constrained frames "
        f"{ {k: v['constrained_frames'] for k, v in counts.items()} }, "
        f"in them {', '.join(f'{k} {v:.3f} s' for k, v in timings.items())} (per arm)"
    )
    print(f"   clipped joint-frames: {clipped}; load average {os.getloadavg()[0]:.1f}")
    return total < TARGET_S


if __name__ == "__main__":
    raise SystemExit(0 if main() else 1)
