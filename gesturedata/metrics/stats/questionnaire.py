"""Reading Likert questionnaires from CSV files, in long or wide form.

Long form has one rating per row: a participant column, a system column, an item column and a
rating column (names recognised case-insensitively, see ``_ALIASES``). Wide form has one row per
participant and one column per item × system, named by a pattern such as ``"{item}_{system}"``.
The form is detected from the header unless given. Every reader call returns a
:class:`QuestionnaireTable` whose ``columns`` lines say how each column was understood.

Validation (docs/metrics.md): ratings must be numbers within the declared scale, a participant may
answer an (item, system) once, and empty cells (``""``, ``NA``, ``NaN``) are missing answers; the
pairing of systems is checked per item by :func:`~gesturedata.metrics.stats.compare_systems`.
Errors name the file, the CSV line (the header is line 1) and the column.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import polars as pl

from gesturedata.errors import StatsError

__all__ = ["QuestionnaireTable", "parse_scale", "read_questionnaire"]

Form = Literal["auto", "long", "wide"]

_ALIASES: dict[str, tuple[str, ...]] = {
    "participant": (
        "participant",
        "participant_id",
        "participantid",
        "subject",
        "respondent",
        "id",
    ),
    "system": ("system", "condition"),
    "item": ("item", "question", "measure"),
    "rating": ("rating", "score", "response", "value"),
}
_MISSING = ("", "na", "nan", "null", "none")

MAX_COLUMNS = 10_000
"""Most columns of a questionnaire CSV (a header's commas bound them, counted before the file is
parsed). Questionnaires have tens to hundreds of item x system columns; polars holds each column
in its own buffers (a one-line file of 60,000 columns, 650 KB, took 440 MB and 1.5 GB of address
space), so wider files are refused."""


@dataclass(frozen=True, eq=False)
class QuestionnaireTable:
    """Ratings in long form, whatever form the files had.

    Attributes
    ----------
    data
        polars DataFrame with columns ``participant`` (str), ``system`` (str), ``item`` (str),
        ``rating`` (float64, never null), ``source`` (file, str) and ``line`` (CSV line, int).
    form
        ``"long"`` or ``"wide"`` per file, joined with ``","`` when files differ.
    columns
        Human-readable lines saying how each column of each file was understood.
    systems
        Systems in order of first appearance.
    items
        Items in order of first appearance.
    scale
        (low, high) declared rating range, or None when not checked.
    integer
        True when every rating is a whole number (differences are then exact integers).
    n_missing
        Number of empty rating cells skipped.
    """

    data: pl.DataFrame
    form: str
    columns: tuple[str, ...]
    systems: tuple[str, ...]
    items: tuple[str, ...]
    scale: tuple[float, float] | None
    integer: bool
    n_missing: int


def parse_scale(text: str) -> tuple[float, float]:
    """Parse ``"1-5"`` (or ``"0-10"``, ``"1..7"``) into (low, high)."""
    m = re.fullmatch(r"\s*(-?\d+(?:\.\d+)?)\s*(?:-|\.\.|:)\s*(-?\d+(?:\.\d+)?)\s*", text)
    if m is None or float(m.group(1)) >= float(m.group(2)):
        raise StatsError(
            f"scale must look like '1-5' (low-high, low < high), got {text!r}",
            field="scale",
            value=text,
        )
    return float(m.group(1)), float(m.group(2))


def _find(columns: Sequence[str], role: str) -> str | None:
    lowered = {c.strip().lower(): c for c in columns}
    for alias in _ALIASES[role]:
        if alias in lowered:
            return lowered[alias]
    return None


def _pattern_regex(
    pattern: str, systems: Sequence[str] | None, *, item_greedy: bool = True
) -> re.Pattern[str]:
    if pattern.count("{item}") != 1 or pattern.count("{system}") != 1:
        raise StatsError(
            f"column pattern must contain {{item}} and {{system}} once each, got {pattern!r}",
            field="pattern",
            value=pattern,
        )
    # one part greedy, the other minimal: "a_b_c" with "{item}_{system}" reads item "a_b",
    # system "c" (item greedy) or item "a", system "b_c"; naming the systems makes it exact
    sys_re = (
        "|".join(re.escape(s) for s in systems) if systems else (".+?" if item_greedy else ".+")
    )
    parts = re.split(r"(\{item\}|\{system\})", pattern)
    body = "".join(
        ("(?P<item>.+)" if item_greedy else "(?P<item>.+?)")
        if p == "{item}"
        else f"(?P<system>{sys_re})"
        if p == "{system}"
        else re.escape(p)
        for p in parts
    )
    return re.compile(f"^{body}$")


def _choose_reading(
    pattern: str, systems: Sequence[str] | None, columns: list[str], notes: list[str]
) -> re.Pattern[str]:
    """Pick how wide-form column names split into item and system.

    With ``systems`` given the split is exact. Otherwise two readings are tried — the item part
    greedy (items may contain the separator) and the system part greedy (systems may) — and the
    first one giving at least two systems with every item rated under every system is used.
    """
    if systems:
        return _pattern_regex(pattern, systems)
    readings = []
    for greedy in (True, False):
        regex = _pattern_regex(pattern, None, item_greedy=greedy)
        pairs = {(m["item"], m["system"]) for c in columns if (m := regex.match(c))}
        items = {i for i, _ in pairs}
        found = {s for _, s in pairs}
        readings.append(regex)
        if len(found) >= 2 and len(pairs) == len(items) * len(found):
            if not greedy:
                notes.append("  (system names contain the separator: item part read minimal)")
            return regex
    notes.append(
        "  (no reading of the column names gives a complete item x system grid; pass the system "
        "names to read them exactly)"
    )
    return readings[0]


def _ratings(
    frame: pl.DataFrame, column: str, path: str, line_offset: int
) -> tuple[pl.Series, int]:
    """Column -> float ratings (null = missing); a non-number is an error naming line/column."""
    raw = frame[column].str.strip_chars()
    missing = raw.is_null() | raw.str.to_lowercase().is_in(list(_MISSING))
    values = raw.cast(pl.Float64, strict=False)
    bad = (~missing) & values.is_null()
    if bad.any():
        idx = bad.arg_true().to_list()[:5]
        cells = ", ".join(f"line {i + line_offset} {raw[i]!r}" for i in idx)
        raise StatsError(
            f"{path}: column {column!r} has ratings that are not numbers ({cells}); ratings must "
            "be numbers, with empty cells or NA for missing answers",
            path=path,
            field=column,
            value=[raw[i] for i in idx],
        )
    return values.set(missing, None), int(missing.sum())


def _read_one(
    path: Path,
    form: Form,
    pattern: str,
    systems: Sequence[str] | None,
    item_columns: Sequence[str] | None,
) -> tuple[pl.DataFrame, str, list[str], int]:
    _check_width(path)
    try:
        frame = pl.read_csv(path, infer_schema=False, null_values=None)
    except (OSError, pl.exceptions.PolarsError) as err:
        raise StatsError(f"{path}: cannot read as CSV: {err}", path=path) from err
    if frame.height == 0:
        raise StatsError(f"{path}: no data rows below the header", path=path)
    cols = frame.columns
    roles = {r: _find(cols, r) for r in _ALIASES}
    is_long = all(roles[r] for r in ("system", "item", "rating"))
    if form == "long" and not is_long:
        raise StatsError(
            f"{path}: long form needs system, item and rating columns; header has {cols}",
            path=path,
        )
    chosen = "long" if (form == "long" or (form == "auto" and is_long)) else "wide"
    notes: list[str] = [f"{path}: read as {chosen} form ({frame.height} rows)"]
    frame = frame.with_row_index("_row")
    lines = pl.col("_row").cast(pl.Int64) + 2
    if chosen == "long":
        pcol = roles["participant"]
        if pcol is None:
            raise StatsError(
                f"{path}: long form needs a participant column (one of "
                f"{list(_ALIASES['participant'])}); header has {cols}",
                path=path,
            )
        rating, n_missing = _ratings(frame, str(roles["rating"]), str(path), 2)
        for role in ("participant", "system", "item", "rating"):
            notes.append(f"  {role} <- column {roles[role]!r}")
        others = [c for c in cols if c not in roles.values()]
        if others:
            notes.append(f"  ignored columns: {others}")
        out = frame.select(
            pl.col(pcol).str.strip_chars().alias("participant"),
            pl.col(str(roles["system"])).str.strip_chars().alias("system"),
            pl.col(str(roles["item"])).str.strip_chars().alias("item"),
            lines.alias("line"),
        ).with_columns(rating.alias("rating"))
        if item_columns:
            out = out.filter(pl.col("item").is_in(list(item_columns)))
    else:
        pcol = roles["participant"]
        candidates = list(item_columns) if item_columns else [c for c in cols if c != pcol]
        known = set(cols)
        unknown = [c for c in candidates if c not in known]
        if unknown:
            raise StatsError(
                f"{path}: item columns {unknown} are not in the header {cols}",
                path=path,
                field="item_columns",
                value=unknown,
            )
        notes.append(
            f"  participant <- column {pcol!r}"
            if pcol
            else "  participant <- row (no participant column; each row is one participant)"
        )
        regex = _choose_reading(pattern, systems, [c.strip() for c in candidates], notes)
        matched: list[tuple[str, str, str]] = []  # column, item, system
        ignored: list[str] = []
        for c in candidates:
            m = regex.match(c.strip())
            if m is None:
                ignored.append(c)
                continue
            matched.append((c, m["item"], m["system"]))
            notes.append(f"  {c!r} -> item {m['item']!r}, system {m['system']!r}")
        if ignored:
            notes.append(f"  ignored columns (not matching {pattern!r}): {ignored}")
        if not matched:
            raise StatsError(
                f"{path}: no column matches the pattern {pattern!r} (header {cols}); pass the "
                "column pattern (e.g. '{item}_{system}') or use long form with participant, "
                "system, item and rating columns",
                path=path,
                field="pattern",
                value=pattern,
            )
        ids = (
            pl.col(pcol).str.strip_chars()
            if pcol
            else pl.lit(f"{path.stem}:") + (pl.col("_row") + 2).cast(pl.Utf8)
        )
        out, n_missing = _wide_ratings(frame, matched, ids, lines, path)
    return out.with_columns(pl.lit(str(path)).alias("source")), chosen, notes, n_missing


def _check_width(path: Path) -> None:
    """Refuse a header of more than :data:`MAX_COLUMNS` columns before polars parses the file
    (every comma of the first line counted, quoted or not: an upper bound)."""
    commas, chunk = 0, b""
    try:
        with path.open("rb") as fh:
            while (chunk := fh.read(1 << 16)) and b"\n" not in chunk and b"\r" not in chunk:
                commas += chunk.count(b",")
                if commas >= MAX_COLUMNS:
                    break
    except OSError as err:
        raise StatsError(f"{path}: cannot read as CSV: {err.strerror or err}", path=path) from err
    commas += chunk.split(b"\n")[0].split(b"\r")[0].count(b",") if commas < MAX_COLUMNS else 0
    if commas + 1 > MAX_COLUMNS:
        raise StatsError(
            f"{path}: the header has more than {MAX_COLUMNS:,} columns (MAX_COLUMNS); a "
            "questionnaire has one per item and system (wide form) or four (long form): check "
            "the file is the questionnaire and its line ends are intact",
            path=path,
            value=MAX_COLUMNS,
        )


def _wide_ratings(
    frame: pl.DataFrame,
    matched: list[tuple[str, str, str]],
    ids: pl.Expr,
    lines: pl.Expr,
    path: Path,
) -> tuple[pl.DataFrame, int]:
    """The wide-form ratings of the ``matched`` (column, item, system) columns in long form, in
    column order, and the number of missing cells: one unpivot of all columns (a file of tens of
    thousands of columns costs what its cells cost, not columns x columns)."""
    names = [f"_c{k}" for k in range(len(matched))]  # unique even if a column is named twice
    long = frame.select(
        ids.alias("participant"),
        lines.alias("line"),
        *[pl.col(c).alias(n) for (c, _, _), n in zip(matched, names, strict=True)],
    ).unpivot(index=["participant", "line"], on=names, variable_name="_col", value_name="_raw")
    raw = pl.col("_raw").str.strip_chars()
    missing = raw.is_null() | raw.str.to_lowercase().is_in(list(_MISSING))
    value = raw.cast(pl.Float64, strict=False)
    long = long.with_columns(missing.alias("_missing"), value.alias("_value"))
    bad = long.filter(~pl.col("_missing") & pl.col("_value").is_null())
    if bad.height:
        first = min(int(c[2:]) for c in bad["_col"].unique().to_list())  # "_c<k>" -> k
        _ratings(frame, matched[first][0], str(path), 2)  # raises, naming lines and column
    out = long.select(
        "participant",
        pl.col("_col").replace_strict(names, [s for _, _, s in matched]).alias("system"),
        pl.col("_col").replace_strict(names, [i for _, i, _ in matched]).alias("item"),
        "line",
        pl.when(pl.col("_missing")).then(None).otherwise(pl.col("_value")).alias("rating"),
    )
    return out, int(long["_missing"].sum())


def read_questionnaire(
    paths: str | Path | Sequence[str | Path],
    *,
    scale: tuple[float, float] | None = (1, 5),
    form: Form = "auto",
    pattern: str = "{item}_{system}",
    systems: Sequence[str] | None = None,
    item_columns: Sequence[str] | None = None,
) -> QuestionnaireTable:
    """Read one or more questionnaire CSV files into a long-form table.

    Parameters
    ----------
    paths
        CSV file(s); their ratings are concatenated (e.g. one file per questionnaire order).
    scale
        (low, high) allowed rating range, inclusive (default the five-point Likert 1–5); None
        skips the check.
    form
        ``"auto"`` (long when the header has system, item and rating columns), ``"long"`` or
        ``"wide"``.
    pattern
        Wide-form column pattern with ``{item}`` and ``{system}``.
    systems
        Known system names: makes wide-form columns match exactly (items may then contain the
        pattern's separator).
    item_columns
        Wide form: the only columns to read as items; long form: the only items to keep.

    Returns
    -------
    QuestionnaireTable
        The ratings with a report of how columns were understood.
    """
    path_list = [Path(paths)] if isinstance(paths, (str, Path)) else [Path(p) for p in paths]
    if not path_list:
        raise StatsError("no questionnaire files given", field="paths")
    frames: list[pl.DataFrame] = []
    forms: list[str] = []
    notes: list[str] = []
    n_missing = 0
    for p in path_list:
        if not p.is_file():
            raise StatsError(f"{p}: no such questionnaire file", path=p)
        f, chosen, n, miss = _read_one(p, form, pattern, systems, item_columns)
        frames.append(f)
        forms.append(chosen)
        notes.extend(n)
        n_missing += miss
    data = pl.concat(frames).filter(pl.col("rating").is_not_null())
    if data.height == 0:
        raise StatsError(f"no ratings found in {[str(p) for p in path_list]}", field="rating")
    _check_labels(data)
    _check_duplicates(data)
    if scale is not None:
        _check_scale(data, scale)
    integer = bool((data["rating"] == data["rating"].round(0)).all())
    return QuestionnaireTable(
        data=data,
        form=",".join(sorted(set(forms))),
        columns=tuple(notes),
        systems=tuple(data["system"].unique(maintain_order=True).to_list()),
        items=tuple(data["item"].unique(maintain_order=True).to_list()),
        scale=None if scale is None else (float(scale[0]), float(scale[1])),
        integer=integer,
        n_missing=n_missing,
    )


def _check_labels(data: pl.DataFrame) -> None:
    """Every rating has a participant, a system and an item (no empty cell among them)."""
    for role in ("participant", "system", "item"):
        empty = data.filter(pl.col(role).is_null() | (pl.col(role) == ""))
        if empty.height:
            where = ", ".join(
                f"{r['source']} line {r['line']}" for r in empty.head(5).iter_rows(named=True)
            )
            raise StatsError(
                f"{empty.height} ratings have an empty {role} cell ({where}); every rating "
                "needs its participant, system and item: fill the cells or remove the rows",
                field=role,
                value=empty["line"].head(5).to_list(),
            )


def _check_duplicates(data: pl.DataFrame) -> None:
    keys = ["participant", "system", "item"]
    dup = data.filter(pl.struct(keys).is_duplicated())
    if dup.height:
        first = dup.group_by(keys, maintain_order=True).agg("source", "line").head(5)
        where = "; ".join(
            f"participant {r['participant']!r}, system {r['system']!r}, item {r['item']!r} at "
            + ", ".join(f"{s} line {ln}" for s, ln in zip(r["source"], r["line"], strict=True))
            for r in first.iter_rows(named=True)
        )
        raise StatsError(
            f"duplicate answers ({dup.height} rows): {where}; each participant may rate an item "
            "for a system once — remove or merge the repeated rows",
            field="participant",
            value=first["participant"].to_list(),
        )


def _check_scale(data: pl.DataFrame, scale: tuple[float, float]) -> None:
    lo, hi = scale
    bad = data.filter((pl.col("rating") < lo) | (pl.col("rating") > hi))
    if bad.height:
        where = ", ".join(
            f"{r['source']} line {r['line']} (item {r['item']!r}, system {r['system']!r}): "
            f"{r['rating']:g}"
            for r in bad.head(5).iter_rows(named=True)
        )
        raise StatsError(
            f"{bad.height} ratings outside the scale {lo:g}-{hi:g}: {where}; fix the data or "
            "declare the scale the questionnaire used (--scale LOW-HIGH)",
            field="rating",
            value=bad["rating"].to_list()[:5],
        )
