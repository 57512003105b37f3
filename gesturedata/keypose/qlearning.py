"""Q-learning over candidate postures that picks the optimal key postures (De Silva et al., eq. 2).

States are postures in time order (the candidates of :mod:`.dissimilarity`, plus the first and last
frame); an action moves from state ``s_i`` to a later state ``s_k`` (the seed's action policy:
forward only, never to the same state) and a connection exists only where the two postures differ
(seed Fig. 3b: ``|s_i − s_k| > 0``; here: their eq.-1 dissimilarity exceeds ``min_change``). The
reward of a connection is that dissimilarity, "the most individual difference values". The last
state is the goal. Q is updated with eq. 2, ``Q(s, a) ← Q(s, a) + α [R(s, a) + γ max_a' Q(s', a')
− Q(s, a)]`` with α = γ = 1 from a zero matrix, i.e. ``Q(s, a) = R(s, a) + max_a' Q(a, a')``.

Why this picks changes of direction: ``1 − r`` is a squared distance between standardised postures,
so adding a state b between two chosen states a and c changes the return by ``−2 ⟨b − a, c − b⟩``,
positive exactly when the motion turns by more than 90° at b. The optimal path therefore keeps
the postures where the motion turns back and skips those on the way.

Learning order: each sweep takes every state once, from the goal backwards, and updates all its
actions at once. On a forward-only graph with α = γ = 1 this reaches the fixed point in one sweep;
episodes in any other order reach the same fixed point, more slowly. The read-out is ε-greedy from
the first state to the goal, with ties and exploratory moves drawn from the seeded ``rng``.

References
----------
De Silva P. R. S. et al. "The extraction of symbolic postures to transfer social cues into robot",
section 4, eq. 2 and Fig. 3 (De Silva et al.).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from gesturedata.keypose.dissimilarity import posture_dissimilarity
from gesturedata.types import F64, I64

__all__ = ["learn_q", "optimal_states", "reward_matrix"]


def reward_matrix(postures: npt.ArrayLike, *, min_change: float = 0.0) -> F64:
    """The reward matrix R (S, S) of S postures in time order; NaN where no connection exists.

    Parameters
    ----------
    postures
        (S, J) the states' postures (rad; hands 0..1), in time order.
    min_change
        Two postures are connected when their eq.-1 dissimilarity exceeds this (>= 0).

    Returns
    -------
    ndarray
        ``R[i, k]`` = dissimilarity of postures i and k for ``i < k`` above ``min_change``; NaN
        elsewhere (backward, the same state, or postures that do not differ).
    """
    p = np.asarray(postures, dtype=np.float64)
    rho = posture_dissimilarity(p[:, None, :], p[None, :, :])
    forward = np.triu(np.ones(rho.shape, dtype=bool), k=1)
    return np.where(forward & (rho > min_change), rho, np.nan)


def learn_q(reward: npt.ArrayLike) -> F64:
    """Q-learning (eq. 2, α = γ = 1, Q starting at zero) on ``reward`` with the last state as goal.

    Returns
    -------
    ndarray
        (S, S) Q values; ``-inf`` where there is no connection or the goal cannot be reached.
    """
    r = np.asarray(reward, dtype=np.float64)
    n = r.shape[0]
    q = np.where(np.isfinite(r), 0.0, -np.inf)
    value = np.full(n, -np.inf)
    value[n - 1] = 0.0  # the goal: an episode ends there
    for s in range(n - 2, -1, -1):
        row = r[s]
        ok = np.isfinite(row)
        q[s, ok] = q[s, ok] + (row[ok] + value[ok] - q[s, ok])  # α = 1, γ = 1
        value[s] = q[s].max() if ok.any() else -np.inf
    return q


def optimal_states(q: npt.ArrayLike, rng: np.random.Generator, *, epsilon: float = 0.0) -> I64:
    """ε-greedy read-out of the state sequence from the first state to the goal.

    Parameters
    ----------
    q
        (S, S) Q values from :func:`learn_q`.
    rng
        Draws ties and, with probability ``epsilon``, an exploratory action among those that still
        reach the goal.
    epsilon
        Exploration probability in [0, 1).

    Returns
    -------
    ndarray
        State indices visited, starting with 0 and ending with S − 1. When the goal cannot be
        reached from the first state (no postures differ), ``[0, S − 1]``.
    """
    qq = np.asarray(q, dtype=np.float64)
    n = qq.shape[0]
    path = [0]
    s = 0
    while s != n - 1:
        row = qq[s]
        valid = np.flatnonzero(np.isfinite(row))
        if valid.size == 0:
            break
        if epsilon > 0 and rng.random() < epsilon:
            s = int(rng.choice(valid))
        else:
            best = valid[np.isclose(row[valid], row[valid].max(), rtol=1e-12, atol=1e-15)]
            s = int(best[0] if best.size == 1 else rng.choice(best))
        path.append(s)
    if path[-1] != n - 1:
        path.append(n - 1)
    return np.asarray(path, dtype=np.int64)
