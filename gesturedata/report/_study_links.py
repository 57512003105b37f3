"""The report's links to the stimulus videos and the study pages, when a study folder exists.

A study folder is what ``gesturedata stimuli -o FOLDER`` writes: ``FOLDER/manifest.json`` (format
``gesturedata.study``) and ``FOLDER/study/`` (pages and clips). The report looks for them among
the folders it is given or, by default, one level inside the report's parent folder, inside
``studies/`` there, and inside the report folder itself (a rerun of the report replaces the
report folder whole, so a study kept there would not survive it: keep studies beside it, e.g.
``studies/pilot/`` next to ``reports/``). Links are relative to the report folder, so they work
from the moved report and from a copy of both folders.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TypedDict, cast

__all__ = ["find_studies", "study_link_blocks"]

_FORMAT = {"name": "gesturedata.study", "version": 1}  # gesturedata.stimuli.study.MANIFEST_FORMAT


class _StudySystem(TypedDict, total=False):
    """A system of the study (the manifest has its robot, source and length too)."""

    name: str


class _StudyVersion(TypedDict, total=False):
    """A counterbalanced questionnaire version: its number, its page (relative to the study
    folder) and its clips in order."""

    version: str
    page: str
    clips: list[str]


class _StudyManifest(TypedDict, total=False):
    """The fields of a study's ``manifest.json`` (:func:`gesturedata.stimuli.build_study`) that
    the links read: the study's id, its clips (how many, seconds each), the layout, the systems
    and the questionnaire versions."""

    format: dict[str, str | int]
    study: str
    n_clips: int
    clip_s: float
    layout: str
    systems: list[_StudySystem]
    versions: list[_StudyVersion]


def _manifest(folder: Path) -> _StudyManifest | None:
    try:
        doc = json.loads((folder / "manifest.json").read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    if not isinstance(doc, dict) or doc.get("format") != _FORMAT:
        return None
    return cast(_StudyManifest, doc)  # a study manifest: its format says so


def find_studies(report_dir: Path) -> list[Path]:
    """Study folders beside the report (see the module docstring), sorted by path."""
    report_dir = Path(report_dir)
    parents = [report_dir, report_dir.parent, report_dir.parent / "studies"]
    found: set[Path] = set()
    for parent in parents:
        if not parent.is_dir():
            continue
        for child in parent.iterdir():
            if child.is_dir() and not child.name.startswith(".") and _manifest(child) is not None:
                found.add(child.resolve())
    return sorted(found)


def study_link_blocks(
    report_dir: Path, studies: Sequence[Path] | None = None
) -> list[tuple[str, str, Any]]:
    """Report blocks (``(kind, title, payload)`` as in :mod:`gesturedata.report.render`) that
    link each study's pages, clips and manifest.

    Parameters
    ----------
    report_dir
        The folder the report is written to (links are relative to it).
    studies
        Study folders; None finds them with :func:`find_studies`.

    Returns
    -------
    list
        Empty when there is no study; else one ``("text", "Stimuli and user study", note)``
        and one ``("links", "", {label: relative path})`` per study.
    """
    folders = find_studies(report_dir) if studies is None else [Path(s) for s in studies]
    blocks: list[tuple[str, str, Any]] = []
    base = Path(report_dir).resolve()
    for folder in folders:
        doc = _manifest(folder)
        if doc is None:
            continue

        def rel(p: Path) -> str:
            return Path(os.path.relpath(p.resolve(), base)).as_posix()

        systems = ", ".join(s["name"] for s in doc.get("systems", []))
        versions = doc.get("versions", [])
        note = (
            f"Study {doc.get('study')}: {doc.get('n_clips')} clip(s) of {doc.get('clip_s'):g} s "
            f"per system ({systems}), layout {doc.get('layout')}, {len(versions)} "
            f"counterbalanced questionnaire versions. The pages open from the folder in a "
            "browser; the manifest is the key to the neutral clip names (keep it from "
            "participants). Ratings: gesturedata study collect RATINGS.csv... -m "
            f"{rel(folder / 'manifest.json')} -o ratings.csv, then gesturedata stats ratings.csv."
        )
        links: dict[str, str] = {}
        for v in versions:
            links[f"{doc.get('study')}: page of version {v['version']}"] = rel(folder / v["page"])
        links[f"{doc.get('study')}: stimulus videos"] = rel(folder / "study" / "clips")
        links[f"{doc.get('study')}: manifest (the key; experimenter only)"] = rel(
            folder / "manifest.json"
        )
        if not blocks:
            blocks.append(("text", "Stimuli and user study", note))
        else:
            blocks.append(("text", "", note))
        blocks.append(("links", "", links))
    return blocks
