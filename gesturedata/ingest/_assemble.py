"""From decoded batches to core types: time base, ordering, missing points, warnings."""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gesturedata.errors import DroppedFramesWarning, IngestError
from gesturedata.types import F32, I64

__all__ = ["PeopleAccumulator", "Stacked", "choose_times", "order_frames"]


@dataclass
class Stacked:
    """Everything a keypoint stream gave, in arrival order (before sorting).

    ``points`` (N, P, K, D) float32 NaN where missing, ``confidence`` (N, P, K) float32,
    ``stamps`` / ``log_ns`` (N,) int64 ns, ``nonfinite`` count of NaN/inf coordinates masked.
    """

    points: F32
    confidence: F32
    stamps: I64
    log_ns: I64
    nonfinite: int


class PeopleAccumulator:
    """Collects decoded batches into growing float32 arrays (no list of per-message objects).

    Parameters
    ----------
    k
        Points per person K.
    d
        Coordinates per point D (2 or 3).
    capacity
        Expected number of messages (from the file's index); grows when exceeded.
    zero_missing
        Treat a point at exactly (0, 0) with confidence 0 as not detected (OpenPose's convention).
    """

    def __init__(self, k: int, d: int = 2, capacity: int = 0, *, zero_missing: bool = True) -> None:
        self.k, self.d, self.zero_missing = k, d, zero_missing
        cap = max(capacity, 16)
        self._pts = np.full((cap, 1, k, d), np.nan, np.float32)
        self._conf = np.zeros((cap, 1, k), np.float32)
        self._stamps = np.zeros(cap, np.int64)
        self._log = np.zeros(cap, np.int64)
        self.n = 0
        self.nonfinite = 0

    def _reserve(self, n: int, p: int) -> None:
        cap, have_p = self._pts.shape[0], self._pts.shape[1]
        if n <= cap and p <= have_p:
            return
        new_cap, new_p = (max(n, int(cap * 1.5)) if n > cap else cap), max(p, have_p)
        pts = np.full((new_cap, new_p, self.k, self.d), np.nan, np.float32)
        conf = np.zeros((new_cap, new_p, self.k), np.float32)
        pts[: self.n, :have_p] = self._pts[: self.n]
        conf[: self.n, :have_p] = self._conf[: self.n]
        self._pts, self._conf = pts, conf
        if new_cap > cap:
            self._stamps = np.resize(self._stamps, new_cap)
            self._log = np.resize(self._log, new_cap)

    def add(self, values: npt.NDArray[np.float64], people: I64, stamps: I64, log_ns: I64) -> None:
        """Append a batch.

        Parameters
        ----------
        values
            (N, P, K, D+1) float64 coordinates then confidence; rows beyond ``people[i]`` unused.
        people
            (N,) number of filled person slots per message.
        stamps, log_ns
            (N,) header stamps and log times, ns since the Unix epoch.
        """
        n, p, d = values.shape[0], values.shape[1], self.d
        self._reserve(self.n + n, p)
        # per point: every coordinate and the confidence finite; all of them exactly zero. The
        # channels one by one (a reduction over a last axis of 3 or 4 is slow in numpy)
        conf = values[..., d]
        finite = np.isfinite(conf)
        zero = conf == 0 if self.zero_missing else None
        for c in range(d):
            finite &= np.isfinite(values[..., c])
            if zero is not None:
                zero &= values[..., c] == 0
        used = (np.arange(p)[None, :] < people[:, None])[..., None]  # (N, P, 1) filled slots
        present = finite & used
        self.nonfinite += int(np.count_nonzero(used)) * values.shape[2] - int(
            np.count_nonzero(present)
        )
        if zero is not None:
            present &= ~zero
        sl = slice(self.n, self.n + n)
        missing = ~present
        out_pts = self._pts[sl, :p]
        for c in range(d):  # channel by channel: a strided float64 -> float32 copy is slower
            out_pts[..., c] = values[..., c]
        out_pts[missing] = np.nan
        conf = np.clip(conf, 0.0, 1.0)
        conf[missing] = 0.0
        self._conf[sl, :p] = conf
        self._stamps[sl] = stamps
        self._log[sl] = log_ns
        self.n += n

    def add_dense(
        self, points: npt.NDArray[np.float64], confidence: npt.NDArray[np.float64],
        has: npt.NDArray[np.bool_], stamps: I64, log_ns: I64,
    ) -> None:  # fmt: skip
        """Append a batch of messages with at most one person each, given apart: the same as
        :meth:`add` with those values in slot 0 of a (N, 1, K, D+1) array and ``people = has``.

        Parameters
        ----------
        points, confidence
            (M, K, D) coordinates and (M, K) confidences float64 of the M messages that have
            a person, in order.
        has
            (N,) whether each message has its person.
        stamps, log_ns
            (N,) header stamps and log times, ns since the Unix epoch.
        """
        n, d = has.size, self.d
        self._reserve(self.n + n, 1)
        finite = np.isfinite(confidence)
        if not np.isfinite(points).all():
            for c in range(d):
                finite &= np.isfinite(points[..., c])
        self.nonfinite += finite.size - int(np.count_nonzero(finite))
        present = finite
        if self.zero_missing:
            zero = np.flatnonzero(confidence == 0)  # few: the coordinates checked there only
            flat = points.reshape(-1, d)
            zero = zero[(flat[zero] == 0).all(axis=1)]
            present.reshape(-1)[zero] = False
        missing = ~present
        rows = np.flatnonzero(has) + self.n
        pts = points.astype(np.float32)
        pts[missing] = np.nan
        self._pts[rows, 0] = pts
        conf = np.clip(confidence, 0.0, 1.0)
        conf[missing] = 0.0
        self._conf[rows, 0] = conf
        sl = slice(self.n, self.n + n)
        self._stamps[sl] = stamps
        self._log[sl] = log_ns
        self.n += n

    def finish(self) -> Stacked:
        """The collected arrays, trimmed to the messages added."""
        n = self.n
        if n == self._pts.shape[0]:
            pts, conf = self._pts, self._conf
        else:
            pts, conf = self._pts[:n].copy(), self._conf[:n].copy()
        self._pts = self._conf = np.empty((0, 1, self.k, self.d), np.float32)
        return Stacked(pts, conf, self._stamps[:n].copy(), self._log[:n].copy(), self.nonfinite)


def choose_times(stamps: I64, log_ns: I64) -> tuple[I64, str]:
    """Header stamps when every message has one set (non-zero), else log times; and which."""
    if stamps.size and np.all(stamps > 0):
        return stamps, "header"
    return log_ns, "log"


def order_frames(
    t_ns: I64, *, what: str, path: object
) -> tuple[npt.NDArray[np.intp] | None, dict[str, int]]:
    """Indices that sort ``t_ns`` and drop repeated stamps (first kept), or None if in order.

    Warns with :class:`~gesturedata.errors.DroppedFramesWarning` counting both fixes.
    """
    if t_ns.size == 0:
        raise IngestError(f"{path}: {what} has no messages", path=str(path), field=what)
    diffs = np.diff(t_ns)
    if np.all(diffs > 0):
        return None, {}
    out_of_order = int(np.count_nonzero(diffs < 0))
    order = np.argsort(t_ns, kind="stable")
    st = t_ns[order]
    keep = np.concatenate([[True], np.diff(st) > 0])
    dup = int(np.count_nonzero(~keep))
    counts = {"out_of_order_stamps": out_of_order, "duplicate_stamps": dup}
    warnings.warn(
        f"{path}: {what}: {out_of_order} message(s) out of time order were sorted and "
        f"{dup} with a repeated time stamp were dropped (the first kept)",
        DroppedFramesWarning,
        stacklevel=3,
    )
    return order[keep], counts
