"""Fit, predict and evaluate: the recognition pipeline end to end, with Yan et al.'s tables.

:func:`fit` builds a model from labelled demonstrations; :func:`predict` segments a recording and
labels every segment (LAN, with distances to every attractor and iterations, and the baselines);
:func:`evaluate` trains on some users and tests on the others, reporting for the LAN and the
baselines the accuracy, the confusion table laid out as seed Table 3 (given gesture × recognised,
``unknown`` included) and the per-user table of Table 4 (gestures, errors, accuracy), plus how the
segmentation did against the labelled intervals.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from gesturedata.errors import GestureDataWarning, RecognitionError
from gesturedata.recognition.data import (
    Labelled,
    Recordings,
    demonstrations,
    match_segments,
    no_movement_phrase,
    parse_sources,
)
from gesturedata.recognition.features import min_frames
from gesturedata.recognition.model import RecognitionModel, fit_model

__all__ = ["METHODS", "confusion", "evaluate", "fit", "format_tables", "predict"]

METHODS = ("lan", "nearest_centroid", "knn")


def fit(
    sources: Sequence[str | Path],
    *,
    sigma: float | str = "pooled",
    sigma_z: float = 0.1,
    k: int = 3,
    params: dict[str, Any] | None = None,
    recordings: Recordings | None = None,
) -> RecognitionModel:
    """Fit a model from labels CSVs and/or recordings per label (see :mod:`.data`).

    ``params`` overrides :data:`~gesturedata.recognition.data.DEFAULT_PARAMS` (``m``,
    ``rate_hz``, ``method``, ``threshold_rad_s``, ...); ``sigma``, ``sigma_z`` as
    :func:`~gesturedata.recognition.model.fit_model`; ``k`` the k-NN baseline's neighbours.
    """
    recs = recordings or Recordings(params)
    items = parse_sources(sources)
    return _fit_items(items, recs, sigma=sigma, sigma_z=sigma_z, k=k)


def _fit_items(
    items: Sequence[Labelled], recs: Recordings, *, sigma: float | str, sigma_z: float, k: int
) -> RecognitionModel:
    x, rows = demonstrations(items, recs)
    p = {
        **recs.params,
        "k": int(k),
        "max_iter": 100,
        "tol": 1e-10,
        "at_tol": 0.01,
        "sources": sorted({str(r.recording) for r in rows}),
    }
    return fit_model(x, [r.label for r in rows], sigma=sigma, sigma_z=sigma_z, params=p)


def predict(
    model: RecognitionModel,
    recording: str | Path,
    recordings: Recordings | None = None,
    *,
    reject: npt.NDArray[np.float64] | float | None = None,
) -> dict[str, Any]:
    """Segment a recording and label each segment.

    Parameters
    ----------
    model, recording
        The fitted model and the recording to label.
    recordings
        A cache of read recordings (tests, evaluation).
    reject
        None: every segment gets one of the model's labels. Per label (or one for all) a
        distance (rad, RMS per feature dimension; :meth:`RecognitionModel.reject_distance` learns
        them from the demonstrations): a segment farther than that from its nearest class centre
        is ``"unknown"``.

    Returns
    -------
    dict
        ``recording``, ``labels`` (attractor order), ``reject_distance`` (label → distance, or
        None), ``segments``:
        per segment its interval and peak speed, ``label`` (LAN; ``"unknown"`` for a spurious
        response or a rejected segment, None when the segment is too short for the FFT, with
        ``skipped`` saying why), ``nearest`` (the nearest class centre's label), ``distance``
        (RMS per dimension to it, rad), ``confidence`` (``1 − d₁ / d₂`` with the nearest and the
        second-nearest centre's distances), ``rejected``, ``converged``, ``iterations``,
        ``distances`` (label → final distance to that attractor, rad), ``initial_distances``
        (of the observation), ``nearest_centroid`` and ``knn`` labels.

    Raises
    ------
    RecognitionError
        When nothing in the recording moves above the threshold (no segments).
    """
    path = Path(recording)
    recs = recordings or Recordings(
        {
            k: v
            for k, v in model.params.items()
            if k
            in ("joints", "m", "rate_hz", "method", "threshold_rad_s", "min_rest_s", "min_length_s")
        }
    )
    traj, segs = recs.get(path.resolve())
    if not segs:
        raise RecognitionError(
            f"{path}: no segments — {no_movement_phrase(recs.params)}, min rest "
            f"{recs.params['min_rest_s']:g} s; refit the model with other segmentation "
            "parameters if the gestures are slower",
            path=path,
            field="threshold_rad_s",
        )
    need = min_frames(int(recs.params["m"]))
    ok = [g for g in segs if g.stop_index - g.start_index >= need]
    out_segs: list[dict[str, Any]] = []
    if len(ok) < len(segs):
        warnings.warn(
            f"{path}: {len(segs) - len(ok)} segments shorter than the {need} frames FFT features "
            f"with M = {recs.params['m']} need were not labelled",
            GestureDataWarning,
            stacklevel=2,
        )
    results: dict[int, dict[str, Any]] = {}
    if ok:
        x = recs.features(traj, ok)
        lan = model.run(x)
        base = model.predict_baselines(x)
        lab = model.label_of(lan.index)
        near, dist, conf = model.nearest(x)
        limit = None if reject is None else np.broadcast_to(reject, (len(model.labels),))
        for i, g in enumerate(ok):
            rejected = limit is not None and float(dist[i]) > float(limit[near[i]])
            results[g.start_index] = {
                "label": "unknown" if rejected else lab[i],
                "nearest": model.labels[int(near[i])],
                "distance": float(dist[i]),
                "confidence": float(conf[i]),
                "rejected": bool(rejected),
                "converged": bool(lan.converged[i]),
                "iterations": int(lan.iterations[i]),
                "distances": dict(zip(model.labels, lan.distances[i].tolist(), strict=True)),
                "initial_distances": dict(zip(model.labels, lan.trace[i, 0].tolist(), strict=True)),
                "nearest_centroid": base["nearest_centroid"][i],
                "knn": base["knn"][i],
            }
    for g in segs:
        row: dict[str, Any] = g.as_dict()
        row.update(
            results.get(g.start_index, {"label": None, "skipped": f"shorter than {need} frames"})
        )
        out_segs.append(row)
    return {
        "recording": str(path),
        "labels": list(model.labels),
        "reject_distance": None
        if reject is None
        else dict(
            zip(model.labels, np.broadcast_to(reject, (len(model.labels),)).tolist(), strict=True)
        ),
        "segments": out_segs,
    }


def confusion(
    given: Sequence[str], recognised: Sequence[str], labels: Sequence[str]
) -> dict[str, dict[str, int]]:
    """Counts ``table[given][recognised]`` over ``labels`` (+ ``unknown``, ``missed`` columns)."""
    cols = [*labels, "unknown", "missed"]
    table = {g: dict.fromkeys(cols, 0) for g in labels}
    for g, r in zip(given, recognised, strict=True):
        table.setdefault(g, dict.fromkeys(cols, 0))
        table[g][r if r in cols else "unknown"] += 1
    return table


def _split(
    users: list[str], train_users: Sequence[str] | None, test_users: Sequence[str] | None
) -> tuple[list[str], list[str]]:
    train = list(train_users) if train_users else users[: max(1, len(users) // 2)]
    test = list(test_users) if test_users else [u for u in users if u not in train]
    unknown = sorted(set(train + test) - set(users))
    if unknown:
        raise RecognitionError(
            f"no labelled gestures of users {unknown}; the data has {', '.join(users)}",
            field="users",
            value=unknown,
        )
    if not test:
        raise RecognitionError(
            f"evaluation needs held-out users; all of {', '.join(users)} are used for training. "
            "Give data of two or more users, or --train-users",
            field="users",
        )
    return train, test


def evaluate(
    sources: Sequence[str | Path],
    *,
    train_users: Sequence[str] | None = None,
    test_users: Sequence[str] | None = None,
    sigma: float | str = "pooled",
    sigma_z: float = 0.1,
    k: int = 3,
    params: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Train on some users' labelled gestures, test on the others' (detected segments).

    Parameters
    ----------
    sources
        Labels CSVs (with a ``user`` column; see :mod:`.data`).
    train_users, test_users
        Users to train / test on; default the first half of the users (at least one, in order of
        appearance) train, the rest test.
    sigma, sigma_z, k, params
        As :func:`fit`.

    Returns
    -------
    dict
        ``train_users``, ``test_users``, ``labels``, ``n_train``, ``n_test``, ``segmentation``
        (labelled, detected, matched, missed, extra, start/stop errors in s), and per method of
        :data:`METHODS`: ``accuracy``, ``confusion`` (Table 3), ``per_user`` (Table 4) and, for
        the LAN, ``unknown`` and ``iterations`` (median, max); ``params`` of the model.
    """
    items = [it for it in parse_sources(sources) if it.start_s is not None]
    if not items:
        raise RecognitionError(
            "evaluate needs labels CSVs with timed, labelled gestures", field="sources"
        )
    users = list(dict.fromkeys(it.user for it in items))
    train, test = _split(users, train_users, test_users)
    recs = Recordings(params)
    model = _fit_items(
        [it for it in items if it.user in train], recs, sigma=sigma, sigma_z=sigma_z, k=k
    )
    test_items = [it for it in items if it.user in test]
    given: list[str] = []
    who: list[str] = []
    rec_label: dict[str, list[str]] = {m: [] for m in METHODS}
    iters: list[int] = []
    seg_err: list[tuple[float, float]] = []
    n_detected = n_extra = 0
    by_rec: dict[Path, list[Labelled]] = {}
    for it in test_items:
        by_rec.setdefault(it.recording, []).append(it)
    for path, its in by_rec.items():
        traj, segs = recs.get(path)
        n_detected += len(segs)
        idx = match_segments([(it.start_s or 0.0, it.stop_s or 0.0) for it in its], segs)
        n_extra += len(segs) - sum(j is not None for j in idx)
        need = min_frames(int(recs.params["m"]))
        hit = [
            (it, segs[j])
            for it, j in zip(its, idx, strict=True)
            if j is not None and segs[j].stop_index - segs[j].start_index >= need
        ]
        for it, j in zip(its, idx, strict=True):
            if j is None or segs[j].stop_index - segs[j].start_index < need:
                given.append(it.label)
                who.append(it.user)
                for m in METHODS:
                    rec_label[m].append("missed")
        if not hit:
            continue
        x = recs.features(traj, [g for _, g in hit])
        lan = model.run(x)
        base = model.predict_baselines(x)
        rec_label["lan"] += model.label_of(lan.index)
        rec_label["nearest_centroid"] += base["nearest_centroid"]
        rec_label["knn"] += base["knn"]
        iters += lan.iterations.tolist()
        for it, g in hit:
            given.append(it.label)
            who.append(it.user)
            seg_err.append((g.start_s - (it.start_s or 0.0), g.stop_s - (it.stop_s or 0.0)))
    err = np.abs(np.array(seg_err)) if seg_err else np.zeros((0, 2))
    out: dict[str, Any] = {
        "train_users": train,
        "test_users": test,
        "labels": list(model.labels),
        "n_train": int(model.demos.shape[0]),
        "n_test": len(given),
        "segmentation": {
            "labelled": len(test_items),
            "detected": n_detected,
            "matched": len(seg_err),
            "missed": len(test_items) - len(seg_err),
            "extra": n_extra,
            "start_error_s": {
                "mean": float(err[:, 0].mean()) if err.size else float("nan"),
                "max": float(err[:, 0].max()) if err.size else float("nan"),
            },
            "stop_error_s": {
                "mean": float(err[:, 1].mean()) if err.size else float("nan"),
                "max": float(err[:, 1].max()) if err.size else float("nan"),
            },
        },
        "params": {k2: v for k2, v in model.params.items() if k2 != "sources"},
        "sigma": model.sigma.tolist(),
        "sigma_z": model.sigma_z,
    }
    for m in METHODS:
        r = rec_label[m]
        correct = [g == x for g, x in zip(given, r, strict=True)]
        per_user = {}
        for u in test:
            sel = [c for c, w in zip(correct, who, strict=True) if w == u]
            per_user[u] = {
                "gestures": len(sel),
                "errors": len(sel) - sum(sel),
                "accuracy": float(np.mean(sel)) if sel else float("nan"),
            }
        out[m] = {
            "accuracy": float(np.mean(correct)) if correct else float("nan"),
            "correct": int(sum(correct)),
            "confusion": confusion(given, r, model.labels),
            "per_user": per_user,
        }
    out["lan"]["unknown"] = sum(x == "unknown" for x in rec_label["lan"])
    out["lan"]["iterations"] = {
        "median": float(np.median(iters)) if iters else float("nan"),
        "max": int(max(iters)) if iters else 0,
    }
    return out


def format_tables(result: dict[str, Any]) -> str:
    """Plain-text tables of an :func:`evaluate` result, laid out as Yan et al. (2012) Tables 3 and
    4."""
    labels = result["labels"]
    lines = [
        f"train users: {', '.join(result['train_users'])} ({result['n_train']} demonstrations); "
        f"test users: {', '.join(result['test_users'])} ({result['n_test']} gestures)",
    ]
    s = result["segmentation"]
    lines.append(
        f"segmentation: {s['matched']}/{s['labelled']} labelled gestures found, {s['extra']} "
        f"extra; |start error| mean {s['start_error_s']['mean']:.3f} s (max "
        f"{s['start_error_s']['max']:.3f}), |stop error| mean {s['stop_error_s']['mean']:.3f} s "
        f"(max {s['stop_error_s']['max']:.3f})"
    )
    names = {"lan": "LAN", "nearest_centroid": "nearest centroid", "knn": "k-NN"}
    cols = [*labels, "unknown", "missed"]
    w = max(9, *(len(c) for c in cols)) + 1
    for m in METHODS:
        r = result[m]
        conf = r["confusion"]
        lines += [
            "",
            f"{names[m]}: accuracy {100 * r['accuracy']:.2f} % ({r['correct']}/{result['n_test']})",
        ]
        if m == "lan":
            lines[-1] += (
                f", {r['unknown']} unknown, iterations median "
                f"{r['iterations']['median']:g} max {r['iterations']['max']}"
            )
        lines.append(f"  Table 3 — {names[m]}: given gesture (rows) × recognised (columns)")
        lines.append("  " + "given".ljust(w) + "n".rjust(5) + "".join(c.rjust(w) for c in cols))
        totals = {c: sum(conf[g][c] for g in conf) for c in cols}
        lines.append(
            "  "
            + "total".ljust(w)
            + str(result["n_test"]).rjust(5)
            + "".join(str(totals[c]).rjust(w) for c in cols)
        )
        for g in labels:
            row = conf[g]
            lines.append(
                "  "
                + g.ljust(w)
                + str(sum(row.values())).rjust(5)
                + "".join((str(row[c]) if row[c] else "-").rjust(w) for c in cols)
            )
        lines.append(f"  Table 4 — {names[m]}: per user")
        lines.append(
            "  " + "user".ljust(w) + "gestures".rjust(10) + "errors".rjust(8) + "accuracy".rjust(10)
        )
        for u, v in r["per_user"].items():
            lines.append(
                "  "
                + u.ljust(w)
                + str(v["gestures"]).rjust(10)
                + str(v["errors"]).rjust(8)
                + f"{100 * v['accuracy']:.1f} %".rjust(10)
            )
    return "\n".join(lines)
