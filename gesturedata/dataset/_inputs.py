"""What ``convert`` reads from the paths a user gives: folders opened, MediaPipe trials grouped,
duplicates read once.

- A folder of BVH files, of MediaPipe CSV exports or of robot animations (``.qianim``,
  ``.xar``) — and of no other recording format — stands for its files, in name order.
- The files of one MediaPipe trial (``<trial>_body.csv``, ``_body_world.csv``, ``_hands.csv``,
  ``_hands_world.csv``), however many of them are named or globbed, are one recording: the trial
  body file, read by :func:`gesturedata.ingest.read_mediapipe` with the others (world
  landmarks preferred where present).
- A file with the same bytes as an earlier input (same sha256) is read once, with a note.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from gesturedata.ingest import MEDIAPIPE_SUFFIXES
from gesturedata.ingest import mediapipe_trial_prefix as trial_prefix
from gesturedata.util.files import sha256_path

__all__ = ["FOLDER_SUFFIXES", "Inputs", "expand_inputs"]

FOLDER_SUFFIXES = (".bvh", ".qianim", ".xar")
"""Files a folder may stand for (MediaPipe CSVs besides)."""


@dataclass(frozen=True)
class Inputs:
    """The recordings to read, the speaker of each (when given) and notes on what was merged."""

    paths: list[Path]
    speakers: list[str] | None
    notes: list[tuple[str, str]]


def _folder_files(folder: Path) -> list[Path] | None:
    """The files a folder stands for, or None when it is a recording itself (or holds none)."""
    if (folder / "metadata.yaml").is_file():
        return None
    # every entry but sub-folders: a FIFO or a dangling link named like a recording fails when read
    # (as an unreadable file does) instead of vanishing from the dataset without a word
    files = sorted(f for f in folder.iterdir() if not f.is_dir())
    mediapipe = [f for f in files if f.name.endswith(MEDIAPIPE_SUFFIXES)]
    for suffix in FOLDER_SUFFIXES:
        found = [f for f in files if f.suffix.lower() == suffix]
        if found:
            return found + mediapipe
    return mediapipe or None


def _digest(path: Path, cache: dict[Path, str]) -> str:
    if path not in cache:
        cache[path] = sha256_path(path)
    return cache[path]


def expand_inputs(paths: Sequence[Path], speakers: Sequence[str] | None = None) -> Inputs:
    """The recordings behind ``paths`` (module docstring), in the order first named.

    Parameters
    ----------
    paths
        What the user gave: files, folders, MediaPipe trial files or prefixes.
    speakers
        One speaker label per path, or None; a folder's files inherit its label.

    Returns
    -------
    Inputs
        Paths to read (a MediaPipe trial as its body file), their speakers, and notes
        ``(path, what happened)`` for inputs read with another one.
    """
    expanded: list[tuple[Path, str | None]] = []
    for i, p in enumerate(paths):
        label = None if speakers is None else speakers[i]
        inner = _folder_files(p) if p.is_dir() else None
        expanded.extend((f, label) for f in (inner if inner is not None else [p]))
    out: list[Path] = []
    labels: list[str | None] = []
    notes: list[tuple[str, str]] = []
    seen_trial: dict[Path, Path] = {}
    seen_size: dict[int, list[Path]] = {}
    digests: dict[Path, str] = {}
    for p, label in expanded:
        is_mediapipe = (p.suffix.lower() == ".csv" and p.name.endswith(MEDIAPIPE_SUFFIXES)) or (
            not p.exists() and trial_prefix(p) is not None
        )
        prefix = trial_prefix(p) if is_mediapipe else None
        if prefix is not None:
            if prefix in seen_trial:
                continue  # another file of a trial already read as one recording
            seen_trial[prefix] = p
            # the trial's body file (world landmarks first): the reader finds the others
            body = [Path(f"{prefix}{s}") for s in ("_body_world.csv", "_body.csv")]
            p = next((b for b in body if b.is_file()), p)
        if p.is_file():
            # hashed only when an earlier file has the same size (large recordings are read once)
            size = p.stat().st_size
            twins = [
                q for q in seen_size.get(size, []) if _digest(q, digests) == _digest(p, digests)
            ]
            if twins:
                notes.append((str(p), f"the same content as {twins[0]}: read once"))
                continue
            seen_size.setdefault(size, []).append(p)
        out.append(p)
        labels.append(label)
    return Inputs(out, None if speakers is None else [str(x) for x in labels], notes)
