"""Baselines on the same FFT features: nearest centroid and k-nearest neighbours (Euclidean).

Both are the prototype classifiers Yan et al.'s introduction sets the LAN against: nearest centroid
uses the same class centres as the LAN's attractors (Remark 3) but no dynamics; k-NN keeps every
demonstration.

References
----------
Yan et al. (2012), section I (prototype-based classifiers: KNN, LVQ, SOM, ART).
"""

from __future__ import annotations

import numpy as np

from gesturedata.errors import RecognitionError
from gesturedata.types import F64, I64

__all__ = ["knn_predict", "nearest_centroid_predict", "pairwise_distances"]


def pairwise_distances(a: F64, b: F64) -> F64:
    """(A, B) Euclidean distances between the rows of ``a`` (A, n) and ``b`` (B, n)."""
    a = np.atleast_2d(np.asarray(a, dtype=np.float64))
    b = np.atleast_2d(np.asarray(b, dtype=np.float64))
    if a.shape[1] != b.shape[1]:
        raise RecognitionError(
            f"feature length {a.shape[1]} does not match the model's {b.shape[1]}",
            field="features",
            value=a.shape[1],
        )
    d2 = (a * a).sum(1)[:, None] - 2.0 * a @ b.T + (b * b).sum(1)[None, :]
    out: F64 = np.sqrt(np.maximum(d2, 0.0))
    return out


def nearest_centroid_predict(x: F64, centres: F64) -> tuple[I64, F64]:
    """Class index of the nearest centre.

    Parameters
    ----------
    x
        (B, n) features.
    centres
        (m, n) class centres.

    Returns
    -------
    index, distances
        (B,) int64 nearest centre, (B, m) distances to every centre.
    """
    d = pairwise_distances(x, centres)
    return np.argmin(d, axis=1).astype(np.int64), d


def knn_predict(x: F64, demos: F64, demo_labels: I64, n_classes: int, k: int = 3) -> I64:
    """Majority vote of the ``k`` nearest demonstrations (ties go to the class with nearer ones).

    Parameters
    ----------
    x
        (B, n) features.
    demos
        (N, n) demonstration features.
    demo_labels
        (N,) int class index of each demonstration, in ``0 … n_classes − 1``.
    n_classes
        Number of classes m.
    k
        Neighbours voting (clipped to N).

    Returns
    -------
    ndarray
        (B,) int64 class index.
    """
    if isinstance(k, bool) or int(k) != k or k < 1:
        raise RecognitionError(f"k must be a positive integer, got {k!r}", field="k", value=k)
    d = pairwise_distances(x, demos)
    kk = min(int(k), demos.shape[0])
    order = np.argsort(d, axis=1, kind="stable")[:, :kk]
    votes = np.zeros((d.shape[0], n_classes))
    labels = np.asarray(demo_labels)[order]  # (B, k)
    np.add.at(votes, (np.arange(d.shape[0])[:, None], labels), 1.0)
    # break ties toward the nearest neighbour: a tiny bonus decreasing with rank
    np.add.at(votes, (np.arange(d.shape[0])[:, None], labels), 1e-6 / (1.0 + np.arange(kk)))
    out: I64 = np.argmax(votes, axis=1).astype(np.int64)
    return out
