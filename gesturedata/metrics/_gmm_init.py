"""Initial responsibilities for EM: seeded k-means (Lloyd), k-means++ seeding, random.

All functions take a :class:`numpy.random.Generator`; the same generator state gives the same
result. Arrays: ``X`` (N, D) float64 samples, responsibilities (N, K) rows summing to one.

References
----------
D. Arthur and S. Vassilvitskii, "k-means++: the advantages of careful seeding", SODA 2007
(the greedy variant with ``2 + log K`` candidates per step).
"""

from __future__ import annotations

import math
from typing import Final

import numpy as np

from gesturedata.types import F64, I64

__all__ = ["INIT_METHODS", "initial_responsibilities", "kmeans", "kmeans_plusplus"]


INIT_METHODS: Final = ("kmeans", "k-means++", "random", "random_from_data")


def _sq_dist(X: F64, x_sq: F64, centers: F64) -> F64:
    """Squared Euclidean distances (N, C), clamped at zero against round-off."""
    d2: F64 = x_sq[:, None] - 2.0 * (X @ centers.T) + (centers**2).sum(axis=1)[None, :]
    np.maximum(d2, 0.0, out=d2)
    return d2


def kmeans_plusplus(X: F64, n_clusters: int, rng: np.random.Generator) -> I64:
    """Indices (K,) of ``n_clusters`` distinct seed rows chosen by greedy k-means++."""
    n = X.shape[0]
    x_sq = (X**2).sum(axis=1)
    trials = 2 + int(math.log(n_clusters))
    chosen = [int(rng.integers(n))]
    closest = _sq_dist(X, x_sq, X[chosen])[:, 0]
    for _ in range(1, n_clusters):
        total = closest.sum()
        if total <= 0.0:  # every point sits on a chosen seed: take unchosen rows at random
            rest = np.setdiff1d(np.arange(n), chosen)
            chosen.append(int(rng.choice(rest)))
            closest = np.minimum(closest, _sq_dist(X, x_sq, X[chosen[-1:]])[:, 0])
            continue
        cumulative = np.cumsum(closest)
        picks = np.searchsorted(cumulative, rng.random(trials) * total, side="right")
        picks = np.minimum(picks, n - 1)
        cand = np.minimum(closest[:, None], _sq_dist(X, x_sq, X[picks]))
        best = int(np.argmin(cand.sum(axis=0)))
        chosen.append(int(picks[best]))
        closest = cand[:, best]
    return np.asarray(chosen, dtype=np.int64)


def kmeans(
    X: F64, n_clusters: int, rng: np.random.Generator, *, max_iter: int = 100, tol: float = 1e-4
) -> I64:
    """Labels (N,) of Lloyd's k-means from k-means++ seeds.

    Stops when no label changes or the centres move less than ``tol`` times the mean feature
    variance (squared). An empty cluster is re-seeded at the point farthest from its centre.
    """
    n = X.shape[0]
    x_sq = (X**2).sum(axis=1)
    centers = X[kmeans_plusplus(X, n_clusters, rng)].copy()
    threshold = tol * float(X.var(axis=0).mean())
    labels = np.full(n, -1, dtype=np.int64)
    for _ in range(max_iter):
        d2 = _sq_dist(X, x_sq, centers)
        new_labels = d2.argmin(axis=1)
        if np.array_equal(new_labels, labels):
            break
        labels = new_labels
        counts = np.bincount(labels, minlength=n_clusters)
        sums = np.zeros_like(centers)
        np.add.at(sums, labels, X)
        empty = np.flatnonzero(counts == 0)
        if empty.size:
            far = np.argsort(d2[np.arange(n), labels])[::-1][: empty.size]
            sums[empty] = X[far]
            counts[empty] = 1
            labels[far] = empty
        new_centers = sums / counts[:, None]
        shift = float(((new_centers - centers) ** 2).sum())
        centers = new_centers
        if shift <= threshold:
            labels = _sq_dist(X, x_sq, centers).argmin(axis=1)
            break
    return labels


def initial_responsibilities(
    X: F64, n_components: int, method: str, rng: np.random.Generator
) -> F64:
    """Responsibilities (N, K) to start EM from, by ``method`` (one of :data:`INIT_METHODS`)."""
    n = X.shape[0]
    resp = np.zeros((n, n_components))
    if method == "kmeans":
        resp[np.arange(n), kmeans(X, n_components, rng)] = 1.0
    elif method == "k-means++":
        resp[kmeans_plusplus(X, n_components, rng), np.arange(n_components)] = 1.0
    elif method == "random":
        resp = rng.uniform(size=(n, n_components))
        resp /= resp.sum(axis=1, keepdims=True)
    else:
        resp[rng.choice(n, size=n_components, replace=False), np.arange(n_components)] = 1.0
    return resp
