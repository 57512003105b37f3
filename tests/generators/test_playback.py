"""Playback of units: one after another at the dataset rate, within position and speed limits."""

from __future__ import annotations

import numpy as np
import pytest

from gesturedata.errors import ModelError
from gesturedata.generators.playback import units_to_trajectory
from gesturedata.robots import UNIT_JOINTS, get_robot
from gesturedata.types import Provenance

RATE = 12.5


def test_units_in_limits_play_back_unchanged_in_order() -> None:
    robot = get_robot("pepper")
    neutral = np.array([robot.neutral[j] for j in UNIT_JOINTS])
    # tiny steps, far from every limit and slow: playback only concatenates
    steps = 0.001 * np.arange(12)[:, None] * np.ones(14)
    units = (neutral + steps).reshape(3, 4, 14)
    traj = units_to_trajectory(units, rate_hz=RATE, joints=UNIT_JOINTS, robot="pepper")
    np.testing.assert_allclose(traj.q, units.reshape(12, 14))
    np.testing.assert_allclose(traj.times, np.arange(12) / RATE)
    assert traj.clipped is not None and not traj.clipped.any()
    assert traj.robot == "pepper" and traj.joints == UNIT_JOINTS
    assert traj.provenance.steps[-1]["step"] == "playback"


def test_out_of_range_units_are_clipped_and_speed_limited() -> None:
    lower, upper, vmax = get_robot("pepper").limits(UNIT_JOINTS)
    rng = np.random.default_rng(0)
    # values far outside the limits, jumping between extremes every frame
    units = rng.uniform(-4.0, 4.0, size=(50, 4, 14))
    prov = Provenance(file="model", sha256="abc")
    traj = units_to_trajectory(
        units, rate_hz=RATE, joints=UNIT_JOINTS, robot="pepper", provenance=prov
    )
    assert traj.q.shape == (200, 14)
    assert np.all(traj.q >= lower - 1e-9) and np.all(traj.q <= upper + 1e-9)
    assert np.all(np.abs(np.diff(traj.q, axis=0)) * RATE <= vmax + 1e-6)
    assert traj.clipped is not None and traj.clipped.mean() > 0.5
    assert traj.provenance.file == "model"
    assert traj.provenance.steps[-1]["clipped_values"] == int(traj.clipped.sum())


def test_bad_units_are_model_errors() -> None:
    with pytest.raises(ModelError, match=r"shape \(N, L, 14\)"):
        units_to_trajectory(np.zeros((2, 4, 3)), rate_hz=RATE, joints=UNIT_JOINTS, robot="pepper")
    bad = np.zeros((3, 4, 14))
    bad[1, 2, 5] = np.inf
    with pytest.raises(ModelError, match="1 of 3 generated units hold NaN or infinite"):
        units_to_trajectory(bad, rate_hz=RATE, joints=UNIT_JOINTS, robot="pepper")
    with pytest.raises(ModelError, match="positive number of frames per second"):
        units_to_trajectory(np.zeros((1, 4, 14)), rate_hz=0.0, joints=UNIT_JOINTS, robot="pepper")
