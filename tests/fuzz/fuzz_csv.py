"""Questionnaire CSV seeds and structural mutations of CSV files (questionnaires, MediaPipe).

Seeds: the simulated example questionnaire of ``gesturedata stats`` in wide form (one row per
participant, ``{item}_{system}`` columns) and the same ratings in long form (participant,
system, item, rating). The mutators keep a file CSV-shaped and change what a questionnaire
reader must check: ratings out of the 1-5 scale (0, 6, 1e308, NaN, inf, text), columns missing,
renamed or repeated, duplicate participants and duplicate answers, empty and ``NA`` cells,
ragged rows, one system only or three, thousands of participants, a header without rows, a
file of one huge line, byte-order marks, other line endings and delimiters, broken quoting.
"""

from __future__ import annotations

import contextlib
import csv
import io
import random
from collections.abc import Callable
from pathlib import Path

_RATINGS = (
    "0",
    "6",
    "-1",
    "5.5",
    "2.5",
    "1e308",
    "-1e308",
    "1e309",
    "NaN",
    "nan",
    "inf",
    "-inf",
    "Infinity",
    "1e-320",
    " 4 ",
    "4,5",
    "",
    "NA",
    "null",
    "five",
    "0x3",
    "1_000",
    "+3",
    "\uff13",
    "3.0",
    "99999999999999999999999",
)


def seed_questionnaires(folder: Path) -> list[Path]:
    """The wide-form example questionnaire (12 participants) and its long form."""
    from gesturedata.metrics.stats.example import write_example_questionnaire

    wide = write_example_questionnaire(folder / "wide.csv", seed=3, n_participants=12)
    rows = read_rows(wide.read_text())
    header, body = rows[0], rows[1:]
    long_rows = [["participant", "system", "item", "rating"]]
    for row in body:
        for col, value in zip(header[1:], row[1:], strict=False):
            if col == "note":
                continue
            # the system names hold an underscore (OpenPose_GAN), the items none
            item, system = col.split("_", 1)
            long_rows.append([row[0], system, item, value])
    long_path = folder / "long.csv"
    long_path.write_text(write_rows(long_rows))
    return [wide, long_path]


def read_rows(text: str) -> list[list[str]]:
    return list(csv.reader(io.StringIO(text)))


def write_rows(rows: list[list[str]], delimiter: str = ",", newline: str = "\n") -> str:
    buf = io.StringIO()
    csv.writer(buf, delimiter=delimiter, lineterminator=newline).writerows(rows)
    return buf.getvalue()


def _rating_cells(rows: list[list[str]]) -> list[tuple[int, int]]:
    """(row, column) of the cells holding numbers (ratings, coordinates)."""
    out = []
    for i, row in enumerate(rows[1:200], start=1):
        for j, v in enumerate(row):
            try:
                float(v)
            except ValueError:
                continue
            out.append((i, j))
    return out


def mut_rating(rows: list[list[str]], rng: random.Random) -> list[list[str]]:
    """One or many ratings out of range, not numbers, or non-finite."""
    cells = _rating_cells(rows)
    for i, j in rng.sample(cells, min(len(cells), rng.choice((1, 1, 3, 50)))):
        rows[i][j] = rng.choice(_RATINGS)
    return rows


def mut_columns(rows: list[list[str]], rng: random.Random) -> list[list[str]]:
    """A column dropped (the participant or rating column too), its header renamed, emptied or
    made the same as another's, or a column added."""
    if not rows or not rows[0]:
        return rows
    j = rng.randrange(len(rows[0]))
    how = rng.choice(("drop", "drop", "rename", "empty", "same", "add"))
    if how == "drop":
        return [r[:j] + r[j + 1 :] for r in rows]
    if how == "rename":
        rows[0][j] = rng.choice(("ID", "Rating", "system", "item", "x_y_z", "a_", "_b", "é"))
    elif how == "empty":
        rows[0][j] = ""
    elif how == "same" and len(rows[0]) > 1:
        rows[0][j] = rows[0][(j + 1) % len(rows[0])]
    else:
        name = rng.choice(("naturalness_Third", "extra", "rating", "participant"))
        rows[0].append(name)
        for r in rows[1:]:
            r.append(rng.choice(("3", "", "x")))
    return rows


def mut_participants(rows: list[list[str]], rng: random.Random) -> list[list[str]]:
    """A row repeated, a participant id given to another row, emptied, or all ids the same."""
    if len(rows) < 2:
        return rows
    i = rng.randrange(1, len(rows))
    how = rng.choice(("dup_row", "same_id", "empty_id", "all_same", "space_id"))
    if how == "dup_row":
        rows.insert(i, list(rows[i]))
    elif how == "same_id" and len(rows) > 2:
        j = 1 + (i % (len(rows) - 1))
        if rows[i] and rows[j]:
            rows[i][0] = rows[j][0]
    elif how == "all_same":
        for r in rows[1:]:
            if r:
                r[0] = "P01"
    elif rows[i]:
        rows[i][0] = "" if how == "empty_id" else f" {rows[i][0]} "
    return rows


def mut_empty_cells(rows: list[list[str]], rng: random.Random) -> list[list[str]]:
    """Cells emptied or set to NA, a few or almost all."""
    cells = [(i, j) for i in range(1, len(rows)) for j in range(len(rows[i]))]
    frac = rng.choice((0.01, 0.1, 0.5, 0.99, 1.0))
    for i, j in rng.sample(cells, int(len(cells) * frac)):
        rows[i][j] = rng.choice(("", "", "NA", "NaN", "none", " "))
    return rows


def mut_ragged(rows: list[list[str]], rng: random.Random) -> list[list[str]]:
    if len(rows) < 2:
        return rows
    i = rng.randrange(1, len(rows))
    if rng.random() < 0.5 and rows[i]:
        rows[i] = rows[i][: rng.randrange(len(rows[i]))]
    else:
        rows[i] = rows[i] + [""] * rng.choice((1, 5))
    return rows


def mut_systems(rows: list[list[str]], rng: random.Random) -> list[list[str]]:
    """One system only (the other's columns or rows renamed to it) or a third system."""
    text = write_rows(rows)
    a, b = "OpenPose_GAN", "OpenNI_GAN"
    how = rng.choice(("one", "three", "swap_some"))
    if how == "one":
        text = text.replace(b, a)
    elif how == "three":
        text = text.replace(b, "Third", rng.choice((1, 2, 1000)))
    else:
        text = text.replace(a, "tmp", 3).replace(b, a, 3).replace("tmp", b)
    return read_rows(text)


def mut_many(rows: list[list[str]], rng: random.Random) -> list[list[str]]:
    """Thousands of rows (new participant ids), or the header alone, or one row."""
    how = rng.choice(("many", "header", "one"))
    if how == "header" or len(rows) < 2:
        return rows[:1]
    if how == "one":
        return rows[:2]
    n = rng.choice((1000, 20_000))
    n = min(n, 100_000 // max(1, len(rows[0])))  # at most 100,000 cells
    body = rows[1:]
    out = [rows[0]]
    for k in range(n):
        r = list(body[k % len(body)])
        if r and rng.random() < 0.99:
            r[0] = f"{r[0]}_{k}"
        out.append(r)
    return out


MUTATORS: dict[str, Callable[[list[list[str]], random.Random], list[list[str]]]] = {
    "rating": mut_rating,
    "columns": mut_columns,
    "participants": mut_participants,
    "empty_cells": mut_empty_cells,
    "ragged": mut_ragged,
    "systems": mut_systems,
    "many": mut_many,
}
"""Name -> mutator of parsed CSV rows."""

_WEIGHTS = {"rating": 3, "columns": 2, "participants": 2}


def _text_level(text: str, rng: random.Random) -> tuple[str, str]:
    """Whole-file changes: one huge line, a BOM, CRLF or CR line ends, another delimiter,
    broken quotes, no rows, an empty file."""
    how = rng.choice(("one_line", "huge_cell", "wide", "bom", "crlf", "cr", "semicolon", "quote"))
    if how == "one_line":
        return text.replace("\n", ","), how
    if how == "huge_cell":
        return text.replace(",", "," + "9" * rng.choice((10_000, 2_000_000)) + ",", 1), how
    if how == "wide":  # a header of one line and tens of thousands of columns
        n = rng.choice((5_000, 9_999, 60_000))  # around the readers' 10,000 columns
        cols = ",".join(f"i{k}_{'AB'[k % 2]}" for k in range(n))
        return "participant," + cols + "\nP1," + ",".join("3" for _ in range(n)) + "\n", how
    if how == "bom":
        return "\ufeff" + text, how
    if how == "crlf":
        return text.replace("\n", "\r\n"), how
    if how == "cr":
        return text.replace("\n", "\r"), how
    if how == "semicolon":
        return text.replace(",", ";"), how
    i = rng.randrange(len(text) or 1)
    return text[:i] + '"' + text[i:], how


def mutate(text: str, rng: random.Random) -> tuple[bytes, list[str]]:
    """One to three row mutators, sometimes a whole-file change; the bytes and the names."""
    rows = read_rows(text)
    names = list(MUTATORS)
    weights = [_WEIGHTS.get(n, 1) for n in names]
    picked = rng.choices(names, weights, k=rng.choice((1, 1, 2, 3)))
    for name in picked:
        # a mutator with nothing to change here (an empty row, no header) is skipped
        with contextlib.suppress(ValueError, IndexError):
            rows = MUTATORS[name](rows, rng)
    out = write_rows(rows)
    if rng.random() < 0.15:
        out, how = _text_level(out, rng)
        picked.append(how)
    if rng.random() < 0.03:
        out, picked = rng.choice(("", "\n", ",", "participant\n")), ["empty"]
    return out.encode("utf-8", "surrogatepass"), picked
