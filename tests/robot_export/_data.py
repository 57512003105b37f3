"""Trajectories whose values lie inside Pepper's limits (Aldebaran documentation, in radians;
hands 0.02 … 0.98), so that an export must write them unchanged."""

from __future__ import annotations

import numpy as np

from gesturedata.types import JointTrajectory, Provenance

JOINTS = (
    "HeadYaw", "HeadPitch",
    "LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll", "LWristYaw", "LHand",
    "RShoulderPitch", "RShoulderRoll", "RElbowYaw", "RElbowRoll", "RWristYaw", "RHand",
)  # fmt: skip

# a pose in the middle of every joint's range (Pepper; the head and elbows far from the coupled
# limits), and an amplitude that keeps every value and every speed (< 1 rad/s) inside
CENTRE = np.array([0.0, -0.1, 1.0, 0.5, -1.0, -0.8, 0.0, 0.5, 1.0, -0.5, 1.0, 0.8, 0.0, 0.5])
AMPLITUDE = 0.2


def in_limits_trajectory(
    seg_lengths: list[int], *, seed: int, rate_hz: float = 15.0
) -> JointTrajectory:
    """Segments of the given frame counts at ``rate_hz``, 1 s apart; smooth values inside the
    limits (speeds at most 2π · 0.7 Hz · 0.2 rad ≈ 0.9 rad/s)."""
    rng = np.random.default_rng(seed)
    times, segs = [], []
    t0 = 0.0
    for s, n in enumerate(seg_lengths):
        times.append(t0 + np.arange(n) / rate_hz)
        segs.append(np.full(n, s, dtype=np.int32))
        t0 = times[-1][-1] + 1.0
    t = np.concatenate(times)
    phase = rng.uniform(0, 2 * np.pi, len(JOINTS))
    q = CENTRE + AMPLITUDE * np.sin(2 * np.pi * 0.7 * t[:, None] + phase[None, :])
    return JointTrajectory(
        times=t,
        q=q,
        joints=JOINTS,
        robot="pepper",
        start_ns=1_700_000_000_000_000_000,
        segments=np.concatenate(segs),
        provenance=Provenance(file="").with_step("retarget", method="closed_form"),
        sample_rate_hz=rate_hz,
    )
