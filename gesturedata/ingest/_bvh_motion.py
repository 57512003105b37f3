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
import warnings
from pathlib import Path

import numpy as np

from gesturedata.errors import IngestError
from gesturedata.ingest import _arrow_text
from gesturedata.types import F64

__all__ = ["read_motion"]


_FAST_MIN_BYTES = _arrow_text.MIN_BYTES
"""Smaller blocks go straight to ``loadtxt``."""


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
    """The block's values by pyarrow (single spaces), or None (see :mod:`._arrow_text`)."""
    return _arrow_text.read_regular(raw, start, n_values, rows, delimiter=" ")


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
