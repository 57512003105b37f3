"""Assembly of a JSON keypoint batch from its general and its fast part (see ``_jsonkp_fast``).

A batch is kept as :class:`Parts`: the rows the general decoder gave, and the rows of at most
one person that simdjson gave, as dense (M, K, D) points and (M, K) confidences. The
accumulator takes the dense rows without the (N, P, K, D+1) interleaved array in between
(:meth:`Parts.add_to`); :meth:`Parts.full` makes that array, exactly the general decoder's.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from gesturedata.ingest._assemble import PeopleAccumulator
from gesturedata.types import F64, I64

__all__ = ["Decoded", "Fast", "Parts", "channel_major", "fill_fast", "merge"]

Decoded = tuple[F64, I64, I64, dict[str, Any]]
"""As :func:`gesturedata.ingest._jsonkp.decode_keypoints_json` returns."""


@dataclass
class Fast:
    """The messages of a batch decoded by simdjson: row indices, stamps (ns), people counts,
    and per person its (K*D,) points and (K,) confidences as raw float64 buffers."""

    rows: list[int]
    stamps: list[int]
    people: list[int]
    points: list[Any]
    confidence: list[Any]
    d: set[int]


@dataclass(frozen=True)
class Parts:
    """A decoded batch of N messages in row order.

    ``values`` (N_v, P_v, K, D+1) holds the rows where ``dense`` is False, in order; the
    others have at most one person, whose points (M, K, D) and confidences (M, K) float64 are
    in ``points`` and ``confidence`` (in order, for the rows where ``people`` is 1).
    ``stamps`` and ``people`` are (N,) for every row; ``p`` is the batch's most people.
    """

    values: F64
    dense: npt.NDArray[np.bool_]
    points: F64
    confidence: F64
    stamps: I64
    people: I64
    p: int
    meta: dict[str, Any]

    def add_to(self, acc: PeopleAccumulator, log_ns: I64) -> None:
        """Append the batch to ``acc`` in row order, as ``acc.add(*self.full()[:3])`` would."""
        if acc.d != int(self.meta["d"]):  # an accumulator of another dimension: as it does
            values, stamps, people, _ = self.full()
            acc.add(values, people, stamps, log_ns)
            return
        edges = np.flatnonzero(np.diff(self.dense)) + 1
        starts = [0, *edges.tolist()]
        stops = [*edges.tolist(), self.dense.size]
        v = j = 0
        for a, b in zip(starts, stops, strict=True):
            sl = slice(a, b)
            if self.dense[a]:
                has = self.people[sl] == 1
                m = int(np.count_nonzero(has))
                acc.add_dense(self.points[j : j + m], self.confidence[j : j + m], has,
                              self.stamps[sl], log_ns[sl])  # fmt: skip
                j += m
            else:
                acc.add(self.values[v : v + b - a], self.people[sl], self.stamps[sl], log_ns[sl])
                v += b - a

    def full(self) -> Decoded:
        """The batch as the general decoder returns it: (N, P, K, D+1) values, stamps, people,
        metadata."""
        k, d = int(self.meta["k"]), int(self.meta["d"])
        values = channel_major(self.dense.size, self.p, k, d)
        values[~self.dense, : self.values.shape[1]] = self.values
        rows = np.flatnonzero(self.dense)[self.people[self.dense] == 1]
        if not rows.size:
            return values, self.stamps, self.people, self.meta
        by_channel = values.transpose(3, 0, 1, 2)
        for c in range(d):
            by_channel[c, rows, 0] = self.points[:, :, c]
        by_channel[d, rows, 0] = self.confidence
        return values, self.stamps, self.people, self.meta


def channel_major(n: int, p: int, k: int, d: int) -> F64:
    """An (N, P, K, D+1) float64 array of NaN stored channel by channel (each coordinate and
    the confidence contiguous), which makes the per-channel copies here and in
    :meth:`~gesturedata.ingest._assemble.PeopleAccumulator.add` contiguous."""
    return np.full((d + 1, n, p, k), np.nan).transpose(1, 2, 3, 0)


def _buffers(bufs: list[Any], shape: tuple[int, ...]) -> F64:
    return np.frombuffer(b"".join(bufs), np.float64).reshape(shape)


def fill_fast(values: F64, fast: Fast, k: int, d: int) -> None:
    """Write the fast messages' points and confidences into ``values`` (N, P, K, D+1) at
    their rows, person slots in order: one join and one reshape per batch, then one copy per
    channel (no per-point Python work)."""
    if not fast.points:
        return
    counts = np.asarray(fast.people, np.int64)
    m = int(counts.sum())
    pts = _buffers(fast.points, (m, k, d))
    conf = _buffers(fast.confidence, (m, k))
    rows = np.repeat(np.asarray(fast.rows, np.intp), counts)
    slots: Any = 0  # one person a message (the common case): slot 0, a faster index
    if counts.max() > 1:
        slots = np.arange(m) - np.repeat(np.cumsum(counts) - counts, counts)
    by_channel = values.transpose(3, 0, 1, 2)  # (D+1, N, P, K), contiguous per channel
    for c in range(d):
        by_channel[c, rows, slots] = pts[:, :, c]
    by_channel[d, rows, slots] = conf


def _has_points(docs: Sequence[Any]) -> bool:
    """Whether decoded-valid messages hold any point that is not null."""
    return any(p is not None for doc in docs for person in doc["people"] for p in person["points"])


def merge(n: int, slow: list[int], docs: Sequence[Any], part: Decoded, fast: Fast) -> Parts | None:
    """One batch from the general decoder's part (``slow`` rows, parsed ``docs``) and the
    fast part, equal to the general decoder's result for the whole batch; None when they may
    differ (points of two dimensions)."""
    values_s, stamps_s, people_s, meta = part
    k, d = int(meta["k"]), int(meta["d"])
    if fast.d:
        (d_fast,) = fast.d
        if d_fast != d:
            if _has_points(docs):
                return None  # two dimensions in one batch: the general decoder's error
            # only null points and empty slots there: every coordinate column is alike
            values_s = np.concatenate(
                [np.repeat(values_s[..., :1], d_fast, axis=-1), values_s[..., d:]], axis=-1
            )
            d = d_fast
    meta["d"] = d
    counts = np.asarray(fast.people, np.int64)
    rows_f = np.asarray(fast.rows, np.intp)
    stamps, people = np.empty(n, np.int64), np.empty(n, np.int64)
    rows_s = np.asarray(slow, np.intp)
    stamps[rows_s], people[rows_s] = stamps_s, people_s
    stamps[rows_f], people[rows_f] = np.asarray(fast.stamps, np.int64), counts
    dense = np.zeros(n, bool)
    dense[rows_f[counts <= 1]] = True
    many = counts > 1
    p_many = int(counts[many].max()) if many.any() else 0
    general = np.flatnonzero(~dense)  # slow rows and fast rows of several people
    at = np.empty(n, np.intp)
    at[general] = np.arange(general.size)
    values = channel_major(general.size, max(values_s.shape[1], p_many), k, d)
    values[at[rows_s], : values_s.shape[1]] = values_s
    person_many = np.repeat(many, counts)
    if many.any():
        sub = Fast(at[rows_f[many]].tolist(), [], counts[many].tolist(), [], [], fast.d)
        sub.points = [b for b, keep in zip(fast.points, person_many, strict=True) if keep]
        sub.confidence = [b for b, keep in zip(fast.confidence, person_many, strict=True) if keep]
        fill_fast(values, sub, k, d)
        one_pts = [b for b, keep in zip(fast.points, person_many, strict=True) if not keep]
        one_conf = [b for b, keep in zip(fast.confidence, person_many, strict=True) if not keep]
    else:
        one_pts, one_conf = fast.points, fast.confidence
    m = len(one_pts)
    p = max(values_s.shape[1], int(counts.max()) if counts.size else 0)
    return Parts(
        values,
        dense,
        _buffers(one_pts, (m, k, d)),
        _buffers(one_conf, (m, k)),
        stamps,
        people,
        p,
        meta,
    )
