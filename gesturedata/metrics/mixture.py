"""A Gaussian mixture fitted by expectation-maximisation, in numpy (no scikit-learn at run time).

The estimator has the shape scikit-learn users know (``sklearn.mixture.GaussianMixture``) and the
same numerics (see :mod:`gesturedata.metrics._gmm_numerics`), so that from identical initial
parameters both reach the same fit. It is the feature extractor of the Fréchet Gesture Distance
(Zabala et al., section 4.1) and the generative model of the GMM gesture generator.

Saved models are a folder with ``params.json`` (hyper-parameters, fit diagnostics, format version)
and ``arrays.npz`` (weights, means, covariances, precision factors; read without pickle).

References
----------
Zabala et al. (2022), "Modeling and evaluating beat gestures for social robots", section 4.1
(GMM posteriors as features for the FGD). A. P. Dempster, N. M. Laird, D. B. Rubin, "Maximum
likelihood from incomplete data via the EM algorithm", JRSS B 39 (1977).
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any, Final

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import solve_triangular
from threadpoolctl import threadpool_info, threadpool_limits

from gesturedata.errors import ConvergenceWarning, MetricsError, ModelError
from gesturedata.metrics import _gmm_numerics as nx
from gesturedata.metrics._gmm_full import FullEM
from gesturedata.metrics._gmm_init import INIT_METHODS, initial_responsibilities
from gesturedata.metrics._gmm_io import load_model_files, save_model_files
from gesturedata.types import F64, I64
from gesturedata.util.files import atomic_dir

__all__ = ["GaussianMixture"]


_FIT_ATTRS: Final = ("weights_", "means_", "covariances_", "precisions_cholesky_")


def _blas_threads() -> int:
    """Threads the BLAS may use now (honours an enclosing ``threadpoolctl`` limit)."""
    counts = [int(p["num_threads"]) for p in threadpool_info() if p.get("user_api") == "blas"]
    return max(1, max(counts, default=1))


def _as_generator(seed: int | np.random.Generator | None) -> np.random.Generator:
    if isinstance(seed, np.random.Generator):
        return seed
    return np.random.default_rng(seed)


class GaussianMixture:
    """Gaussian mixture model fitted by EM.

    Parameters
    ----------
    n_components
        Number of mixture components ``K``.
    covariance_type
        ``"full"`` (K, D, D), ``"diag"`` (K, D), ``"tied"`` (D, D) or ``"spherical"`` (K,).
    tol
        EM stops when the mean log-likelihood per sample (nats) changes by less than this.
    reg_covar
        Added to every covariance diagonal (squared feature units) to keep it positive definite.
    max_iter
        Maximum EM iterations per initialisation.
    n_init
        Number of initialisations; the one with the largest final lower bound is kept.
    init_params
        ``"kmeans"`` (seeded Lloyd k-means), ``"k-means++"``, ``"random"`` or
        ``"random_from_data"``: how the starting responsibilities are drawn.
    weights_init, means_init, precisions_init
        Starting weights (K,), means (K, D) and precisions (shaped as ``covariance_type``);
        each given one replaces the value computed from the starting responsibilities.
    random_state
        Seed or :class:`numpy.random.Generator` for initialisation (and the default of
        :meth:`sample`). The same seed gives the same fit.

    Attributes
    ----------
    weights_ : ndarray (K,)
    means_ : ndarray (K, D)
    covariances_, precisions_, precisions_cholesky_ : ndarray, shaped by ``covariance_type``
        ``precisions_cholesky_`` is upper triangular ``U`` with ``precisions_ = U @ U.T``.
    converged_ : bool
    n_iter_ : int
        EM iterations of the kept initialisation.
    lower_bound_ : float
        Mean log-likelihood per sample (nats) at the last iteration of the kept initialisation
        (evaluated, as in scikit-learn, at the parameters before that iteration's M-step).
    lower_bounds_ : tuple of float
        The lower bound after every iteration of the kept initialisation (never decreases).
    n_features_in_ : int
    """

    def __init__(
        self,
        n_components: int = 1,
        *,
        covariance_type: str = "full",
        tol: float = 1e-3,
        reg_covar: float = 1e-6,
        max_iter: int = 100,
        n_init: int = 1,
        init_params: str = "kmeans",
        weights_init: ArrayLike | None = None,
        means_init: ArrayLike | None = None,
        precisions_init: ArrayLike | None = None,
        random_state: int | np.random.Generator | None = None,
    ) -> None:
        self.n_components = n_components
        self.covariance_type = covariance_type
        self.tol = tol
        self.reg_covar = reg_covar
        self.max_iter = max_iter
        self.n_init = n_init
        self.init_params = init_params
        self.weights_init = weights_init
        self.means_init = means_init
        self.precisions_init = precisions_init
        self.random_state = random_state

    # ------------------------------------------------------------------ validation
    def _check_params(self, n_features: int) -> tuple[F64 | None, F64 | None, F64 | None]:
        def bad(field: str, value: object, want: str) -> MetricsError:
            return MetricsError(f"{field}={value!r} is invalid: {want}", field=field, value=value)

        if not isinstance(self.n_components, int | np.integer) or self.n_components < 1:
            raise bad("n_components", self.n_components, "give an integer >= 1")
        if self.covariance_type not in nx.COVARIANCE_TYPES:
            raise bad("covariance_type", self.covariance_type, f"use one of {nx.COVARIANCE_TYPES}")
        if self.init_params not in INIT_METHODS:
            raise bad("init_params", self.init_params, f"use one of {INIT_METHODS}")
        if not self.tol >= 0.0:
            raise bad("tol", self.tol, "give a number >= 0")
        if not self.reg_covar >= 0.0 or not math.isfinite(self.reg_covar):
            raise bad("reg_covar", self.reg_covar, "give a finite number >= 0")
        if not isinstance(self.max_iter, int | np.integer) or self.max_iter < 0:
            raise bad("max_iter", self.max_iter, "give an integer >= 0")
        if not isinstance(self.n_init, int | np.integer) or self.n_init < 1:
            raise bad("n_init", self.n_init, "give an integer >= 1")
        k, d = int(self.n_components), n_features
        shapes = {"full": (k, d, d), "tied": (d, d), "diag": (k, d), "spherical": (k,)}
        checked: list[F64 | None] = []
        for name, value, shape in (
            ("weights_init", self.weights_init, (k,)),
            ("means_init", self.means_init, (k, d)),
            ("precisions_init", self.precisions_init, shapes[self.covariance_type]),
        ):
            if value is None:
                checked.append(None)
                continue
            arr = np.array(value, dtype=np.float64)
            if arr.shape != shape:
                raise bad(name, f"array of shape {arr.shape}", f"expected shape {shape}")
            if not np.isfinite(arr).all():
                raise bad(name, "array with NaN/inf", "give finite values")
            checked.append(arr)
        weights = checked[0]
        if weights is not None and (np.any(weights < 0) or abs(weights.sum() - 1.0) > 1e-6):
            raise bad("weights_init", weights.tolist(), "weights must be >= 0 and sum to 1")
        return checked[0], checked[1], checked[2]

    def _require_fitted(self) -> None:
        if not hasattr(self, "precisions_cholesky_"):
            raise MetricsError(
                "this GaussianMixture is not fitted yet; call fit(X) or GaussianMixture.load()",
                field="GaussianMixture",
            )

    # ------------------------------------------------------------------ EM
    def _initialize(
        self,
        X: F64,
        rng: np.random.Generator,
        inits: tuple[F64 | None, F64 | None, F64 | None],
        em: FullEM | None,
    ) -> None:
        weights_init, means_init, precisions_init = inits
        n = X.shape[0]
        if weights_init is None or means_init is None or precisions_init is None:
            resp = initial_responsibilities(X, self.n_components, self.init_params, rng)
            if em is not None:
                nk, means, cov = em.m_step(resp, self.reg_covar)
            else:
                nk, means, cov = nx.estimate_parameters(
                    X, resp, self.reg_covar, self.covariance_type
                )
        self.weights_ = nk / n if weights_init is None else weights_init.copy()
        self.means_ = means if means_init is None else means_init.copy()
        if precisions_init is None:
            self.covariances_ = cov
            self.precisions_cholesky_ = nx.precisions_cholesky_from_covariances(
                cov, self.covariance_type, self.reg_covar, self._data_scale
            )
        else:
            self.precisions_cholesky_ = nx.precisions_cholesky_from_precisions(
                precisions_init, self.covariance_type
            )
            self.covariances_ = nx.covariances_from_precisions_cholesky(
                self.precisions_cholesky_, self.covariance_type
            )

    def _estimate_weighted_log_prob(self, X: F64) -> F64:
        log_prob = nx.estimate_log_gaussian_prob(
            X, self.means_, self.precisions_cholesky_, self.covariance_type
        )
        log_prob += np.log(self.weights_)
        return log_prob

    def _e_step(self, X: F64) -> tuple[F64, F64]:
        weighted = self._estimate_weighted_log_prob(X)
        log_norm = nx.logsumexp_rows(weighted)
        weighted -= log_norm[:, None]
        return log_norm, weighted

    def _m_step(self, X: F64, log_resp: F64) -> None:
        self._take_m_step(
            *nx.estimate_parameters(X, np.exp(log_resp), self.reg_covar, self.covariance_type)
        )

    def _take_m_step(self, nk: F64, means: F64, covariances: F64) -> None:
        """The parameters an M-step found: weights from the masses ``nk``, means, covariances
        and their precision factors."""
        self.weights_ = nk / nk.sum()
        self.means_, self.covariances_ = means, covariances
        self.precisions_cholesky_ = nx.precisions_cholesky_from_covariances(
            covariances, self.covariance_type, self.reg_covar, self._data_scale
        )

    def _em_iteration(self, X: F64, em: FullEM | None) -> float:
        """One EM iteration (E-step at the current parameters, then M-step); the lower bound."""
        if em is None:
            log_norm, log_resp = self._e_step(X)
            self._m_step(X, log_resp)
            return float(log_norm.mean())
        log_det = nx.log_det_cholesky(self.precisions_cholesky_, "full", X.shape[1])
        total = em.e_step(
            self.weights_, self.means_, self.precisions_cholesky_, np.asarray(log_det), em.resp
        )
        self._take_m_step(*em.m_step(em.resp, self.reg_covar))  # em: covariance_type "full"
        return float(total / X.shape[0])

    def fit(self, X: ArrayLike) -> GaussianMixture:
        """Fit the mixture to samples ``X`` (N, D) by EM; returns ``self``.

        Raises
        ------
        MetricsError
            Bad parameters, NaN/inf in ``X``, fewer than ``max(2, K)`` samples, or a covariance
            that is not positive definite (with the remedy).
        """
        self._fit(X, stacklevel=3, labels=False)
        return self

    def fit_predict(self, X: ArrayLike) -> I64:
        """Fit by EM and return the most probable component (N,) of every sample.

        A final E-step with the kept parameters makes the labels equal ``fit(X).predict(X)``.
        Warns :class:`~gesturedata.errors.ConvergenceWarning` when the kept initialisation did
        not converge within ``max_iter``.
        """
        labels = self._fit(X, stacklevel=3, labels=True)
        assert labels is not None
        return labels

    def _fit(self, X: ArrayLike, *, stacklevel: int, labels: bool) -> I64 | None:
        X_arr = nx.check_samples(X, n_components=int(self.n_components))
        weights_init, means_init, precisions_init = self._check_params(X_arr.shape[1])
        rng = _as_generator(self.random_state)
        # EM runs on centred samples (translation-equivariant; better round-off in the M-step's
        # second moments); the means are shifted back at the end.
        center = X_arr.mean(axis=0)
        inits = (weights_init, None if means_init is None else means_init - center, precisions_init)
        if self.covariance_type == "full":
            # fused blocked EM: Python threads over row chunks, each with single-threaded BLAS
            n_threads = _blas_threads()
            with (
                threadpool_limits(1, user_api="blas"),
                FullEM(X_arr, center, int(self.n_components), n_threads) as em,
            ):
                best, best_bound, best_bounds, best_n_iter, converged_best = self._em_runs(
                    em.centred, rng, inits, em
                )
        else:
            best, best_bound, best_bounds, best_n_iter, converged_best = self._em_runs(
                X_arr - center, rng, inits, None
            )
        for name, value in zip(_FIT_ATTRS, best, strict=True):
            setattr(self, name, value)
        self.means_ = self.means_ + center
        self.precisions_ = nx.precisions_from_cholesky(
            self.precisions_cholesky_, self.covariance_type
        )
        self.converged_ = converged_best or self.max_iter == 0
        self.n_iter_ = best_n_iter
        self.lower_bound_ = best_bound
        self.lower_bounds_ = tuple(best_bounds)
        self.n_features_in_ = X_arr.shape[1]
        if not self.converged_:
            warnings.warn(
                f"GaussianMixture did not converge in max_iter={self.max_iter} iterations "
                f"(last lower-bound change above tol={self.tol:g}); increase max_iter or tol, "
                "try other init_params, or check for degenerate data",
                ConvergenceWarning,
                stacklevel=stacklevel,
            )
        if not labels:
            return None
        # the final E-step, at the kept parameters (the same kernel as predict)
        found: I64 = self._estimate_weighted_log_prob(X_arr).argmax(axis=1).astype(np.int64)
        return found

    def _em_runs(
        self,
        Xc: F64,
        rng: np.random.Generator,
        inits: tuple[F64 | None, F64 | None, F64 | None],
        em: FullEM | None,
    ) -> tuple[tuple[F64, ...], float, list[float], int, bool]:
        """``n_init`` EM runs on centred ``Xc`` (N, D); the kept run's parameters and trace."""
        self._data_scale = float(max(Xc.max(), -Xc.min())) ** 2  # max x^2, no (N, D) temporary
        best_bound = -np.inf
        best: tuple[F64, ...] = ()
        best_bounds: list[float] = []
        best_n_iter, converged_best = 0, False
        for _ in range(int(self.n_init)):
            self._initialize(Xc, rng, inits, em)
            bound, bounds, converged, n_iter = -np.inf, [], False, 0
            for iteration in range(1, int(self.max_iter) + 1):
                n_iter = iteration
                previous = bound
                bound = self._em_iteration(Xc, em)
                bounds.append(bound)
                if abs(bound - previous) < self.tol:
                    converged = True
                    break
            if not best or bound > best_bound:
                best_bound, best_bounds, best_n_iter = bound, bounds, n_iter
                best = tuple(getattr(self, a) for a in _FIT_ATTRS)
                converged_best = converged
        return best, best_bound, best_bounds, best_n_iter, converged_best

    # ------------------------------------------------------------------ inference
    def _checked(self, X: ArrayLike) -> F64:
        self._require_fitted()
        return nx.check_samples(X, n_features=int(self.means_.shape[1]))

    def score_samples(self, X: ArrayLike) -> F64:
        """Log density ``log p(x)`` (nats) of every sample, shape (N,)."""
        return nx.logsumexp_rows(self._estimate_weighted_log_prob(self._checked(X)))

    def score(self, X: ArrayLike) -> float:
        """Mean log-likelihood per sample (nats)."""
        return float(self.score_samples(X).mean())

    def predict_proba(self, X: ArrayLike) -> F64:
        """Posterior component probabilities (N, K); each row sums to one."""
        _, log_resp = self._e_step(self._checked(X))
        return np.exp(log_resp)

    def predict(self, X: ArrayLike) -> I64:
        """Most probable component of every sample, shape (N,)."""
        labels: I64 = self._estimate_weighted_log_prob(self._checked(X)).argmax(axis=1)
        return labels.astype(np.int64)

    def sample(
        self, n_samples: int = 1, rng: int | np.random.Generator | None = None
    ) -> tuple[F64, I64]:
        """Draw ``n_samples`` independent samples: ``(X (n, D), labels (n,))``.

        Each sample picks its component with probability ``weights_`` and is then drawn from that
        Gaussian, so the rows come in random order (scikit-learn groups them by component; a
        generator of unit sequences needs them shuffled). ``rng`` (seed or Generator) defaults to
        ``random_state``.
        """
        self._require_fitted()
        if not isinstance(n_samples, int | np.integer) or n_samples < 1:
            raise MetricsError(
                f"n_samples={n_samples!r} is invalid: give an integer >= 1", field="n_samples"
            )
        gen = _as_generator(self.random_state if rng is None else rng)
        k_all = int(self.n_components)
        labels = gen.choice(k_all, size=int(n_samples), p=self.weights_ / self.weights_.sum())
        d = self.means_.shape[1]
        z = gen.standard_normal((int(n_samples), d))
        out = np.empty((int(n_samples), d))
        for k in range(k_all):
            rows = np.flatnonzero(labels == k)
            if rows.size == 0:
                continue
            zk = z[rows]
            # x = mu + inv(U).T z has covariance inv(U).T inv(U) = inv(U U.T) = Sigma.
            if self.covariance_type == "full":
                offset = solve_triangular(self.precisions_cholesky_[k], zk.T, trans="T").T
            elif self.covariance_type == "tied":
                offset = solve_triangular(self.precisions_cholesky_, zk.T, trans="T").T
            else:
                offset = zk / self.precisions_cholesky_[k]
            out[rows] = self.means_[k] + offset
        return out, labels.astype(np.int64)

    def _n_parameters(self) -> int:
        k, d = int(self.n_components), int(self.means_.shape[1])
        cov = {"full": k * d * (d + 1) / 2, "diag": k * d, "tied": d * (d + 1) / 2, "spherical": k}
        return int(cov[self.covariance_type] + k * d + k - 1)

    def bic(self, X: ArrayLike) -> float:
        """Bayesian information criterion on ``X``: ``-2 log L + p log N`` (lower is better)."""
        X_arr = self._checked(X)
        n = X_arr.shape[0]
        return float(-2.0 * self.score(X_arr) * n + self._n_parameters() * math.log(n))

    def aic(self, X: ArrayLike) -> float:
        """Akaike information criterion on ``X``: ``-2 log L + 2 p`` (lower is better)."""
        X_arr = self._checked(X)
        return float(-2.0 * self.score(X_arr) * X_arr.shape[0] + 2.0 * self._n_parameters())

    # ------------------------------------------------------------------ persistence
    def get_params(self) -> dict[str, Any]:
        """Hyper-parameters (JSON-able; a Generator ``random_state`` is given as ``None``)."""
        seed = self.random_state
        return {
            "n_components": int(self.n_components),
            "covariance_type": self.covariance_type,
            "tol": float(self.tol),
            "reg_covar": float(self.reg_covar),
            "max_iter": int(self.max_iter),
            "n_init": int(self.n_init),
            "init_params": self.init_params,
            "random_state": int(seed) if isinstance(seed, int | np.integer) else None,
        }

    def save(self, folder: str | Path, *, force: bool = False) -> Path:
        """Write the fitted model to ``folder`` (``params.json`` + ``arrays.npz``); returns it."""
        self._require_fitted()
        with atomic_dir(folder, force=force) as tmp:
            save_model_files(
                tmp,
                params=self.get_params(),
                fit={
                    "converged": bool(self.converged_),
                    "n_iter": int(self.n_iter_),
                    "lower_bound": float(self.lower_bound_),
                    "lower_bounds": [float(b) for b in self.lower_bounds_],
                },
                arrays={a.rstrip("_"): getattr(self, a) for a in _FIT_ATTRS},
            )
        return Path(folder)

    @classmethod
    def load(cls, folder: str | Path) -> GaussianMixture:
        """Read a model written by :meth:`save`; :class:`ModelError` if missing or inconsistent."""
        params, fit, arrays = load_model_files(Path(folder))
        try:
            model = cls(**params)
            model._check_params(int(arrays["means"].shape[1]))
        except (TypeError, MetricsError) as err:
            raise ModelError(f"{folder}: params.json is invalid: {err}", path=folder) from err
        for name in _FIT_ATTRS:
            setattr(model, name, arrays[name.rstrip("_")])
        model.precisions_ = nx.precisions_from_cholesky(
            model.precisions_cholesky_, model.covariance_type
        )
        model.converged_ = bool(fit["converged"])
        model.n_iter_ = int(fit["n_iter"])
        model.lower_bound_ = float(fit["lower_bound"])
        model.lower_bounds_ = tuple(float(b) for b in fit["lower_bounds"])
        model.n_features_in_ = int(model.means_.shape[1])
        return model

    def __repr__(self) -> str:
        params = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"GaussianMixture({params})"
