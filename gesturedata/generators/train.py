"""Train a registered generator on a dataset folder, and generate a dataset from a trained model.

A model folder holds ``model.json`` (format version, generator name and its package version,
parameters, seed, the training dataset — its path, manifest sha256, the sha256 of each of its
source recordings and, for a part of a split, the split —, joints, robot, rate, unit length, the
training log), ``generator/`` (the generator's own arrays and JSON) and, when the training log
has per-epoch curves, ``loss.png``. A generated dataset repeats what its model was trained on
(``params.generate.trained_on``), so that ``evaluate`` can tell when a system's training data
overlaps the test part from the manifests alone.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Mapping
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numpy as np

from gesturedata.errors import ModelError
from gesturedata.generators.base import (
    ProgressCallback,
    coerce_params,
    read_versioned_json,
    write_json,
)
from gesturedata.generators.playback import units_to_trajectory
from gesturedata.generators.registry import available_generators, load_generator
from gesturedata.types import Provenance
from gesturedata.util.files import atomic_dir, sha256_path

__all__ = ["MODEL_FORMAT", "generate", "read_model", "train", "training_sources"]

MODEL_FORMAT = 1
_GENERATOR_DIR = "generator"


def _gesturedata_version() -> str:
    try:
        return version("gesturedata")
    except PackageNotFoundError:
        return "unknown"


def _check_seed(seed: int) -> int:
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ModelError(f"seed must be a non-negative integer, got {seed!r}", field="seed")
    return seed


def train(
    dataset_path: str | Path,
    generator: str,
    out: str | Path,
    *,
    seed: int = 0,
    params: Mapping[str, Any] | None = None,
    force: bool = False,
    progress: ProgressCallback | None = None,
    dataset_recorded_as: str | Path | None = None,
) -> Path:
    """Fit the generator ``generator`` on the units of a dataset folder and save the model.

    Parameters
    ----------
    dataset_path
        Dataset folder written by ``gesturedata convert``.
    generator
        Registry name (``gesturedata generators`` lists them).
    out
        Model folder to write (atomically; an existing one only with ``force``).
    seed
        Seed of the ``numpy.random.Generator`` passed to ``fit``; recorded in ``model.json``.
    params
        Generator parameters; strings (``--set key=value``) are converted to each parameter's type.
    force
        Replace an existing ``out``.
    progress
        ``progress(done, total)`` passed to the generator's ``fit`` when it accepts one.
    dataset_recorded_as
        The training dataset's path as ``model.json`` records it (default ``dataset_path``):
        its final path when it is read from a temporary folder that is moved into place later
        (the report's work folder).

    Returns
    -------
    Path
        ``out``.
    """
    from gesturedata.dataset import read_dataset

    seed = _check_seed(seed)
    out = Path(out)
    if out.exists() and not force:
        raise ModelError(f"{out} already exists; pass --force to replace it", path=out)
    cls = load_generator(generator)
    values = coerce_params(generator, cls.parameters(), dict(params or {}))
    model = cls(**values)
    dataset_path = Path(dataset_path)
    dataset = read_dataset(dataset_path)
    units = dataset.units
    rng = np.random.default_rng(seed)
    if progress is not None and "progress" in inspect.signature(model.fit).parameters:
        log = model.fit(units, rng, progress=progress)
    else:
        log = model.fit(units, rng)
    info = next(i for i in available_generators() if i.name == generator)
    manifest = dataset.manifest
    doc: dict[str, Any] = {
        "format": MODEL_FORMAT,
        "generator": generator,
        "package": info.package,
        "package_version": info.version,
        "gesturedata_version": _gesturedata_version(),
        "params": model.describe().get("params", values),
        "seed": seed,
        "dataset": {
            "path": str(dataset_path if dataset_recorded_as is None else dataset_recorded_as),
            "manifest_sha256": sha256_path(dataset_path / "manifest.json"),
            "n_units": units.n_units,
            **training_sources(manifest),
        },
        "joints": list(units.joints),
        "robot": units.robot,
        "rate_hz": float(units.rate_hz),
        "unit_length": units.unit_length,
        "stride": int(manifest.get("stride", units.unit_length)),
        "training": log,
    }
    with atomic_dir(out, force=force) as tmp:
        (tmp / _GENERATOR_DIR).mkdir()
        model.save(tmp / _GENERATOR_DIR)
        try:
            write_json(tmp / "model.json", doc)
        except (TypeError, ValueError) as err:
            raise ModelError(
                f"generator {generator!r} returned a training log that is not plain JSON ({err})",
                field="training",
            ) from err
        curves = log.get("curves") if isinstance(log, dict) else None
        if isinstance(curves, dict) and curves:
            groups = log.get("curve_groups")
            _plot_curves(
                curves,
                tmp / "loss.png",
                title=f"{generator} training ({units.n_units} units, seed {seed})",
                groups=groups if isinstance(groups, dict) else None,
            )
    return out


def training_sources(manifest: Mapping[str, Any]) -> dict[str, Any]:
    """What a training dataset's manifest says it was made of: ``sources`` (name, speaker and
    sha256 of each source recording; for a part of a split, of the recording it was cut from)
    and, for a part of a split, ``split`` (the split's method, part, speakers and the sha256 of
    the split dataset's manifest)."""
    out: dict[str, Any] = {
        "sources": [
            {
                "name": str(src.get("name", "")),
                "speaker": str(src.get("speaker", src.get("name", ""))),
                "sha256": str(src.get("origin_sha256") or src.get("sha256") or ""),
            }
            for src in manifest.get("sources", [])
        ]
    }
    split = (manifest.get("params") or {}).get("split")
    if isinstance(split, Mapping):
        keep = ("method", "part", "fraction", "seed", "train_speakers", "test_speakers",
                "dataset_manifest_sha256")  # fmt: skip
        out["split"] = {k: split[k] for k in keep if k in split}
    return out


def _plot_curves(
    curves: Mapping[str, Any], path: Path, *, title: str, groups: Mapping[str, Any] | None = None
) -> None:
    """Per-epoch curves as a PNG: one panel per group (y label -> curve names), else one panel."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    panels: list[tuple[str, list[str]]] = [
        (str(label), [n for n in names if n in curves]) for label, names in (groups or {}).items()
    ]
    panels = [p for p in panels if p[1]]
    if not panels:
        panels = [("value", list(curves))]
    fig = Figure(figsize=(6.5, 2.2 + 1.6 * len(panels)), dpi=100)
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (label, names) in zip(axes, panels, strict=True):
        for name in names:
            y = np.asarray(curves[name], dtype=np.float64)
            ax.plot(np.arange(1, y.size + 1), y, label=name, linewidth=1.2)
        ax.set_ylabel(label)
        ax.legend(loc="best", fontsize="small")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("epoch")
    axes[0].set_title(title)
    fig.tight_layout()
    fig.savefig(path)


def read_model(model_path: str | Path) -> dict[str, Any]:
    """Read and check a model folder's ``model.json``.

    Raises
    ------
    ModelError
        When the folder or file is missing, of another format version, or lacks a field.
    """
    model_path = Path(model_path)
    if not model_path.is_dir():
        raise ModelError(
            f"{model_path} is not a model folder; make one with `gesturedata train`",
            path=model_path,
        )
    doc = read_versioned_json(
        model_path / "model.json", f"the model folder {model_path}", MODEL_FORMAT
    )
    needed = ("generator", "joints", "robot", "rate_hz", "unit_length")
    lacking = [k for k in needed if k not in doc]
    if lacking:
        raise ModelError(
            f"{model_path / 'model.json'} lacks {', '.join(lacking)}; train the model again",
            path=model_path / "model.json",
            field=lacking[0],
        )
    return doc


def generate(
    model_path: str | Path,
    *,
    seconds: float,
    out: str | Path,
    seed: int = 0,
    force: bool = False,
    model_recorded_as: str | Path | None = None,
) -> Path:
    """Sample ``ceil(seconds · rate / L)`` units, play them back and write them as a dataset.

    The dataset holds the samples as sampled, one after another at the training dataset's rate,
    clipped to the robot's position limits only
    (:func:`~gesturedata.generators.playback.units_to_trajectory` with ``velocity_limits=False``),
    so that its units are the generator's: the transitions between units and the velocity limits
    are the one playback's (:func:`~gesturedata.generators.playback.play_units_smoothly`), applied
    when ``evaluate``, ``report`` and ``audit`` play it, as for every unit-based system. One
    recording named after the generator, whose source is the model folder with its sha256.

    Parameters
    ----------
    model_path
        Model folder written by :func:`train`.
    seconds
        Duration to generate, s (> 0); rounded up to whole units.
    out
        Dataset folder to write.
    seed
        Seed of the sampling ``numpy.random.Generator``; recorded in the manifest.
    force
        Replace an existing ``out``.
    model_recorded_as
        The model's path as the dataset's provenance records it (default ``model_path``): its
        final path when the model is in a temporary folder that is moved into place later (the
        report's work folder); the sha256 is of the folder's content, the same after the move.

    Returns
    -------
    Path
        ``out``.
    """
    from gesturedata.dataset import DatasetRecording, write_dataset

    seed = _check_seed(seed)
    if not (isinstance(seconds, (int, float)) and math.isfinite(seconds) and seconds > 0):
        raise ModelError(
            f"--seconds must be a positive number, got {seconds!r}", field="seconds", value=seconds
        )
    out = Path(out)
    if out.exists() and not force:
        raise ModelError(f"{out} already exists; pass --force to replace it", path=out)
    model_path = Path(model_path)
    doc = read_model(model_path)
    name = str(doc["generator"])
    try:
        cls = load_generator(name)
    except ModelError as err:
        package = doc.get("package") or "its package"
        raise ModelError(
            f"{model_path} was trained with generator {name!r} from {package} "
            f"{doc.get('package_version', '')}, which cannot be loaded here: {err}",
            path=model_path,
            field="generator",
            value=name,
        ) from err
    model = cls.load(model_path / _GENERATOR_DIR)
    joints = tuple(str(j) for j in doc["joints"])
    rate_hz = float(doc["rate_hz"])
    length = int(doc["unit_length"])
    n = math.ceil(seconds * rate_hz / length - 1e-9)
    units = np.asarray(model.sample(n, np.random.default_rng(seed)))
    if units.shape != (n, length, len(joints)):
        raise ModelError(
            f"generator {name!r} sampled an array of shape {units.shape}; expected "
            f"{(n, length, len(joints))} (units × poses × joints of its training data)",
            field="sample",
            value=units.shape,
        )
    model_sha = sha256_path(model_path)
    recorded = str(model_path if model_recorded_as is None else model_recorded_as)
    prov = Provenance(file=recorded, sha256=model_sha).with_step(
        "generate", generator=name, seed=seed, seconds=float(seconds), units=n
    )
    traj = units_to_trajectory(
        units, rate_hz=rate_hz, joints=joints, robot=str(doc["robot"]), provenance=prov,
        velocity_limits=False,
    )  # fmt: skip
    source = {"path": recorded, "sha256": model_sha, "format": "gesturedata.model"}
    recording = DatasetRecording(
        name=name, speaker=name, trajectory=traj, keypoints=None, source=source
    )
    params = {
        "rate_hz": rate_hz,
        "generate": {
            "model": recorded,
            "model_sha256": model_sha,
            "generator": name,
            "package": doc.get("package", ""),
            "package_version": doc.get("package_version", ""),
            "seed": seed,
            "seconds": float(seconds),
            "units": n,
            "clipped_values": 0 if traj.clipped is None else int(np.count_nonzero(traj.clipped)),
            "trained_on": doc.get("dataset", {}),
        },
    }
    write_dataset(out, [recording], unit_length=length, stride=length, params=params, force=force)
    return out
