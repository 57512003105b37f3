"""Did a system see the test part? What the manifests' hashes say.

A generated dataset records what its model was trained on (``params.generate.trained_on``,
copied from the model's ``model.json``; see :mod:`gesturedata.generators.train`): the training
dataset's manifest sha256, the sha256 of each of its source recordings (for a part of a split,
of the recording the part was cut from) and, for a part of a split, the split. The test part of
an evaluation is made of recordings of ``--real`` whose sources have sha256s too. A system saw
the test part when

- it was trained on ``--real`` itself (the same manifest sha256): every test recording; or
- its training data holds a source recording of the test part (the same sha256), unless both
  are parts of one split by time with the same fraction (the first and the last part of the
  same recordings, disjoint in time).

A system scored on recordings it was trained on is scored on motion it saw: its FGD says how
well it reproduced them, not how well it generalises (docs/generators.md trained a generator on
the whole dataset and evaluated it on the same data).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypedDict, cast

from gesturedata.evaluation.split import Split

__all__ = ["TrainedOn", "TrainingSource", "overlap_warning", "seen_test_recordings", "trained_on"]


class TrainingSource(TypedDict, total=False):
    """One source recording of a training dataset: its name, speaker and sha256 (for a part of
    a split, of the recording it was cut from)."""

    name: str
    speaker: str
    sha256: str


class TrainingSplit(TypedDict, total=False):
    """The split a training dataset is a part of: its method, the part, fraction and seed, the
    speakers, and the sha256 of the split dataset's manifest."""

    method: str
    part: str
    fraction: float | None
    seed: int
    train_speakers: list[str]
    test_speakers: list[str]
    dataset_manifest_sha256: str


class TrainedOn(TypedDict, total=False):
    """What a model was trained on, as ``model.json``'s ``dataset`` and a generated manifest's
    ``params.generate.trained_on`` hold it (:mod:`gesturedata.generators.train`): the dataset's
    path, its manifest's sha256, its units, its sources and the split it is a part of."""

    path: str
    manifest_sha256: str
    n_units: int
    sources: list[TrainingSource]
    split: TrainingSplit


def trained_on(manifest: Mapping[str, Any]) -> TrainedOn | None:
    """What the generated dataset with ``manifest`` was trained on, or None (not generated).

    From ``params.generate.trained_on``; for datasets generated before that field existed, from
    the model folder's ``model.json`` when it still exists (``params.generate.model``).
    """
    gen = (manifest.get("params") or {}).get("generate")
    if not isinstance(gen, Mapping):
        return None
    known = gen.get("trained_on")
    if isinstance(known, Mapping) and known:
        return cast(TrainedOn, dict(known))  # read from JSON: the shape generators.train writes
    model = gen.get("model")
    if not model:
        return None
    path = Path(str(model)) / "model.json"
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    data = doc.get("dataset") if isinstance(doc, dict) else None
    if not isinstance(data, dict):
        return None
    out = cast(TrainedOn, dict(data))  # read from JSON: the shape generators.train writes
    if "sources" not in out and out.get("path"):
        from gesturedata.generators.train import training_sources

        try:
            man = json.loads((Path(str(out["path"])) / "manifest.json").read_text("utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError):
            return out
        if isinstance(man, dict):
            made_of = training_sources(man)
            out["sources"] = made_of["sources"]
            if "split" in made_of:
                out["split"] = made_of["split"]
    return out


def _time_disjoint(train_split: Mapping[str, Any], split: Split) -> bool:
    """True when the training data is the train part of a split by time with the fraction of
    ``split`` (also by time): the same recordings, but the first and the last part of each."""
    return (
        train_split.get("part") == "train"
        and train_split.get("method") == "by-time"
        and split.method == "by-time"
        and train_split.get("fraction") == split.description.get("fraction")
    )


def seen_test_recordings(info: TrainedOn, split: Split) -> list[str]:
    """The recordings of ``split``'s test part that a system trained on ``info``
    (:func:`trained_on`) was trained on (module docstring), sorted; empty when none."""
    test = sorted(split.test)
    train_split = info.get("split")
    if isinstance(train_split, Mapping) and _time_disjoint(train_split, split):
        return []
    real_sha = split.description.get("dataset_manifest_sha256")
    if real_sha and info.get("manifest_sha256") == real_sha:
        return test
    hashes = {str(s.get("sha256")) for s in info.get("sources", []) if s.get("sha256")}
    return [n for n in test if split.source_sha256.get(n) in hashes]


def overlap_warning(name: str, manifest: Mapping[str, Any], split: Split) -> str | None:
    """A warning in words when system ``name`` (a generated dataset with ``manifest``) was
    trained on recordings of ``split``'s test part, else None."""
    info = trained_on(manifest)
    if info is None:
        return None
    seen = seen_test_recordings(info, split)
    if not seen:
        return None
    test = sorted(split.test)
    where = str(info.get("path") or "its training dataset")
    which = (
        "every recording of the test part"
        if len(seen) == len(test)
        else f"{len(seen)} of the {len(test)} recordings of the test part"
    )
    shown = ", ".join(seen[:5]) + (", ..." if len(seen) > 5 else "")
    return (
        f"system {name!r} was trained on {where}, which holds {which} ({shown}), as the "
        "manifests' hashes say: it is scored on motion it saw; train it on the train part "
        "(evaluate --write-train-part, then train on that) or evaluate it on other data"
    )
