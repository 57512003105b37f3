"""The held-out split: which human motion trains the generators and which one scores them.

``leave-one-speaker-out`` (the default with at least 3 speakers) makes one fold per speaker: each
speaker is the test part once and the generators are trained on the others, so that no ranking
rests on which speaker happened to be held out (with one held-out speaker the ranking of the
demo's systems changed with the speaker: Kendall τ −0.07 to 0.21 between choices). ``by-speaker``
leaves the chosen speakers out (no person's style is in both parts: what a system is scored on is
motion it could not have seen, from a person it never saw); ``by-time``
holds out the last ``fraction`` (default 30 %) of every segment, contiguous, so that neighbouring
frames — near copies of each other at 15 Hz — never fall on both sides (a random split of units
would put the unit before and the unit after a test unit into training: the issue measured 0.0075
for it against 0.036 for a split by time at equal size). ``none`` splits nothing: the whole
dataset is the test part, for systems trained elsewhere (a user's own held-out test set); there
is no train part, so no ``human`` row, no memorisation check and no comparison of the sanity
battery with other people's motion.

Units are cut inside each part separately, so no unit straddles the cut.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Final

import numpy as np

from gesturedata.errors import MetricsError
from gesturedata.evaluation.document import SplitDescription
from gesturedata.types import JointTrajectory, UnitSet

__all__ = [
    "LOSO",
    "METHODS",
    "MIN_LOSO_SPEAKERS",
    "MIN_UNITS",
    "NONE",
    "Split",
    "SplitSpec",
    "check_split",
    "make_folds",
    "split_dataset",
]

LOSO: Final = "leave-one-speaker-out"
NONE: Final = "none"
METHODS: Final = ("auto", LOSO, "by-speaker", "by-time", NONE)
#: Fewest speakers a leave-one-speaker-out split needs (each fold trains on two or more people).
MIN_LOSO_SPEAKERS: Final = 3
#: Fewest units each part needs (the FGD of a part needs a covariance estimate).
MIN_UNITS: Final = 20


@dataclass(frozen=True)
class SplitSpec:
    """How to split (``[split]`` in report.toml, ``evaluate --split``).

    Attributes
    ----------
    method
        ``"auto"`` (leave-one-speaker-out with >= 3 speakers, else by-time),
        ``"leave-one-speaker-out"``, ``"by-speaker"``, ``"by-time"``, ``"none"`` (the whole
        dataset is the test part: for systems trained elsewhere).
    fraction
        Test fraction: of every segment's frames (by-time), of the speakers (by-speaker, rounded,
        at least one).
    test_speakers
        By-speaker: the speakers to hold out (default: drawn with ``seed``).
    seed
        Seed of the drawn test speakers.
    """

    method: str = "auto"
    fraction: float = 0.3
    test_speakers: tuple[str, ...] = ()
    seed: int = 0

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise MetricsError(
                f"split method {self.method!r} is unknown; use one of {', '.join(METHODS)}",
                field="split.method",
                value=self.method,
            )
        if not 0.0 < self.fraction < 1.0:
            raise MetricsError(
                f"split fraction {self.fraction!r} must be between 0 and 1 (e.g. 0.3)",
                field="split.fraction",
                value=self.fraction,
            )


@dataclass(frozen=True, eq=False)
class Split:
    """The two parts of the human data.

    Attributes
    ----------
    method
        ``"by-speaker"``, ``"by-time"`` (``auto`` resolved) or ``"none"`` (an empty train part).
    train, test
        Recording name → trajectory of that part (frames of a part keep their segment ids).
    train_speakers, test_speakers
        Speaker of each recording of the part.
    train_units, test_units
        Units cut inside each part.
    description
        JSON-able: method, fraction, speakers per part, units and frames per part, seed, and
        ``dataset_manifest_sha256`` (the sha256 of the split dataset's ``manifest.json``).
    source_sha256
        Recording name → the sha256 of its source file (the dataset manifest's), so that a
        part written as a dataset (:func:`write_part`) still names what it came from.
    """

    method: str
    train: dict[str, JointTrajectory]
    test: dict[str, JointTrajectory]
    train_speakers: dict[str, str]
    test_speakers: dict[str, str]
    train_units: UnitSet
    test_units: UnitSet
    description: SplitDescription = field(default_factory=lambda: SplitDescription())
    source_sha256: dict[str, str] = field(default_factory=dict)


def _subset(traj: JointTrajectory, keep: np.ndarray) -> JointTrajectory:
    return replace(
        traj,
        times=traj.times[keep],
        q=traj.q[keep],
        segments=traj.segment_ids()[keep],
        clipped=None if traj.clipped is None else traj.clipped[keep],
    )


def _tail_mask(segments: np.ndarray, fraction: float) -> np.ndarray:
    """True on the last ``fraction`` of the frames of every segment (vectorised over frames)."""
    n = segments.shape[0]
    if n == 0:
        return np.zeros(0, dtype=bool)
    bounds = np.flatnonzero(np.diff(segments) != 0) + 1
    lo = np.r_[0, bounds]
    hi = np.r_[bounds, n]
    size = hi - lo
    first_test = lo + np.ceil(size * (1.0 - fraction) - 1e-9).astype(np.int64)
    per_frame = np.repeat(first_test, size)
    return np.arange(n) >= per_frame


def _units(
    parts: dict[str, JointTrajectory], speakers: dict[str, str], length: int, stride: int,
    like: UnitSet,
) -> UnitSet:  # fmt: skip
    import polars as pl

    from gesturedata.dataset.units import cut_units, empty_units

    sets = [
        cut_units(t, length=length, stride=stride, recording=n, speaker=speakers[n])[0]
        for n, t in parts.items()
        if t.n_frames
    ]
    sets = [s for s in sets if s.n_units]
    if not sets:
        return empty_units(like.joints, like.robot, like.rate_hz, length)
    index = pl.concat([s.index for s in sets]).with_columns(
        pl.int_range(0, sum(s.n_units for s in sets), dtype=pl.Int64).alias("unit_id")
    )
    return UnitSet(
        np.concatenate([s.units for s in sets]), like.joints, like.robot, like.rate_hz, index
    )


def split_dataset(dataset: Any, spec: SplitSpec | None = None) -> Split:
    """Split a human dataset into a train and a test part (module docstring).

    Parameters
    ----------
    dataset
        A :class:`~gesturedata.dataset.Dataset`.
    spec
        The split (default :class:`SplitSpec()`).

    Raises
    ------
    MetricsError
        A by-speaker split with fewer than 2 speakers, unknown test speakers, or a part with
        fewer than :data:`MIN_UNITS` units (the message names the counts and what to change).
    """
    spec = spec or SplitSpec()
    trajs: dict[str, JointTrajectory] = dataset.trajectories()
    speaker_of = {
        r["name"]: str(r.get("speaker", r["name"])) for r in dataset.manifest["recordings"]
    }
    speakers = sorted(set(speaker_of.values()))
    method = spec.method
    if method in ("auto", LOSO):
        # a single split of a leave-one-speaker-out spec is its fold of spec.test_speakers (or
        # the by-speaker default); make_folds makes every fold
        method = "by-speaker" if len(speakers) >= MIN_LOSO_SPEAKERS else "by-time"
    length = int(dataset.units.unit_length)
    stride = int(dataset.manifest.get("stride", length))
    train: dict[str, JointTrajectory] = {}
    test: dict[str, JointTrajectory] = {}
    if method == NONE:
        _check_none(spec)
        test = dict(trajs)
    elif method == "by-speaker":
        held = _held_speakers(spec, speakers, dataset.path)
        for name, traj in trajs.items():
            (test if speaker_of[name] in held else train)[name] = traj
    else:
        for name, traj in trajs.items():
            tail = _tail_mask(traj.segment_ids(), spec.fraction)
            train[name] = _subset(traj, ~tail)
            test[name] = _subset(traj, tail)
    units = dataset.units
    train_units = _units(train, speaker_of, length, stride, units)
    test_units = _units(test, speaker_of, length, stride, units)
    split = Split(
        method,
        {n: t for n, t in train.items() if t.n_frames},
        {n: t for n, t in test.items() if t.n_frames},
        {n: speaker_of[n] for n in train},
        {n: speaker_of[n] for n in test},
        train_units,
        test_units,
        _description(dataset, spec, method, speakers, (train, test), speaker_of, train_units,
                     test_units),
        _origins(dataset),
    )  # fmt: skip
    check_split(split)
    return split


def _check_none(spec: SplitSpec) -> None:
    """Split none holds out everything: test speakers make no sense with it."""
    if spec.test_speakers:
        raise MetricsError(
            f"split.test_speakers {list(spec.test_speakers)} choose who to hold out, while "
            "split none holds out everything (the whole dataset is the test part); leave "
            "test_speakers out, or use by-speaker",
            field="split.test_speakers",
            value=list(spec.test_speakers),
        )


def _held_speakers(spec: SplitSpec, speakers: list[str], where: Any) -> list[str]:
    """The speakers a by-speaker split holds out: ``spec.test_speakers``, or drawn with
    ``spec.seed`` (``round(fraction * speakers)``, at least one, at most all but one)."""
    if len(speakers) < 2:
        raise MetricsError(
            f"a by-speaker split needs at least 2 speakers; {where} has "
            f"{len(speakers)} ({speakers}); use --split by-time (or [split] method = "
            '"by-time") or add recordings of other speakers',
            field="split.method",
            value=len(speakers),
        )
    if spec.test_speakers:
        unknown = sorted(set(spec.test_speakers) - set(speakers))
        if unknown:
            raise MetricsError(
                f"split.test_speakers {unknown} are not speakers of {where} (speakers: {speakers})",
                field="split.test_speakers",
                value=unknown,
            )
        held = sorted(spec.test_speakers)
    else:
        k = min(len(speakers) - 1, max(1, round(spec.fraction * len(speakers))))
        order = np.random.default_rng(spec.seed).permutation(len(speakers))
        held = sorted(speakers[i] for i in order[:k])
    if len(held) >= len(speakers):
        raise MetricsError(
            f"split.test_speakers holds every speaker ({held}); leave at least one for training",
            field="split.test_speakers",
        )
    return held


def _description(
    dataset: Any,
    spec: SplitSpec,
    method: str,
    speakers: list[str],
    parts: tuple[dict[str, JointTrajectory], dict[str, JointTrajectory]],
    speaker_of: dict[str, str],
    train_units: UnitSet,
    test_units: UnitSet,
) -> SplitDescription:
    """The split's JSON-able description (:attr:`Split.description`)."""
    train, test = parts
    desc: SplitDescription = {
        "method": method,
        "requested": spec.method,
        "fraction": None if method == NONE else spec.fraction,
        "seed": spec.seed,
        "speakers": speakers,
        "train_speakers": sorted({speaker_of[n] for n, t in train.items() if t.n_frames}),
        "test_speakers": sorted({speaker_of[n] for n, t in test.items() if t.n_frames}),
        "train_units": train_units.n_units,
        "test_units": test_units.n_units,
        "train_frames": int(sum(t.n_frames for t in train.values())),
        "test_frames": int(sum(t.n_frames for t in test.values())),
        "why": _why(method, spec.fraction),
    }
    manifest_file = Path(dataset.path) / "manifest.json"
    if manifest_file.is_file():
        from gesturedata.util.files import sha256_path

        desc["dataset_manifest_sha256"] = sha256_path(manifest_file)
    if method == NONE:
        desc["dataset"] = str(dataset.path)
    return desc


def _origins(dataset: Any) -> dict[str, str]:
    """Recording name → the sha256 of its source file (the original's, for a derived one)."""
    return {
        str(src["name"]): str(src.get("origin_sha256") or src.get("sha256") or "")
        for src in dataset.manifest.get("sources", [])
        if "name" in src
    }


def _why(method: str, fraction: float) -> str:
    if method == NONE:
        return (
            "no split: the whole dataset is the test part, for systems trained elsewhere "
            "(no train part: no human row, no memorisation check)"
        )
    if method == "by-speaker":
        return "whole speakers held out: scored on people the generators never saw"
    return (
        f"last {fraction:.0%} of every segment held out, contiguous: neighbouring frames never "
        "fall on both sides"
    )


def make_folds(dataset: Any, spec: SplitSpec | None = None) -> list[Split]:
    """The folds of a split spec: one per speaker for leave-one-speaker-out (``auto`` with at
    least :data:`MIN_LOSO_SPEAKERS` speakers), else the one split of :func:`split_dataset`.

    Every fold's ``description`` has ``fold`` (its index), ``n_folds`` and, for a fallback from
    leave-one-speaker-out to by-time, ``fallback`` (why, in words).

    Raises
    ------
    MetricsError
        As :func:`split_dataset`, with the fold named: a fold whose parts are too small.
    """
    spec = spec or SplitSpec()
    speaker_of = [str(r.get("speaker", r["name"])) for r in dataset.manifest["recordings"]]
    speakers = sorted(set(speaker_of))
    fallback = ""
    if spec.test_speakers and spec.method == LOSO:
        raise MetricsError(
            f"split.test_speakers {list(spec.test_speakers)} name who to hold out, while "
            "leave-one-speaker-out holds out every speaker in turn; use method by-speaker (or "
            "auto) with test_speakers, or leave test_speakers out",
            field="split.test_speakers",
            value=list(spec.test_speakers),
        )
    if spec.test_speakers and spec.method == "auto":
        # who to hold out was said: one by-speaker split, as before folds existed
        spec = replace(spec, method="by-speaker")
    if spec.method in ("auto", LOSO) and len(speakers) < MIN_LOSO_SPEAKERS:
        fallback = (
            f"{len(speakers)} speaker(s) ({', '.join(speakers)}): leave-one-speaker-out needs at "
            f"least {MIN_LOSO_SPEAKERS} so that every fold trains on two people; the split falls "
            f"back to by-time (the last {spec.fraction:.0%} of every segment)"
        )
        specs = [replace(spec, method="by-time")]
    elif spec.method in ("auto", LOSO):
        specs = [replace(spec, method="by-speaker", test_speakers=(s,)) for s in speakers]
    else:
        specs = [spec]
    folds = []
    for i, sp in enumerate(specs):
        try:
            fold = split_dataset(dataset, sp)
        except MetricsError as err:
            who = f" (test speaker {sp.test_speakers[0]})" if len(specs) > 1 else ""
            raise MetricsError(
                f"fold {i + 1} of {len(specs)}{who}: {err}", field=err.field, value=err.value
            ) from err
        fold.description["fold"] = i
        fold.description["n_folds"] = len(specs)
        fold.description["requested"] = spec.method
        fold.description["scheme"] = LOSO if len(specs) > 1 else fold.method
        if fallback:
            fold.description["fallback"] = fallback
        folds.append(fold)
    return folds


def check_split(split: Split, *, min_units: int = MIN_UNITS) -> None:
    """Refuse a split that cannot give defensible numbers.

    Raises
    ------
    MetricsError
        When a by-speaker split has a speaker in both parts, or a part has fewer than
        ``min_units`` units.
    """
    if split.method == "by-speaker":
        both = sorted(set(split.train_speakers.values()) & set(split.test_speakers.values()))
        if both:
            raise MetricsError(
                f"the by-speaker split leaves speaker(s) {both} in both the train and the test "
                "part; each speaker's recordings must all go to one part (check the speaker "
                "labels of the recordings)",
                field="split",
                value=both,
            )
    parts = [("test", split.test_units)]
    if split.method != NONE:
        parts.insert(0, ("train", split.train_units))
    for part, units in parts:
        if units.n_units < min_units:
            raise MetricsError(
                f"the {split.method} split leaves {units.n_units} units in the {part} part "
                f"(train {split.train_units.n_units}, test {split.test_units.n_units}); at least "
                f"{min_units} are needed: use longer recordings, "
                + (
                    "more speakers or --split by-time"
                    if split.method == "by-speaker"
                    else "or more recordings"
                    if split.method == NONE
                    else "or another split fraction (--split-fraction)"
                ),
                field="split",
                value=units.n_units,
            )


def write_part(split: Split, part: str, out: Path, *, unit_length: int, stride: int) -> Path:
    """Write one part of the split as a dataset folder (what the generators train on).

    Raises
    ------
    MetricsError
        For the train part of a ``none`` split (there is none).
    """
    from gesturedata.dataset import DatasetRecording, write_dataset

    if part == "train" and split.method == NONE:
        raise MetricsError(
            "split none has no train part to write (the whole dataset is the test part); "
            "use another split to write one",
            field="split.method",
            value=split.method,
        )
    trajs = split.train if part == "train" else split.test
    speakers = split.train_speakers if part == "train" else split.test_speakers
    recs = [
        DatasetRecording(
            name=n, speaker=speakers[n], trajectory=t, keypoints=None,
            source={"format": "split", "part": part, "method": split.method,
                    "origin_sha256": split.source_sha256.get(n, "")},
        )
        for n, t in trajs.items()
    ]  # fmt: skip
    written: Path = write_dataset(
        out,
        recs,
        unit_length=unit_length,
        stride=stride,
        params={"split": {**split.description, "part": part}},
        force=True,
    )
    return written
