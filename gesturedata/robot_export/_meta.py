"""What every robot export shares: the limited pieces, the metadata document and the result."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gesturedata.robot_export._limit_check import LimitCounts, enforce, warn_counts
from gesturedata.robot_export._source import ExportSource, Piece, pieces

__all__ = ["EXPORT_FORMAT", "ExportResult", "limited_pieces", "metadata"]

EXPORT_FORMAT = {"name": "gesturedata.robot_export", "version": 1}


@dataclass(frozen=True)
class ExportResult:
    """What a robot export wrote.

    Attributes
    ----------
    format
        ``"qianim"``, ``"ros2"``, ``"ros1"`` or ``"naoqi"``.
    path
        The output (file or folder).
    files
        Every file written, the metadata file included.
    robot
        Robot the export is for.
    rate_hz
        The data's frame rate, Hz.
    per
        ``"sequence"`` or ``"recording"``: what one animation or trajectory message holds.
    items
        Animations (qianim files, NAOqi motions) or trajectory messages written.
    frames
        Frames written (sum over the items).
    limits
        Values the limits changed: ``{"position_clipped", "velocity_limited", "total"}``.
    metadata
        The export's metadata document.
    """

    format: str
    path: Path
    files: tuple[Path, ...]
    robot: str
    rate_hz: float
    per: str
    items: int
    frames: int
    limits: dict[str, Any]
    metadata: dict[str, Any]


def limited_pieces(
    src: ExportSource, per: str, fmt: str, *, warn: bool = True
) -> tuple[list[Piece], LimitCounts]:
    """The source's pieces with the robot's limits applied (and one warning counting changes).

    A unit sequence is limited on its own; a whole recording as one continuous motion (a robot
    playing it moves across the gaps too, so the speed limit holds there as well).
    """
    counts = LimitCounts()
    out = []
    for p in pieces(src, per):
        segs = None if per == "recording" else p.segments
        q = enforce(src.robot, src.joints, p.times_s, p.q, segs, counts)
        out.append(dataclasses.replace(p, q=q))
    if warn:
        warn_counts(counts, src.robot, fmt, sum(p.q.size for p in out))
    return out, counts


def metadata(
    fmt: str, src: ExportSource, per: str, counts: LimitCounts, items: list[dict[str, Any]]
) -> dict[str, Any]:
    """The metadata document of an export: which robot, rate and source, the limits' changes and
    one entry per item (no timestamps: the same input gives the same document)."""
    from gesturedata import __version__

    rate = src.rate_hz
    return {
        "format": EXPORT_FORMAT,
        "export": fmt,
        "gesturedata_version": __version__,
        "robot": src.robot,
        "rate_hz": round(rate, 9) if np.isfinite(rate) else None,
        "source": src.metadata(),
        "per": per,
        "joints": list(src.joints),
        "limits": counts.as_dict(),
        "items": items,
    }
