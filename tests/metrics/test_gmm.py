"""GaussianMixture: oracles (scikit-learn, scipy), EM invariants, bad input, save and load."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from scipy.special import logsumexp
from scipy.stats import multivariate_normal
from sklearn.mixture import GaussianMixture as SkGaussianMixture
from threadpoolctl import threadpool_limits

from gesturedata.errors import ConvergenceWarning, MetricsError, ModelError
from gesturedata.metrics import GaussianMixture

K = 3


def _blobs(separation: float, n_per: int = 250, d: int = 4, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    centres = rng.normal(0.0, 1.0, size=(K, d)) * separation
    parts = []
    for k in range(K):
        a = rng.normal(0.0, 0.5, size=(d, d)) + np.eye(d)
        parts.append(centres[k] + rng.standard_normal((n_per, d)) @ a.T)
    return np.concatenate(parts)


def _init(X: np.ndarray, cov_type: str) -> dict[str, np.ndarray]:
    d = X.shape[1]
    means = X[[0, len(X) // 2, len(X) - 1]] + 0.1
    prec = {
        "full": np.stack([np.eye(d) * (1.0 + 0.1 * k) for k in range(K)]),
        "diag": np.ones((K, d)) * np.array([[1.0], [0.8], [1.2]]),
        "tied": np.eye(d),
        "spherical": np.array([1.0, 0.7, 1.3]),
    }[cov_type]
    return {"weights_init": np.array([0.2, 0.3, 0.5]), "means_init": means, "precisions_init": prec}


DATASETS = {"separated": 6.0, "overlapping": 0.8}


@pytest.mark.parametrize("cov_type", ["full", "diag", "tied", "spherical"])
@pytest.mark.parametrize("data", sorted(DATASETS))
def test_matches_sklearn_from_identical_initial_parameters(cov_type: str, data: str) -> None:
    X = _blobs(DATASETS[data])
    kw = dict(covariance_type=cov_type, tol=1e-6, max_iter=500, **_init(X, cov_type))
    ours = GaussianMixture(K, **kw).fit(X)
    theirs = SkGaussianMixture(K, **kw).fit(X)
    assert ours.converged_ and theirs.converged_
    assert ours.n_iter_ == theirs.n_iter_
    np.testing.assert_allclose(ours.weights_, theirs.weights_, rtol=0, atol=1e-6)
    np.testing.assert_allclose(ours.means_, theirs.means_, rtol=0, atol=1e-6)
    np.testing.assert_allclose(ours.covariances_, theirs.covariances_, rtol=0, atol=1e-6)
    np.testing.assert_allclose(ours.precisions_, theirs.precisions_, rtol=1e-6, atol=1e-6)
    assert abs(ours.lower_bound_ - theirs.lower_bound_) <= 1e-8 * abs(theirs.lower_bound_)
    np.testing.assert_allclose(ours.lower_bounds_, theirs.lower_bounds_, rtol=1e-8)
    np.testing.assert_allclose(ours.score_samples(X), theirs.score_samples(X), rtol=1e-8)
    np.testing.assert_allclose(ours.predict_proba(X), theirs.predict_proba(X), atol=1e-7)
    np.testing.assert_array_equal(ours.predict(X), theirs.predict(X))
    assert ours.bic(X) == pytest.approx(theirs.bic(X), rel=1e-10)
    assert ours.aic(X) == pytest.approx(theirs.aic(X), rel=1e-10)


@pytest.mark.parametrize("data", sorted(DATASETS))
def test_many_row_chunks_match_sklearn_and_do_not_depend_on_threads(data: str) -> None:
    # 9,000 rows: several row chunks of the fused full-covariance EM (4,096 rows each), taken by
    # worker threads when BLAS may use more than one; the fit must not depend on that count.
    X = _blobs(DATASETS[data], n_per=3000, seed=8)
    kw = dict(covariance_type="full", tol=1e-6, max_iter=500, **_init(X, "full"))
    theirs = SkGaussianMixture(K, **kw).fit(X)
    fits = []
    for threads in (1, 2, 3):
        with threadpool_limits(threads, user_api="blas"):
            fits.append(GaussianMixture(K, **kw).fit(X))
    ours = fits[0]
    for other in fits[1:]:
        np.testing.assert_array_equal(other.means_, ours.means_)
        np.testing.assert_array_equal(other.covariances_, ours.covariances_)
        assert other.lower_bounds_ == ours.lower_bounds_
    assert ours.converged_ and ours.n_iter_ == theirs.n_iter_
    np.testing.assert_allclose(ours.weights_, theirs.weights_, rtol=0, atol=1e-6)
    np.testing.assert_allclose(ours.means_, theirs.means_, rtol=0, atol=1e-6)
    np.testing.assert_allclose(ours.covariances_, theirs.covariances_, rtol=0, atol=1e-6)
    np.testing.assert_allclose(ours.lower_bounds_, theirs.lower_bounds_, rtol=1e-8)
    np.testing.assert_array_equal(GaussianMixture(K, **kw).fit_predict(X), ours.predict(X))


@pytest.mark.parametrize("init_params", ["kmeans", "k-means++", "random", "random_from_data"])
@pytest.mark.parametrize("cov_type", ["full", "diag"])
def test_lower_bound_never_decreases(init_params: str, cov_type: str) -> None:
    X = _blobs(1.5, seed=3)
    gm = GaussianMixture(
        4,
        covariance_type=cov_type,
        init_params=init_params,
        tol=1e-8,
        max_iter=1000,
        random_state=7,
    ).fit(X)
    bounds = np.asarray(gm.lower_bounds_)
    assert len(bounds) == gm.n_iter_ >= 2
    assert np.all(np.diff(bounds) >= -1e-10 * np.abs(bounds[1:]))
    assert gm.lower_bound_ == bounds[-1]


@pytest.mark.parametrize("cov_type", ["full", "diag", "tied", "spherical"])
def test_score_samples_equals_scipy_mixture(cov_type: str) -> None:
    X = _blobs(2.0, seed=1)
    gm = GaussianMixture(K, covariance_type=cov_type, random_state=0).fit(X)
    d = X.shape[1]
    covs: Callable[[int], np.ndarray] = {
        "full": lambda k: gm.covariances_[k],
        "diag": lambda k: np.diag(gm.covariances_[k]),
        "tied": lambda k: gm.covariances_,
        "spherical": lambda k: np.eye(d) * gm.covariances_[k],
    }[cov_type]
    per_component = np.stack(
        [
            np.log(gm.weights_[k]) + multivariate_normal(gm.means_[k], covs(k)).logpdf(X)
            for k in range(K)
        ],
        axis=1,
    )
    np.testing.assert_allclose(gm.score_samples(X), logsumexp(per_component, axis=1), rtol=1e-10)
    assert gm.score(X) == pytest.approx(float(logsumexp(per_component, axis=1).mean()), rel=1e-10)
    proba = gm.predict_proba(X)
    np.testing.assert_allclose(proba.sum(axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(
        proba, np.exp(per_component - logsumexp(per_component, 1)[:, None]), atol=1e-9
    )


def test_fit_predict_agrees_with_predict_and_kmeans_finds_clusters() -> None:
    X = _blobs(8.0, seed=2)
    truth = np.repeat(np.arange(K), 250)
    gm = GaussianMixture(K, random_state=0)
    labels = gm.fit_predict(X)
    np.testing.assert_array_equal(labels, gm.predict(X))
    # every true cluster maps to exactly one component
    pairs = {(t, lab) for t, lab in zip(truth.tolist(), labels.tolist(), strict=True)}
    assert len(pairs) == K and len({lab for _, lab in pairs}) == K


def test_same_seed_same_fit_and_n_init_keeps_the_best() -> None:
    X = _blobs(1.0, seed=4)
    a = GaussianMixture(5, random_state=11, init_params="random").fit(X)
    b = GaussianMixture(5, random_state=11, init_params="random").fit(X)
    np.testing.assert_array_equal(a.means_, b.means_)
    assert a.lower_bound_ == b.lower_bound_
    gen = GaussianMixture(5, random_state=np.random.default_rng(11), init_params="random").fit(X)
    np.testing.assert_array_equal(gen.means_, a.means_)
    # the first of n_init initialisations draws what the single one drew: best >= it
    best = GaussianMixture(5, random_state=11, init_params="random", n_init=4).fit(X)
    assert best.lower_bound_ >= a.lower_bound_


def test_convergence_warning() -> None:
    X = _blobs(1.0)
    with pytest.warns(ConvergenceWarning, match="did not converge"):
        gm = GaussianMixture(K, max_iter=2, tol=1e-12, random_state=0).fit(X)
    assert not gm.converged_ and gm.n_iter_ == 2


def _constant_feature() -> np.ndarray:
    X = _blobs(3.0, seed=5)
    X[:, 2] = 4.25
    return X


def _duplicated_points() -> np.ndarray:
    rng = np.random.default_rng(6)
    return np.repeat(rng.normal(size=(K, 4)) * 5.0, 40, axis=0)


@pytest.mark.parametrize("cov_type", ["full", "diag"])
@pytest.mark.parametrize("make", [_constant_feature, _duplicated_points])
def test_degenerate_data_needs_reg_covar(cov_type: str, make) -> None:  # type: ignore[no-untyped-def]
    X = make()
    with pytest.raises(MetricsError, match=r"not positive definite.*increase reg_covar") as info:
        GaussianMixture(K, covariance_type=cov_type, reg_covar=0.0, random_state=0).fit(X)
    assert "reduce n_components" in str(info.value)
    assert "constant/duplicate features" in str(info.value)
    gm = GaussianMixture(K, covariance_type=cov_type, reg_covar=1e-6, random_state=0).fit(X)
    assert np.isfinite(gm.score_samples(X)).all()
    assert np.isfinite(gm.lower_bound_)


@pytest.mark.parametrize(
    ("X", "match"),
    [
        (np.array([[0.0, 1.0], [np.nan, 2.0], [1.0, 1.0], [2.0, 2.0]]), "NaN or infinite.*\\[1\\]"),
        (np.array([[0.0, np.inf], [1.0, 2.0], [1.0, 1.0], [2.0, 2.0]]), "NaN or infinite"),
        (np.zeros((2, 3)), "2 samples, too few for n_components=3"),
        (np.zeros(10), "must be 2-D"),
        (np.zeros((5, 2, 2)), "must be 2-D"),
        ([["a", "b"]], "not a numeric array"),
    ],
)
def test_bad_samples(X: object, match: str) -> None:
    with pytest.raises(MetricsError, match=match):
        GaussianMixture(3).fit(X)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"covariance_type": "banana"}, "covariance_type"),
        ({"n_components": 0}, "n_components"),
        ({"init_params": "magic"}, "init_params"),
        ({"reg_covar": -1.0}, "reg_covar"),
        ({"max_iter": -1}, "max_iter"),
        ({"means_init": np.zeros((2, 4))}, "means_init"),
        ({"weights_init": np.array([0.5, 0.6, 0.1])}, "weights_init"),
    ],
)
def test_bad_parameters(kwargs: dict[str, object], field: str) -> None:
    params = {"n_components": K, **kwargs}
    with pytest.raises(MetricsError, match=field) as info:
        GaussianMixture(**params).fit(_blobs(2.0))
    assert info.value.field == field


def test_unfitted_and_wrong_feature_count() -> None:
    with pytest.raises(MetricsError, match="not fitted"):
        GaussianMixture(2).predict(np.zeros((3, 2)))
    gm = GaussianMixture(2, random_state=0).fit(_blobs(2.0))
    with pytest.raises(MetricsError, match="3 features but the model was fitted on 4"):
        gm.score_samples(np.zeros((3, 3)))


@pytest.mark.parametrize("cov_type", ["full", "diag", "tied", "spherical"])
def test_save_load_round_trip(tmp_path: Path, cov_type: str) -> None:
    X = _blobs(2.0)
    gm = GaussianMixture(K, covariance_type=cov_type, random_state=3).fit(X)
    folder = gm.save(tmp_path / "gmm")
    assert sorted(p.name for p in folder.iterdir()) == ["arrays.npz", "params.json"]
    back = GaussianMixture.load(folder)
    for name in ("weights_", "means_", "covariances_", "precisions_cholesky_", "precisions_"):
        np.testing.assert_array_equal(getattr(back, name), getattr(gm, name))
    np.testing.assert_array_equal(back.score_samples(X), gm.score_samples(X))
    assert back.get_params() == gm.get_params()
    assert (back.converged_, back.n_iter_, back.lower_bound_, back.lower_bounds_) == (
        gm.converged_,
        gm.n_iter_,
        gm.lower_bound_,
        gm.lower_bounds_,
    )
    with pytest.raises(Exception, match="already exists"):
        gm.save(folder)
    gm.save(folder, force=True)


def test_load_rejects_bad_folders(tmp_path: Path) -> None:
    with pytest.raises(ModelError, match=r"params\.json is missing"):
        GaussianMixture.load(tmp_path / "nothing")
    gm = GaussianMixture(K, random_state=0).fit(_blobs(2.0))
    folder = gm.save(tmp_path / "gmm")
    doc = json.loads((folder / "params.json").read_text())
    (folder / "params.json").write_text(json.dumps({**doc, "version": 99}))
    with pytest.raises(ModelError, match="version 99"):
        GaussianMixture.load(folder)
    (folder / "params.json").write_text(json.dumps({**doc, "format": "other"}))
    with pytest.raises(ModelError, match="not a GaussianMixture file"):
        GaussianMixture.load(folder)
    (folder / "params.json").write_text("{not json")
    with pytest.raises(ModelError, match="not readable JSON"):
        GaussianMixture.load(folder)
    (folder / "params.json").write_text(json.dumps(doc))
    np.savez(
        folder / "arrays.npz",
        weights=gm.weights_,
        means=gm.means_[:, :2],
        covariances=gm.covariances_,
        precisions_cholesky=gm.precisions_cholesky_,
    )
    with pytest.raises(ModelError, match="covariances has shape"):
        GaussianMixture.load(folder)
    (folder / "arrays.npz").write_bytes(b"garbage")
    with pytest.raises(ModelError, match=r"not a readable \.npz"):
        GaussianMixture.load(folder)


@pytest.mark.parametrize("cov_type", ["full", "diag", "tied", "spherical"])
def test_sample_shapes_seeding_and_moments(cov_type: str) -> None:
    gm = GaussianMixture(K, covariance_type=cov_type, random_state=0).fit(_blobs(4.0))
    X1, labels1 = gm.sample(20_000, rng=5)
    X2, labels2 = gm.sample(20_000, rng=np.random.default_rng(5))
    assert X1.shape == (20_000, 4) and labels1.shape == (20_000,)
    np.testing.assert_array_equal(X1, X2)
    np.testing.assert_array_equal(labels1, labels2)
    assert not np.array_equal(X1, gm.sample(20_000, rng=6)[0])
    assert set(np.unique(labels1)) <= set(range(K))
    assert not np.all(np.diff(labels1) >= 0)  # independent draws, not grouped by component
    for k in range(K):
        part = X1[labels1 == k]
        assert len(part) / len(X1) == pytest.approx(gm.weights_[k], abs=0.02)
        np.testing.assert_allclose(part.mean(axis=0), gm.means_[k], atol=0.1)
    full_cov = {
        "full": gm.covariances_[0],
        "diag": np.diag(gm.covariances_[0]) if cov_type == "diag" else None,
        "tied": gm.covariances_,
        "spherical": np.eye(4) * gm.covariances_[0],
    }[cov_type]
    np.testing.assert_allclose(np.cov(X1[labels1 == 0], rowvar=False), full_cov, atol=0.15)
    with pytest.raises(MetricsError, match="n_samples"):
        gm.sample(0)


def test_no_sklearn_import_in_package() -> None:
    root = Path(__file__).resolve().parents[2] / "gesturedata"
    for path in root.rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        assert "import sklearn" not in text and "from sklearn" not in text, path
