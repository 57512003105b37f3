"""Pooling the folds of a cross-validated evaluation: per-system scores with the speaker as the
unit, the battery in every fold, rank agreement, and pairwise decisions that hold in every fold.

With leave-one-speaker-out, each fold holds one speaker out, trains the generators on the others
and scores every system against the held-out speaker (:func:`~gesturedata.evaluation.
evaluate_systems`). Pooled over folds:

- a system's score is the mean of its fold scores; its 95 % interval is Student's t over the
  folds (``mean ± t(0.975, k − 1) · sd / √k``): the speaker, not the window, is the unit, so the
  interval says how much the score moves with the person scored against;
- a space is fit to rank systems when it passes the sanity battery in every fold;
- ``rank_agreement`` is the mean Kendall τ-b between the rankings of every two folds;
- a pair of systems whose difference changes sign between folds is *unresolved*; a pair is
  *distinguishable* only when the difference has one sign in every fold and every fold's own
  Holm-corrected block-bootstrap test rejects (an intersection–union test: its level is at most
  each fold's, α, without a further correction); otherwise it is not distinguishable.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from typing import Any, TypeVar, cast

import numpy as np

from gesturedata.evaluation.document import (
    FoldRecord,
    FoldSystemScores,
    MemorisationRecord,
    MetricsDocument,
    PairwiseRow,
    PooledFolds,
    PooledSanity,
    ProtocolRecord,
    RankAgreement,
    SanityVerdict,
    ScoreSummary,
    SpaceRecord,
    SplitDescription,
    SystemRecord,
)
from gesturedata.evaluation.evaluate import EvaluationResult

__all__ = ["cross_validated_document", "kendall_tau_b", "pool_folds", "t_interval"]


def kendall_tau_b(x: Sequence[float], y: Sequence[float]) -> float:
    """Kendall's τ-b of two equally long sequences (ties counted as in scipy's ``kendalltau``);
    NaN when either is constant."""
    a, b = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    i, j = np.triu_indices(a.size, k=1)
    da, db = np.sign(a[i] - a[j]), np.sign(b[i] - b[j])
    n0 = float(i.size)
    ta = float(np.sum(da == 0))
    tb = float(np.sum(db == 0))
    denom = np.sqrt((n0 - ta) * (n0 - tb))
    return float(np.sum(da * db) / denom) if denom > 0 else float("nan")


def t_interval(values: Sequence[float], level: float = 0.95) -> list[float]:
    """Student's t interval of the mean of ``values`` (the folds), [lo, hi]; NaN for fewer
    than two values."""
    v = np.asarray(values, dtype=np.float64)
    if v.size < 2:
        return [float("nan"), float("nan")]
    from scipy.stats import t

    half = float(t.ppf(0.5 + level / 2.0, v.size - 1)) * float(v.std(ddof=1)) / np.sqrt(v.size)
    return [float(v.mean() - half), float(v.mean() + half)]


_Shape = TypeVar("_Shape", bound=Mapping[str, Any])


def _numeric_mean(dicts: Sequence[_Shape]) -> _Shape:
    """Key-wise mean of the numbers of ``dicts`` (nested dicts recursively; other values from the
    first): a record of the first's shape, its keys in its order."""
    out = {k: _mean_value(v, [d.get(k) for d in dicts]) for k, v in dicts[0].items()}
    return cast(_Shape, out)  # the first's keys, each value of the first's kind


def _mean_value(first: Any, values: Sequence[Any]) -> Any:
    """The mean of ``values`` (the folds' values of one key) where ``first`` is a number, the
    key-wise mean where it is a mapping, else ``first``."""
    if isinstance(first, Mapping):
        return _numeric_mean([x for x in values if isinstance(x, Mapping)])
    if isinstance(first, (int, float)) and not isinstance(first, bool):
        nums = [float(x) for x in values if isinstance(x, (int, float)) and x == x]
        return float(np.mean(nums)) if nums else float("nan")
    return first


def _pooled_fgd(per_fold: list[ScoreSummary], names: list[str]) -> ScoreSummary:
    values = [float(f["mean"]) for f in per_fold]
    if len(values) == 1:
        out = per_fold[0].copy()
        out["fold_values"] = values
        out["n_folds"] = 1
        out["interval"] = "block bootstrap within the fold"
        return out
    lo, hi = t_interval(values)
    return {
        "mean": float(np.mean(values)),
        "fold_values": values,
        "folds": names,
        "sd_over_folds": float(np.std(values, ddof=1)),
        "ci95": [max(lo, 0.0), max(hi, 0.0)],
        "n_folds": len(values),
        "interval": "Student's t over folds (the held-out speaker is the unit)",
        "fold_ci95": [list(f["ci95"]) for f in per_fold],
        "matched_n": [_fold_n(f.get("matched_n")) for f in per_fold],
    }


def _fold_n(value: int | list[int] | None) -> int:
    """A fold's own ``matched_n`` (an int within a fold; 0 where there is none)."""
    return int(value) if isinstance(value, int) else 0


def _pool_system(name: str, entries: list[tuple[str, SystemRecord]], default_space: str
                 ) -> SystemRecord:  # fmt: skip
    folds = [f for f, _ in entries]
    docs = [d for _, d in entries]
    out = docs[0].copy()
    if all("effectors" in d for d in docs):
        out["effectors"] = _numeric_mean([d["effectors"] for d in docs])
    if all("head" in d for d in docs):
        out["head"] = _numeric_mean([d["head"] for d in docs])
    if all("duration_s" in d for d in docs):
        out["duration_s"] = float(np.mean([d["duration_s"] for d in docs]))
    if all("fps" in d for d in docs):
        out["fps"] = float(np.mean([d["fps"] for d in docs]))
    if all("n_units" in d for d in docs):
        out["n_units"] = float(np.mean([d["n_units"] for d in docs]))
    if len(docs) > 1:
        out["table1_folds"] = {f: {"effectors": d.get("effectors"), "head": d.get("head")}
                               for f, d in entries}  # fmt: skip
    spaces = set.intersection(*(set(d.get("fgd_spaces", {})) for d in docs))
    out["fgd_spaces"] = {
        s: _pooled_fgd([d["fgd_spaces"][s] for d in docs], folds) for s in sorted(spaces)
    }
    if default_space in out["fgd_spaces"]:
        out["fgd"] = out["fgd_spaces"][default_space].copy()
        out["fgd"]["space"] = default_space
    if all("diversity" in d for d in docs):
        vals = [float(d["diversity"]["mean_pairwise_distance"]) for d in docs]
        out["diversity"] = {"mean_pairwise_distance": float(np.mean(vals)), "fold_values": vals}
    mems = [d["memorisation"] for d in docs if "memorisation" in d]
    if len(mems) == len(docs):
        out["memorisation"] = _pooled_memorisation(folds, mems)
    out["n_folds"] = len(docs)
    return out


def _pooled_memorisation(folds: list[str], mems: list[MemorisationRecord]) -> MemorisationRecord:
    """The leakage check over folds: the folds' numbers averaged, flagged when flagged in any
    fold (the statement says in which), every fold's check."""
    flagged = [f for f, m in zip(folds, mems, strict=True) if m.get("flagged")]
    out = _numeric_mean(mems)
    out["flagged"] = bool(flagged)
    out["flagged_in_folds"] = flagged
    out["per_fold"] = dict(zip(folds, mems, strict=True))
    if flagged and len(mems) > 1:
        out["statement"] = (
            f"flagged in {len(flagged)} of {len(mems)} folds ({', '.join(flagged)}): "
            + str(mems[folds.index(flagged[0])].get("statement", ""))
        )
    return out


def _pool_sanity(
    fold_names: list[str], per_fold: list[dict[str, SanityVerdict]]
) -> dict[str, PooledSanity]:
    out: dict[str, PooledSanity] = {}
    spaces = sorted(set().union(*(set(s) for s in per_fold)))
    for s in spaces:
        docs = [(f, d.get(s)) for f, d in zip(fold_names, per_fold, strict=True)]
        failed = [
            f"fold {f}: {reason}"
            for f, d in docs
            for reason in ((d or {}).get("failed") or (["not run"] if d is None else []))
        ]
        out[s] = {
            "passed": all(bool((d or {}).get("passed")) for _, d in docs),
            "failed": failed,
            "folds_passed": [f for f, d in docs if (d or {}).get("passed")],
            "per_fold": {f: d for f, d in docs},
        }
    return out


def _pool_pairwise(fold_names: list[str], tables: list[list[PairwiseRow]], alpha: float
                   ) -> list[PairwiseRow]:  # fmt: skip
    by_pair: dict[tuple[str, str], list[PairwiseRow]] = {}
    for table in tables:
        for r in table:
            by_pair.setdefault((r["a"], r["b"]), []).append(r)
    rows: list[PairwiseRow] = []
    for (a, b), rs in by_pair.items():
        if len(rs) != len(tables):
            continue
        diffs = [float(r["difference"]) for r in rs]
        signs = {int(np.sign(d)) for d in diffs} - {0}  # an exact tie takes neither side
        every = all(bool(r["distinguishable"]) for r in rs)
        if len(tables) == 1:
            rows.append({**rs[0], "fold_differences": diffs})
            continue
        if len(signs) > 1:
            decision, dist = "unresolved: the difference changes sign between folds", False
        elif every:
            closer = a if diffs[0] < 0 else b
            decision, dist = f"{closer} closer to the held-out speaker in every fold", True
        else:
            n_rej = sum(bool(r["distinguishable"]) for r in rs)
            decision = (
                f"not distinguishable: same sign in every fold, distinguishable (Holm) in "
                f"{n_rej} of {len(rs)}"
            )
            dist = False
        rows.append({
            "a": a,
            "b": b,
            "difference": float(np.mean(diffs)),
            "fold_differences": diffs,
            "folds": fold_names,
            "ci95": t_interval(diffs),
            "p_bootstrap": float(max(r["p_bootstrap"] for r in rs)),
            "fold_p_bootstrap": [float(r["p_bootstrap"]) for r in rs],
            "fold_distinguishable": [bool(r["distinguishable"]) for r in rs],
            "distinguishable": dist,
            "unresolved": len(signs) > 1,
            "decision": decision,
            "correction": "holm within each fold; intersection-union across folds",
            "alpha": alpha,
        })  # fmt: skip
    return rows


def _rank_agreement(
    fold_names: list[str], systems_per_fold: list[dict[str, SystemRecord]], space: str
) -> RankAgreement:
    common = sorted(
        set.intersection(*({n for n, d in s.items() if space in d.get("fgd_spaces", {})}
                           for s in systems_per_fold))
    )  # fmt: skip
    scores = [[float(s[n]["fgd_spaces"][space]["mean"]) for n in common] for s in systems_per_fold]
    taus = {
        f"{fold_names[i]} vs {fold_names[j]}": kendall_tau_b(scores[i], scores[j])
        for i, j in itertools.combinations(range(len(scores)), 2)
    }
    vals = [v for v in taus.values() if v == v]
    return {
        "mean_kendall_tau": float(np.mean(vals)) if vals else float("nan"),
        "pairs": taus,
        "systems": common,
        "rankings": {
            f: [common[k] for k in np.argsort(sc, kind="stable")]
            for f, sc in zip(fold_names, scores, strict=True)
        },
    }


def _fold_doc(name: str, desc: SplitDescription, r: EvaluationResult) -> FoldRecord:
    """One entry of ``folds`` (:func:`pool_folds`): the fold's speakers, split, protocol numbers,
    per-space scores of every system that ran, sanity and pairwise tables."""
    return {
        "name": name,
        "test_speakers": list(desc.get("test_speakers", [])),
        "train_speakers": list(desc.get("train_speakers", [])),
        "split": desc,
        "matched_n": r.protocol.get("matched_n"),
        "n_boot": r.protocol.get("n_boot"),
        "noise_floor": r.protocol.get("noise_floor"),
        "test_diversity": r.protocol.get("test_diversity"),
        "systems": {n: _fold_scores(d) for n, d in r.systems.items() if d.get("status") == "ok"},
        "sanity": r.sanity,
        "pairwise": r.pairwise_spaces,
    }  # fmt: skip


def _fold_scores(d: SystemRecord) -> FoldSystemScores:
    """One system's entry of a fold's ``systems``: FGD and interval per space, diversity."""
    scores = d.get("fgd_spaces", {})
    diversity = d.get("diversity")
    return {
        "fgd": {s: v["mean"] for s, v in scores.items()},
        "fgd_ci95": {s: v["ci95"] for s, v in scores.items()},
        "diversity": None if diversity is None else diversity.get("mean_pairwise_distance"),
    }


def pool_folds(
    folds: Sequence[tuple[SplitDescription, EvaluationResult]], *, default_space: str, alpha: float
) -> PooledFolds:
    """Pool per-fold evaluations (module docstring).

    Parameters
    ----------
    folds
        ``(split description, EvaluationResult)`` per fold.
    default_space, alpha
        The protocol's default space and family-wise level.

    Returns
    -------
    PooledFolds
        ``systems`` (pooled, each with ``n_folds``), ``sanity`` (per space: ``passed`` in every
        fold, ``failed`` with the fold named, ``per_fold``), ``pairwise`` (default space, when it
        passes), ``pairwise_spaces``, ``rank_agreement`` (default space) and
        ``rank_agreement_spaces``, and ``folds`` (one entry per fold: ``test_speakers``,
        ``systems.NAME.fgd`` per space, ``sanity``, ``matched_n``, ``n_boot``).
    """
    names = [
        ",".join(d.get("test_speakers", [])) if d.get("n_folds", 1) > 1 else d.get("method", "")
        for d, _ in folds
    ]
    results = [r for _, r in folds]
    all_systems = list(dict.fromkeys(n for r in results for n in r.systems))
    systems: dict[str, SystemRecord] = {}
    for n in all_systems:
        entries = [
            (f, r.systems[n]) for f, r in zip(names, results, strict=True)
            if r.systems.get(n, {}).get("status") == "ok"
        ]  # fmt: skip
        if entries:
            systems[n] = _pool_system(n, entries, default_space)
        else:
            systems[n] = next(r.systems[n] for r in results if n in r.systems)
    sanity = _pool_sanity(names, [r.sanity for r in results])
    spaces = sorted(set.intersection(*(set(r.spaces) for r in results)))
    # without the battery (--no-sanity) every space ranks, as within a fold
    battery_ran = any(r.sanity for r in results)
    ranking_spaces = [s for s in spaces if not battery_ran or (s in sanity and sanity[s]["passed"])]
    pairwise_spaces = {
        s: _pool_pairwise(names, [r.pairwise_spaces.get(s, []) for r in results], alpha)
        for s in ranking_spaces
    }
    ok_spaces = [s for s in spaces if all(r.spaces[s].get("status") == "ok" for r in results)]
    agreement = (
        {s: _rank_agreement(names, [r.systems for r in results], s) for s in ok_spaces}
        if len(results) > 1
        else {}
    )
    fold_docs = [_fold_doc(f, desc, r) for (desc, r), f in zip(folds, names, strict=True)]
    return {
        "systems": systems,
        "sanity": sanity,
        "pairwise": pairwise_spaces.get(default_space, []),
        "pairwise_spaces": pairwise_spaces,
        "ranking_spaces": ranking_spaces,
        "rank_agreement": (
            agreement[default_space]["mean_kendall_tau"] if default_space in agreement else None
        ),
        "rank_agreement_spaces": agreement,
        "folds": fold_docs,
    }


def cross_validated_document(
    folds: Sequence[tuple[SplitDescription, EvaluationResult]], *, default_space: str, alpha: float
) -> MetricsDocument:
    """The metrics document of a (possibly one-fold) evaluation: :func:`pool_folds` plus the
    protocol of the folds, as ``evaluate`` and ``report`` write it.

    Parameters
    ----------
    folds
        ``(split description, EvaluationResult)`` per fold, in fold order.
    default_space, alpha
        The protocol's default space and family-wise level.

    Returns
    -------
    MetricsDocument
        ``systems``, ``protocol`` (the first fold's, with ``split`` naming every fold,
        ``scheme``, ``n_folds``, ``folds``, ``matched_n`` per fold, ``rank_agreement`` and
        ``pooling``), ``sanity``, ``spaces`` (with ``fold_status``), ``pairwise``,
        ``pairwise_spaces``, ``parameters`` and ``folds``.
    """
    pooled = pool_folds(folds, default_space=default_space, alpha=alpha)
    descs = [d for d, _ in folds]
    results = [r for _, r in folds]
    first = results[0]
    protocol: ProtocolRecord = first.protocol.copy()
    many = len(results) > 1
    # assigned in this order, the pooled keys follow the fold's own in metrics.json
    protocol["split"] = {**descs[0], "folds": descs}
    protocol["scheme"] = descs[0].get("scheme")
    protocol["n_folds"] = len(results)
    protocol["folds"] = [f["name"] for f in pooled["folds"]]
    protocol["matched_n"] = (
        [_fold_n(r.protocol["matched_n"]) for r in results] if many else first.protocol["matched_n"]
    )
    protocol["rank_agreement"] = pooled["rank_agreement"]
    protocol["rank_agreement_spaces"] = pooled["rank_agreement_spaces"]
    protocol["ranking_spaces"] = pooled["ranking_spaces"]
    protocol["pooling"] = (
        "one fold per held-out speaker; a system's score is the mean over folds with a "
        "Student's t interval over folds (the speaker is the unit); a pair is "
        "distinguishable only when its difference has one sign in every fold and every "
        "fold's Holm-corrected block-bootstrap test rejects; a sign change is unresolved"
        if many
        else "one split: intervals from the block bootstrap within it"
    )
    spaces: dict[str, SpaceRecord] = {s: d.copy() for s, d in first.spaces.items()}
    for s in spaces:
        spaces[s]["fold_status"] = [r.spaces.get(s, {}).get("status") for r in results]
    return {
        "systems": pooled["systems"],
        "protocol": protocol,
        "sanity": pooled["sanity"],
        "spaces": spaces,
        "pairwise": pooled["pairwise"],
        "pairwise_spaces": pooled["pairwise_spaces"],
        "parameters": first.parameters,
        "folds": pooled["folds"],
    }
