"""A fitted recognition model: LAN attractors and the baseline on the same features; save/load.

A model folder holds ``model.json`` (format name and version, labels, every parameter of the
segmentation, features and LAN, and where the demonstrations came from) and ``arrays.npz``
(attractors, widths, pulls, demonstration features and labels), written atomically. No pickles.

References
----------
Yan et al. (2012), section III.E, Remark 3 (attractors at the class centres, widths from
the attractor basins) and steps 1–7.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from gesturedata.errors import ModelError, RecognitionError
from gesturedata.recognition.baseline import knn_predict, nearest_centroid_predict
from gesturedata.recognition.lan import LanResult, run_lan
from gesturedata.types import F64, I64
from gesturedata.util.files import atomic_dir
from gesturedata.util.versioned import check_format_version

__all__ = ["FORMAT", "FORMAT_VERSION", "RecognitionModel", "fit_model", "load_model"]


FORMAT = "gesturedata-recognition-model"
FORMAT_VERSION = 1
_SIGMA_MODES = ("pooled", "per_class")
REJECT_FACTOR = 1.2
"""A label's reject distance over its demonstrations' largest leave-one-out distance to their own
class centre."""


@dataclass(frozen=True, eq=False)
class RecognitionModel:
    """Attractors (one per label) and demonstrations, with every parameter needed to predict.

    Attributes
    ----------
    labels
        m class labels, attractor order.
    attractors
        (m, n) class centres of the demonstration features (rad).
    sigma
        (m,) attractor widths σ_i (rad, per feature dimension).
    pi
        (m,) pulls π_i.
    sigma_z
        Observation unreliability σ_z (rad, per dimension).
    demos
        (N, n) demonstration features (for k-NN).
    demo_labels
        (N,) int64 label index of each demonstration.
    params
        Segmentation, feature and LAN parameters (``joints``, ``m``, ``rate_hz``, ``method``,
        ``threshold_rad_s``, ``min_rest_s``, ``min_length_s``, ``sigma_mode``, ``k``,
        ``max_iter``, ``tol``, ``at_tol``) and ``sources``.
    """

    labels: tuple[str, ...]
    attractors: F64
    sigma: F64
    pi: F64
    sigma_z: float
    demos: F64
    demo_labels: I64
    params: dict[str, Any] = field(default_factory=dict)

    def run(self, features: F64) -> LanResult:
        """LAN dynamics from each (B, n) feature vector (see :func:`run_lan`)."""
        return run_lan(
            features,
            self.attractors,
            self.sigma,
            self.pi,
            sigma_z=self.sigma_z,
            max_iter=int(self.params.get("max_iter", 100)),
            tol=float(self.params.get("tol", 1e-10)),
            at_tol=float(self.params.get("at_tol", 0.01)),
        )

    def label_of(self, index: I64) -> list[str]:
        """Labels of indices, ``"unknown"`` for −1."""
        return [self.labels[i] if i >= 0 else "unknown" for i in np.asarray(index).tolist()]

    def reject_distance(self, factor: float = REJECT_FACTOR) -> F64:
        """(m,) per label the distance (rad, RMS per feature dimension) to its class centre beyond
        which an observation is no gesture of it: ``factor`` × the largest leave-one-out distance
        of the label's demonstrations to the centre of its other demonstrations (so new gestures
        of a known label fall inside); a label with one demonstration takes the largest of the
        others' (0 when no label has two)."""
        n_dim = self.demos.shape[1]
        out = np.zeros(len(self.labels))
        for j in range(len(self.labels)):
            own = self.demos[self.demo_labels == j]
            if own.shape[0] < 2:
                continue
            loo = (own.sum(axis=0)[None, :] - own) / (own.shape[0] - 1)
            out[j] = float(np.max(np.linalg.norm(own - loo, axis=1)) / np.sqrt(n_dim))
        missing = out == 0
        if missing.any() and (~missing).any():
            out[missing] = out[~missing].max()
        return factor * out

    def nearest(self, features: F64) -> tuple[npt.NDArray[np.intp], F64, F64]:
        """Per (B, n) feature vector the nearest class centre: (B,) its index, (B,) the RMS
        distance to it (rad per dimension) and (B,) the confidence ``1 − d₁ / d₂`` (d₂ the
        second-nearest centre's distance: 0 when the two are equally near, towards 1 when the
        nearest is much nearer)."""
        x = np.asarray(features, dtype=np.float64)
        n_dim = x.shape[1]
        d = np.sqrt(((x[:, None, :] - self.attractors[None, :, :]) ** 2).sum(axis=2) / n_dim)
        order = np.argsort(d, axis=1)
        rows = np.arange(x.shape[0])
        d1 = d[rows, order[:, 0]]
        if d.shape[1] < 2:
            return order[:, 0], d1, np.ones(x.shape[0])
        d2 = d[rows, order[:, 1]]
        with np.errstate(invalid="ignore", divide="ignore"):
            conf = np.where(d2 > 0, 1.0 - d1 / d2, 0.0)
        return order[:, 0], d1, conf

    def predict_baselines(self, features: F64) -> dict[str, list[str]]:
        """Nearest-centroid and k-NN labels of (B, n) features."""
        nc, _ = nearest_centroid_predict(features, self.attractors)
        knn = knn_predict(
            features, self.demos, self.demo_labels, len(self.labels), int(self.params.get("k", 3))
        )
        return {"nearest_centroid": self.label_of(nc), "knn": self.label_of(knn)}

    def save(self, folder: str | Path, *, force: bool = False) -> Path:
        """Write ``model.json`` and ``arrays.npz`` into ``folder`` (atomically)."""
        doc = {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "labels": list(self.labels),
            "sigma_z": self.sigma_z,
            "params": self.params,
        }
        with atomic_dir(folder, force=force) as tmp:
            np.savez(
                tmp / "arrays.npz",
                attractors=self.attractors,
                sigma=self.sigma,
                pi=self.pi,
                demos=self.demos,
                demo_labels=self.demo_labels,
            )
            (tmp / "model.json").write_text(json.dumps(doc, indent=2) + "\n")
        return Path(folder)


def load_model(folder: str | Path) -> RecognitionModel:
    """Read a model folder written by :meth:`RecognitionModel.save`.

    Raises
    ------
    ModelError
        Missing files, another format or format version, or inconsistent arrays.
    """
    folder = Path(folder)
    meta, arrays = folder / "model.json", folder / "arrays.npz"
    if not meta.is_file() or not arrays.is_file():
        raise ModelError(
            f"{folder} is not a recognition model folder (needs model.json and arrays.npz); "
            "write one with `gesturedata recognize fit`",
            path=folder,
        )
    try:
        doc = json.loads(meta.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise ModelError(f"{meta}: cannot read the model description: {err}", path=meta) from err
    found = doc.get("format") if isinstance(doc, dict) else None
    if not isinstance(doc, dict) or found != FORMAT:
        raise ModelError(
            f"{meta} is not a {FORMAT} file (format {found!r}); write models with "
            "`gesturedata recognize fit`",
            path=meta,
            field="format",
        )
    check_format_version(
        doc,
        "format_version",
        FORMAT_VERSION,
        path=meta,
        remedy="refit the model with `gesturedata recognize fit`",
        error=ModelError,
    )
    try:
        with np.load(arrays, allow_pickle=False) as z:
            a = {k: np.asarray(z[k]) for k in ("attractors", "sigma", "pi", "demos", "demo_labels")}
    except (OSError, ValueError, KeyError) as err:
        raise ModelError(f"{arrays}: cannot read the model arrays: {err}", path=arrays) from err
    labels = tuple(str(x) for x in doc.get("labels", []))
    m = len(labels)
    if a["attractors"].shape[0] != m or a["sigma"].shape != (m,) or a["pi"].shape != (m,):
        raise ModelError(f"{folder}: arrays do not match the {m} labels", path=folder)
    return RecognitionModel(
        labels,
        a["attractors"].astype(np.float64),
        a["sigma"].astype(np.float64),
        a["pi"].astype(np.float64),
        float(doc["sigma_z"]),
        a["demos"].astype(np.float64),
        a["demo_labels"].astype(np.int64),
        dict(doc.get("params", {})),
    )


def fit_model(
    features: F64,
    labels: Sequence[str],
    *,
    sigma: float | str = "pooled",
    sigma_z: float = 0.1,
    pi: float = 1.0,
    min_sigma: float = 1e-3,
    params: dict[str, Any] | None = None,
) -> RecognitionModel:
    """Fit the LAN attractors (class centres, Remark 3) and keep the demonstrations.

    Parameters
    ----------
    features
        (N, n) demonstration features (rad).
    labels
        N labels.
    sigma
        Attractor widths (rad, per dimension): a number for every attractor (the seed's 0.1 in its
        units), ``"pooled"`` (default: one width, the pooled within-class RMS spread per
        dimension, needs some label with two or more demonstrations) or ``"per_class"`` (each
        label's own spread, Remark 3; needs two or more demonstrations of every label).
    sigma_z
        Observation unreliability (rad, per dimension); the seed uses 0.1.
    pi
        Pull of every attractor (the seed uses 1).
    min_sigma
        Floor of an estimated width (identical demonstrations give 0).
    params
        Recorded in the model (segmentation, features, sources).

    Returns
    -------
    RecognitionModel

    Raises
    ------
    ModelError
        No demonstrations, mismatched lengths, or too few demonstrations for the width asked.
    """
    x = np.asarray(features, dtype=np.float64)
    if x.ndim != 2 or x.shape[0] == 0 or x.shape[0] != len(labels):
        raise ModelError(
            f"fit needs (N, n) features and N labels with N > 0; got {x.shape} and {len(labels)}",
            field="features",
        )
    if not np.isfinite(x).all():
        raise ModelError("fit: demonstration features are not finite", field="features")
    names = tuple(sorted(set(labels)))
    idx = np.array([names.index(lb) for lb in labels], dtype=np.int64)
    counts = np.bincount(idx, minlength=len(names))
    centres = np.stack([x[idx == i].mean(axis=0) for i in range(len(names))])
    n = x.shape[1]
    resid2 = ((x - centres[idx]) ** 2).sum(axis=1)
    if isinstance(sigma, str):
        if sigma not in _SIGMA_MODES:
            raise ModelError(
                f"sigma must be a number or one of {_SIGMA_MODES}, got {sigma!r}",
                field="sigma",
                value=sigma,
            )
        single = [nm for nm, c in zip(names, counts, strict=True) if c < 2]
        if sigma == "per_class" and single:
            raise ModelError(
                f"per-class attractor widths need two or more demonstrations of every label; "
                f"{', '.join(single)} {'has' if len(single) == 1 else 'have'} only one. Add "
                "demonstrations, or use sigma='pooled' or a fixed width (--sigma 0.05)",
                field="sigma",
                value=single,
            )
        if sigma == "pooled" and len(single) == len(names):
            raise ModelError(
                "a pooled attractor width needs some label with two or more demonstrations; "
                f"every label ({', '.join(names)}) has one. Give a fixed width (--sigma 0.05)",
                field="sigma",
                value=single,
            )
        if sigma == "per_class":
            widths = np.array(
                [np.sqrt(resid2[idx == i].sum() / ((c - 1) * n)) for i, c in enumerate(counts)]
            )
        else:
            pooled = np.sqrt(resid2.sum() / ((x.shape[0] - len(names)) * n))
            widths = np.full(len(names), pooled)
        widths = np.maximum(widths, min_sigma)
    else:
        if not (np.isfinite(sigma) and sigma > 0):
            raise ModelError(f"sigma must be positive, got {sigma!r}", field="sigma", value=sigma)
        widths = np.full(len(names), float(sigma))
    if not (np.isfinite(sigma_z) and sigma_z >= 0):
        raise RecognitionError(f"sigma_z must be >= 0, got {sigma_z!r}", field="sigma_z")
    p = {
        **(params or {}),
        "sigma_mode": sigma if isinstance(sigma, str) else "fixed",
        "demos_per_label": dict(zip(names, counts.tolist(), strict=True)),
    }
    return RecognitionModel(
        names, centres, widths, np.full(len(names), float(pi)), float(sigma_z), x.copy(), idx, p
    )
