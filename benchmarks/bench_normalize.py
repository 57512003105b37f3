"""Normalise + retarget + forward kinematics of one hour at 30 Hz (issue 3's performance target).

108,000 frames of BODY_25+HANDS in metres (a camera optical frame), with missed points, short
gaps and a few long ones, go through :func:`gesturedata.normalize.normalize`,
:func:`gesturedata.retarget.retarget` (Pepper) and
:meth:`gesturedata.robots.RobotModel.forward_kinematics`. Target: under 3 s in all on a 2-core
machine. The baseline measured in the same run is one pass of ``scipy.signal.sosfiltfilt`` over
the same array (the cheapest thing the normaliser must do), so the printed ratio says how many
such passes the whole pipeline costs. Each figure is the best of ``REPEATS`` runs (the machines
are shared: the best run is the one least disturbed by other work); the CPU time of the process
and the load average are printed too, since on a busy machine the wall time is not ours alone.
"""

from __future__ import annotations

import os
import time
import warnings

import numpy as np
from scipy import signal

from gesturedata import layouts
from gesturedata.types import PeopleSequence, Provenance, Recording

FPS = 30.0
FRAMES = 108_000
TARGET_S = 3.0
REPEATS = 3
LAYOUT = "BODY_25+HANDS"


def _recording(seed: int = 0) -> Recording:
    """One hour of a waving speaker in a camera optical frame, vectorised (no per-frame loop)."""
    rng = np.random.default_rng(seed)
    t = np.arange(FRAMES) / FPS
    k = layouts.n_points(LAYOUT)
    # a rest skeleton in the body frame (X forward, Y left, Z up), arms moving on top
    rest = rng.normal(0.0, 0.05, (k, 3))
    idx = {n: layouts.index(LAYOUT, n) for n in layouts.layout_points(LAYOUT)}
    for name, p in {
        "Neck": (0, 0, 0),
        "Nose": (0.09, 0, 0.17),
        "LEar": (0, 0.07, 0.19),
        "REar": (0, -0.07, 0.19),
        "LShoulder": (0, 0.18, -0.02),
        "RShoulder": (0, -0.18, -0.02),
        "MidHip": (0, 0, -0.52),
        "LHip": (0, 0.1, -0.52),
        "RHip": (0, -0.1, -0.52),
    }.items():
        rest[idx[name]] = p
    body = np.broadcast_to(rest, (FRAMES, k, 3)).copy()
    for side, sgn in (("L", 1.0), ("R", -1.0)):
        a = 0.3 + 0.25 * np.sin(2 * np.pi * 0.8 * t + (0 if side == "L" else 1.3))
        elbow = np.stack([0.28 * np.sin(a), sgn * (0.2 + 0.0 * t), -0.02 - 0.28 * np.cos(a)], 1)
        b = 1.0 + 0.6 * np.sin(2 * np.pi * 1.1 * t)
        wrist = elbow + np.stack([0.25 * np.sin(b), sgn * 0.05 + 0 * t, -0.25 * np.cos(b)], 1)
        body[:, idx[f"{side}Elbow"]] = elbow
        body[:, idx[f"{side}Wrist"]] = wrist
        hand = [idx[f"{side}Hand.{n}"] for n in layouts.HAND_21]
        body[:, hand] = wrist[:, None] + rest[hand] * 0.5
    body += rng.normal(0.0, 0.004, body.shape)  # detector jitter
    r = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]])  # facing the camera
    cam = (body @ r.T + np.array([0.1, -0.2, 2.2])).astype(np.float32)
    conf = np.full((FRAMES, k), 0.9, np.float32)
    conf[rng.random((FRAMES, k)) < 0.02] = 0.05  # missed points (1-frame gaps)
    starts = rng.choice(FRAMES - 40, 60, replace=False)  # long gaps of the right arm
    for s in starts:
        conf[s : s + 30, idx["RWrist"]] = 0.0
    cam[conf == 0.0] = np.nan
    people = PeopleSequence(
        times=t,
        start_ns=0,
        points=cam[:, None],
        confidence=conf[:, None],
        layout=LAYOUT,
        space="metric",
        frame_id="camera_color_optical_frame",
        provenance=Provenance(file="benchmark"),
    )
    return Recording(path="benchmark", format="synthetic", people=people)


def main() -> bool:
    from gesturedata.normalize import normalize
    from gesturedata.retarget import retarget
    from gesturedata.robots import get_robot

    rec = _recording()
    people = rec.people
    if people is None:  # pragma: no cover - built above
        return False
    flat = np.nan_to_num(people.points[:, 0].reshape(FRAMES, -1).astype(np.float64))
    sos = signal.butter(4, 4.0, fs=FPS, output="sos")
    cols_t = np.ascontiguousarray(flat.T)
    base_s = np.inf
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        signal.sosfiltfilt(sos, cols_t, axis=-1)
        base_s = min(base_s, time.perf_counter() - t0)

    robot = get_robot("pepper")
    best = (np.inf, 0.0, 0.0, 0.0)
    best_cpu = (np.inf, 0.0, 0.0, 0.0)
    load = os.getloadavg()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for _ in range(REPEATS):
            t0, c0 = time.perf_counter(), time.process_time()
            seq = normalize(rec)
            t1, c1 = time.perf_counter(), time.process_time()
            timings: dict[str, float] = {}
            traj = retarget(seq, robot="pepper", timings=timings)
            t2, c2 = time.perf_counter(), time.process_time()
            fk = robot.forward_kinematics(traj.q, traj.joints)
            t3, c3 = time.perf_counter(), time.process_time()
            if t3 - t0 < best[0]:
                best = (t3 - t0, t1 - t0, t2 - t1, t3 - t2)
            if c3 - c0 < best_cpu[0]:
                best_cpu = (c3 - c0, c1 - c0, c2 - c1, c3 - c2)
    total, t_norm, t_ret, t_fk = best
    # same-run baseline of the retarget stage: the closed-form solver (each joint clipped alone)
    step = traj.provenance.steps[-1]
    constrained = {k: v["constrained_frames"] for k, v in step["solver_counts"].items()}
    t_cons = ", ".join(f"{side} {s:.3f} s" for side, s in timings.items())
    t_cf = np.inf
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for _ in range(REPEATS):
            t0 = time.perf_counter()
            retarget(seq, robot="pepper", solver="closed_form")
            t_cf = min(t_cf, time.perf_counter() - t0)
    # speaker tracking is not in the single-person path above: time it on two slots, a second
    # person (a shifted copy) present in every other minute
    from dataclasses import replace

    from gesturedata.normalize import track_people

    second = people.points[:, 0] + np.array([0.9, 0.0, 0.4], dtype=np.float32)
    second[(np.arange(FRAMES) // int(60 * FPS)) % 2 == 0] = np.nan
    two = replace(
        people,
        points=np.stack([people.points[:, 0], second], axis=1),
        confidence=np.repeat(people.confidence, 2, axis=1),
    )
    t0 = time.perf_counter()
    n_tracks = int(track_people(two).max()) + 1
    t_track = time.perf_counter() - t0
    ok = total < TARGET_S and np.isfinite(traj.q).all() and np.isfinite(fk["LHand"]).all()
    print(
        f"   normalise {t_norm:.2f} s, retarget {t_ret:.2f} s, FK {t_fk:.2f} s: "
        f"{total:.2f} s for {FRAMES} frames ({FRAMES / total:,.0f} frames/s; target < {TARGET_S} s)"
    )
    print(
        f"   CPU time (process_time, best run): normalise {best_cpu[1]:.2f} s, retarget "
        f"{best_cpu[2]:.2f} s, FK {best_cpu[3]:.2f} s: {best_cpu[0]:.2f} s; load average "
        f"{load[0]:.2f} before, {os.getloadavg()[0]:.2f} after (2 cores: above ~1 the wall "
        "times include waiting for the CPU)"
    )
    print(
        f"   {seq.n_frames} output frames at 15 Hz, {int(seq.segment_ids()[-1]) + 1} segments; "
        f"one sosfiltfilt pass {base_s:.2f} s, pipeline = {total / base_s:.1f}x that"
    )
    print(f"   tracking two person slots over the hour: {t_track:.2f} s ({n_tracks} tracks)")
    print(
        f"   retarget with the limit-aware solver {t_ret:.2f} s vs closed form {t_cf:.2f} s "
        f"(ratio {t_ret / t_cf:.2f}); constrained frames {constrained}, in them {t_cons} "
        "(per arm; the arms run on two threads)"
    )
    return bool(ok)


if __name__ == "__main__":
    raise SystemExit(0 if main() else 1)
