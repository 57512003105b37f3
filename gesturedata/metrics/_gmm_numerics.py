"""Numerical kernels of the Gaussian mixture: E-step, M-step, Cholesky factors of precisions.

Pure functions over float64 arrays, following scikit-learn's ``sklearn.mixture`` numerics:
``reg_covar`` added to covariance diagonals, the upper-triangular Cholesky factor ``U`` of each
precision (``precision = U @ U.T``) found by a triangular solve (never an explicit inverse), the
log-determinant read from the factor's diagonal, and log-sum-exp for normalising.

Shapes use ``N`` samples, ``D`` features and ``K`` components. Precision factors and covariances
are stored per covariance type as scikit-learn does: ``full`` (K, D, D), ``tied`` (D, D), ``diag``
(K, D), ``spherical`` (K,).

The kernels work on row blocks of ``_BLOCK`` samples so that temporaries stay in cache and no
(N, K, D) array is ever built: the E-step of a ``full`` mixture is one matrix product per block
against all K factors stacked side by side, the M-step one symmetric rank-k update per component
and block. The M-step uses second moments about the origin (``sum r x x^T / n_k - m m^T``), so the
caller centres ``X`` on its mean first (:class:`~gesturedata.metrics.GaussianMixture` does, once
per fit); round-off is then relative to the data's spread, not to its offset.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import Final

import numpy as np
import scipy.linalg

from gesturedata.errors import MetricsError
from gesturedata.types import F64

__all__ = [
    "COVARIANCE_TYPES",
    "check_samples",
    "covariances_from_precisions_cholesky",
    "estimate_log_gaussian_prob",
    "estimate_parameters",
    "log_det_cholesky",
    "logsumexp_rows",
    "precisions_cholesky_from_covariances",
    "precisions_cholesky_from_precisions",
    "precisions_from_cholesky",
]


COVARIANCE_TYPES: Final = ("full", "tied", "diag", "spherical")

_BLOCK: Final = 2048
_REMEDY: Final = "increase reg_covar, reduce n_components, or remove constant/duplicate features"


def check_samples(
    X: object, *, n_components: int | None = None, n_features: int | None = None, what: str = "X"
) -> F64:
    """Return ``X`` as a C-contiguous float64 (N, D) array, or raise :class:`MetricsError`.

    Parameters
    ----------
    X
        Samples, array-like of shape (N, D), any units (one row per sample).
    n_components
        When given, ``N`` must be at least this (and at least 2).
    n_features
        When given, ``D`` must equal it (the fitted model's feature count).
    what
        Name of the argument, for messages.
    """
    try:
        arr = np.asarray(X, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise MetricsError(f"{what} is not a numeric array: {err}", field=what) from err
    if arr.ndim != 2:
        raise MetricsError(
            f"{what} must be 2-D (n_samples, n_features); got shape {arr.shape}; reshape units "
            "(N, L, J) to (N, L*J) first",
            field=what,
            value=arr.shape,
        )
    n, d = arr.shape
    if d == 0:
        raise MetricsError(f"{what} has no features (shape {arr.shape})", field=what)
    if n_features is not None and d != n_features:
        raise MetricsError(
            f"{what} has {d} features but the model was fitted on {n_features}",
            field=what,
            value=d,
        )
    if n_components is not None and n < max(2, n_components):
        raise MetricsError(
            f"{what} has {n} samples, too few for n_components={n_components} (need at least "
            f"{max(2, n_components)}); reduce n_components or give more samples",
            field=what,
            value=n,
        )
    if n == 0:
        raise MetricsError(f"{what} has no samples", field=what)
    finite = np.isfinite(arr)
    if not finite.all():
        rows = np.flatnonzero(~finite.all(axis=1))
        raise MetricsError(
            f"{what} has {rows.size} rows with NaN or infinite values (first rows: "
            f"{rows[:5].tolist()}); drop or interpolate them first",
            field=what,
        )
    return np.ascontiguousarray(arr)


def logsumexp_rows(a: F64) -> F64:
    """Row-wise ``log(sum(exp(a), axis=1))`` of an (N, K) array, stable for large magnitudes."""
    top = a.max(axis=1)
    top[~np.isfinite(top)] = 0.0
    out: F64 = np.exp(a - top[:, None]).sum(axis=1)
    np.log(out, out=out)
    out += top
    return out


def _not_pd(k: int | None, detail: str, reg_covar: float) -> MetricsError:
    where = "the tied covariance" if k is None else f"the covariance of component {k}"
    return MetricsError(
        f"{where} is not positive definite ({detail}; reg_covar={reg_covar:g}): {_REMEDY}",
        field="covariances",
    )


def _upper_precision_factor(cov: F64, k: int | None, reg_covar: float, data_scale: float) -> F64:
    d = cov.shape[0]
    try:
        lower = scipy.linalg.cholesky(cov, lower=True, check_finite=False)
    except np.linalg.LinAlgError as err:
        raise _not_pd(k, "Cholesky factorisation failed", reg_covar) from err
    pivots = np.diag(lower) ** 2
    scale = max(float(np.max(np.abs(np.diag(cov)))), data_scale)
    if not np.all(np.isfinite(pivots)) or pivots.min() <= d * np.finfo(np.float64).eps * scale:
        raise _not_pd(k, f"numerically singular, smallest pivot {pivots.min():.3g}", reg_covar)
    inv_lower = scipy.linalg.solve_triangular(lower, np.eye(d), lower=True, check_finite=False)
    return np.ascontiguousarray(inv_lower.T)


def precisions_cholesky_from_covariances(
    cov: F64, covariance_type: str, reg_covar: float, data_scale: float = 0.0
) -> F64:
    """Upper Cholesky factors ``U`` of the precisions (``inv(cov) = U @ U.T``).

    Raises :class:`MetricsError` with a remedy when a covariance is not positive definite, or is so
    close to singular that its precision is meaningless: a Cholesky pivot (a variance, for
    ``diag``) at or below ``D * eps * max(max(diag(cov)), data_scale)``, where ``data_scale`` is
    the largest squared magnitude of the (centred) samples, the resolution of their second moments.
    """
    if covariance_type == "full":
        return np.stack(
            [_upper_precision_factor(c, k, reg_covar, data_scale) for k, c in enumerate(cov)]
        )
    if covariance_type == "tied":
        return _upper_precision_factor(cov, None, reg_covar, data_scale)
    var = cov if covariance_type == "diag" else cov[:, None]
    scale = np.maximum(np.abs(var).max(axis=1), data_scale)
    floor = var.shape[1] * np.finfo(np.float64).eps * scale
    bad = np.flatnonzero(~(var.min(axis=1) > floor) | ~np.isfinite(var).all(axis=1))
    if bad.size:
        raise _not_pd(int(bad[0]), "a variance is zero, negative or not finite", reg_covar)
    return 1.0 / np.sqrt(cov)


def precisions_cholesky_from_precisions(prec: F64, covariance_type: str) -> F64:
    """Upper factors ``U`` with ``prec = U @ U.T`` (a reversed-order Cholesky), as scikit-learn."""

    def one(p: F64, k: int | None) -> F64:
        flipped = p[::-1, ::-1]
        try:
            low = np.linalg.cholesky(flipped)
        except np.linalg.LinAlgError as err:
            where = "tied precision" if k is None else f"precision of component {k}"
            raise MetricsError(
                f"precisions_init: the {where} is not positive definite; pass symmetric "
                "positive-definite precision matrices",
                field="precisions_init",
            ) from err
        return np.ascontiguousarray(low[::-1, ::-1])

    if covariance_type == "full":
        return np.stack([one(p, k) for k, p in enumerate(prec)])
    if covariance_type == "tied":
        return one(prec, None)
    if np.any(prec <= 0.0):
        raise MetricsError("precisions_init must be positive", field="precisions_init")
    return np.sqrt(prec)


def precisions_from_cholesky(prec_chol: F64, covariance_type: str) -> F64:
    """Precision matrices ``U @ U.T`` (full, tied) or ``U**2`` (diag, spherical)."""
    if covariance_type == "full":
        full: F64 = np.matmul(prec_chol, prec_chol.transpose(0, 2, 1))
        return full
    if covariance_type == "tied":
        return prec_chol @ prec_chol.T
    return prec_chol**2


def covariances_from_precisions_cholesky(prec_chol: F64, covariance_type: str) -> F64:
    """Covariances ``inv(U @ U.T) = inv(U).T @ inv(U)``, via triangular solves."""

    def one(u: F64) -> F64:
        inv_u = scipy.linalg.solve_triangular(u, np.eye(u.shape[0]), lower=False)
        cov: F64 = inv_u.T @ inv_u
        return cov

    if covariance_type == "full":
        return np.stack([one(u) for u in prec_chol])
    if covariance_type == "tied":
        return one(prec_chol)
    return 1.0 / prec_chol**2


def log_det_cholesky(prec_chol: F64, covariance_type: str, n_features: int) -> F64 | float:
    """``log det U`` per component: half the log-determinant of the precision."""
    if covariance_type == "full":
        per_full: F64 = np.log(np.diagonal(prec_chol, axis1=1, axis2=2)).sum(axis=1)
        return per_full
    if covariance_type == "tied":
        return float(np.log(np.diag(prec_chol)).sum())
    if covariance_type == "diag":
        per_diag: F64 = np.log(prec_chol).sum(axis=1)
        return per_diag
    return n_features * np.log(prec_chol)


def estimate_log_gaussian_prob(X: F64, means: F64, prec_chol: F64, covariance_type: str) -> F64:
    """Log density of every sample under every component, shape (N, K), no weights.

    ``log N(x | mu_k, Sigma_k) = -0.5 * (D log 2 pi + ||U_k^T (x - mu_k)||^2) + log det U_k``.
    """
    n, d = X.shape
    k = means.shape[0]
    if covariance_type in ("full", "tied"):
        factors = prec_chol if covariance_type == "full" else np.broadcast_to(prec_chol, (k, d, d))
        # One product per row block: [x, 1] @ [[U_1 ... U_K], [-mu_1 U_1 ... -mu_K U_K]].
        stacked = np.empty((d + 1, k * d))
        stacked[:d] = factors.transpose(1, 0, 2).reshape(d, k * d)
        stacked[d] = -np.einsum("kd,kde->ke", means, factors).reshape(k * d)
        maha = np.empty((n, k))
        block = min(_BLOCK, n)
        xb = np.empty((block, d + 1))
        xb[:, d] = 1.0
        yb = np.empty((block, k * d))
        for start in range(0, n, block):
            stop = min(start + block, n)
            m = stop - start
            xb[:m, :d] = X[start:stop]
            y = yb[:m]
            np.matmul(xb[:m], stacked, out=y)
            y3 = y.reshape(m, k, d)
            np.einsum("nkd,nkd->nk", y3, y3, out=maha[start:stop])
    else:
        prec = prec_chol**2 if covariance_type == "diag" else np.outer(prec_chol**2, np.ones(d))
        maha = (means**2 * prec).sum(axis=1) - 2.0 * (X @ (means * prec).T) + (X**2) @ prec.T
    log_det = log_det_cholesky(prec_chol, covariance_type, d)
    out: F64 = -0.5 * (d * math.log(2.0 * math.pi) + maha) + log_det
    return out


_SPARSE_RESP: Final = 1e-12
"""A component's covariance sum may leave out rows whose responsibility is at most this, but only
when the mass left out is at most ``_SPARSE_RESP`` of the component's mass ``nk`` (else that
component takes the dense path): the covariance then changes by at most that fraction of the
largest ``|x|^2`` (x centred), far below the 1e-6 agreement with scikit-learn the tests check. On
separated data most rows drop out of most components (sparse EM)."""


def _blocked_scatter(X: F64, resp: F64) -> F64:
    """(K', D, D) sums ``sum_n r_nj x_n x_n^T`` over all rows, block by block, for the
    responsibilities ``resp`` (N, K') of the components that take the dense path."""
    n, d = X.shape
    sqrt_resp = np.sqrt(resp)
    out = np.zeros((resp.shape[1], d, d))
    block = min(_BLOCK, n)
    buf = np.empty((block, d))
    for start in range(0, n, block):
        stop = min(start + block, n)
        b = buf[: stop - start]
        xs = X[start:stop]
        for j in range(resp.shape[1]):
            np.multiply(xs, sqrt_resp[start:stop, j, None], out=b)
            out[j] += b.T @ b
    return out


def full_covariances(
    X: F64,
    resp: F64,
    nk: F64,
    means: F64,
    reg_covar: float,
    dense_scatter: Callable[[F64], F64] | None = None,
) -> F64:
    """(K, D, D) covariances of a ``full`` mixture from responsibilities ``resp`` (N, K), masses
    ``nk`` and ``means``: a component whose responsibilities are sparse (``_SPARSE_RESP``) sums
    over its active rows only; the others over all rows with ``dense_scatter`` (responsibilities
    (N, K') -> (K', D, D) scatter sums; by default row blocks in this thread)."""
    n, d = X.shape
    k = means.shape[0]
    cov = np.zeros((k, d, d))
    active = resp > _SPARSE_RESP
    dense: list[int] = []
    for j in range(k):
        rows = np.flatnonzero(active[:, j])
        kept = resp[rows, j]
        if rows.size > n // 2 or nk[j] - kept.sum() > _SPARSE_RESP * nk[j]:
            dense.append(j)
            continue
        b = X[rows] * np.sqrt(kept)[:, None]
        cov[j] = b.T @ b  # numpy routes A.T @ A to a symmetric rank-k update
    if dense:
        scatter = dense_scatter or functools.partial(_blocked_scatter, X)
        cov[dense] = scatter(resp[:, dense])
    cov /= nk[:, None, None]
    cov -= means[:, :, None] * means[:, None, :]
    cov[:, np.arange(d), np.arange(d)] += reg_covar
    return cov


def masses_and_means(X: F64, resp: F64) -> tuple[F64, F64]:
    """Component masses ``nk`` (K,), with ``10 * eps`` added (as scikit-learn) so that empty
    components do not divide by zero, and means (K, D)."""
    nk = resp.sum(axis=0) + 10.0 * np.finfo(np.float64).eps
    means = (resp.T @ X) / nk[:, None]
    return nk, means


def estimate_parameters(
    X: F64, resp: F64, reg_covar: float, covariance_type: str
) -> tuple[F64, F64, F64]:
    """M-step: component masses ``nk`` (K,), means (K, D) and covariances from responsibilities.

    ``X`` (N, D) should be centred on its mean (see the module notes). ``nk`` has ``10 * eps``
    added (as scikit-learn), so empty components do not divide by zero.
    """
    nk, means = masses_and_means(X, resp)
    d = X.shape[1]
    if covariance_type == "full":
        cov = full_covariances(X, resp, nk, means, reg_covar)
    elif covariance_type == "tied":
        cov = (X.T @ X - (nk * means.T) @ means) / nk.sum()
        cov = 0.5 * (cov + cov.T)
        cov[np.arange(d), np.arange(d)] += reg_covar
    else:
        diag = (resp.T @ (X * X)) / nk[:, None] - means**2 + reg_covar
        cov = diag if covariance_type == "diag" else diag.mean(axis=1)
    return nk, means, cov
