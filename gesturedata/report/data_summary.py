"""The report's ``data`` section: the recordings converted into the human dataset, what each
gave, and what the conversion dropped, clipped, skipped or failed on."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, TypedDict, cast

if TYPE_CHECKING:
    from gesturedata.dataset import Dataset
    from gesturedata.dataset.conversion import ConvertSummary

__all__ = ["DataSummary", "RecordingSummary", "data_summary"]


class RecordingSummary(TypedDict):
    """One recording of the human dataset: its name and speaker, where it was read from (path,
    format, sha256), the frames it had and kept (at the dataset rate), its segments and units,
    and the frames the pipeline dropped."""

    name: str
    speaker: str
    path: str
    format: str
    sha256: str
    source_frames: int
    frames: int
    segments: int
    units: int
    dropped_frames: int


class DataSummary(TypedDict):
    """``data`` of ``metrics.json``: every recording, the frames and units over all of them,
    the dataset rate (Hz), the frames dropped, per joint the frames clipped to a limit, the
    ``[path, reason]`` of each input that failed or was skipped, and the shape-error table
    (header, rows; :func:`~gesturedata.report.shape_table.shape_error_rows`)."""

    recordings: list[RecordingSummary]
    frames: int
    units: int
    rate_hz: float
    dropped_frames: int
    clipped_frames: dict[str, int]
    failures: list[list[str]]
    skipped: list[list[str]]
    shape_error: tuple[list[str], list[list[str]]]


def data_summary(summary: ConvertSummary, human: Dataset) -> DataSummary:
    """The report's data section from the conversion summary and the dataset manifest."""
    from gesturedata.report.shape_table import ShapeManifest, shape_error_rows

    man = human.manifest
    per_rec = {r["name"]: r for r in man.get("recordings", [])}
    recs: list[RecordingSummary] = []
    for src in man.get("sources", []):
        name = src.get("name", Path(src.get("path", "")).name)
        rec = per_rec.get(name, {})
        dropped = sum(int(st.get("dropped_frames", 0)) for st in rec.get("steps", []))
        recs.append(
            {
                "name": name,
                "speaker": src.get("speaker", name),
                "path": src.get("path", ""),
                "format": src.get("format", ""),
                "sha256": src.get("sha256", ""),
                "source_frames": int(src.get("frames", 0)),
                "frames": int(rec.get("frames", 0)),
                "segments": int(rec.get("segments", 0)),
                "units": int(rec.get("units", 0)),
                "dropped_frames": dropped,
            }
        )
    return {
        "recordings": recs,
        "frames": int(summary.frames),
        "units": int(human.units.n_units),
        "rate_hz": float(human.units.rate_hz),
        "dropped_frames": int(summary.dropped_frames),
        "clipped_frames": {k: int(v) for k, v in (summary.clipped_frames or {}).items()},
        "failures": [[path, reason] for path, reason in summary.failures],
        "skipped": [[path, reason] for path, reason in summary.skipped],
        # issue 12: per recording and arm (the manifest's recordings, as ShapeManifest reads them)
        "shape_error": shape_error_rows(cast(ShapeManifest, man)),
    }
