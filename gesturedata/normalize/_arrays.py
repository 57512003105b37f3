"""Vectorised array helpers shared by the normalisation steps (no loop over frames)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

F64 = npt.NDArray[np.float64]
I32 = npt.NDArray[np.int32]
BoolArr = npt.NDArray[np.bool_]


def segment_bounds(segments: npt.NDArray[np.int32]) -> list[tuple[int, int]]:
    """Half-open ``[lo, hi)`` frame ranges of runs of equal segment id, in order."""
    n = int(segments.shape[0])
    if n == 0:
        return []
    cuts = np.flatnonzero(np.diff(segments) != 0) + 1
    los = np.r_[0, cuts]
    his = np.r_[cuts, n]
    return [(int(lo), int(hi)) for lo, hi in zip(los, his, strict=True)]


def prev_next_valid(valid: BoolArr, segments: npt.NDArray[np.int32]) -> tuple[I32, I32]:
    """Index of the previous and next valid frame of each (frame, column), within a segment.

    Parameters
    ----------
    valid
        (T, C) bool, True where a value is present.
    segments
        (T,) int32 segment ids; a neighbour in another segment does not count.

    Returns
    -------
    prev, nxt
        (T, C) int32: the last valid frame at or before ``t`` and the first valid frame at or after
        ``t`` in the same segment; -1 where there is none.
    """
    n = valid.shape[0]
    idx = np.arange(n, dtype=np.int32)[:, None]
    prev = np.maximum.accumulate(np.where(valid, idx, np.int32(-1)), axis=0)
    nxt = np.where(valid, idx, np.int32(n))[::-1]
    nxt = np.minimum.accumulate(nxt, axis=0)[::-1]
    # a neighbour before the segment's first frame (or after its last) does not count
    ar = np.arange(n, dtype=np.int32)
    change = np.r_[True, segments[1:] != segments[:-1]] if n else np.zeros(0, dtype=bool)
    first = np.maximum.accumulate(np.where(change, ar, np.int32(0)))
    ends = np.r_[segments[1:] != segments[:-1], True] if n else np.zeros(0, dtype=bool)
    last = np.minimum.accumulate(np.where(ends, ar, np.int32(n))[::-1])[::-1]
    prev = np.where(prev >= first[:, None], prev, np.int32(-1))
    nxt = np.where(nxt <= last[:, None], nxt, np.int32(-1))
    return prev, nxt


def interp_missing(
    x: F64,
    times: F64,
    segments: npt.NDArray[np.int32],
    *,
    max_span_s: float = np.inf,
    hold_edges: bool = False,
) -> tuple[F64, BoolArr]:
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

    Returns
    -------
    filled, was_filled
        (T, C, D) filled copy and a (T, C) mask of the points that were filled.
    """
    valid: BoolArr = np.asarray(~np.isnan(x).any(axis=2))
    prev, nxt = prev_next_valid(valid, segments)
    missing = ~valid
    inner = missing & (prev >= 0) & (nxt >= 0)
    rows, cols = np.nonzero(inner)
    out = x.copy()
    if rows.size:
        p = prev[rows, cols]
        q = nxt[rows, cols]
        tp = times[p]
        span = times[q] - tp
        ok = span <= max_span_s + 1e-9
        rows, cols, p, q, tp, span = rows[ok], cols[ok], p[ok], q[ok], tp[ok], span[ok]
        w = ((times[rows] - tp) / span)[:, None]
        xp = x[p, cols]
        out[rows, cols] = xp + (x[q, cols] - xp) * w
        inner = np.zeros_like(valid)
        inner[rows, cols] = True
    filled = inner
    if hold_edges:
        lead = missing & (prev < 0) & (nxt >= 0)
        trail = missing & (nxt < 0) & (prev >= 0)
        r, c = np.nonzero(lead)
        out[r, c] = x[nxt[r, c], c]
        r, c = np.nonzero(trail)
        out[r, c] = x[prev[r, c], c]
        filled = filled | lead | trail
    return out, filled
