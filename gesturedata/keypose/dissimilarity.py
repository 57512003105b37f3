"""Posture dissimilarity (De Silva et al., eq. 1) and the candidate key postures it selects.

Reading of eq. 1
----------------
The extracted equation is ``ρ = |[(n−1) σ_i σ_{i+1} − Σ_j (β_ij − β̄_i)(β_{i+1,j} − β̄_{i+1})] /
((n−1) σ_i σ_{i+1})|`` over the n joint values of two postures, with β̄ and σ each posture's mean
and (sample) standard deviation over its joints. The sum divided by ``(n−1) σ_i σ_{i+1}`` is the
Pearson correlation r of the two posture vectors, so ``ρ = |1 − r|``. Because r ≤ 1 the absolute
value never acts and ρ ∈ [0, 2]; the seed's stated range [0, 1] holds when the two vectors are not
anti-correlated. ``1 − r`` is exactly the squared Euclidean distance between the two postures after
each is standardised over its joints, divided by ``2 (n − 1)`` (used by :mod:`.qlearning`).

Which postures are compared
---------------------------
Applied to two raw consecutive postures, ρ measures how fast the body moves, and it is smallest
exactly where the motion changes direction (the speed passes through zero), the opposite of the
points the seed looks for ("the highest potential dissimilarity posture can change the direction
of the motion"). The candidates are therefore selected with eq. 1 applied to consecutive posture
*changes* (``q[i] − q[i−1]`` against ``q[i+1] − q[i]``, all joints at once): ρ is 0 where every
joint keeps its direction, about 1 where the body starts an unrelated movement and 2 for a
reversal. :func:`consecutive_dissimilarity` gives the literal raw-posture series too.

Threshold
---------
The seed keeps postures with ``0.8 < ρ ≤ 1``. Here a posture is a candidate when ``ρ > threshold``
(default 0.8, i.e. consecutive changes correlate below 0.2); the upper bound is read as the range
the seed expected, not as a cut, because reversals (ρ > 1) are the clearest changes of direction.
Of consecutive candidates only the earliest is kept, as the seed does.

References
----------
De Silva P. R. S. et al. "The extraction of symbolic postures to transfer social cues into robot",
section 3, eq. 1 (De Silva et al.).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from gesturedata.types import F64, I64

__all__ = [
    "candidate_postures",
    "consecutive_dissimilarity",
    "despike",
    "posture_dissimilarity",
    "turning_dissimilarity",
]

_TINY = 1e-12


def posture_dissimilarity(a: npt.ArrayLike, b: npt.ArrayLike) -> F64:
    """Eq. 1: ``|1 − r|`` with r the Pearson correlation of two posture vectors over their joints.

    Parameters
    ----------
    a, b
        (..., J) postures (rad; hands 0..1), broadcast against each other, J >= 2.

    Returns
    -------
    ndarray
        (...) dissimilarity in [0, 2] (dimensionless). A posture with all joints equal has no
        defined correlation; it counts as r = 1 against an identical posture and r = 0 otherwise.
    """
    x = np.asarray(a, dtype=np.float64)
    y = np.asarray(b, dtype=np.float64)
    xc = x - x.mean(axis=-1, keepdims=True)
    yc = y - y.mean(axis=-1, keepdims=True)
    sxy = np.sum(xc * yc, axis=-1)
    sxx = np.sum(xc * xc, axis=-1)
    syy = np.sum(yc * yc, axis=-1)
    denom = np.sqrt(sxx * syy)
    ok = denom > _TINY
    r = np.where(ok, sxy / np.where(ok, denom, 1.0), 0.0)
    same = np.all(np.isclose(x, y, rtol=0.0, atol=_TINY), axis=-1)
    r = np.where(~ok & same, 1.0, r)
    out: F64 = np.abs(1.0 - np.clip(r, -1.0, 1.0))
    return out


def consecutive_dissimilarity(q: npt.ArrayLike) -> F64:
    """Eq. 1 between each posture and the next: (T−1,) values ρ_{i,i+1} of a (T, J) trajectory."""
    arr = np.asarray(q, dtype=np.float64)
    return posture_dissimilarity(arr[:-1], arr[1:])


def turning_dissimilarity(q: npt.ArrayLike) -> F64:
    """Eq. 1 between the posture change arriving at each frame and the one leaving it.

    Parameters
    ----------
    q
        (T, J) postures, T >= 3.

    Returns
    -------
    ndarray
        (T,) ρ_i = |1 − r(q_i − q_{i−1}, q_{i+1} − q_i)|; 0 at the first and last frames.
    """
    arr = np.asarray(q, dtype=np.float64)
    d = np.diff(arr, axis=0)
    rho = np.zeros(arr.shape[0])
    rho[1:-1] = posture_dissimilarity(d[:-1], d[1:])
    return rho


def despike(q: npt.ArrayLike) -> F64:
    """Running median over 3 frames per joint (end frames kept): removes single-frame spikes.

    A tracking glitch that lasts one frame makes that posture dissimilar to both neighbours and
    would otherwise look like the sharpest change of direction in the motion; the seed's claim
    that such postures are never key postures is made to hold by comparing the median postures.
    A true turning point (an extremum reached over several frames) moves by at most the change
    of one frame.

    Parameters
    ----------
    q
        (T, J) postures.

    Returns
    -------
    ndarray
        (T, J) new array.
    """
    arr = np.asarray(q, dtype=np.float64)
    out = arr.copy()
    if arr.shape[0] >= 3:
        out[1:-1] = np.median(np.stack([arr[:-2], arr[1:-1], arr[2:]]), axis=0)
    return out


def candidate_postures(rho: npt.ArrayLike, threshold: float) -> I64:
    """Frames with ``ρ > threshold``, keeping the earliest of each run of consecutive frames.

    Parameters
    ----------
    rho
        (T,) dissimilarity per frame (:func:`turning_dissimilarity`).
    threshold
        Selection threshold (dimensionless, in [0, 2)).

    Returns
    -------
    ndarray
        Sorted frame indices.
    """
    r = np.asarray(rho, dtype=np.float64)
    hit = r > threshold
    first = hit & ~np.concatenate([[False], hit[:-1]])
    return np.flatnonzero(first).astype(np.int64)
