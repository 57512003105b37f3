"""OpenPose ``--write_json`` folders: one ``<name>_<frame>_keypoints.json`` per video frame.

The frame index comes from the digits before ``_keypoints.json`` (files may be missing: those
frames are absent); times are ``(index - first index) / fps`` with ``fps`` given by the user, as
the files hold no time. ``pose_keypoints_2d`` is BODY_25 (75 values: x, y pixels, confidence),
``hand_left/right_keypoints_2d`` 21 points each; a point at (0, 0) with confidence 0 was not
detected. When the ``*_3d`` arrays are filled (OpenPose's 3-D reconstruction, 4 values per point:
x, y, z, score) those are read instead, in metres in the camera optical frame (z forward, x right,
y down); values whose median depth exceeds 20 are taken to be millimetres (OpenPose writes the
units of its calibration, usually mm) and divided by 1000, with a warning.
"""

from __future__ import annotations

import json
import re
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from gesturedata.errors import GestureDataWarning, IngestError
from gesturedata.ingest._assemble import PeopleAccumulator

__all__ = ["FRAME_FILE", "read_openpose_folder"]

FRAME_FILE = re.compile(r"(\d+)_keypoints\.json$")
_FIELDS_2D = (
    ("pose_keypoints_2d", 25),
    ("hand_left_keypoints_2d", 21),
    ("hand_right_keypoints_2d", 21),
)
_FIELDS_3D = (
    ("pose_keypoints_3d", 25),
    ("hand_left_keypoints_3d", 21),
    ("hand_right_keypoints_3d", 21),
)


def frame_files(folder: Path) -> list[tuple[int, Path]]:
    """(frame index, file) of every ``*_keypoints.json`` in ``folder``, by index."""
    found = []
    for p in folder.iterdir():
        m = FRAME_FILE.search(p.name)
        if m and p.is_file():
            found.append((int(m.group(1)), p))
    return sorted(found)


def _load(path: Path) -> dict[str, Any]:
    try:
        doc = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise IngestError(
            f"{path} is not readable OpenPose JSON ({err}); remove or re-export it", path=path
        ) from err
    if not isinstance(doc, dict) or not isinstance(doc.get("people"), list):
        raise IngestError(
            f"{path} has no 'people' list: not OpenPose --write_json output", path=path
        )
    return doc


def _is_3d(doc: dict[str, Any]) -> bool:
    return any(
        isinstance(p, dict) and len(p.get("pose_keypoints_3d") or ()) > 0 for p in doc["people"]
    )


def read_openpose_folder(folder: Path, fps: float | None) -> tuple[Any, int]:
    """Read a folder; returns (Stacked arrays, frame indices) — see :func:`gesturedata.ingest.read`.

    Returns
    -------
    stacked
        :class:`~gesturedata.ingest._assemble.Stacked` with ``log_ns`` = frame times in ns.
    d
        2 (pixels) or 3 (metres).
    """
    if fps is None or not np.isfinite(fps) or fps <= 0:
        raise IngestError(
            f"{folder} is an OpenPose JSON folder, which holds no timestamps; pass its frame "
            "rate with fps=... (--fps), e.g. fps=30",
            path=folder,
            field="fps",
            value=fps,
        )
    files = frame_files(folder)
    if not files:
        raise IngestError(f"{folder} holds no *_keypoints.json files", path=folder)
    docs = [_load(p) for _, p in files]
    three_d = _is_3d(docs[0]) or any(_is_3d(d) for d in docs)
    fields, d = (_FIELDS_3D, 3) if three_d else (_FIELDS_2D, 2)
    width = d + 1
    p_max = max(len(doc["people"]) for doc in docs)
    values = np.full((len(docs), max(p_max, 1), 67, width), np.nan)
    people = np.array([len(doc["people"]) for doc in docs], np.int64)
    for i, (doc, (_, path)) in enumerate(zip(docs, files, strict=True)):
        for j, person in enumerate(doc["people"]):
            k0 = 0
            for name, k in fields:
                raw = person.get(name) or [] if isinstance(person, dict) else []
                if len(raw) == 0 and name != fields[0][0]:
                    values[i, j, k0 : k0 + k] = 0.0  # hands not exported: not detected
                elif len(raw) != k * width:
                    raise IngestError(
                        f"{path}: person {j} {name} has {len(raw)} values; {k} points x {width} "
                        f"are needed (BODY_25 with hands). Was OpenPose run with another "
                        "--model_pose (e.g. COCO)? Only BODY_25 is read",
                        path=path,
                        field=name,
                        value=len(raw),
                    )
                else:
                    values[i, j, k0 : k0 + k] = np.asarray(raw, dtype=np.float64).reshape(k, width)
                k0 += k
    if three_d:
        z = values[..., 2][values[..., 3] > 0]
        if z.size and np.nanmedian(np.abs(z)) > 20.0:
            warnings.warn(
                f"{folder}: 3-D keypoints look like millimetres (median depth "
                f"{np.nanmedian(np.abs(z)):.0f}); converted to metres",
                GestureDataWarning,
                stacklevel=3,
            )
            values[..., :3] /= 1000.0
    idx = np.array([i for i, _ in files], np.int64)
    t_ns = np.round((idx - idx[0]) / float(fps) * 1e9).astype(np.int64)
    acc = PeopleAccumulator(67, d, capacity=len(docs))
    acc.add(values, people, np.zeros_like(t_ns), t_ns)
    return acc.finish(), d
