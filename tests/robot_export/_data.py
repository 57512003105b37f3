"""Trajectories whose values lie inside Pepper's limits (Aldebaran documentation, in radians;
hands 0.02 … 0.98), so that an export must write them unchanged."""

from __future__ import annotations

import numpy as np

from gesturedata.types import JointTrajectory
from tests.dataset._factories import JOINTS, pepper_trajectory, sine_waves

__all__ = ["AMPLITUDE", "CENTRE", "JOINTS", "in_limits_trajectory"]

# a pose in the middle of every joint's range (Pepper; the head and elbows far from the coupled
# limits), and an amplitude that keeps every value and every speed (< 1 rad/s) inside
CENTRE = np.array([0.0, -0.1, 1.0, 0.5, -1.0, -0.8, 0.0, 0.5, 1.0, -0.5, 1.0, 0.8, 0.0, 0.5])
AMPLITUDE = 0.2


def in_limits_trajectory(
    seg_lengths: list[int], *, seed: int, rate_hz: float = 15.0
) -> JointTrajectory:
    """Segments of the given frame counts at ``rate_hz``, 1 s apart; smooth values inside the
    limits (speeds at most 2π · 0.7 Hz · 0.2 rad ≈ 0.9 rad/s)."""
    t, waves, segments = sine_waves(seg_lengths, rate_hz=rate_hz, seed=seed)
    q = CENTRE + AMPLITUDE * waves
    return pepper_trajectory(t, q, segments, sample_rate_hz=rate_hz)
