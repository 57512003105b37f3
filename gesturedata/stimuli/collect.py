"""Back to Table 3: the study pages' CSVs → ratings per real system, for ``gesturedata stats``.

The pages write what was rated under neutral names (``clip-07``, ``clip-07-A``). This step reads
the hidden manifest, checks that every row belongs to this study (the ``study`` id) and to one
of its versions, that the rated clip is in that version and the item in the questionnaire, maps
each neutral name to its system, and averages a participant's ratings of a system's clips item
by item (one clip per system, as in Zabala et al.: the rating itself). A participant id may
appear in one version only (two versions would be two different people under one code).

The output is the long form ``gesturedata stats`` reads: ``participant,system,item,rating``,
then ``version`` and ``n_clips`` (columns stats lists as ignored).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import polars as pl

from gesturedata.errors import StatsError
from gesturedata.stimuli.page import CSV_HEADER
from gesturedata.util.files import atomic_file

__all__ = ["CollectResult", "collect_ratings", "read_manifest"]


def read_manifest(path: str | Path) -> dict[str, Any]:
    """Read a study ``manifest.json`` (a study folder is accepted for its manifest).

    Raises
    ------
    StatsError
        Missing, not JSON, or not a gesturedata study manifest.
    """
    from gesturedata.stimuli.study import MANIFEST_FORMAT

    p = Path(path)
    if p.is_dir():
        p = p / "manifest.json"
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise StatsError(
            f"{p}: cannot read the study manifest ({err}); give the manifest.json that "
            "`gesturedata stimuli` wrote beside the study/ folder",
            path=p,
        ) from err
    fmt = doc.get("format") if isinstance(doc, dict) else None
    if fmt != MANIFEST_FORMAT:
        raise StatsError(
            f"{p} is not a gesturedata study manifest (format {fmt!r}, expected {MANIFEST_FORMAT})",
            path=p,
            field="format",
            value=fmt,
        )
    return dict(doc)


@dataclass(frozen=True)
class CollectResult:
    """The resolved ratings and where they went.

    Attributes
    ----------
    data
        polars DataFrame: participant, system, item, rating (float64), version, n_clips.
    out
        The CSV written, or None.
    participants
        Participants per version.
    files
        The page CSVs read.
    """

    data: pl.DataFrame
    out: Path | None
    participants: dict[str, int]
    files: tuple[str, ...]

    def to_dict(self) -> dict[str, Any]:
        """JSON-able summary."""
        return {
            "out": None if self.out is None else str(self.out),
            "rows": self.data.height,
            "participants": self.participants,
            "systems": self.data["system"].unique(maintain_order=True).to_list(),
            "files": list(self.files),
        }


def _read_page_csv(path: Path) -> pl.DataFrame:
    try:
        frame = pl.read_csv(path, infer_schema=False)
    except (OSError, pl.exceptions.PolarsError) as err:
        raise StatsError(f"{path}: cannot read as CSV: {err}", path=path) from err
    missing = [c for c in CSV_HEADER if c not in frame.columns]
    if missing:
        raise StatsError(
            f"{path}: not a study page's ratings (no columns {missing}; the page writes "
            f"{','.join(CSV_HEADER)})",
            path=path,
            field=missing[0],
        )
    return frame.with_row_index("line", offset=2).with_columns(
        pl.lit(str(path)).alias("source"), pl.col("line").cast(pl.Int64)
    )


def _check_rows(frame: pl.DataFrame, manifest: dict[str, Any], where: str) -> None:
    """Every row rates a clip, version and item of ``manifest``'s study: the first that does
    not is refused, naming its file and line and the column at fault."""
    study = manifest["study"]
    versions = {v["version"]: set(v["clips"]) for v in manifest["versions"]}
    items = {i["id"] for i in manifest["questionnaire"]["items"]}
    targets = {t: c["name"] for c in manifest["clips"] for t in c["targets"]}
    for row in frame.iter_rows(named=True):
        problem = _row_problem(row, study, versions, items, targets, where)
        if problem is not None:
            field, message = problem
            raise StatsError(
                f"{row['source']} line {row['line']}: {message}",
                path=row["source"],
                field=field,
                value=row[field],
            )


def _row_problem(
    row: dict[str, Any],
    study: str,
    versions: dict[str, set[str]],
    items: set[str],
    targets: dict[str, str],
    where: str,
) -> tuple[str, str] | None:
    """What is wrong with one ratings row, as ``(column, message)``; None when nothing is."""
    known = ", ".join(sorted(versions))
    if row["study"] != study:
        return "study", (
            f"ratings of study {row['study']!r} version {row['version']!r}, but {where} is "
            f"study {study!r} (versions {known}); collect these ratings with the manifest of "
            "their own study"
        )
    if row["version"] not in versions:
        return "version", (
            f"version {row['version']!r} is not a version of study {study!r} (versions {known})"
        )
    clip = targets.get(row["system"])
    if clip is None or clip != row["clip"] or clip not in versions[row["version"]]:
        return "system", (
            f"{row['system']!r} (clip {row['clip']!r}) is not rated in version "
            f"{row['version']!r} of study {study!r}; the file does not belong to this "
            "study's pages"
        )
    if row["item"] not in items:
        return "item", (
            f"item {row['item']!r} is not in the study's questionnaire ({', '.join(sorted(items))})"
        )
    return None


def _check_repeats(raw: pl.DataFrame) -> None:
    """A participant rates an item of a clip once: a second row (a file collected twice, two
    people under one code) is refused, naming both places."""
    keys = ["participant", "system", "item"]
    dup = raw.filter(pl.struct(keys).is_duplicated())
    if dup.height:
        first = dup.group_by(keys, maintain_order=True).agg("source", "line").row(0, named=True)
        where = ", ".join(
            f"{s} line {n}" for s, n in zip(first["source"], first["line"], strict=True)
        )
        raise StatsError(
            f"participant {first['participant']!r} rated {first['item']!r} of "
            f"{first['system']!r} more than once ({where}); collect each page's file once and "
            "give different people different codes",
            field="participant",
            value=first["participant"],
        )


def collect_ratings(
    paths: Sequence[str | Path], manifest: str | Path, out: str | Path | None = None
) -> CollectResult:
    """Map the pages' ratings to the real systems and write the ``gesturedata stats`` CSV.

    Parameters
    ----------
    paths
        CSV files downloaded from the study pages (any versions of the study).
    manifest
        The study's ``manifest.json`` (or the folder holding it).
    out
        CSV to write (atomically), or None to only return the table.

    Raises
    ------
    StatsError
        A row of another study or version, a clip or item the study does not have, a rating
        that is not a whole number on the scale, or a participant in two versions.
    """
    doc = read_manifest(manifest)
    where = str(Path(manifest))
    if not paths:
        raise StatsError("no ratings files given", field="paths")
    frames = [_read_page_csv(Path(p)) for p in paths]
    raw = pl.concat(frames, how="diagonal_relaxed").with_columns(
        pl.col(c).str.strip_chars() for c in CSV_HEADER
    )
    if raw.height == 0:
        raise StatsError(
            f"no ratings in {[str(p) for p in paths]} (a header only); give the CSVs the pages "
            "downloaded after the last video",
            field="rating",
        )
    _check_rows(raw, doc, where)
    q = doc["questionnaire"]["scale"]
    ratings = raw["rating"].cast(pl.Float64, strict=False)
    bad = raw.filter(
        ratings.is_null()
        | (ratings < q["low"])
        | (ratings > q["high"])
        | (ratings.round(0) != ratings)
    )
    if bad.height:
        r = bad.row(0, named=True)
        raise StatsError(
            f"{r['source']} line {r['line']}: rating {r['rating']!r} is not a whole number in "
            f"the study's scale {q['low']}-{q['high']}",
            path=r["source"],
            field="rating",
            value=r["rating"],
        )
    spans = raw.group_by("participant").agg(pl.col("version").n_unique().alias("n"))
    two = spans.filter(pl.col("n") > 1)
    if two.height:
        raise StatsError(
            f"participant {two['participant'][0]!r} has ratings in more than one version of "
            f"study {doc['study']!r}; a code must stand for one person: rename one of them",
            field="participant",
            value=two["participant"][0],
        )
    _check_repeats(raw)
    system_of = {t: s for c in doc["clips"] for t, s in c["targets"].items()}
    mapped = raw.with_columns(
        pl.col("system").replace_strict(system_of).alias("system"), ratings.alias("rating")
    )
    table = mapped.group_by(["participant", "system", "item"], maintain_order=True).agg(
        pl.col("rating").mean(),
        pl.col("version").first(),
        pl.col("clip").n_unique().alias("n_clips"),
    )
    # rows by participant, then systems and items in the study's order (Table 3 follows it)
    system_rank = {m["name"]: k for k, m in enumerate(doc["systems"])}
    item_rank = {i["id"]: k for k, i in enumerate(doc["questionnaire"]["items"])}
    table = (
        table.with_columns(
            pl.col("system").replace_strict(system_rank).alias("_s"),
            pl.col("item").replace_strict(item_rank).alias("_i"),
        )
        .sort(["participant", "_s", "_i"])
        .drop("_s", "_i")
    )
    counts = table.group_by("version").agg(pl.col("participant").n_unique())
    participants = {str(v): int(n) for v, n in counts.sort("version").iter_rows()}
    out_path = None if out is None else Path(out)
    if out_path is not None:
        with atomic_file(out_path) as tmp:
            table.write_csv(tmp)
    return CollectResult(table, out_path, participants, tuple(str(p) for p in paths))
