"""Small trajectories and keypoint sequences built in memory for the dataset tests."""

from __future__ import annotations

from typing import Any

import numpy as np

from gesturedata.types import JointTrajectory, KeypointSequence, Provenance

JOINTS = (
    "HeadYaw", "HeadPitch",
    "LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll", "LWristYaw", "LHand",
    "RShoulderPitch", "RShoulderRoll", "RElbowYaw", "RElbowRoll", "RWristYaw", "RHand",
)  # fmt: skip


def sine_waves(
    seg_lengths: list[int], *, rate_hz: float, seed: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times (T,) of segments of the given frame counts at ``rate_hz``, a 1 s gap between
    consecutive ones; (T, 14) 0.7 Hz unit sine waves of random phases (``seed``); segment ids."""
    rng = np.random.default_rng(seed)
    times, segs = [], []
    t0 = 0.0
    for s, n in enumerate(seg_lengths):
        times.append(t0 + np.arange(n) / rate_hz)
        segs.append(np.full(n, s, dtype=np.int32))
        t0 = times[-1][-1] + 1.0 if n else t0
    t = np.concatenate(times)
    phase = rng.uniform(0, 2 * np.pi, len(JOINTS))
    return t, np.sin(2 * np.pi * 0.7 * t[:, None] + phase[None, :]), np.concatenate(segs)


def pepper_trajectory(
    t: np.ndarray, q: np.ndarray, segments: np.ndarray, *, file: str = "", **fields: Any
) -> JointTrajectory:
    """A retargeted (``closed_form``) Pepper trajectory of :data:`JOINTS`."""
    return JointTrajectory(
        times=t,
        q=q,
        joints=JOINTS,
        robot="pepper",
        start_ns=1_700_000_000_000_000_000,
        segments=segments,
        provenance=Provenance(file=file).with_step("retarget", method="closed_form"),
        **fields,
    )


def make_trajectory(
    seg_lengths: list[int],
    *,
    rate_hz: float = 15.0,
    seed: int = 0,
    file: str = "",
    clip_every: int = 0,
) -> JointTrajectory:
    """A smooth random 14-joint trajectory made of segments of the given frame counts; a 1 s gap
    separates consecutive segments."""
    t, waves, segments = sine_waves(seg_lengths, rate_hz=rate_hz, seed=seed)
    q = 0.5 * waves
    clipped = None
    if clip_every:
        clipped = np.zeros(q.shape, dtype=bool)
        clipped[::clip_every, 3] = True
    return pepper_trajectory(t, q, segments, file=file, clipped=clipped)


def make_keypoints(
    traj: JointTrajectory, *, layout: str = "BODY_25", seed: int = 1
) -> KeypointSequence:
    """Body-frame 3-D keypoints on the trajectory's frames, some points missing."""
    from gesturedata.layouts import n_points

    rng = np.random.default_rng(seed)
    k = n_points(layout)
    pts = rng.normal(0, 0.3, (traj.n_frames, k, 3)).astype(np.float32)
    conf = rng.uniform(0.2, 1.0, (traj.n_frames, k)).astype(np.float32)
    pts[::7, 4] = np.nan
    conf[::7, 4] = 0.0
    return KeypointSequence(
        times=traj.times.copy(),
        start_ns=traj.start_ns,
        points=pts,
        confidence=conf,
        layout=layout,
        space="metric",
        frame_id="body",
        segments=traj.segment_ids().copy(),
    )
