"""BVH text → hierarchy and motion arrays (no kinematics here; see ``_bvh_fk``).

The hierarchy is read token by token (it is small); the motion block by a C++ CSV reader over the
whole block (:mod:`._bvh_motion`). Every error is an :class:`IngestError` naming the file
and the line.

Channel semantics (Biovision, as Blender and bvhio read them): a joint's local transform is a
translation — the ``OFFSET``, with any axis that has a position channel replaced by that channel's
value — followed by the rotations in the order their channels are listed (intrinsic Euler angles in
degrees: ``Zrotation Xrotation Yrotation`` is ``Rz · Rx · Ry``). Position channels may sit on any
joint and before or after the rotations; non-root ones that hold offsets *from* the OFFSET
(MakeHuman) are added instead (:func:`._bvh_fk.additive_position_joints`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gesturedata.errors import IngestError
from gesturedata.ingest._bvh_hierarchy import CHANNEL_NAMES, BvhHierarchy, parse_hierarchy
from gesturedata.ingest._bvh_motion import read_motion
from gesturedata.types import F64

__all__ = [
    "CHANNEL_NAMES",
    "FRAME_TIME_RANGE_S",
    "BvhFile",
    "BvhHierarchy",
    "parse_bvh",
    "parse_hierarchy",
]


@dataclass(frozen=True, eq=False)
class BvhFile:
    """A parsed BVH file.

    Attributes
    ----------
    path
        The file.
    hierarchy
        The skeleton.
    frame_time
        ``Frame Time``, seconds per frame.
    motion
        (T, C) float64 channel values per frame (degrees for rotations, file units for positions).
    """

    path: Path
    hierarchy: BvhHierarchy
    frame_time: float
    motion: F64

    @property
    def n_frames(self) -> int:
        """Frames T."""
        return int(self.motion.shape[0])

    @property
    def rate_hz(self) -> float:
        """Frame rate, Hz (1 / ``Frame Time``)."""
        return 1.0 / self.frame_time


_HEADER = re.compile(r"^\s*(Frames|Frame\s+Time)\s*:\s*(\S*)\s*$")


def _header_value(path: Path, line: int, text: str, key: str) -> str:
    m = _HEADER.match(text)
    if m is None or re.sub(r"\s+", " ", m.group(1)) != key:
        raise IngestError(
            f"{path}, line {line}: expected '{key}: <number>', found {text.strip()[:60]!r}",
            path=path,
            field=f"line {line}",
        )
    return m.group(2)


FRAME_TIME_RANGE_S = (1e-4, 10.0)
"""Accepted ``Frame Time`` values, seconds: 0.1 to 10,000 frames per second (motion capture runs
at 30-1,000 fps; anything outside is a broken header, and a tiny or huge value would make frame
times that overflow or segments of one frame)."""


def parse_bvh(path: str | Path) -> BvhFile:
    """Read a BVH file: hierarchy, frame time and the (T, C) motion values.

    Raises
    ------
    IngestError
        Unreadable file, syntax errors, unknown channels, duplicate joints, a missing or bad
        ``Frames:`` / ``Frame Time:`` line, rows with the wrong number of values or non-numbers,
        and a row count that disagrees with ``Frames:`` — each naming the line.
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as err:
        raise IngestError(f"cannot read {p}: {err}", path=p) from err
    if raw.startswith(b"\xef\xbb\xbf"):  # UTF-8 byte order mark
        raw = raw[3:]
    m = re.search(rb"^[ \t]*MOTION[ \t\r]*$", raw, re.MULTILINE)
    if m is None:
        raise IngestError(
            f"{p}: no MOTION line; a BVH file is a HIERARCHY section followed by MOTION "
            "(truncated file?)",
            path=p,
        )
    head = raw[: m.start()].decode("latin-1").splitlines()
    first = next((ln.strip() for ln in head if ln.strip()), "")
    if first != "HIERARCHY":
        raise IngestError(f"{p}: does not start with HIERARCHY: not a BVH file", path=p)
    hier = parse_hierarchy(p, head)
    motion_line = len(head) + 1
    rest_start = raw.find(b"\n", m.start())
    rest_start = len(raw) if rest_start < 0 else rest_start + 1
    # the two header lines, skipping blank lines
    pos, line = rest_start, motion_line + 1
    header: list[tuple[int, str]] = []
    while len(header) < 2:
        key = ("Frames", "Frame Time")[len(header)]
        if pos >= len(raw):
            raise IngestError(
                f"{p}, line {line}: the file ends before the '{key}:' line of the MOTION "
                "section (truncated file?)",
                path=p,
                field=f"line {line}",
            )
        end = raw.find(b"\n", pos)
        end = len(raw) if end < 0 else end
        ln = raw[pos:end].decode("latin-1")
        if ln.strip():
            header.append((line, _header_value(p, line, ln, key)))
        pos, line = end + 1, line + 1
    (f_line, f_val), (t_line, t_val) = header
    if not f_val.isdigit():
        raise IngestError(
            f"{p}, line {f_line}: 'Frames: {f_val}' is not a whole number of frames",
            path=p,
            field=f"line {f_line}",
            value=f_val,
        )
    try:
        frame_time = float(t_val)
    except ValueError:
        frame_time = float("nan")
    lo, hi = FRAME_TIME_RANGE_S
    if not (np.isfinite(frame_time) and lo <= frame_time <= hi):
        raise IngestError(
            f"{p}, line {t_line}: 'Frame Time: {t_val}' must be a number of seconds per frame "
            f"from {lo:g} to {hi:g} ({1 / hi:g}-{1 / lo:g} frames per second); fix the header "
            "(e.g. 0.0083333 for 120 fps)",
            path=p,
            field=f"line {t_line}",
            value=t_val,
        )
    n_frames = int(f_val)
    motion = read_motion(p, raw, min(pos, len(raw)), line, hier.n_channels, n_frames)
    if motion.shape[0] != n_frames:
        first_data = line
        data_lines = [
            first_data + i
            for i, ln in enumerate(raw[min(pos, len(raw)) :].decode("latin-1").splitlines())
            if ln.strip()
        ]
        if motion.shape[0] < n_frames:
            last = data_lines[-1] if data_lines else first_data - 1
            raise IngestError(
                f"{p}, line {f_line}: 'Frames: {n_frames}' but the motion block has only "
                f"{motion.shape[0]} rows (it ends at line {last}); the file is truncated or the "
                "count is wrong",
                path=p,
                field=f"line {f_line}",
                value=n_frames,
            )
        extra = data_lines[n_frames]
        raise IngestError(
            f"{p}, line {extra}: row {n_frames + 1} of the motion block is beyond "
            f"'Frames: {n_frames}' (line {f_line}), which has {motion.shape[0]} rows; fix the "
            "count or remove the extra rows",
            path=p,
            field=f"line {extra}",
            value=n_frames,
        )
    if n_frames == 0:
        raise IngestError(f"{p}, line {f_line}: 'Frames: 0': the file has no motion", path=p)
    return BvhFile(p, hier, frame_time, motion)
