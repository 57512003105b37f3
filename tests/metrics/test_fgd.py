"""Fréchet distance and FGD: scipy oracle, invariances, the sum-to-zero projection, ordering."""

from __future__ import annotations

import itertools
import json
import warnings
from typing import Any

import numpy as np
import pytest
import scipy.linalg

from gesturedata.errors import MetricsError
from gesturedata.metrics import GaussianMixture, GMMPosteriorSpace, RawSpace, frechet_distance
from gesturedata.metrics.gesture_distance import (
    FGDResult,
    FittedSpace,
    fgd,
    frechet_distance_from_stats,
    frechet_terms,
    sum_to_zero_basis,
)


def _spd(rng: np.random.Generator, d: int) -> np.ndarray:
    a = rng.normal(size=(d, d))
    return a @ a.T + 0.1 * np.eye(d)


def _scipy_frechet(mu1: np.ndarray, s1: np.ndarray, mu2: np.ndarray, s2: np.ndarray) -> float:
    """The textbook evaluation with scipy.linalg.sqrtm (the oracle)."""
    root = scipy.linalg.sqrtm(s1 @ s2)
    return float(((mu1 - mu2) ** 2).sum() + np.trace(s1 + s2 - 2.0 * np.real(root)))


@pytest.mark.parametrize("d", [1, 3, 10, 40])
def test_matches_direct_scipy_sqrtm_on_random_spd(d: int) -> None:
    rng = np.random.default_rng(d)
    for _ in range(3):
        mu1, mu2 = rng.normal(size=d), rng.normal(size=d)
        s1, s2 = _spd(rng, d), _spd(rng, d)
        ours = frechet_distance_from_stats(mu1, s1, mu2, s2)
        assert ours == pytest.approx(_scipy_frechet(mu1, s1, mu2, s2), rel=1e-9)
        terms = frechet_terms(mu1, s1, mu2, s2)
        assert terms.value == pytest.approx(terms.mean_term + terms.trace_term, rel=1e-12)
        assert terms.mean_term == pytest.approx(float(((mu1 - mu2) ** 2).sum()))


def test_features_zero_for_identical_sets_and_rotation_invariant() -> None:
    rng = np.random.default_rng(0)
    a = rng.normal(size=(500, 6)) @ rng.normal(size=(6, 6))
    b = rng.normal(0.3, 1.2, size=(400, 6))
    assert frechet_distance(a, a) == pytest.approx(0.0, abs=1e-9)
    base = frechet_distance(a, b)
    assert base > 0.1
    q, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    assert frechet_distance(a @ q, b @ q) == pytest.approx(base, rel=1e-9)
    # a translation of both sets changes nothing either
    assert frechet_distance(a + 5.0, b + 5.0) == pytest.approx(base, rel=1e-9)
    # the oracle on the same statistics
    oracle = _scipy_frechet(a.mean(0), np.cov(a, rowvar=False), b.mean(0), np.cov(b, rowvar=False))
    assert base == pytest.approx(oracle, rel=1e-9)


def test_clamping_of_round_off_is_reported() -> None:
    # a rank-1 covariance: its zero eigenvalues come out of eigh as +-1e-17-ish
    v = np.array([[1.0, 2.0, 3.0]])
    s = v.T @ v / 3.0
    terms = frechet_terms(np.zeros(3), s, np.zeros(3), s)
    assert terms.value == pytest.approx(0.0, abs=1e-12)
    assert terms.value >= 0.0
    assert (terms.n_clamped > 0) == (terms.most_negative < 0.0)
    # clearly indefinite "covariances" are rejected, not clamped
    with pytest.raises(MetricsError, match="not positive semi-definite"):
        frechet_terms(np.zeros(2), np.diag([1.0, -0.5]), np.zeros(2), np.eye(2))


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((np.zeros(2), np.eye(2), np.zeros(3), np.eye(3)), "different dimensions"),
        ((np.zeros(2), np.eye(3), np.zeros(2), np.eye(2)), "sigma1 must have shape"),
        ((np.array([np.nan, 0.0]), np.eye(2), np.zeros(2), np.eye(2)), "mu1 has NaN"),
        ((np.zeros(2), np.full((2, 2), np.inf), np.zeros(2), np.eye(2)), "sigma1 has NaN"),
        ((np.zeros(2), np.array([[1.0, 0.5], [0.0, 1.0]]), np.zeros(2), np.eye(2)), "symmetric"),
        ((np.full(2, 1e200), np.eye(2), np.full(2, -1e200), np.eye(2)), "not finite"),
    ],
)
def test_frechet_bad_input(args: tuple[np.ndarray, ...], match: str) -> None:
    with pytest.raises(MetricsError, match=match):
        frechet_distance_from_stats(*args)


def test_frechet_distance_feature_checks() -> None:
    with pytest.raises(MetricsError, match="at least 2"):
        frechet_distance(np.zeros((1, 3)), np.zeros((5, 3)))
    with pytest.raises(MetricsError, match="NaN or infinite values in rows \\[2\\]"):
        frechet_distance(np.zeros((5, 3)), np.where(np.arange(15).reshape(5, 3) == 7, np.nan, 0.0))
    with pytest.raises(MetricsError, match="same space"):
        frechet_distance(np.zeros((5, 3)), np.zeros((5, 2)))


def test_sum_to_zero_basis() -> None:
    for k in (2, 5, 16):
        b = sum_to_zero_basis(k)
        assert b.shape == (k, k - 1)
        np.testing.assert_allclose(b.T @ b, np.eye(k - 1), atol=1e-12)
        np.testing.assert_allclose(np.ones(k) @ b, 0.0, atol=1e-12)
    with pytest.raises(MetricsError):
        sum_to_zero_basis(1)


def _posteriors(k: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Posteriors of real and of shifted data under a GMM with overlapping components."""
    rng = np.random.default_rng(1)
    reference = rng.normal(size=(1200, 3))
    gm = GaussianMixture(k, random_state=0).fit(reference)
    p_real = gm.predict_proba(rng.normal(size=(800, 3)))
    p_gen = gm.predict_proba(rng.normal(0.4, 1.3, size=(800, 3)))
    return p_real, p_gen


def test_projection_equals_full_computation_and_dropping_a_component_differs() -> None:
    p_real, p_gen = _posteriors()
    k = p_real.shape[1]
    basis = sum_to_zero_basis(k)
    projected = frechet_distance(p_real @ basis, p_gen @ basis)
    # Full K: covariances are singular (rank K - 1) but the symmetric evaluation handles it.
    full = frechet_distance(p_real, p_gen)
    assert projected == pytest.approx(full, rel=1e-7)
    # the scipy oracle on the projected (well-conditioned, full-rank) statistics
    c_real, c_gen = np.cov(p_real @ basis, rowvar=False), np.cov(p_gen @ basis, rowvar=False)
    assert np.linalg.cond(c_real) < 1e6 and np.linalg.cond(c_gen) < 1e6
    oracle = _scipy_frechet((p_real @ basis).mean(0), c_real, (p_gen @ basis).mean(0), c_gen)
    assert projected == pytest.approx(oracle, rel=1e-8)
    # Dropping the last component is an invertible but not orthonormal map of the sum-to-zero
    # hyperplane, so it changes the distance; the orthonormal projection does not.
    dropped = frechet_distance(p_real[:, :-1], p_gen[:, :-1])
    assert abs(dropped - projected) > 1e-3 * projected


def _units(rng: np.random.Generator, n: int, d: int = 8) -> np.ndarray:
    mix = np.linalg.cholesky(_spd(np.random.default_rng(42), d) / d)
    return rng.standard_normal((n, d)) @ mix.T


SPACE = GMMPosteriorSpace(n_components=6)


def test_fgd_copy_of_real_is_zero_and_noise_orders_monotonically() -> None:
    rng = np.random.default_rng(0)
    reference, real = _units(rng, 1000), _units(rng, 600)
    # sample_size = n: both sides are permutations of the same units: exactly the same statistics
    same = fgd(
        real, real.copy(), reference=reference, space=SPACE, repeats=2, sample_size=len(real)
    )
    assert max(same.values) == pytest.approx(0.0, abs=1e-10)
    boot = fgd(real, real.copy(), reference=reference, space=SPACE, repeats=4, seed=1)
    means = [boot.mean]
    for sigma in (0.3, 0.6, 1.0, 2.0):
        noisy = real + sigma * rng.standard_normal(real.shape)
        means.append(fgd(real, noisy, reference=reference, space=SPACE, repeats=4, seed=1).mean)
    assert all(b > a for a, b in itertools.pairwise(means)), means
    assert means[0] < 0.1 * means[2]


def test_fgd_is_deterministic_and_records_its_parameters() -> None:
    rng = np.random.default_rng(2)
    reference, real, gen = _units(rng, 800), _units(rng, 300), _units(rng, 250) * 1.2
    a = fgd(real, gen, reference=reference, space=SPACE, repeats=3, seed=5)
    b = fgd(real, gen, reference=reference, space=SPACE, repeats=3, seed=5)
    c = fgd(real, gen, reference=reference, space=SPACE, repeats=3, seed=6)
    assert isinstance(a, FGDResult)
    assert a.values == b.values and a.parameters == b.parameters
    assert a.values != c.values
    assert len(a.values) == 3
    assert a.mean == pytest.approx(np.mean(a.values))
    assert a.std == pytest.approx(np.std(a.values, ddof=1))
    p = a.parameters
    assert (p["K"], p["covariance_type"], p["feature_dim"]) == (6, "full", 5)
    assert (p["n_real"], p["n_generated"], p["n_reference"]) == (300, 250, 800)
    assert (p["repeats"], p["seed"], p["sample_size"]) == (3, 5, None)
    assert "GMM fit seed" in p["repeated"] and "bootstrap" in p["repeated"]
    assert [set(r) >= {"fit_seed", "draw_seed", "gmm_seed", "value"} for r in p["per_repeat"]]
    assert len({r["gmm_seed"] for r in p["per_repeat"]}) == 3
    json.dumps(p)  # JSON-able as it is


def test_fgd_raw_space_and_unit_arrays() -> None:
    rng = np.random.default_rng(3)
    reference, real, gen = _units(rng, 100), _units(rng, 200), _units(rng, 200) + 0.5
    res = fgd(real, gen, reference=reference, space="raw", repeats=2, sample_size=200)
    # a subsample of all units is a permutation: the plain Fréchet distance of the raw units
    assert res.values[0] == pytest.approx(frechet_distance(real, gen), rel=1e-10)
    assert res.parameters["space"] == {"kind": "raw", "feature_dim": 8}
    assert "GMM" not in res.parameters["repeated"]
    # (N, L, J) units are flattened; the unit length is recorded
    res3 = fgd(
        real.reshape(200, 2, 4),
        gen.reshape(200, 2, 4),
        reference=reference.reshape(100, 2, 4),
        space=RawSpace(),
        repeats=1,
    )
    assert res3.parameters["unit_length"] == 2 and np.isnan(res3.std)


class _FirstFeatures:
    """A plug-in feature space: the first two features, scaled by the reference's spread."""

    def describe(self) -> dict[str, Any]:
        return {"kind": "first-two"}

    def fit(self, reference: np.ndarray, rng: np.random.Generator) -> FittedSpace:
        scale = reference[:, :2].std(axis=0)

        class _Fitted:
            def transform(self, X: np.ndarray) -> np.ndarray:
                return np.asarray(X[:, :2] / scale)

            def describe(self) -> dict[str, Any]:
                return {"kind": "first-two", "feature_dim": 2}

        return _Fitted()


def test_fgd_pluggable_space() -> None:
    rng = np.random.default_rng(4)
    reference, real, gen = _units(rng, 100), _units(rng, 200), _units(rng, 200)
    res = fgd(real, gen, reference=reference, space=_FirstFeatures(), repeats=2, sample_size=150)
    assert res.parameters["space"]["kind"] == "first-two" and res.parameters["feature_dim"] == 2
    assert res.mean > 0.0


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"generated": np.zeros((10, 7))}, "unit sizes differ"),
        ({"generated": np.where(np.eye(10, 8) > 0, np.nan, 0.0)}, "generated has 8 units with NaN"),
        ({"real": np.zeros((1, 8))}, "real has 1 units"),
        ({"reference": np.zeros(8)}, "reference must be units"),
        ({"repeats": 0}, "repeats=0"),
        ({"sample_size": 11}, "sample_size=11"),
        ({"space": "inception"}, "space='inception' is unknown"),
        ({"space": object()}, "not a FeatureSpace"),
    ],
)
def test_fgd_bad_input(change: dict[str, Any], match: str) -> None:
    rng = np.random.default_rng(5)
    kwargs: dict[str, Any] = {
        "real": _units(rng, 10),
        "generated": _units(rng, 10),
        "reference": _units(rng, 50),
        "space": "raw",
        "repeats": 1,
    }
    kwargs.update(change)
    with pytest.raises(MetricsError, match=match):
        fgd(**kwargs)


def test_fgd_reference_too_small_for_k() -> None:
    rng = np.random.default_rng(6)
    with pytest.raises(
        MetricsError, match="reference set has 10 units, too few for a 16-component"
    ):
        fgd(_units(rng, 20), _units(rng, 20), reference=_units(rng, 10), repeats=1)


def test_package_name_fgd_is_callable() -> None:
    import gesturedata.metrics as metrics

    rng = np.random.default_rng(7)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # the package's lazy name is the function (no submodule of that name shadows it)
        res = metrics.fgd(
            _units(rng, 30), _units(rng, 30), reference=_units(rng, 30), space="raw", repeats=1
        )
    assert isinstance(res, FGDResult)
