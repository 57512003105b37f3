"""FFT features of a gesture segment (Yan et al., section III.D).

For each joint, the first ``M`` coefficients of the discrete Fourier transform of the segment's
values (real and imaginary parts), concatenated joint after joint:
``Cf = [Re c_0..c_{M-1}, Im c_0..c_{M-1}]_{joint 1} ... [..]_{joint J}``, length ``2·M·J``.

Reading chosen: the coefficients are divided by the segment length ``N`` (``c_k = (1/N) Σ_t q_t
e^{−2πikt/N}``) so that ``c_0`` is the mean angle and the features of gestures of different
durations are comparable (the seed does not say; without it the coefficients grow with ``N``).
``c_k`` is the ``k``-th harmonic of the segment (``k`` cycles per segment), so segments are
compared by shape over their own duration. The DFT needs ``N ≥ 2M − 1`` frames for ``M``
independent coefficients (``c_k`` and ``c_{N−k}`` are conjugate for real signals).

References
----------
Yan et al. (2012), section III.D ("the coefficients of the first M lower frequencies";
M = 10 in section IV, Fig. 12).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from gesturedata.errors import RecognitionError
from gesturedata.recognition.segment import Segment
from gesturedata.types import F64, JointTrajectory

__all__ = ["DEFAULT_M", "fft_features", "min_frames", "segment_features"]


DEFAULT_M = 10
"""Frequencies per joint (Yan et al. (2012) uses 10)."""


def min_frames(m: int) -> int:
    """Fewest frames a segment needs for ``m`` independent DFT coefficients: ``2m − 1``."""
    return 2 * m - 1


def fft_features(values: F64, m: int = DEFAULT_M, *, where: str = "segment") -> F64:
    """Feature vector of one segment.

    Parameters
    ----------
    values
        (N, J) joint values over the segment (rad), finite.
    m
        Number of low frequencies kept per joint (``M``).
    where
        Names the segment in error messages.

    Returns
    -------
    ndarray
        (2·M·J,) float64: per joint ``Re c_0..c_{M−1}`` then ``Im c_0..c_{M−1}`` (rad).

    Raises
    ------
    RecognitionError
        ``m < 1``, non-finite values, or a segment shorter than :func:`min_frames` ``(m)``.
    """
    q = np.asarray(values, dtype=np.float64)
    if isinstance(m, bool) or int(m) != m or m < 1:
        raise RecognitionError(f"M must be a positive integer, got {m!r}", field="m", value=m)
    m = int(m)
    if q.ndim != 2:
        raise RecognitionError(f"{where}: values must be (N, J), got {q.shape}", field="values")
    need = min_frames(m)
    if q.shape[0] < need:
        raise RecognitionError(
            f"{where} has {q.shape[0]} frames; FFT features with M = {m} need at least {need} "
            f"frames; use a smaller M, a higher frame rate, or drop segments this short",
            field="m",
            value=q.shape[0],
        )
    if not np.isfinite(q).all():
        raise RecognitionError(
            f"{where}: non-finite joint values; retarget fills missing frames, so check the "
            "trajectory's source",
            field="values",
        )
    c = np.fft.rfft(q, axis=0)[:m] / q.shape[0]  # (M, J)
    out: F64 = np.concatenate([c.real.T, c.imag.T], axis=1).reshape(-1)
    return out


def segment_features(
    traj: JointTrajectory,
    segments: Sequence[Segment],
    *,
    joints: Sequence[str],
    m: int = DEFAULT_M,
) -> F64:
    """Feature vectors of several segments of one trajectory.

    Parameters
    ----------
    traj
        Joint trajectory (rad).
    segments
        Segments (frame ranges) of ``traj``.
    joints
        Joint names, in feature order.
    m
        Frequencies per joint.

    Returns
    -------
    ndarray
        (S, 2·M·J) float64.
    """
    missing = [j for j in joints if j not in traj.joints]
    if missing:
        raise RecognitionError(
            f"{traj.provenance.file or 'the trajectory'} has no joints {missing}; it has "
            f"{', '.join(traj.joints)}",
            field="joints",
            value=missing,
        )
    cols = [traj.joints.index(j) for j in joints]
    where = traj.provenance.file or "trajectory"
    rows = [
        fft_features(
            traj.q[g.start_index : g.stop_index][:, cols],
            m,
            where=f"{where} segment [{g.start_s:.2f}, {g.stop_s:.2f}) s",
        )
        for g in segments
    ]
    if not rows:
        return np.zeros((0, 2 * m * len(cols)))
    return np.stack(rows)
