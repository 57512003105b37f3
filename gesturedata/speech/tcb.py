"""Kochanek–Bartels (TCB) splines: cubic Hermite curves through key points with tension,
continuity and bias per key.

At key i with neighbours P_{i−1}, P_{i+1} and parameters (t, c, b), the tangent leaving the key is
``(1−t)(1+b)(1+c)/2 · (P_i − P_{i−1}) + (1−t)(1−b)(1−c)/2 · (P_{i+1} − P_i)`` and the tangent
arriving is ``(1−t)(1+b)(1−c)/2 · (P_i − P_{i−1}) + (1−t)(1−b)(1+c)/2 · (P_{i+1} − P_i)``, both per
key interval; for unevenly spaced keys they are rescaled by ``2 Δ_i / (Δ_{i−1} + Δ_i)`` (leaving)
and ``2 Δ_{i−1} / (Δ_{i−1} + Δ_i)`` (arriving) so the velocity is continuous when c = 0. The first
and last keys have zero tangents (the motion starts and ends at rest). With t = c = b = 0 and even
spacing this is the Catmull–Rom spline. Tension (seed Fig. 5): raising t shortens the tangents and
pulls the curve toward the straight lines between the keys (t = 1: no overshoot, the motion stops
at each key); lowering it below 0 makes the curve rounder and wider.

References
----------
Kochanek D. H. U., Bartels R. H. "Interpolating splines with local tension, continuity, and bias
control", SIGGRAPH 1984; cited by Ng-Thow-Hing et al. (2010), section IV-D.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from gesturedata.types import F64

__all__ = ["tcb_evaluate", "tcb_tangents"]


def tcb_tangents(
    key_times: npt.ArrayLike,
    keys: npt.ArrayLike,
    tension: npt.ArrayLike = 0.0,
    continuity: npt.ArrayLike = 0.0,
    bias: npt.ArrayLike = 0.0,
) -> tuple[F64, F64]:
    """Arriving and leaving tangents of the keys, per key interval (units of ``keys``).

    Parameters
    ----------
    key_times
        (K,) strictly increasing times, s.
    keys
        (K, D) key values.
    tension, continuity, bias
        Scalars or (K,) values per key, each in [−1, 1].

    Returns
    -------
    arriving, leaving
        (K, D) each; zero at the first and last key.
    """
    t_k = np.asarray(key_times, dtype=np.float64)
    p = np.asarray(keys, dtype=np.float64)
    n = p.shape[0]
    ten, con, bia = (
        np.broadcast_to(np.asarray(v, dtype=np.float64), (n,)) for v in (tension, continuity, bias)
    )
    arriving = np.zeros_like(p)
    leaving = np.zeros_like(p)
    if n < 3:
        return arriving, leaving
    back = p[1:-1] - p[:-2]
    fwd = p[2:] - p[1:-1]
    tt, cc, bb = ten[1:-1, None], con[1:-1, None], bia[1:-1, None]
    out = (1 - tt) * (1 + bb) * (1 + cc) / 2 * back + (1 - tt) * (1 - bb) * (1 - cc) / 2 * fwd
    inn = (1 - tt) * (1 + bb) * (1 - cc) / 2 * back + (1 - tt) * (1 - bb) * (1 + cc) / 2 * fwd
    d_prev = np.diff(t_k)[:-1, None]
    d_next = np.diff(t_k)[1:, None]
    leaving[1:-1] = out * 2 * d_next / (d_prev + d_next)
    arriving[1:-1] = inn * 2 * d_prev / (d_prev + d_next)
    return arriving, leaving


def tcb_evaluate(
    key_times: npt.ArrayLike,
    keys: npt.ArrayLike,
    times: npt.ArrayLike,
    tension: npt.ArrayLike = 0.0,
    continuity: npt.ArrayLike = 0.0,
    bias: npt.ArrayLike = 0.0,
) -> F64:
    """Evaluate the TCB spline through ``keys`` at ``times`` (vectorised over times).

    Parameters
    ----------
    key_times
        (K,) strictly increasing key times, s, K >= 1.
    keys
        (K, D) key values (e.g. joint angles, rad).
    times
        (T,) evaluation times, s; before the first key the first key's value, after the last key
        the last one's.
    tension, continuity, bias
        Per-key shape parameters (see :func:`tcb_tangents`).

    Returns
    -------
    ndarray
        (T, D) values.
    """
    t_k = np.asarray(key_times, dtype=np.float64)
    p = np.asarray(keys, dtype=np.float64)
    t = np.asarray(times, dtype=np.float64)
    if p.shape[0] == 1:
        return np.repeat(p, t.shape[0], axis=0)
    arriving, leaving = tcb_tangents(t_k, p, tension, continuity, bias)
    seg = np.clip(np.searchsorted(t_k, t, side="right") - 1, 0, p.shape[0] - 2)
    s = np.clip((t - t_k[seg]) / (t_k[seg + 1] - t_k[seg]), 0.0, 1.0)[:, None]
    h00 = 2 * s**3 - 3 * s**2 + 1
    h10 = s**3 - 2 * s**2 + s
    h01 = -2 * s**3 + 3 * s**2
    h11 = s**3 - s**2
    return h00 * p[seg] + h10 * leaving[seg] + h01 * p[seg + 1] + h11 * arriving[seg + 1]
