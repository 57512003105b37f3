"""The Gaussian-mixture generator: shapes, determinism, save/load, capping, distribution."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from generator_helpers import small_units

from gesturedata.errors import ModelError
from gesturedata.generators.gmm import GMMGenerator
from gesturedata.types import UnitSet


def test_fit_and_sample_shapes(unit_set: UnitSet) -> None:
    gmm = GMMGenerator(n_components=4)
    log = gmm.fit(unit_set, np.random.default_rng(0))
    assert log["n_components"] == 4 and "n_components_requested" not in log
    assert isinstance(log["converged"], bool) and log["n_iter"] >= 1
    assert np.isfinite(log["mean_log_likelihood"])
    samples = gmm.sample(33, np.random.default_rng(1))
    assert samples.shape == (33, 4, 14) and samples.dtype == np.float32
    assert gmm.sample(0, np.random.default_rng(1)).shape == (0, 4, 14)


def test_samples_follow_the_training_distribution(unit_set: UnitSet) -> None:
    gmm = GMMGenerator(n_components=4)
    gmm.fit(unit_set, np.random.default_rng(0))
    samples = gmm.sample(4000, np.random.default_rng(2))
    real_mean = unit_set.units.mean(axis=0)
    real_std = unit_set.units.std(axis=0)
    # per value (pose, joint): sample mean within a tenth of the data's spread of the data mean
    assert np.all(np.abs(samples.mean(axis=0) - real_mean) <= 0.1 * real_std + 1e-3)
    np.testing.assert_allclose(samples.std(axis=0), real_std, rtol=0.15, atol=1e-3)


def test_same_seed_same_samples(unit_set: UnitSet) -> None:
    a, b = GMMGenerator(n_components=3), GMMGenerator(n_components=3)
    assert a.fit(unit_set, np.random.default_rng(5)) == b.fit(unit_set, np.random.default_rng(5))
    np.testing.assert_array_equal(
        a.sample(40, np.random.default_rng(9)), b.sample(40, np.random.default_rng(9))
    )
    assert not np.array_equal(
        a.sample(40, np.random.default_rng(9)), a.sample(40, np.random.default_rng(10))
    )


def test_save_load_round_trip_gives_identical_samples(tmp_path: Path, unit_set: UnitSet) -> None:
    gmm = GMMGenerator(n_components=3, covariance_type="diag")
    gmm.fit(unit_set, np.random.default_rng(0))
    gmm.save(tmp_path)
    assert (tmp_path / "gmm_generator.json").is_file() and (tmp_path / "mixture").is_dir()
    assert not list(tmp_path.rglob("*.pkl")) and not list(tmp_path.rglob("*.pickle"))
    loaded = GMMGenerator.load(tmp_path)
    assert loaded.params == gmm.params
    np.testing.assert_array_equal(
        loaded.sample(25, np.random.default_rng(4)), gmm.sample(25, np.random.default_rng(4))
    )


def test_components_are_capped_by_the_number_of_units() -> None:
    gmm = GMMGenerator(n_components=16, covariance_type="diag")
    log = gmm.fit(small_units(6), np.random.default_rng(0))
    assert log["n_components"] == 6 and log["n_components_requested"] == 16


def test_untrained_and_missing_model_errors(tmp_path: Path) -> None:
    with pytest.raises(ModelError, match="not trained"):
        GMMGenerator().sample(2, np.random.default_rng(0))
    with pytest.raises(ModelError, match="not trained"):
        GMMGenerator().save(tmp_path)
    with pytest.raises(ModelError, match=r"gmm_generator\.json is missing"):
        GMMGenerator.load(tmp_path)
