"""Key-posture imitation (De Silva et al.): a few key postures stand for the whole motion.

The dissimilarity of consecutive postures over all joints (eq. 1) selects candidate postures,
Q-learning over the candidates (eq. 2) picks the optimal key postures, and a natural cubic spline
through them regenerates every joint (eqs. 3–5) within the robot's limits. Robust to tracking noise:
single-frame glitches are never key postures, so they do not reach the regenerated motion.

Public names: ``imitate``, ``key_postures``, ``regenerate``, ``KeyPoseResult``, ``MIN_FRAMES``,
``posture_dissimilarity``, ``consecutive_dissimilarity``, ``turning_dissimilarity``, ``despike``,
``candidate_postures``, ``reward_matrix``, ``learn_q``, ``optimal_states``.
"""

from __future__ import annotations

from gesturedata.keypose.dissimilarity import (
    candidate_postures,
    consecutive_dissimilarity,
    despike,
    posture_dissimilarity,
    turning_dissimilarity,
)
from gesturedata.keypose.imitate import MIN_FRAMES, KeyPoseResult, imitate, key_postures, regenerate
from gesturedata.keypose.qlearning import learn_q, optimal_states, reward_matrix

__all__ = [
    "MIN_FRAMES",
    "KeyPoseResult",
    "candidate_postures",
    "consecutive_dissimilarity",
    "despike",
    "imitate",
    "key_postures",
    "learn_q",
    "optimal_states",
    "posture_dissimilarity",
    "regenerate",
    "reward_matrix",
    "turning_dissimilarity",
]
