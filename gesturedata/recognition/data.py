"""Labelled demonstrations: labels CSVs, recordings → arm-joint trajectories → segments → features.

A *labels CSV* has a header with at least ``recording,label,start_s,stop_s`` (and optionally
``user``); ``recording`` is a path relative to the CSV's folder, ``[start_s, stop_s)`` a half-open
interval in seconds from the recording start. A *recording per label* is given as ``LABEL=PATH``
or as a path whose name gives the label (``left.mcap``, ``left_body_world.csv`` → ``left``).

Each recording goes through :func:`gesturedata.pipeline.recording_to_trajectory` (ingest →
normalise → retarget with the pan-tilt inverse by default) at ``rate_hz``, is segmented
(:func:`~gesturedata.recognition.segment.segment_trajectory`), and every labelled interval is
matched to the detected segment that overlaps it most (the labelled interval itself when none
does, with a warning).
"""

from __future__ import annotations

import csv
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gesturedata.errors import GestureDataWarning, RecognitionError
from gesturedata.recognition.features import DEFAULT_M, segment_features
from gesturedata.recognition.segment import (
    ARM_JOINTS,
    DEFAULT_JOINT_PARAMS,
    Segment,
    segment_trajectory,
)
from gesturedata.types import F64, JointTrajectory

__all__ = [
    "DEFAULT_PARAMS",
    "Labelled",
    "Recordings",
    "demonstrations",
    "match_segments",
    "no_movement_phrase",
    "parse_sources",
    "read_labels",
]


DEFAULT_PARAMS: dict[str, Any] = {
    "joints": list(ARM_JOINTS),
    "m": DEFAULT_M,
    "rate_hz": 30.0,
    "method": "pantilt",
    "threshold_rad_s": None,
    "min_rest_s": DEFAULT_JOINT_PARAMS.min_rest_s,
    "min_length_s": DEFAULT_JOINT_PARAMS.min_length_s,
}
"""Pipeline, segmentation and feature parameters (recorded in every model). ``threshold_rad_s``
None: thresholds relative to each recording's rest level (the segmentation defaults of
:data:`~gesturedata.recognition.segment.DEFAULT_JOINT_PARAMS`); a number: the absolute
single-threshold segmenter (models fitted before the relative default record 0.8 rad/s)."""

_SUFFIXES = ("_body_world.csv", "_hands_world.csv", "_body.csv", "_hands.csv")


@dataclass(frozen=True)
class Labelled:
    """One labelled gesture: ``[start_s, stop_s)`` of ``recording`` (None: the whole recording's
    detected segments)."""

    recording: Path
    label: str
    user: str
    start_s: float | None = None
    stop_s: float | None = None


def read_labels(path: str | Path) -> list[Labelled]:
    """Rows of a labels CSV (see the module docstring).

    Raises
    ------
    RecognitionError
        Unreadable file, missing columns, bad numbers, ``stop_s <= start_s``.
    """
    path = Path(path)
    try:
        with path.open(newline="") as f:
            rows = list(csv.DictReader(f))
            header = rows[0].keys() if rows else []
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise RecognitionError(f"cannot read labels CSV {path}: {err}", path=path) from err
    need = {"recording", "label", "start_s", "stop_s"}
    if not rows or not need <= set(header):
        raise RecognitionError(
            f"{path}: a labels CSV needs a header with {', '.join(sorted(need))} (optional user) "
            f"and at least one row; found columns {list(header)}",
            path=path,
            field="header",
        )
    out = []
    for i, r in enumerate(rows, start=2):
        try:
            a, b = float(r["start_s"]), float(r["stop_s"])
        except (TypeError, ValueError) as err:
            raise RecognitionError(
                f"{path} line {i}: start_s/stop_s must be numbers of seconds, got "
                f"{r['start_s']!r}, {r['stop_s']!r}",
                path=path,
                field="start_s",
            ) from err
        if not (np.isfinite(a) and np.isfinite(b) and b > a):
            raise RecognitionError(
                f"{path} line {i}: need start_s < stop_s, got [{a}, {b})",
                path=path,
                field="stop_s",
                value=(a, b),
            )
        rec = (path.parent / r["recording"]).resolve()
        user = r.get("user") or rec.name
        out.append(Labelled(rec, str(r["label"]).strip(), str(user), a, b))
    return out


def _label_from_name(p: Path) -> str:
    for s in _SUFFIXES:
        if p.name.endswith(s):
            return p.name[: -len(s)]
    return p.stem if p.suffix else p.name


def _is_labels_csv(p: Path) -> bool:
    if p.suffix != ".csv" or not p.is_file():
        return False
    try:
        with p.open() as f:
            first = f.readline()
    except (OSError, UnicodeDecodeError):
        return False
    cols = {c.strip() for c in first.split(",")}
    return {"recording", "label"} <= cols


def parse_sources(sources: Sequence[str | Path]) -> list[Labelled]:
    """Labels CSVs, ``LABEL=PATH`` recordings, or recordings named after their label."""
    out: list[Labelled] = []
    for s in sources:
        text = str(s)
        if "=" in text and not Path(text).exists():
            label, _, rest = text.partition("=")
            p = Path(rest)
            if not label or not p.exists():
                raise RecognitionError(
                    f"{text!r}: expected LABEL=PATH with an existing recording", field="demos"
                )
            out.append(Labelled(p.resolve(), label, p.name))
            continue
        p = Path(text)
        if not p.exists():
            raise RecognitionError(f"{p} does not exist", path=p, field="demos")
        if _is_labels_csv(p):
            out.extend(read_labels(p))
        else:
            out.append(Labelled(p.resolve(), _label_from_name(p), p.name))
    return out


class Recordings:
    """Trajectories and segments of recordings, each processed once.

    Parameters
    ----------
    params
        :data:`DEFAULT_PARAMS` overrides.
    """

    def __init__(self, params: dict[str, Any] | None = None) -> None:
        self.params = {**DEFAULT_PARAMS, **(params or {})}
        self._cache: dict[Path, tuple[JointTrajectory, list[Segment]]] = {}

    def get(self, path: Path) -> tuple[JointTrajectory, list[Segment]]:
        """Trajectory (rad, ``rate_hz``) and detected segments of one recording."""
        if path not in self._cache:
            from gesturedata.pipeline import PipelineOptions, recording_to_trajectory

            p = self.params
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                traj = recording_to_trajectory(
                    path, PipelineOptions(method=p["method"]), rate_hz=float(p["rate_hz"])
                ).trajectory
            for w in caught:
                # hands and wrists do not enter the arm features: their fallbacks are not news
                if not (
                    issubclass(w.category, GestureDataWarning) and "hand points" in str(w.message)
                ):
                    warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
            thr = p["threshold_rad_s"]
            segs = segment_trajectory(
                traj,
                threshold_rad_s=None if thr is None else float(thr),
                min_rest_s=float(p["min_rest_s"]),
                min_length_s=float(p["min_length_s"]),
                joints=p["joints"],
            )
            self._cache[path] = (traj, segs)
        return self._cache[path]

    def features(self, traj: JointTrajectory, segs: Sequence[Segment]) -> F64:
        """(S, 2·M·J) features of segments of ``traj``."""
        return segment_features(traj, segs, joints=self.params["joints"], m=int(self.params["m"]))


def match_segments(
    wanted: Sequence[tuple[float, float]], found: Sequence[Segment]
) -> list[int | None]:
    """For each wanted interval ``[a, b)``, the index of the found segment overlapping it most
    (None when none overlaps); each found segment is used at most once, largest overlaps first."""
    pairs = []
    for i, (a, b) in enumerate(wanted):
        for j, g in enumerate(found):
            ov = min(b, g.stop_s) - max(a, g.start_s)
            if ov > 0:
                pairs.append((ov, i, j))
    out: list[int | None] = [None] * len(wanted)
    used: set[int] = set()
    for _, i, j in sorted(pairs, reverse=True):
        if out[i] is None and j not in used:
            out[i] = j
            used.add(j)
    return out


def no_movement_phrase(params: dict[str, Any]) -> str:
    """What \"nothing moves\" means under these segmentation parameters (for error messages)."""
    thr = params.get("threshold_rad_s")
    if thr is None:
        return "no movement above the recording's rest level"
    return f"no movement above {float(thr):g} rad/s (lower --threshold-rad-s)"


def _interval_segment(traj: JointTrajectory, a: float, b: float) -> Segment:
    i0 = int(np.searchsorted(traj.times, a, side="left"))
    i1 = int(np.searchsorted(traj.times, b, side="left"))
    return Segment(a, b, i0, max(i1, i0), float("nan"), "")


def demonstrations(items: Sequence[Labelled], recs: Recordings) -> tuple[F64, list[Labelled]]:
    """Features of labelled gestures (matched detected segments, see the module docstring).

    Returns
    -------
    features, rows
        (N, n) features and the labelled row of each (a whole-recording source gives one row per
        detected segment, with its interval filled in).

    Raises
    ------
    RecognitionError
        A recording per label in which nothing moves above the threshold; segments too short for
        the FFT.
    """
    by_rec: dict[Path, list[Labelled]] = {}
    for it in items:
        by_rec.setdefault(it.recording, []).append(it)
    feats: list[F64] = []
    rows: list[Labelled] = []
    for path, its in by_rec.items():
        traj, segs = recs.get(path)
        whole = [it for it in its if it.start_s is None]
        timed = [it for it in its if it.start_s is not None]
        for it in whole:
            if not segs:
                raise RecognitionError(
                    f"{path}: {no_movement_phrase(recs.params)}, so no demonstration of "
                    f"{it.label!r} was found; check the recording",
                    path=path,
                    field="threshold_rad_s",
                )
            feats.append(recs.features(traj, segs))
            rows += [Labelled(path, it.label, it.user, g.start_s, g.stop_s) for g in segs]
        if timed:
            idx = match_segments([(it.start_s or 0.0, it.stop_s or 0.0) for it in timed], segs)
            use = []
            for it, j in zip(timed, idx, strict=True):
                if j is None:
                    warnings.warn(
                        f"{path}: no detected movement overlaps the labelled {it.label!r} "
                        f"[{it.start_s:.2f}, {it.stop_s:.2f}) s; using the labelled interval",
                        GestureDataWarning,
                        stacklevel=2,
                    )
                    use.append(_interval_segment(traj, it.start_s or 0.0, it.stop_s or 0.0))
                else:
                    use.append(segs[j])
            feats.append(recs.features(traj, use))
            rows += timed
    return (np.concatenate(feats) if feats else np.zeros((0, 0))), rows
