"""Vectorised array helpers shared by the normalisation steps (no loop over frames)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from gesturedata.types import F64, BoolArr

Arr = npt.NDArray[np.floating]
IntArr = npt.NDArray[np.intp]


def segment_bounds(segments: npt.NDArray[np.int32]) -> list[tuple[int, int]]:
    """Half-open ``[lo, hi)`` frame ranges of runs of equal segment id, in order."""
    n = int(segments.shape[0])
    if n == 0:
        return []
    cuts = np.flatnonzero(np.diff(segments) != 0) + 1
    los = np.r_[0, cuts]
    his = np.r_[cuts, n]
    return [(int(lo), int(hi)) for lo, hi in zip(los, his, strict=True)]


def missing_runs(
    missing: BoolArr, segments: npt.NDArray[np.int32]
) -> tuple[IntArr, IntArr, IntArr, IntArr, IntArr]:
    """Runs of missing values per column, split at segment boundaries.

    Parameters
    ----------
    missing
        (T, C) bool, True where a value is missing.
    segments
        (T,) segment ids.

    Returns
    -------
    col, start, stop, prev, nxt
        One entry per run: its column, frames ``[start, stop)``, the valid frame before it and
        the one after it in the same segment (-1 where the run touches the segment's edge).
    """
    t = missing.shape[0]
    e = np.zeros(0, dtype=np.intp)
    if t == 0:
        return e, e, e, e, e
    # the missing entries in (column, frame) order: one pass over the mask, then work on the
    # (few) missing entries only; a stable sort by column (radix sort for int16 keys) puts them
    # in that order without transposing the whole mask
    frame, col_all = np.divmod(np.flatnonzero(missing), missing.shape[1])
    if frame.size == 0:
        return e, e, e, e, e
    key = col_all.astype(np.int16) if missing.shape[1] < 2**15 else col_all
    order = np.argsort(key, kind="stable")
    col_all, frame = col_all[order], frame[order]
    flat = col_all * t + frame  # index into the (C, T) transpose
    seg_start = np.r_[True, segments[1:] != segments[:-1]]
    # a run starts where the previous entry is not the previous frame of the same column, or
    # at a segment's first frame (frame 0 of a column is one)
    first = np.empty(flat.size, dtype=bool)
    first[0] = True
    np.not_equal(flat[1:], flat[:-1] + 1, out=first[1:])
    first |= seg_start[frame]
    at = np.flatnonzero(first)
    col = col_all[at]
    start = frame[at]
    last = frame[np.r_[at[1:] - 1, flat.size - 1]]
    stop = last + 1
    seg_end = np.r_[segments[1:] != segments[:-1], True]
    prev = np.where(seg_start[start], -1, start - 1)
    nxt = np.where(seg_end[last], -1, stop)
    return col, start, stop, prev, nxt


def _expand(start: IntArr, stop: IntArr) -> tuple[IntArr, IntArr]:
    """Frames of runs ``[start, stop)`` laid end to end, with each frame's run index."""
    lengths = stop - start
    run = np.repeat(np.arange(start.size), lengths)
    offsets = np.cumsum(lengths) - lengths
    frames = np.arange(int(lengths.sum())) - offsets[run] + start[run]
    return frames, run


def fill_values(
    x: Arr,
    times: F64,
    segments: npt.NDArray[np.int32],
    missing: BoolArr,
    *,
    max_span_s: float = np.inf,
    hold_edges: bool = False,
) -> tuple[IntArr, IntArr, Arr]:
    """The values :func:`interp_missing` writes, without writing them.

    Parameters
    ----------
    x
        (T, C, D) values, NaN where missing. Not modified.
    times
        (T,) seconds.
    segments
        (T,) segment ids.
    missing
        (T, C) missing mask of ``x`` (:func:`point_missing`).
    max_span_s, hold_edges
        As for :func:`interp_missing`.

    Returns
    -------
    frames, cols, values
        (M,) frame and column of each filled point (each pair once) and its (M, D) values,
        dtype of ``x``.
    """
    col, start, stop, prev, nxt = missing_runs(missing, segments)
    inner = (prev >= 0) & (nxt >= 0)
    span = np.where(inner, times[nxt] - times[prev], np.inf)
    inner &= span <= max_span_s + 1e-9
    sel = np.flatnonzero(inner)
    frames, run = _expand(start[sel], stop[sel])
    r = sel[run]
    c = col[r]
    w = ((times[frames] - times[prev[r]]) / span[r]).astype(x.dtype)[:, None]
    n_col = x.shape[1]
    rows = x.reshape(-1, x.shape[2])  # (T·C, D): one flat index per point gathers fastest
    xp = np.take(rows, prev[r] * n_col + c, axis=0)
    values: Arr = xp + (np.take(rows, nxt[r] * n_col + c, axis=0) - xp) * w
    if not hold_edges:
        return frames, c, values
    parts: list[tuple[IntArr, IntArr, Arr]] = [(frames, c, values)]
    for cond, src in (((prev < 0) & (nxt >= 0), nxt), ((nxt < 0) & (prev >= 0), prev)):
        sel = np.flatnonzero(cond)
        frames, run = _expand(start[sel], stop[sel])
        r = sel[run]
        parts.append((frames, col[r], np.take(rows, src[r] * n_col + col[r], axis=0)))
    return (
        np.concatenate([p[0] for p in parts]),
        np.concatenate([p[1] for p in parts]),
        np.concatenate([p[2] for p in parts]),
    )


def interp_missing(
    x: Arr,
    times: F64,
    segments: npt.NDArray[np.int32],
    *,
    max_span_s: float = np.inf,
    hold_edges: bool = False,
    missing: BoolArr | None = None,
    inplace: bool = False,
) -> tuple[Arr, BoolArr]:
    """Linearly interpolate missing runs of each point from the valid values either side.

    Parameters
    ----------
    x
        (T, C, D) values, NaN where missing (a point counts as missing when any of its D
        coordinates is NaN). Not modified.
    times
        (T,) seconds.
    segments
        (T,) segment ids; interpolation never crosses a segment boundary.
    max_span_s
        Only fill a run when the time between the valid samples either side is at most this (s).
    hold_edges
        Also fill runs at a segment's start or end with the nearest valid value.
    missing
        (T, C) missing mask, when the caller has it already.
    inplace
        Fill ``x`` itself (the caller owns it) instead of a copy.

    Returns
    -------
    filled, was_filled
        (T, C, D) filled copy (``x`` itself when ``inplace``), and a (T, C) mask of the points
        that were filled.
    """
    if missing is None:
        missing = point_missing(x)
    frames, cols, values = fill_values(
        x, times, segments, missing, max_span_s=max_span_s, hold_edges=hold_edges
    )
    out = x if inplace else x.copy()
    filled = np.zeros(missing.shape, dtype=bool)
    out[frames, cols] = values
    filled[frames, cols] = True
    return out, filled


def point_missing(x: Arr) -> BoolArr:
    """(…, D) points → (…) bool, True where any coordinate is NaN (fast for small D)."""
    if x.shape[-1] == 1:
        return np.isnan(x[..., 0])
    acc = x[..., 0] + x[..., 1]  # the first sum allocates; no separate copy of x[..., 0]
    for d in range(2, x.shape[-1]):
        acc += x[..., d]
    return np.isnan(acc)
