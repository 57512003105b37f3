"""Zero-phase low-pass filtering and resampling onto a uniform time grid, per segment."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import numpy.typing as npt
from threadpoolctl import threadpool_limits

from gesturedata.errors import NormalizeError
from gesturedata.normalize._arrays import fill_values, point_missing, segment_bounds
from gesturedata.normalize._iir import BlockIIR, butter_lowpass_sos, step_state
from gesturedata.types import DEFAULT_RATE_HZ, F64, KeypointSequence
from gesturedata.util.threads import map_in_threads, stage_threads

__all__ = ["DEFAULT_CUTOFF_HZ", "default_cutoff_hz", "lowpass", "resample"]


_THREADED_VALUES = 1 << 20
"""Recordings with fewer values (frames x points x coordinates) are filtered in one thread."""

DEFAULT_CUTOFF_HZ = 4.0
"""Default low-pass cutoff, Hz. Zabala et al. (2022) low-pass filters its 3D OpenPose skeleton "to
stabilize them and avoid trembling" without giving a cutoff; its training data amount to about 15
poses/s (2,018 units of 4 poses from ~9 min), so the output Nyquist frequency is 7.5 Hz.
Beat-gesture strokes last a few hundred milliseconds (content mostly below ~3 Hz) while
physiological tremor and detector jitter sit above ~5 Hz; 4 Hz keeps the strokes and, with the
default 4th-order filter run forwards and backwards, attenuates 7.5 Hz by about 44 dB, so the filter
is also the anti-alias filter of the resampling that follows."""


def default_cutoff_hz(rate_hz: float) -> float:
    """Default cutoff for an output rate: 4 Hz, or 40 % of the output rate when that is lower."""
    return float(min(DEFAULT_CUTOFF_HZ, 0.4 * rate_hz))


_TASK_VALUES = 1 << 21
"""With several threads, a segment of more values than this is filtered in groups of points of
about this many values each (a whole hour in one segment would otherwise use one thread)."""


def _points_per_task(n: int, k: int, d: int, threads: int) -> int:
    """Points per filtering task of a segment of ``n`` frames of ``k`` points of ``d`` values."""
    if threads <= 1 or n * k * d <= _TASK_VALUES:
        return k
    return max(1, -(-k // -(-(n * k * d) // _TASK_VALUES)))


def _check_rate(rate_hz: float, name: str) -> None:
    if not (np.isfinite(rate_hz) and rate_hz > 0):
        raise NormalizeError(
            f"{name} must be a positive number of Hz, got {rate_hz!r}", field=name, value=rate_hz
        )


def _filtfilt(iir: BlockIIR, zi: F64, x: npt.NDArray[np.floating], pad: int) -> F64:
    """``scipy.signal.sosfiltfilt(sos, x, axis=0, padlen=pad)`` (odd padding), to rounding.

    The same steps as scipy's: the columns of ``x`` (n, C) (any float dtype, time along axis 0)
    extended at both ends by ``pad`` samples of odd reflection, filtered forwards from the
    initial states ``zi`` (``step_state(sos)``, (n_sections, 2)) times the first sample, then
    backwards from ``zi`` times the last output. ``iir`` holds the sections' block matrices;
    the signal is copied once into a float64 buffer of the filter's padded length. Returns an
    (n, C) view. tests/normalize compares it with scipy.
    """
    n = x.shape[0]
    total = n + 2 * pad
    ext = np.empty((iir.padded_length(total), x.shape[1]), dtype=np.float64)
    mid = ext[pad : pad + n]
    mid[...] = x
    if pad:
        ext[:pad] = 2 * mid[:1] - mid[pad:0:-1]
        ext[pad + n : total] = 2 * mid[-1:] - mid[-2 : -(pad + 2) : -1]
    ext[total:] = 0.0
    z = zi.reshape(-1, 1)
    y = iir.run(ext, z * ext[:1])
    ext[:total] = y[total - 1 :: -1]  # backwards: the output reversed, in the same buffer
    y = iir.run(ext, z * ext[:1])
    out: F64 = y[total - 1 - pad : pad - 1 if pad else None : -1]
    return out


def lowpass(
    seq: KeypointSequence, cutoff_hz: float = DEFAULT_CUTOFF_HZ, order: int = 4
) -> KeypointSequence:
    """Zero-phase Butterworth low-pass filter along time, segment by segment.

    The filter (a Butterworth design as second-order sections, ``scipy.signal.butter``'s, built
    and run by :mod:`gesturedata.normalize._iir` in numpy) runs forwards and backwards as
    ``scipy.signal.sosfiltfilt`` does: no delay, magnitude response squared. The sampling rate
    is the median frame rate of the timestamps. Missing values inside a segment are bridged by
    interpolation (held at the segment's ends) only for filtering and are NaN again afterwards;
    a point missing in a whole segment stays NaN. Segments shorter than the default padding use
    a shorter pad; segments of fewer than 4 frames are left as they are (counted in
    ``unfiltered_segments``).

    Parameters
    ----------
    seq
        Keypoints (T, K, D) with ``segments``.
    cutoff_hz
        -3 dB cutoff of the one-way filter, Hz; must lie below the input Nyquist frequency.
    order
        Butterworth order of the one-way filter (the zero-phase result has twice the order).

    References
    ----------
    Zabala et al., "Modeling and evaluating beat gestures for social robots", sec. 3.1:
    extracted keypoints are low-pass filtered to avoid trembling.
    """
    _check_rate(cutoff_hz, "cutoff_hz")
    if not (isinstance(order, int | np.integer) and 1 <= order <= 10):
        raise NormalizeError(
            f"filter order must be an integer in 1..10, got {order!r}", field="order", value=order
        )
    if seq.n_frames < 2:
        raise NormalizeError("cannot low-pass filter fewer than 2 frames", field="frames")
    seg = seq.segment_ids()
    dt = np.diff(seq.times)
    same = np.diff(seg) == 0
    fs = float(1.0 / np.median(dt[same])) if same.any() else float("nan")
    if np.isfinite(fs) and cutoff_hz >= 0.5 * fs:
        raise NormalizeError(
            f"low-pass cutoff {cutoff_hz} Hz is not below the Nyquist frequency {0.5 * fs:.3g} Hz "
            f"of the {fs:.3g} Hz keypoints; pass a lower cutoff",
            field="cutoff_hz",
            value=cutoff_hz,
        )
    t, k, d = seq.points.shape
    missing = point_missing(seq.points)
    # holes bridged (and held at segment ends) only for filtering, segment by segment below
    frames, cols, values = fill_values(seq.points, seq.times, seg, missing, hold_edges=True)
    by_frame = np.argsort(frames, kind="stable")
    frames, cols, values = frames[by_frame], cols[by_frame], values[by_frame]
    src = seq.points.reshape(t, k * d)
    pts = np.empty_like(src)  # every row is written below
    sos = None
    if np.isfinite(fs):
        sos = butter_lowpass_sos(order, cutoff_hz, fs)
        zi = step_state(sos)
        iir = BlockIIR.from_sos(sos)
        default_pad = 3 * (2 * len(sos) + 1)

    def one(task: tuple[int, int, int, int]) -> int:
        """Filter the rows ``lo:hi`` of one segment, points ``k0:k1``, into ``pts``; 1 when the
        segment is left unfiltered (counted by its first task)."""
        lo, hi, k0, k1 = task
        n, c0, c1 = hi - lo, k0 * d, k1 * d
        block = src[lo:hi, c0:c1]
        first, last = np.searchsorted(frames, [lo, hi])
        if last > first:  # a copy of the block with its holes bridged
            fr, co, va = frames[first:last], cols[first:last], values[first:last]
            mine = (co >= k0) & (co < k1)
            if mine.any():
                block = block.copy()
                block.reshape(n, k1 - k0, d)[fr[mine] - lo, co[mine] - k0] = va[mine]
        unfiltered = int((sos is None or n < 4) and k0 == 0)
        keep = np.flatnonzero(~np.isnan(block[0]))
        if sos is None or n < 4 or keep.size == 0:
            pts[lo:hi, c0:c1] = block
            return unfiltered
        every = keep.size == block.shape[1]
        filt = _filtfilt(iir, zi, block if every else block[:, keep], min(default_pad, n - 1))
        if every:
            pts[lo:hi, c0:c1] = filt
        else:
            pts[lo:hi, c0:c1] = block
            pts[lo:hi, c0 + keep] = filt
        return 0

    # segments, and long segments' groups of points, write disjoint parts of ``pts``, each the
    # same values whichever thread filters it (each column is filtered on its own); the BLAS
    # products release the GIL (one BLAS thread each), so a second core halves the filter's wall
    # time on long recordings
    bounds = list(segment_bounds(seg))
    threads = stage_threads() if src.size >= _THREADED_VALUES else 1
    tasks = [
        (lo, hi, k0, min(k0 + step, k))
        for lo, hi in bounds
        for step in [_points_per_task(hi - lo, k, d, threads)]
        for k0 in range(0, k, step)
    ]
    with threadpool_limits(1, user_api="blas"):  # the tasks are this stage's threads
        unfiltered = sum(map_in_threads(one, tasks, threads))
    points = pts.reshape(t, k, d)
    pts.reshape(t * k, d)[np.flatnonzero(missing)] = np.nan  # flat rows: fastest
    return replace(
        seq,
        points=points,
        provenance=seq.provenance.with_step(
            "lowpass",
            filter="butterworth_sosfiltfilt",
            cutoff_hz=float(cutoff_hz),
            order=int(order),
            sample_rate_hz=fs,
            unfiltered_segments=int(unfiltered),
        ),
    )


def resample(seq: KeypointSequence, rate_hz: float = DEFAULT_RATE_HZ) -> KeypointSequence:
    """Resample onto a uniform time grid per segment, by linear interpolation in time.

    Each segment ``[t_first, t_last]`` gets the times ``t_first + n / rate_hz`` that do not pass
    ``t_last``; a single-frame segment keeps its frame. A point missing at either neighbouring
    input frame is missing at the output frame. Confidence is interpolated the same way.

    Parameters
    ----------
    seq
        Keypoints (T, K, D) with strictly increasing real timestamps (s) and ``segments``.
    rate_hz
        Output frame rate, Hz. Default 15 Hz: Zabala et al.'s 2,018 units of 4 poses from about nine
        minutes of speech are ~15 poses per second.
    """
    _check_rate(rate_hz, "rate_hz")
    seg = seq.segment_ids()
    idx_lo: list[npt.NDArray[np.intp]] = []
    weights: list[F64] = []
    grids: list[F64] = []
    seg_out: list[npt.NDArray[np.int32]] = []
    for lo, hi in segment_bounds(seg):
        t = seq.times[lo:hi]
        n = int(np.floor((t[-1] - t[0]) * rate_hz + 1e-9)) + 1
        grid = t[0] + np.arange(n, dtype=np.float64) / rate_hz
        if hi - lo == 1:
            j = np.zeros(n, dtype=np.intp)
            w = np.zeros(n)
        else:
            j = np.clip(np.searchsorted(t, grid, side="right") - 1, 0, hi - lo - 2)
            w = np.clip((grid - t[j]) / (t[j + 1] - t[j]), 0.0, 1.0)
        idx_lo.append(j + lo)
        weights.append(w)
        grids.append(grid)
        seg_out.append(np.full(n, seg[lo], dtype=np.int32))
    j_all = np.concatenate(idx_lo)
    w_all = np.concatenate(weights)
    j_hi = np.minimum(j_all + 1, seq.n_frames - 1)
    j_hi = np.where(w_all > 0, j_hi, j_all)
    j_all = np.where(w_all >= 1, j_hi, j_all)
    wp = w_all[:, None, None].astype(np.float32)
    a = seq.points[j_all]
    points = seq.points[j_hi]  # becomes a + (b - a) * w, in place
    points -= a
    points *= wp
    points += a
    ca = seq.confidence[j_all]
    conf = seq.confidence[j_hi]
    conf -= ca
    conf *= wp[:, :, 0]
    conf += ca
    return replace(
        seq,
        times=np.concatenate(grids),
        points=points.astype(np.float32, copy=False),
        confidence=conf.astype(np.float32, copy=False),
        segments=np.concatenate(seg_out),
        provenance=seq.provenance.with_step(
            "resample", rate_hz=float(rate_hz), frames_in=seq.n_frames, frames_out=len(j_all)
        ),
    )
