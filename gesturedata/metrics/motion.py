"""Motion measures: mean jerk, acceleration and speed, path length and speed histograms (the
Table 1 battery on a robot joint trajectory, built on them, is :mod:`gesturedata.metrics.battery`,
public as ``gesturedata.metrics.motion_battery``).

Conventions. A position array is (T, D) — one point of D coordinates per frame, the norm taken
over D — or (T, P, 3) — P points, the norm over xyz, then the mean over the P points. Derivatives
are finite differences scaled by the frame rate: the k-th difference times ``fps**k``. ``fps`` is
always an argument (frames per second of the data, > 0); nothing is hard-coded. NaN or infinite
input is an error (:class:`~gesturedata.errors.MetricsError`): cut the data into gap-free segments
first, as ``motion_battery`` does.

References
----------
Zabala et al. (2022), section 4.1, eq. 8 (norm of jerk; the text writes ``accel`` but names
the measure jerk — the third derivative is used here, as in the GENEA numerical evaluation) and
eq. 9 (path length), Table 1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gesturedata.errors import MetricsError
from gesturedata.types import F64

__all__ = [
    "SpeedHistogram",
    "hellinger_distance",
    "mean_acceleration",
    "mean_jerk",
    "mean_speed",
    "path_length",
    "speed_histogram",
]


def _check_positions(x: npt.ArrayLike, min_frames: int, what: str) -> F64:
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim not in (2, 3) or (arr.ndim == 3 and arr.shape[-1] != 3):
        raise MetricsError(
            f"{what}: positions must have shape (T, D) or (T, P, 3), got {arr.shape}",
            field="x",
            value=arr.shape,
        )
    if arr.shape[0] < min_frames:
        raise MetricsError(
            f"{what} needs at least {min_frames} frames, got {arr.shape[0]}; use a longer segment",
            field="x",
            value=arr.shape[0],
        )
    finite = np.isfinite(arr)
    if not finite.all():
        frames = np.flatnonzero(~finite.reshape(arr.shape[0], -1).all(axis=1))
        raise MetricsError(
            f"{what}: {frames.size} frames hold NaN or infinite values (first frames "
            f"{frames[:5].tolist()}); fill the gaps or cut the data into gap-free segments",
            field="x",
            value=frames[:5].tolist(),
        )
    return arr


def _check_fps(fps: float) -> float:
    if not (
        isinstance(fps, (int, float, np.floating, np.integer)) and np.isfinite(fps) and fps > 0
    ):
        raise MetricsError(
            f"fps must be a positive number of frames per second, got {fps!r}",
            field="fps",
            value=fps,
        )
    return float(fps)


def _mean_norm(d: F64) -> float:
    """Mean of the norms over the last axis, over time (and over points for (T, P, 3))."""
    return float(np.linalg.norm(d, axis=-1).mean())


def mean_jerk(x: npt.ArrayLike, fps: float) -> float:
    """Mean norm of the jerk, ``(1 / (T - 3)) Σ_t ‖Δ³x_t‖ · fps³``.

    Parameters
    ----------
    x
        (T, D) or (T, P, 3) positions sampled at ``fps`` (T >= 4), e.g. metres.
    fps
        Frames per second of ``x`` (> 0).

    Returns
    -------
    float
        Position unit per s³ (m/s³ for metres, rad/s³ for angles), averaged over points.

    References
    ----------
    Zabala et al. (2022), eq. 8.
    """
    fps = _check_fps(fps)
    arr = _check_positions(x, 4, "mean jerk")
    return _mean_norm(np.diff(arr, n=3, axis=0)) * fps**3


def mean_acceleration(x: npt.ArrayLike, fps: float) -> float:
    """Mean norm of the acceleration, ``(1 / (T - 2)) Σ_t ‖Δ²x_t‖ · fps²``.

    Parameters
    ----------
    x
        (T, D) or (T, P, 3) positions (T >= 3).
    fps
        Frames per second (> 0).

    Returns
    -------
    float
        Position unit per s².
    """
    fps = _check_fps(fps)
    arr = _check_positions(x, 3, "mean acceleration")
    return _mean_norm(np.diff(arr, n=2, axis=0)) * fps**2


def mean_speed(x: npt.ArrayLike, fps: float) -> float:
    """Mean speed, ``(1 / (T - 1)) Σ_t ‖Δx_t‖ · fps``.

    Parameters
    ----------
    x
        (T, D) or (T, P, 3) positions (T >= 2).
    fps
        Frames per second (> 0).

    Returns
    -------
    float
        Position unit per s.
    """
    fps = _check_fps(fps)
    arr = _check_positions(x, 2, "mean speed")
    return _mean_norm(np.diff(arr, axis=0)) * fps


def path_length(x: npt.ArrayLike) -> float:
    """Length of the path, ``Σ_{t>=2} ‖x_t − x_{t−1}‖`` (for (T, P, 3): mean over the points).

    Parameters
    ----------
    x
        (T, D) or (T, P, 3) positions (T >= 1; one frame has length 0).

    Returns
    -------
    float
        Position unit (m for metres). It grows with duration: report it with the duration.

    References
    ----------
    Zabala et al. (2022), eq. 9.
    """
    arr = _check_positions(x, 1, "path length")
    if arr.shape[0] < 2:
        return 0.0
    norms = np.linalg.norm(np.diff(arr, axis=0), axis=-1)
    return float(norms.sum(axis=0).mean()) if norms.ndim == 2 else float(norms.sum())


@dataclass(frozen=True, eq=False)
class SpeedHistogram:
    """Histogram of frame-to-frame speeds.

    Attributes
    ----------
    edges
        (B + 1,) bin edges, position unit per s, starting at 0 and increasing.
    counts
        (B + 1,) int64: counts of the B bins ``[edges[i], edges[i + 1])`` and, last, the overflow
        bin of speeds ``>= edges[-1]``.
    """

    edges: F64
    counts: npt.NDArray[np.int64]

    @property
    def frequencies(self) -> F64:
        """(B + 1,) counts divided by their total."""
        return self.counts / max(int(self.counts.sum()), 1)


def speed_histogram(
    x: npt.ArrayLike, fps: float, bins: int | npt.ArrayLike, *, max_speed: float | None = None
) -> SpeedHistogram:
    """Histogram of speeds ``‖Δx_t‖ · fps`` with an overflow bin.

    Parameters
    ----------
    x
        (T, D) or (T, P, 3) positions (T >= 2); for (T, P, 3) the speeds of all points are pooled.
    fps
        Frames per second (> 0).
    bins
        Increasing edges starting at 0 (position unit per s), or a number of equal bins on
        ``[0, max_speed)``.
    max_speed
        Upper edge when ``bins`` is a number.

    Returns
    -------
    SpeedHistogram
        Counts per bin; speeds at or above the last edge go to the overflow bin (never dropped).
    """
    fps = _check_fps(fps)
    arr = _check_positions(x, 2, "speed histogram")
    if isinstance(bins, (int, np.integer)):
        if bins < 1 or max_speed is None or not (np.isfinite(max_speed) and max_speed > 0):
            raise MetricsError(
                f"a number of bins ({bins!r}) needs bins >= 1 and a positive max_speed "
                f"(got {max_speed!r})",
                field="bins",
                value=bins,
            )
        edges = np.linspace(0.0, float(max_speed), int(bins) + 1)
    else:
        edges = np.asarray(bins, dtype=np.float64)
        if (
            edges.ndim != 1
            or edges.size < 2
            or edges[0] != 0
            or not np.all(np.diff(edges) > 0)
            or not np.all(np.isfinite(edges))
        ):
            raise MetricsError(
                "bin edges must be a finite increasing 1-D sequence starting at 0, got "
                f"{edges.tolist()}",
                field="bins",
                value=edges.tolist(),
            )
    speeds = (np.linalg.norm(np.diff(arr, axis=0), axis=-1) * fps).ravel()
    idx = np.searchsorted(edges, speeds, side="right") - 1  # in [0, B]; B = overflow
    counts = np.bincount(np.minimum(idx, edges.size - 1), minlength=edges.size)
    return SpeedHistogram(edges=edges, counts=counts.astype(np.int64))


def hellinger_distance(
    h1: SpeedHistogram | npt.ArrayLike, h2: SpeedHistogram | npt.ArrayLike
) -> float:
    """Hellinger distance ``sqrt(1 − Σ sqrt(p_i q_i))`` between two histograms, in [0, 1].

    Parameters
    ----------
    h1, h2
        :class:`SpeedHistogram` objects with the same edges, or non-negative count or frequency
        arrays of the same length (normalised here).
    """
    if (
        isinstance(h1, SpeedHistogram)
        and isinstance(h2, SpeedHistogram)
        and (h1.edges.shape != h2.edges.shape or not np.allclose(h1.edges, h2.edges))
    ):
        raise MetricsError(
            "histograms have different bin edges; compute both with the same bins",
            field="bins",
        )
    p = np.asarray(h1.counts if isinstance(h1, SpeedHistogram) else h1, dtype=np.float64)
    q = np.asarray(h2.counts if isinstance(h2, SpeedHistogram) else h2, dtype=np.float64)
    if p.shape != q.shape or p.ndim != 1:
        raise MetricsError(f"histograms must be 1-D of one length, got {p.shape} and {q.shape}")
    for name, h in (("h1", p), ("h2", q)):
        if not np.all(np.isfinite(h)) or np.any(h < 0) or h.sum() <= 0:
            raise MetricsError(
                f"{name} must hold finite non-negative counts with a positive total",
                field=name,
            )
    bc = float(np.sum(np.sqrt((p / p.sum()) * (q / q.sum()))))
    return float(np.sqrt(max(0.0, 1.0 - bc)))
