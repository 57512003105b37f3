"""The seed-000 GAN: training, shapes, determinism, limits after playback, safe save/load."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from generator_helpers import RATE_HZ, small_units

from gesturedata.errors import ModelError
from gesturedata.generators.gan import GANGenerator
from gesturedata.generators.playback import units_to_trajectory
from gesturedata.robots import get_robot
from gesturedata.types import UnitSet

torch = pytest.importorskip(
    "torch", reason="the gan extra (torch) is not installed: pip install -e '.[gan]'"
)

FAST = {"epochs": 3, "batch_size": 32, "width": 32}


def test_trains_and_samples_units_of_the_training_shape(unit_set: UnitSet) -> None:
    gan = GANGenerator(**FAST)
    seen: list[tuple[int, int]] = []
    log = gan.fit(unit_set, np.random.default_rng(0), progress=lambda d, t: seen.append((d, t)))
    assert seen == [(1, 3), (2, 3), (3, 3)]
    assert set(log["curves"]) == {"d_loss", "g_loss", "d_real", "d_fake"}
    assert all(len(v) == 3 and np.all(np.isfinite(v)) for v in log["curves"].values())
    assert log["steps"] == 3 * (unit_set.n_units // 32)
    samples = gan.sample(50, np.random.default_rng(1))
    assert samples.shape == (50, 4, 14) and samples.dtype == np.float32
    # G ends in tanh: every value lies inside the per-joint range the training data covered
    lo = unit_set.units.min(axis=(0, 1)) - 1e-5
    hi = unit_set.units.max(axis=(0, 1)) + 1e-5
    assert np.all((samples >= lo) & (samples <= hi))
    assert samples.std(axis=0).mean() > 0  # not a constant output


def test_playback_of_samples_stays_within_joint_limits(unit_set: UnitSet) -> None:
    gan = GANGenerator(**FAST)
    gan.fit(unit_set, np.random.default_rng(0))
    samples = gan.sample(100, np.random.default_rng(2))
    traj = units_to_trajectory(samples, rate_hz=RATE_HZ, joints=unit_set.joints, robot="pepper")
    lower, upper, vmax = get_robot("pepper").limits(unit_set.joints)
    assert traj.q.shape == (400, 14)
    assert np.all(traj.q >= lower - 1e-9) and np.all(traj.q <= upper + 1e-9)
    speed = np.abs(np.diff(traj.q, axis=0)) * RATE_HZ
    assert np.all(speed <= vmax + 1e-6)


def test_same_seed_same_model_other_seed_other_model() -> None:
    units = small_units(96)
    a, b, c = GANGenerator(**FAST), GANGenerator(**FAST), GANGenerator(**FAST)
    log_a = a.fit(units, np.random.default_rng(7))
    log_b = b.fit(units, np.random.default_rng(7))
    c.fit(units, np.random.default_rng(8))
    assert log_a["curves"] == log_b["curves"]
    sa = a.sample(20, np.random.default_rng(3))
    np.testing.assert_array_equal(sa, b.sample(20, np.random.default_rng(3)))
    assert not np.array_equal(sa, c.sample(20, np.random.default_rng(3)))
    assert not np.array_equal(sa, a.sample(20, np.random.default_rng(4)))


def test_global_torch_random_state_is_left_alone() -> None:
    torch.manual_seed(123)
    expected = torch.rand(3)
    torch.manual_seed(123)
    GANGenerator(**FAST).fit(small_units(64), np.random.default_rng(0))
    assert torch.equal(torch.rand(3), expected)


def test_save_load_round_trip_gives_identical_samples(tmp_path: Path) -> None:
    gan = GANGenerator(**FAST)
    gan.fit(small_units(64), np.random.default_rng(0))
    gan.save(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["gan.json", "weights.pt"]
    loaded = GANGenerator.load(tmp_path)
    assert loaded.params == gan.params
    np.testing.assert_array_equal(
        loaded.sample(30, np.random.default_rng(5)), gan.sample(30, np.random.default_rng(5))
    )


class _NotATensor:
    """Pickled into a weights file to check that loading refuses arbitrary objects."""


def test_load_refuses_weights_that_are_not_only_tensors(tmp_path: Path) -> None:
    gan = GANGenerator(**FAST)
    gan.fit(small_units(64), np.random.default_rng(0))
    gan.save(tmp_path)
    torch.save({"generator": _NotATensor()}, tmp_path / "weights.pt")
    with pytest.raises(ModelError, match="weights_only"):
        GANGenerator.load(tmp_path)


def test_load_reports_missing_and_truncated_files(tmp_path: Path) -> None:
    with pytest.raises(ModelError, match=r"gan\.json is missing"):
        GANGenerator.load(tmp_path)
    gan = GANGenerator(**FAST)
    gan.fit(small_units(64), np.random.default_rng(0))
    gan.save(tmp_path)
    data = (tmp_path / "weights.pt").read_bytes()
    (tmp_path / "weights.pt").write_bytes(data[: len(data) // 2])
    with pytest.raises(ModelError, match=r"weights\.pt"):
        GANGenerator.load(tmp_path)


def test_constant_joint_is_reproduced_not_spread() -> None:
    units = small_units(64)
    arr = units.units.copy()
    arr[:, :, 0] = 0.25  # HeadYaw never moves in this data
    still = UnitSet(arr, units.joints, units.robot, units.rate_hz, units.index)
    gan = GANGenerator(**FAST)
    gan.fit(still, np.random.default_rng(0))
    np.testing.assert_allclose(gan.sample(10, np.random.default_rng(0))[:, :, 0], 0.25)


def test_bad_input_is_a_model_error() -> None:
    with pytest.raises(ModelError, match="epochs must be at least 1"):
        GANGenerator(epochs=0)
    with pytest.raises(ModelError, match="not trained"):
        GANGenerator().sample(3, np.random.default_rng(0))
    units = small_units(8)
    arr = units.units.copy()
    arr[2, 1, 3] = np.nan
    with pytest.raises(ModelError, match="1 of 8 training units hold NaN"):
        GANGenerator(**FAST).fit(
            UnitSet(arr, units.joints, units.robot, units.rate_hz, units.index),
            np.random.default_rng(0),
        )
