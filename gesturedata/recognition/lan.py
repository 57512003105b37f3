"""Localist attractor network (LAN, Yan et al. (2012) section II, eqs. 1–4, the procedure of Fig.
4).

State ``y ∈ R^n``, attractors ``w_i`` with widths ``σ_i`` and pulls ``π_i``, observation ``e``:

- (1) ``q_i(t) = π_i g(y(t), w_i, σ_i) / Σ_j π_j g(y(t), w_j, σ_j)``,
  ``g(y, w, σ) = exp(−|y − w|² / (2σ²))``;
- (2) ``y(t+1) = α(t) e + (1 − α(t)) Σ_i q_i(t) w_i``;
- (3) ``α(t) = σ_y²(t) / (σ_y²(t) + σ_z²)``;
- (4) ``σ_y²(t) = (1/n) Σ_i q_i(t) |y(t) − w_i|²``.

Starting from ``y(0) = e`` (Fig. 4, steps 2–3) the state is iterated until it stops moving; it
has *converged to an attractor* when it then lies within ``at_tol · σ_i`` (per dimension) of
``w_i``, which gives that attractor's class. A state that settles elsewhere (with a small ``σ_z``
the observation keeps it away from every attractor) or does not settle in ``max_iter`` steps is
the seed's *spurious* response, reported as unknown (index −1).

Reading chosen for eq. 1's normaliser (garbled in the extracted text as ``σ_i`` inside the sum):
each attractor's own width ``σ_j``, which makes ``q`` a posterior over attractors, as in the
generative reading of Remark 2. The softmax is evaluated with log-sum-exp, so tiny widths do not
underflow to 0/0.

Why unknowns appear: near attractor ``i`` (``q_i ≈ 1``) the distance ``d = |y − w_i|`` maps to
``D d² / (d² + n σ_z²)`` with ``D = |e − w_i|``; for ``D < 2 √n σ_z`` the only fixed point is
``d = 0`` (convergence, quadratic), beyond it the state stops at
``d* = (D + √(D² − 4 n σ_z²)) / 2`` — an observation farther than about ``2 √n σ_z`` from every
attractor is rejected.

References
----------
Yan et al. (2012), section II (eqs. 1–5, Remarks 1–2, Figs. 2–4) and section III.E
(Remark 3, steps 1–7), after Zemel & Mozer, "Localist attractor networks", Neural Computation 2001.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gesturedata.errors import RecognitionError
from gesturedata.types import F64, I64, BoolArr

__all__ = ["LanResult", "LanStep", "lan_step", "run_lan"]


@dataclass(frozen=True, eq=False)
class LanStep:
    """One update of eqs. 1–4 for a batch of B states.

    Attributes
    ----------
    y
        (B, n) the new state ``y(t+1)``.
    q
        (B, m) attractor activities ``q_i(t)`` (rows sum to 1).
    sigma_y2
        (B,) ``σ_y²(t)``.
    alpha
        (B,) ``α(t)``.
    """

    y: F64
    q: F64
    sigma_y2: F64
    alpha: F64


@dataclass(frozen=True, eq=False)
class LanResult:
    """Where the network settled for each of B observations.

    Attributes
    ----------
    index
        (B,) int64 attractor index the state converged to, −1 for unknown (spurious response).
    converged
        (B,) bool: the state stopped moving within ``max_iter`` updates.
    iterations
        (B,) int64 updates done until the state stopped moving (``max_iter`` if it did not).
    distances
        (B, m) final ``|y − w_i|`` (feature units).
    state
        (B, n) final state.
    trace
        (B, max_iter + 1, m) ``|y(t) − w_i|`` for ``t = 0 …``, the last value repeated after
        convergence (Yan et al. (2012) Tables 1–2 list these rows).
    """

    index: I64
    converged: BoolArr
    iterations: I64
    distances: F64
    state: F64
    trace: F64


def _check(e: F64, w: F64, sigma: F64, pi: F64, sigma_z: float) -> tuple[F64, F64, F64, F64]:
    e2 = np.atleast_2d(np.asarray(e, dtype=np.float64))
    w2 = np.atleast_2d(np.asarray(w, dtype=np.float64))
    m, n = w2.shape
    s = np.broadcast_to(np.asarray(sigma, dtype=np.float64), (m,)).copy()
    p = np.broadcast_to(np.asarray(pi, dtype=np.float64), (m,)).copy()
    if e2.shape[1] != n:
        raise RecognitionError(
            f"observations have {e2.shape[1]} features but the attractors have {n}; "
            "use features computed with the model's joints and M",
            field="features",
            value=e2.shape[1],
        )
    for name, v in (("sigma", s), ("pi", p)):
        if not (np.isfinite(v).all() and (v > 0).all()):
            raise RecognitionError(f"LAN {name} must be positive and finite, got {v}", field=name)
    if not (np.isfinite(sigma_z) and sigma_z >= 0):
        raise RecognitionError(
            f"LAN sigma_z must be >= 0 and finite, got {sigma_z!r}", field="sigma_z", value=sigma_z
        )
    if not (np.isfinite(e2).all() and np.isfinite(w2).all()):
        raise RecognitionError("LAN observations and attractors must be finite", field="features")
    return e2, w2, s, p


def _sq_dist(y: F64, w: F64) -> F64:
    """(B, m) squared distances, clamped at 0 (the expansion can round below)."""
    d2 = (y * y).sum(1)[:, None] - 2.0 * y @ w.T + (w * w).sum(1)[None, :]
    out: F64 = np.maximum(d2, 0.0)
    return out


def lan_step(y: F64, e: F64, w: F64, sigma: F64, pi: F64, sigma_z: float) -> LanStep:
    """One update of the LAN state (eqs. 1–4), vectorised over a batch.

    Parameters
    ----------
    y
        (B, n) current states ``y(t)``.
    e
        (B, n) observations.
    w
        (m, n) attractors.
    sigma, pi
        (m,) widths ``σ_i`` (feature units) and pulls ``π_i``.
    sigma_z
        Observation unreliability ``σ_z`` (feature units, per dimension).

    Returns
    -------
    LanStep
    """
    n = w.shape[1]
    d2 = _sq_dist(y, w)
    logits = np.log(pi)[None, :] - d2 / (2.0 * sigma[None, :] ** 2)
    logits -= logits.max(axis=1, keepdims=True)
    g = np.exp(logits)
    q = g / g.sum(axis=1, keepdims=True)
    sigma_y2 = (q * d2).sum(axis=1) / n
    denom = sigma_y2 + sigma_z**2
    alpha = np.divide(sigma_y2, denom, out=np.zeros_like(denom), where=denom > 0)
    y_next = alpha[:, None] * e + (1.0 - alpha)[:, None] * (q @ w)
    return LanStep(y_next, q, sigma_y2, alpha)


def run_lan(
    e: F64,
    w: F64,
    sigma: F64 | float,
    pi: F64 | float = 1.0,
    *,
    sigma_z: float = 0.1,
    max_iter: int = 100,
    tol: float = 1e-10,
    at_tol: float = 0.01,
) -> LanResult:
    """Iterate the LAN from each observation until its state settles (Yan et al. (2012) Fig. 4).

    Parameters
    ----------
    e
        (B, n) or (n,) observations (feature vectors).
    w
        (m, n) attractors.
    sigma
        (m,) or scalar widths ``σ_i`` (feature units, per dimension).
    pi
        (m,) or scalar pulls ``π_i`` (the seed uses 1).
    sigma_z
        Observation unreliability (feature units, per dimension).
    max_iter
        Most updates per observation.
    tol
        The state has stopped moving when its RMS change per dimension is below this.
    at_tol
        A settled state belongs to attractor ``i`` when its RMS distance per dimension to
        ``w_i`` is below ``at_tol · σ_i``.

    Returns
    -------
    LanResult
    """
    e2, w2, s, p = _check(
        np.asarray(e), np.asarray(w), np.asarray(sigma), np.asarray(pi), float(sigma_z)
    )
    b, n = e2.shape
    m = w2.shape[0]
    y = e2.copy()
    active = np.ones(b, dtype=bool)
    iterations = np.full(b, int(max_iter), dtype=np.int64)
    trace = np.empty((b, max_iter + 1, m))
    trace[:, 0] = np.sqrt(_sq_dist(y, w2))
    for it in range(1, max_iter + 1):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            trace[:, it:] = trace[:, it - 1 : it]
            break
        step = lan_step(y[idx], e2[idx], w2, s, p, float(sigma_z))
        moved = np.sqrt(((step.y - y[idx]) ** 2).sum(axis=1) / n)
        y[idx] = step.y
        trace[:, it] = np.sqrt(_sq_dist(y, w2))
        done = moved <= tol
        iterations[idx[done]] = it
        active[idx[done]] = False
    converged = ~active
    dist = np.sqrt(_sq_dist(y, w2))
    nearest = np.argmin(dist, axis=1)
    at = dist[np.arange(b), nearest] / np.sqrt(n) <= at_tol * s[nearest]
    index = np.where(converged & at, nearest, -1).astype(np.int64)
    return LanResult(index, converged, iterations, dist, y, trace)
