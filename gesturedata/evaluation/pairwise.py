"""Comparisons: the leakage (memorisation) check and the pairwise table of systems.

Leakage: for every unit of a system, its Euclidean distance (radians, over the L*J values) to the
nearest unit of the human train part. The threshold comes from new motion of the train speakers:
the last 30 % of every train recording, in time, against the first 70 % (a seen speaker's new
motion lies this far from what they did before). A system whose median distance is below half of
that reproduces its training data: it is flagged. (Calibrating on the held-out test speaker
instead flagged new motion of a seen speaker, which lies closer than another person's.) The
fraction of its units within 1e-6 rad of a training unit (copies) is reported too.

Pairwise: for systems A and B, the paired-bootstrap differences ``FGD_A[b] - FGD_B[b]`` (the same
test and system draws for both, shifted so their mean is the observed difference) give an
interval and a two-sided bootstrap p value ``min(1, 2 (k + 1) / (B + 1))`` with
``k = min(#{d <= 0}, #{d >= 0})`` (never 0: the smallest p B draws can give); Holm's step-down
procedure over all pairs decides which differences are distinguishable from
noise at ``alpha``.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from typing import Any

import numpy as np

from gesturedata.evaluation.document import Diversity, MemorisationRecord, PairwiseRow
from gesturedata.metrics.stats.correction import holm_rejections
from gesturedata.types import F64

__all__ = [
    "HOLDOUT_FRACTION",
    "MEMORISATION_FRACTION",
    "holdout_units",
    "holm",
    "mean_pairwise_distance",
    "memorisation",
    "nearest_distances",
    "pairwise_table",
]


def nearest_distances(a: F64, b: F64, *, chunk: int = 512) -> F64:
    """(len(a),) Euclidean distance from each row of ``a`` to its nearest row of ``b``."""
    b2 = np.einsum("ij,ij->i", b, b)
    out = np.empty(a.shape[0])
    for lo in range(0, a.shape[0], chunk):
        x = a[lo : lo + chunk]
        d2 = np.einsum("ij,ij->i", x, x)[:, None] + b2[None, :] - 2.0 * x @ b.T
        out[lo : lo + chunk] = np.sqrt(np.maximum(d2.min(axis=1), 0.0))
    return out


#: A system is flagged when its median distance to the train part is below this fraction of the
#: median distance of new motion of the train speakers (their time-blocked hold-out).
MEMORISATION_FRACTION = 0.5
#: Share of every train recording (its end, in time) held out to calibrate the flag.
HOLDOUT_FRACTION = 0.3


def holdout_units(split: Any, length: int) -> tuple[F64, F64]:
    """Units of the first 70 % and of the last 30 % (in time) of every train recording.

    Returns
    -------
    early, late
        (N1, L*J), (N2, L*J) rad: ``late`` is new motion of the train speakers, ``early`` what
        it is compared with.
    """
    from gesturedata.dataset.units import cut_units
    from gesturedata.evaluation.split import _subset, _tail_mask

    early: list[F64] = []
    late: list[F64] = []
    for traj in split.train.values():
        tail = _tail_mask(traj.segment_ids(), HOLDOUT_FRACTION)
        for part, keep in ((early, ~tail), (late, tail)):
            sub = _subset(traj, keep)
            if sub.n_frames >= length:
                u = cut_units(sub, length=length, stride=length)[0]
                if u.n_units:
                    part.append(u.flat().astype(np.float64))
    width = split.train_units.flat().shape[1]
    return tuple(  # type: ignore[return-value]
        np.concatenate(p) if p else np.zeros((0, width)) for p in (early, late)
    )


def memorisation(system: F64, train: F64, calibration: F64) -> MemorisationRecord:
    """Leakage check of one system's units (N, L*J) against the human train part.

    Parameters
    ----------
    system
        (N, L*J) the system's units, rad.
    train
        (M, L*J) the human train units.
    calibration
        Nearest-neighbour distances (rad) of new motion of the train speakers (the last 30 % of
        every train recording) to the rest of it (:func:`holdout_units`): how far motion that
        was not copied lies from what the speakers did before.

    Returns
    -------
    dict
        ``median_nn_to_train``, ``median_nn_new_motion`` (the calibration's median),
        ``threshold`` (:data:`MEMORISATION_FRACTION` of it), ``ratio``, ``copies`` (fraction of
        units within 1e-6 rad of a train unit), ``flagged``, ``statement``.
    """
    d_train = nearest_distances(system, train)
    ref = float(np.median(calibration)) if calibration.size else float("nan")
    threshold = MEMORISATION_FRACTION * ref
    med = float(np.median(d_train))
    flagged = bool(med < threshold)
    return {
        "median_nn_to_train": med,
        "median_nn_new_motion": ref,
        "threshold": threshold,
        "ratio": med / ref if ref > 0 else float("nan"),
        "copies": float(np.mean(d_train < 1e-6)),
        "flagged": flagged,
        "statement": (
            f"closer to its training data (median nearest neighbour {med:.3g} rad) than half "
            f"the distance of new motion of the train speakers ({ref:.3g} rad): it may "
            "reproduce its training units"
            if flagged
            else f"no sign of memorisation ({med:.3g} rad; new motion of the train speakers "
            f"{ref:.3g} rad)"
        ),
    }


def mean_pairwise_distance(x: F64) -> Diversity:
    """Diversity: the mean Euclidean distance (rad, over all values of an item) between every
    pair of distinct items of ``x`` (N, D)."""
    n = int(x.shape[0])
    if n < 2:
        return {"mean_pairwise_distance": float("nan"), "items": n}
    sq = np.einsum("ij,ij->i", x, x)
    d2 = sq[:, None] + sq[None, :] - 2.0 * x @ x.T
    iu = np.triu_indices(n, k=1)
    return {
        "mean_pairwise_distance": float(np.sqrt(np.maximum(d2[iu], 0.0)).mean()),
        "items": n,
    }


def holm(p_values: list[float], alpha: float) -> list[bool]:
    """Holm's step-down rejections for ``p_values`` at family-wise level ``alpha``
    (:func:`gesturedata.metrics.stats.correction.holm_rejections`)."""
    return [bool(x) for x in holm_rejections(p_values, alpha)]


def pairwise_table(boot: Mapping[str, F64], point: Mapping[str, float], *,
                   alpha: float = 0.05) -> list[PairwiseRow]:  # fmt: skip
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
    rows: list[PairwiseRow] = []
    for a, b in itertools.combinations(list(boot), 2):
        d = np.asarray(boot[a]) - np.asarray(boot[b])
        d = d - (d.mean() - (point[a] - point[b]))  # shift out the resampling bias
        # (k + 1) / (B + 1): the smallest p a bootstrap of B draws can honestly give
        n_b = d.shape[0]
        k = min(int(np.sum(d <= 0)), int(np.sum(d >= 0)))
        p = float(min(1.0, 2.0 * (k + 1) / (n_b + 1)))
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
