"""Files of a saved Gaussian mixture: ``params.json`` and ``arrays.npz`` (no pickle).

``params.json`` holds ``format`` (``"gesturedata.GaussianMixture"``), ``version``, the
hyper-parameters under ``params`` and the fit diagnostics under ``fit``. ``arrays.npz`` holds
``weights`` (K,), ``means`` (K, D), ``covariances`` and ``precisions_cholesky`` (shaped by the
covariance type).
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import Any, Final

import numpy as np
from numpy.typing import NDArray

from gesturedata.errors import ModelError
from gesturedata.util.versioned import check_format_version

__all__ = ["FORMAT", "VERSION", "load_model_files", "save_model_files"]

FORMAT: Final = "gesturedata.GaussianMixture"
VERSION: Final = 1
_PARAMS: Final = "params.json"
_ARRAYS: Final = "arrays.npz"
_ARRAY_NAMES: Final = ("weights", "means", "covariances", "precisions_cholesky")
_FIT_KEYS: Final = ("converged", "n_iter", "lower_bound", "lower_bounds")


def save_model_files(
    folder: Path,
    *,
    params: dict[str, Any],
    fit: dict[str, Any],
    arrays: dict[str, NDArray[np.float64]],
) -> None:
    """Write ``params.json`` and ``arrays.npz`` into an existing ``folder``."""
    doc = {"format": FORMAT, "version": VERSION, "params": params, "fit": fit}
    (folder / _PARAMS).write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    with (folder / _ARRAYS).open("wb") as fh:
        np.savez(fh, allow_pickle=False, **{n: np.asarray(arrays[n]) for n in _ARRAY_NAMES})


def _expected_shapes(cov_type: str, k: int, d: int) -> dict[str, tuple[int, ...]]:
    square = {"full": (k, d, d), "tied": (d, d), "diag": (k, d), "spherical": (k,)}[cov_type]
    return {"weights": (k,), "means": (k, d), "covariances": square, "precisions_cholesky": square}


def load_model_files(
    folder: Path,
) -> tuple[dict[str, Any], dict[str, Any], dict[str, NDArray[np.float64]]]:
    """Read and check a saved model: ``(params, fit, arrays)``; :class:`ModelError` if invalid."""
    params_path, arrays_path = folder / _PARAMS, folder / _ARRAYS
    for path in (params_path, arrays_path):
        if not path.is_file():
            raise ModelError(
                f"{path} is missing; {folder} is not a saved GaussianMixture (it needs "
                f"{_PARAMS} and {_ARRAYS}, written by GaussianMixture.save)",
                path=path,
            )
    try:
        doc = json.loads(params_path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ModelError(f"{params_path} is not readable JSON: {err}", path=params_path) from err
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ModelError(
            f"{params_path} is not a GaussianMixture file (format {doc.get('format')!r} "
            f"if a dict; expected {FORMAT!r})"
            if isinstance(doc, dict)
            else f"{params_path} is not a GaussianMixture file (top level is not an object)",
            path=params_path,
            field="format",
        )
    check_format_version(
        doc,
        "version",
        VERSION,
        path=params_path,
        remedy="re-fit and save the model with this version",
        error=ModelError,
    )
    params, fit = doc.get("params"), doc.get("fit")
    if not isinstance(params, dict) or not isinstance(fit, dict):
        raise ModelError(f"{params_path} lacks the 'params' or 'fit' object", path=params_path)
    missing = [key for key in _FIT_KEYS if key not in fit]
    if missing:
        raise ModelError(f"{params_path}: 'fit' lacks {missing}", path=params_path)
    try:
        with np.load(arrays_path, allow_pickle=False) as npz:
            arrays = {name: np.asarray(npz[name], dtype=np.float64) for name in _ARRAY_NAMES}
    except KeyError as err:
        raise ModelError(f"{arrays_path} lacks array {err}", path=arrays_path) from err
    except (OSError, ValueError, zipfile.BadZipFile) as err:
        raise ModelError(f"{arrays_path} is not a readable .npz: {err}", path=arrays_path) from err
    means = arrays["means"]
    cov_type = params.get("covariance_type")
    if means.ndim != 2 or cov_type not in ("full", "tied", "diag", "spherical"):
        raise ModelError(
            f"{folder}: means have shape {means.shape} and covariance_type is {cov_type!r}; "
            "the files are inconsistent",
            path=folder,
        )
    expected = _expected_shapes(cov_type, means.shape[0], means.shape[1])
    for name, shape in expected.items():
        if arrays[name].shape != shape:
            raise ModelError(
                f"{arrays_path}: {name} has shape {arrays[name].shape}, expected {shape}",
                path=arrays_path,
                field=name,
            )
        if not np.isfinite(arrays[name]).all():
            raise ModelError(f"{arrays_path}: {name} has NaN/inf", path=arrays_path, field=name)
    if params.get("n_components") != means.shape[0]:
        raise ModelError(
            f"{params_path}: n_components={params.get('n_components')!r} but means have "
            f"{means.shape[0]} rows",
            path=params_path,
            field="n_components",
        )
    return params, fit, arrays
