"""Regularly laid-out numeric text → a float64 array, by pyarrow's C++ CSV reader.

The fast path of the BVH motion block and of MediaPipe's CSV exports: values separated by one
delimiter character, LF or CRLF line ends, optionally one trailing delimiter on every line,
blank lines anywhere. Anything else gives None, and the caller's slower reader (numpy's
``loadtxt``, then a line scan that names the bad line) takes over, so the error messages stay
theirs. pyarrow rounds every decimal correctly, as ``loadtxt`` does: the values are the same bit
for bit (``tests/ingest/test_bvh_motion.py``, ``tests/ingest/test_mediapipe_fast.py``).

pyarrow's thread pool is safe in forked workers (:mod:`gesturedata.executors` forks): Arrow
restarts it in the child.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np

from gesturedata.types import F64

__all__ = ["read_regular"]


MIN_BYTES = 4 << 20
"""Smaller texts are better left to ``loadtxt`` (under 0.1 s): the import of pyarrow.csv costs
~0.3 s once per process."""

BLOCK_BYTES = 1 << 20
"""pyarrow's unit of parallel work (bytes of text)."""

PIECE_BYTES = 32 << 20
"""Bytes of text per pyarrow call (see :func:`read_regular`)."""

_FIRST_ROW = re.compile(rb"[^\r\n][^\n]*")


def read_regular(
    raw: bytes, start: int, n_values: int, rows: int, *, delimiter: str = " "
) -> F64 | None:
    """The values of the text from ``raw[start]`` if it is laid out regularly and has at most
    ``rows`` rows, else None.

    The text is read in pieces of whole lines (:data:`PIECE_BYTES`) into one preallocated array,
    so that Arrow reuses one piece's memory rather than holding a table as large as the result
    (fresh memory costs page faults of the order of the parse itself here).

    Parameters
    ----------
    raw
        The file's bytes.
    start
        Where the numeric rows start in ``raw`` (after any header).
    n_values
        Values per row.
    rows
        The most rows expected (a declared count, or the file's line count).
    delimiter
        The one character between values.

    Returns
    -------
    numpy.ndarray or None
        (rows read, n_values) float64, possibly Fortran-ordered; None for another layout, a
        non-number, a non-finite value, an empty field or more than ``rows`` rows.
    """
    first = _FIRST_ROW.search(raw, start)
    if first is None or n_values == 0:
        return None
    # a trailing delimiter on every line is one more, empty, column
    trailing = first.group().rstrip(b"\r").endswith(delimiter.encode())
    # a row takes at least 2 bytes per value: no huge array for a corrupt row count
    rows = min(rows, (len(raw) - start + 1) // (2 * n_values))
    out = np.empty((n_values, rows), np.float64)  # value-major: one copy per column and piece
    view = memoryview(raw)
    done = 0
    while start < len(raw):
        stop = raw.find(b"\n", start + PIECE_BYTES) if len(raw) > start + PIECE_BYTES else -1
        stop = len(raw) if stop < 0 else stop + 1
        table = _arrow_table(view[start:stop], n_values, trailing, delimiter)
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


def _arrow_table(text: memoryview, n_values: int, trailing: bool, delimiter: str) -> Any:
    """pyarrow's table of float64 columns of ``delimiter``-separated ``text``, or None where
    pyarrow finds another layout or a non-number."""
    import pyarrow as pa
    import pyarrow.csv as pcsv

    # with a trailing delimiter, the extra column is typed null so that a value there fails;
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
                column_names=names, block_size=BLOCK_BYTES, use_threads=True
            ),
            parse_options=pcsv.ParseOptions(
                delimiter=delimiter, quote_char=False, double_quote=False, escape_char=False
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
