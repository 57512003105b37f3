"""Reading robot animations by file type, and reference sets of them at a common rate."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from gesturedata.errors import GestureDataError, IngestError
from gesturedata.ingest._reader_boundary import reader_boundary
from gesturedata.ingest.animations.choregraphe_py import read_choregraphe_py
from gesturedata.ingest.animations.qianim import read_qianim
from gesturedata.ingest.animations.xar import read_xar
from gesturedata.types import JointTrajectory
from gesturedata.util.trajectory import resample_trajectory

__all__ = ["ANIMATION_SUFFIXES", "animation_files", "read_animation", "read_reference_set"]

ANIMATION_SUFFIXES = (".qianim", ".xar", ".py")
"""File types read as animations."""


@reader_boundary
def read_animation(
    path: str | Path, *, rate_hz: float | None = None, robot: str = "pepper"
) -> JointTrajectory:
    """Read one robot animation into a joint trajectory.

    Parameters
    ----------
    path
        A Choregraphe / QiSDK ``.qianim`` file, a Choregraphe ``.xar`` behaviour, or a
        Choregraphe Python export (``.py``, parsed, never executed).
    rate_hz
        Sampling rate for Python exports, Hz (required there; they carry none). ``.qianim`` and
        ``.xar`` files are sampled once per frame at their own rate and ignore it.
    robot
        Robot name given to the trajectory.

    Returns
    -------
    JointTrajectory
        Radians (hands 0 … 1) of the joints the file animates; others are absent (the caller
        fills them, e.g. with :func:`gesturedata.util.trajectory.select_joints`).
    """
    p = Path(path)
    if not p.is_file():
        raise IngestError(f"{p}: no such animation file", path=p)
    suffix = p.suffix.lower()
    if suffix == ".qianim":
        return read_qianim(p, robot=robot)
    if suffix == ".xar":
        return read_xar(p, robot=robot)
    if suffix == ".py":
        if rate_hz is None:
            raise IngestError(
                f"{p}: a Choregraphe Python export has no frame rate; pass rate_hz",
                path=p,
                field="rate_hz",
            )
        return read_choregraphe_py(p, rate_hz=rate_hz, robot=robot)
    raise IngestError(
        f"{p}: unknown animation type {suffix!r}; readable: {', '.join(ANIMATION_SUFFIXES)}",
        path=p,
        field="suffix",
        value=suffix,
    )


def animation_files(folder_or_files: str | Path | Sequence[str | Path]) -> list[Path]:
    """Animation files named, or found (recursively, sorted) in named folders."""
    items = [folder_or_files] if isinstance(folder_or_files, (str, Path)) else list(folder_or_files)
    files: list[Path] = []
    for item in items:
        p = Path(item)
        if p.is_dir():
            found = sorted(
                f for f in p.rglob("*") if f.is_file() and f.suffix.lower() in ANIMATION_SUFFIXES
            )
            if not found:
                raise IngestError(
                    f"{p}: no animation files ({', '.join(ANIMATION_SUFFIXES)}) in this folder",
                    path=p,
                )
            files.extend(found)
        elif p.is_file():
            files.append(p)
        else:
            raise IngestError(f"{p}: no such file or folder", path=p)
    if not files:
        raise IngestError("no animation files given", field="paths")
    return files


def read_reference_set(
    folder_or_files: str | Path | Sequence[str | Path],
    *,
    rate_hz: float,
    robot: str = "pepper",
) -> list[JointTrajectory]:
    """Read a reference set of animations, each resampled to ``rate_hz``.

    Parameters
    ----------
    folder_or_files
        Animation files and/or folders of them (searched recursively).
    rate_hz
        Common frame rate, Hz (the evaluated dataset's rate).
    robot
        Robot name given to the trajectories.

    Returns
    -------
    list of JointTrajectory
        One per file, in order, sampled at the file's rate and resampled linearly with
        :func:`gesturedata.util.trajectory.resample_trajectory` (provenance records both).
    """
    if not (isinstance(rate_hz, (int, float)) and rate_hz > 0):
        raise IngestError(
            f"rate_hz must be a positive number, got {rate_hz!r}", field="rate_hz", value=rate_hz
        )
    out: list[JointTrajectory] = []
    for f in animation_files(folder_or_files):
        traj = read_animation(f, rate_hz=rate_hz, robot=robot)
        try:
            out.append(resample_trajectory(traj, rate_hz))
        except GestureDataError as err:
            raise IngestError(f"{f}: {err}", path=f) from err
    return out
