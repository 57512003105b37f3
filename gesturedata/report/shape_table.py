"""The report's shape-error table: per recording and arm, from the dataset manifest (issue 12).

Self-contained so that the report's restructuring can move it as it is: :func:`shape_error_rows`
reads the ``shape_error`` field that :func:`gesturedata.dataset.write_dataset` records per
recording (see :func:`gesturedata.retarget.shape.summary`) and returns a header and rows.
"""

from __future__ import annotations

from typing import TypedDict

__all__ = [
    "HEADER",
    "ArmShapeError",
    "ErrorStats",
    "LimitErrors",
    "ShapeManifest",
    "ShapeRecording",
    "shape_error_rows",
]


class ErrorStats(TypedDict, total=False):
    """Statistics of an angle error over frames, deg (None for an empty set of frames; an older
    manifest has no ``median`` or ``max`` in some places)."""

    median: float | None
    p95: float | None
    max: float | None


class LimitErrors(TypedDict, total=False):
    """The upper-arm and forearm errors over the frames at a position limit."""

    upper_arm_deg: ErrorStats
    forearm_deg: ErrorStats


class ArmShapeError(TypedDict, total=False):
    """One arm's shape error (:func:`gesturedata.retarget.shape.summary`)."""

    frames: int
    missing_frames: int
    at_limit_fraction: float | None
    upper_arm_deg: ErrorStats
    forearm_deg: ErrorStats
    at_limit: LimitErrors
    final_deg: ErrorStats
    velocity_added_deg: ErrorStats


class ShapeRecording(TypedDict, total=False):
    """The part of a manifest's recording entry the table reads: its name and, per arm
    (``L``, ``R``), the shape error (absent for joint-state recordings)."""

    name: str
    shape_error: dict[str, ArmShapeError] | None


class ShapeManifest(TypedDict, total=False):
    """The part of a dataset manifest (``manifest.json``) the table reads."""

    recordings: list[ShapeRecording]


HEADER = [
    "recording",
    "arm",
    "frames",
    "at a limit (%)",
    "upper arm median / p95 (deg)",
    "forearm median / p95 (deg)",
    "at a limit: upper arm / forearm p95 (deg)",
    "played, median / p95 / max (deg)",
    "velocity stage added, median / p95 / max (deg)",
]


def _deg(value: float | None) -> str:
    return "–" if value is None else f"{float(value):.1f}"


def _pair(first: float | None, second: float | None) -> str:
    """``first / second``, deg ("–" for None)."""
    return f"{_deg(first)} / {_deg(second)}"


def _three(stats: ErrorStats) -> str:
    """``median / p95 / max`` (an older manifest without the median or max shows "–")."""
    return " / ".join(_deg(v) for v in (stats.get("median"), stats.get("p95"), stats.get("max")))


def shape_error_rows(manifest: ShapeManifest) -> tuple[list[str], list[list[str]]]:
    """(header, rows) of the shape-error table; no rows when no recording has a shape error
    (joint-state recordings, datasets written before issue 12)."""
    rows: list[list[str]] = []
    for rec in manifest.get("recordings", []):
        for side, se in sorted((rec.get("shape_error") or {}).items()):
            frac = se.get("at_limit_fraction")
            lim = se.get("at_limit", {})
            upper, fore = se.get("upper_arm_deg", {}), se.get("forearm_deg", {})
            rows.append(
                [
                    str(rec.get("name", "")),
                    side,
                    str(se.get("frames", 0)),
                    "–" if frac is None else f"{100 * float(frac):.0f}",
                    _pair(upper.get("median"), upper.get("p95")),
                    _pair(fore.get("median"), fore.get("p95")),
                    _pair(
                        lim.get("upper_arm_deg", {}).get("p95"),
                        lim.get("forearm_deg", {}).get("p95"),
                    ),
                    _three(se.get("final_deg", {})),
                    _three(se.get("velocity_added_deg", {})),
                ]
            )
    return list(HEADER), rows
