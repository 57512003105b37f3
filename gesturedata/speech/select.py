"""Gesture-type selection by expressivity (Ng-Thow-Hing et al. (2010), eqs. 1–2).

Each type i has a Gaussian weight over expressivity x ∈ [0, 1], ``w_i(x) = exp(−(x − μ_i)² /
(2 σ_i²)) / (σ_i √(2π))`` (eq. 1); over the set C of types proposed for a word the probability of
type i is ``p_i(x) = w_i(x) / Σ_{j ∈ C} w_j(x)`` (eq. 2). The means follow the seed's hierarchy
(no gesture, beats, iconic, metaphoric, deictic, emblems): no gesture and beats wide over the
whole range, iconic, metaphoric and deictic gestures centred at intermediate values, emblems high
with a small spread. A selected type is assigned to every word its candidate spans; the words a
span covers are not selected again.

References
----------
Ng-Thow-Hing et al. (2010), "Synchronized gesture and speech production for humanoid robots",
section IV-B, eqs. 1–2 and Fig. 4.
"""

from __future__ import annotations

import math

import numpy as np

from gesturedata.speech.grammar import Candidate
from gesturedata.speech.text import SpeechError

__all__ = [
    "TYPE_WEIGHTS",
    "check_expressivity",
    "select_gestures",
    "type_probabilities",
    "type_weight",
]

TYPE_WEIGHTS: dict[str, tuple[float, float]] = {
    "none": (0.0, 0.35),
    "beat": (0.25, 0.35),
    "iconic": (0.5, 0.2),
    "metaphoric": (0.55, 0.2),
    "deictic": (0.65, 0.2),
    "emblem": (0.75, 0.2),
}
"""Gesture type -> (mean μ, standard deviation σ) of its weight over expressivity."""


def check_expressivity(x: float) -> float:
    """Return ``x`` as a float after checking it lies in [0, 1]."""
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not (0.0 <= float(x) <= 1.0):
        raise SpeechError(
            f"expressivity must be a number in [0, 1] (0: hardly any gesture, 1: the most "
            f"expressive types), got {x!r}",
            field="expressivity",
            value=x,
        )
    return float(x)


def type_weight(gtype: str, x: float) -> float:
    """Eq. 1: the Gaussian weight of a gesture type at expressivity ``x``."""
    mu, sigma = TYPE_WEIGHTS[gtype]
    return math.exp(-((x - mu) ** 2) / (2 * sigma**2)) / (sigma * math.sqrt(2 * math.pi))


def type_probabilities(types: list[str] | tuple[str, ...], x: float) -> dict[str, float]:
    """Eq. 2: probabilities of the distinct candidate ``types`` at expressivity ``x``."""
    x = check_expressivity(x)
    uniq = list(dict.fromkeys(types))
    w = np.array([type_weight(t, x) for t in uniq])
    return {t: float(v) for t, v in zip(uniq, w / w.sum(), strict=True)}


def select_gestures(
    per_word: list[list[Candidate]],
    x: float,
    rng: np.random.Generator,
    *,
    selection: str = "sample",
) -> list[Candidate]:
    """Choose one candidate per uncovered word, left to right (eq. 2 over its types).

    Parameters
    ----------
    per_word
        Candidates starting at each word (:func:`gesturedata.speech.grammar.candidates`).
    x
        Expressivity in [0, 1].
    rng
        Draws the type (``"sample"``), then a lexeme uniformly among that type's candidates.
    selection
        ``"sample"``: the type is drawn with eq. 2's probabilities (variety over many words; the
        ``rules`` generator uses it). ``"most_likely"``: the type of highest eq.-2 probability
        (the single most likely plan for one utterance; ``gesturedata speak``'s default, so the
        same text always gets the same gesture types).

    Returns
    -------
    list of Candidate
        Chosen candidates (``none`` included) in word order; their spans do not overlap.
    """
    x = check_expressivity(x)
    if selection not in ("sample", "most_likely"):
        raise SpeechError(
            f"selection must be 'sample' or 'most_likely', got {selection!r}",
            field="selection",
            value=selection,
        )
    chosen: list[Candidate] = []
    i = 0
    while i < len(per_word):
        cands = per_word[i]
        probs = type_probabilities([c.gtype for c in cands], x)
        types = list(probs)
        p = np.array([probs[t] for t in types])
        if selection == "most_likely":
            gtype = types[int(np.argmax(p))]
        else:
            gtype = types[int(rng.choice(len(types), p=p))]
        pool = [c for c in cands if c.gtype == gtype]
        pick = pool[int(rng.integers(len(pool)))] if len(pool) > 1 else pool[0]
        chosen.append(pick)
        i = max(i, pick.last) + 1
    return chosen
