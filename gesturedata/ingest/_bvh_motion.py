"""The MOTION data block of a BVH file → a (T, C) float64 array, with line-numbered errors.

Two readers give the same values bit for bit (both round every decimal correctly):

- the fast path, pyarrow's multithreaded C++ CSV reader (~2x numpy's ``loadtxt`` per value on
  one core, ~3x on two), takes blocks of 4 MiB and more in the layout nearly every exporter
  writes: values separated by one space, LF or CRLF line ends, optionally one trailing space on
  every line, blank lines anywhere;
- anything else (tabs, runs of spaces, ragged rows, non-numbers, non-finite values, small blocks)
  goes to numpy's ``loadtxt``, and when that fails too, a line-by-line scan names the first bad
  line.

pyarrow's thread pool is safe in forked workers (:mod:`gesturedata.executors` forks): Arrow
restarts it in the child.
"""

from __future__ import annotations

import io
import re
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from gesturedata.errors import IngestError

__all__ = ["read_motion"]

F64 = npt.NDArray[np.float64]

_FAST_MIN_BYTES = 4 << 20
"""Smaller blocks go straight to ``loadtxt`` (under 0.1 s), sparing the import of pyarrow.csv
(~0.3 s once per process)."""

_BLOCK_BYTES = 1 << 20
"""pyarrow's unit of parallel work (bytes of text)."""

_FIRST_ROW = re.compile(rb"[^\r\n][^\n]*")


def read_motion(
    path: Path, raw: bytes, start: int, first_line: int, n_values: int, rows: int
) -> F64:
    """(rows, n_values) values of a MOTION data block (the text after ``Frame Time:``).

    Parameters
    ----------
    path
        The file, for messages.
    raw
        The file's bytes.
    start
        Where the data block starts in ``raw``.
    first_line
        The file's line number of the block's first line, for messages.
    n_values
        Values per row (the hierarchy's channels).
    rows
        The ``Frames:`` count: the rows expected (more rows are read by the slower fallback).

    Returns
    -------
    numpy.ndarray
        (rows, n_values) float64, degrees for rotations and file units for positions; blank lines
        are no rows. The array may be Fortran-ordered.

    Raises
    ------
    IngestError
        A row with another number of values, a non-number or a non-finite value, naming the line.
    """
    if len(raw) - start >= _FAST_MIN_BYTES:
        fast = _read_regular(raw, start, n_values, rows)
        if fast is not None:
            return fast
    block = memoryview(raw)[start:]
    values = _read_any_spacing(block, n_values)
    if values is not None:
        return values
    text = bytes(block).decode("latin-1").splitlines()
    err = _bad_row(path, text, first_line, n_values)
    if err is not None:
        raise err
    raise IngestError(f"{path}: the MOTION data cannot be read", path=path)  # pragma: no cover


def _read_regular(raw: bytes, start: int, n_values: int, rows: int) -> F64 | None:
    """The values of the block from ``raw[start]`` by pyarrow if it is laid out regularly and
    has at most ``rows`` rows (the ``Frames:`` count), else None.

    The block is read in pieces of whole lines into one preallocated array, so that Arrow reuses
    one piece's memory rather than holding a table as large as the result (fresh memory costs
    page faults of the order of the parse itself here)."""
    first = _FIRST_ROW.search(raw, start)
    if first is None or n_values == 0:
        return None
    # a trailing space on every line is one more, empty, column
    trailing = first.group().rstrip(b"\r").endswith(b" ")
    # a row takes at least 2 bytes per value: no huge array for a corrupt Frames count
    rows = min(rows, (len(raw) - start + 1) // (2 * n_values))
    out = np.empty((n_values, rows), np.float64)  # channel-major: one copy per column and piece
    view = memoryview(raw)
    done = 0
    while start < len(raw):
        stop = raw.find(b"\n", start + _PIECE_BYTES) if len(raw) > start + _PIECE_BYTES else -1
        stop = len(raw) if stop < 0 else stop + 1
        table = _arrow_table(view[start:stop], n_values, trailing)
        start = stop
        if table is None or done + table.num_rows > rows:
            return None
        if table.num_rows == 0:  # only blank lines
            continue
        for k in range(n_values):
            column = table.column(k)
            if column.null_count:
                return None
            dest = out[k, done : done + table.num_rows]
            parts = [chunk.to_numpy(zero_copy_only=True) for chunk in column.chunks]
            np.concatenate(parts, out=dest)
            if not np.isfinite(dest).all():  # while the piece is in cache
                return None
        done += table.num_rows
    values: F64 = out[:, :done].T
    return values


_PIECE_BYTES = 32 << 20
"""Bytes of text per pyarrow call."""


def _arrow_table(text: memoryview, n_values: int, trailing: bool) -> Any:
    """pyarrow's table of float64 columns of single-space separated ``text``, or None where
    pyarrow finds another layout or a non-number."""
    import pyarrow as pa
    import pyarrow.csv as pcsv

    # with trailing spaces, the extra column is typed null so that a value there fails;
    # null_values=[""] then lets an empty value elsewhere through as a null (the caller's null
    # count catches it)
    names = [str(k) for k in range(n_values + trailing)]
    types = {k: pa.float64() for k in names[:n_values]}
    if trailing:
        types[names[-1]] = pa.null()
    try:
        return pcsv.read_csv(
            pa.py_buffer(text),
            read_options=pcsv.ReadOptions(
                column_names=names, block_size=_BLOCK_BYTES, use_threads=True
            ),
            parse_options=pcsv.ParseOptions(
                delimiter=" ", quote_char=False, double_quote=False, escape_char=False
            ),
            convert_options=pcsv.ConvertOptions(
                column_types=types,
                null_values=[""] if trailing else [],
                strings_can_be_null=False,
                quoted_strings_can_be_null=False,
            ),
        )
    except pa.ArrowInvalid:
        return None


def _read_any_spacing(block: memoryview, n_values: int) -> F64 | None:
    """The block's values by numpy's ``loadtxt`` (any whitespace), or None if it fails."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            values: F64 = np.loadtxt(
                io.BytesIO(block), dtype=np.float64, ndmin=2, comments=None, encoding="latin-1"
            )
    except (ValueError, UserWarning):
        return None
    if values.size == 0:
        return np.empty((0, n_values))
    if values.shape[1] != n_values or not np.isfinite(values).all():
        return None
    return values


def _bad_row(path: Path, text: list[str], first_line: int, n_values: int) -> IngestError | None:
    """The first data line with another number of values or a non-number (slow; errors only)."""
    for i, ln in enumerate(text):
        toks = ln.split()
        if not toks:
            continue
        line = first_line + i
        for tok in toks:
            try:
                if "_" in tok:  # float() takes "1_0", loadtxt does not
                    raise ValueError(tok)
                v = float(tok)
            except ValueError:
                return IngestError(
                    f"{path}, line {line}: motion value {tok[:30]!r} is not a number",
                    path=path,
                    field=f"line {line}",
                    value=tok[:30],
                )
            if not np.isfinite(v):
                return IngestError(
                    f"{path}, line {line}: motion value {tok!r} is not finite",
                    path=path,
                    field=f"line {line}",
                    value=tok,
                )
        if len(toks) != n_values:
            return IngestError(
                f"{path}, line {line}: a motion row has {len(toks)} values, the hierarchy's "
                f"channels need {n_values} per frame (truncated or damaged row?)",
                path=path,
                field=f"line {line}",
                value=len(toks),
            )
    return None
