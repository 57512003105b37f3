"""Comparisons: the leakage (memorisation) check and the pairwise table of systems.

Leakage: for every unit of a system, its Euclidean distance (radians, over the L*J values) to the
nearest unit of the human train part and to the nearest unit of the human test part. A system
whose units lie closer to the train part than the human test units do (median nearest-neighbour
distance below the test part's own) reproduces its training data rather than the motion's
distribution: it is flagged. The fraction of its units within 1e-6 rad of a training unit
(copies) is reported too.

Pairwise: for systems A and B, the paired-bootstrap differences ``FGD_A[b] - FGD_B[b]`` (the same
test and system draws for both, shifted so their mean is the observed difference) give an
interval and a two-sided bootstrap p value ``min(1, 2 * min(P(d <= 0), P(d >= 0)))``; Holm's
step-down procedure over all pairs decides which differences are distinguishable from
noise at ``alpha``.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["holm", "memorisation", "nearest_distances", "pairwise_table"]

F64 = NDArray[np.float64]


def nearest_distances(a: F64, b: F64, *, chunk: int = 512) -> F64:
    """(len(a),) Euclidean distance from each row of ``a`` to its nearest row of ``b``."""
    b2 = np.einsum("ij,ij->i", b, b)
    out = np.empty(a.shape[0])
    for lo in range(0, a.shape[0], chunk):
        x = a[lo : lo + chunk]
        d2 = np.einsum("ij,ij->i", x, x)[:, None] + b2[None, :] - 2.0 * x @ b.T
        out[lo : lo + chunk] = np.sqrt(np.maximum(d2.min(axis=1), 0.0))
    return out


def memorisation(system: F64, train: F64, test: F64, test_to_train: F64) -> dict[str, Any]:
    """Leakage check of one system's units (N, L*J) against the human train and test parts.

    ``test_to_train`` is :func:`nearest_distances` of the test units to the train units.
    """
    d_train = nearest_distances(system, train)
    d_test = nearest_distances(system, test)
    ref = float(np.median(test_to_train))
    med = float(np.median(d_train))
    flagged = bool(med < ref)
    return {
        "median_nn_to_train": med,
        "median_nn_to_test": float(np.median(d_test)),
        "median_nn_test_to_train": ref,
        "ratio": med / ref if ref > 0 else float("nan"),
        "copies": float(np.mean(d_train < 1e-6)),
        "flagged": flagged,
        "statement": (
            f"closer to its training data (median nearest neighbour {med:.3g} rad) than the "
            f"human test part is ({ref:.3g} rad): it may reproduce its training units"
            if flagged
            else f"no sign of memorisation ({med:.3g} rad vs {ref:.3g} rad)"
        ),
    }


def holm(p_values: list[float], alpha: float) -> list[bool]:
    """Holm's step-down rejections for ``p_values`` at family-wise level ``alpha``."""
    m = len(p_values)
    order = np.argsort(p_values, kind="stable")
    reject = [False] * m
    for rank, i in enumerate(order):
        if p_values[i] <= alpha / (m - rank):
            reject[i] = True
        else:
            break
    return reject


def pairwise_table(boot: Mapping[str, F64], point: Mapping[str, float], *,
                   alpha: float = 0.05) -> list[dict[str, Any]]:  # fmt: skip
    """Every pair of systems: difference, 95 % interval, bootstrap p, Holm decision.

    Parameters
    ----------
    boot
        System → (B,) paired bootstrap FGDs (the same draws for every system).
    point
        System → point FGD.
    alpha
        Family-wise level.
    """
    rows: list[dict[str, Any]] = []
    for a, b in itertools.combinations(list(boot), 2):
        d = np.asarray(boot[a]) - np.asarray(boot[b])
        d = d - (d.mean() - (point[a] - point[b]))  # shift out the resampling bias
        p = float(min(1.0, 2.0 * min(np.mean(d <= 0), np.mean(d >= 0))))
        lo, hi = np.percentile(d, [2.5, 97.5])
        rows.append({"a": a, "b": b, "difference": float(point[a] - point[b]),
                     "ci95": [float(lo), float(hi)], "p_bootstrap": p})  # fmt: skip
    decisions = holm([r["p_bootstrap"] for r in rows], alpha)
    for r, rej in zip(rows, decisions, strict=True):
        r["distinguishable"] = rej
        r["decision"] = (
            (
                f"{r['a']} closer to the human test part"
                if r["difference"] < 0
                else f"{r['b']} closer to the human test part"
            )
            if rej
            else "not distinguishable from noise"
        )
        r["correction"] = "holm"
        r["alpha"] = alpha
    return rows
