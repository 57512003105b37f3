"""Multiple-comparison corrections: Bonferroni (default, as in Zabala et al. (2022)) and Holm.

Adjusted p-values follow R's ``p.adjust``: Bonferroni ``min(1, m p)``; Holm's step-down
``max_{j <= i} min(1, (m - j + 1) p_(j))`` over the ascending p-values. A hypothesis is rejected
when its adjusted p-value is below α, which is the same as comparing the raw p-value with α / m
(Bonferroni) or with Holm's step thresholds α / (m - i + 1).

References
----------
Zabala et al. (2022), section 4.2: six hypotheses, α = 0.05 / 6 = 0.0083.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from gesturedata.errors import StatsError

__all__ = [
    "Correction",
    "Decisions",
    "adjust_p_values",
    "decisions_from_p_values",
    "holm_rejections",
]

Correction = Literal["bonferroni", "holm"]


def _check_p(p: npt.ArrayLike) -> npt.NDArray[np.float64]:
    arr = np.asarray(p, dtype=np.float64)
    if arr.ndim != 1 or arr.size == 0:
        raise StatsError(
            f"p-values must be a non-empty 1-D sequence, got shape {arr.shape}", field="p"
        )
    bad = np.flatnonzero(~np.isfinite(arr) | (arr < 0) | (arr > 1))
    if bad.size:
        raise StatsError(
            f"p-values must lie in [0, 1]; got {arr[bad].tolist()} at positions {bad.tolist()}",
            field="p",
            value=arr[bad].tolist(),
        )
    return arr


def _check_alpha(alpha: float) -> float:
    if not (np.isfinite(alpha) and 0 < alpha < 1):
        raise StatsError(f"alpha must lie in (0, 1), got {alpha!r}", field="alpha", value=alpha)
    return float(alpha)


def adjust_p_values(p: npt.ArrayLike, method: Correction = "bonferroni") -> npt.NDArray[np.float64]:
    """Adjust p-values for ``m = len(p)`` simultaneous tests.

    Parameters
    ----------
    p
        (m,) raw p-values in [0, 1].
    method
        ``"bonferroni"`` or ``"holm"``.

    Returns
    -------
    numpy.ndarray
        (m,) adjusted p-values in the input order (R's ``p.adjust(p, method)``).
    """
    arr = _check_p(p)
    m = arr.size
    if method == "bonferroni":
        return np.minimum(1.0, m * arr)
    if method == "holm":
        order = np.argsort(arr, kind="stable")
        steps = (m - np.arange(m)) * arr[order]
        adjusted_sorted = np.minimum(1.0, np.maximum.accumulate(steps))
        out = np.empty(m, dtype=np.float64)
        out[order] = adjusted_sorted
        return out
    raise StatsError(
        f"correction must be 'bonferroni' or 'holm', got {method!r}",
        field="correction",
        value=method,
    )


def thresholds(p: npt.ArrayLike, alpha: float, method: Correction) -> npt.NDArray[np.float64]:
    """(m,) per-test α each raw p-value is compared with (α/m, or Holm's α/(m - rank + 1))."""
    arr = _check_p(p)
    m = arr.size
    if method == "bonferroni":
        return np.full(m, alpha / m)
    order = np.argsort(arr, kind="stable")
    out = np.empty(m, dtype=np.float64)
    out[order] = alpha / (m - np.arange(m))
    return out


def holm_rejections(p: npt.ArrayLike, alpha: float) -> npt.NDArray[np.bool_]:
    """(m,) Holm's step-down rejections: in increasing order of p, each p-value is rejected while
    it and every smaller one are at most its :func:`thresholds` (α/(m - rank)); the first that is
    not stops the procedure. Input order; an empty sequence gives an empty result."""
    if np.asarray(p).size == 0:
        return np.zeros(0, dtype=bool)
    arr = _check_p(p)
    order = np.argsort(arr, kind="stable")
    ok = np.logical_and.accumulate(arr[order] <= thresholds(arr, alpha, "holm")[order])
    out = np.zeros(arr.size, dtype=bool)
    out[order] = ok
    return out


@dataclass(frozen=True)
class Decisions:
    """Corrected decisions for named hypotheses.

    Attributes
    ----------
    items
        Hypothesis names, in input order.
    p_values, p_adjusted
        (m,) raw and adjusted p-values.
    alpha_threshold
        (m,) α each raw p-value was compared with.
    significant
        (m,) bool, adjusted p < α.
    alpha
        Family-wise α.
    alpha_per_test
        α / m (Bonferroni's per-test level; Holm's strictest step).
    correction
        ``"bonferroni"`` or ``"holm"``.
    """

    items: tuple[str, ...]
    p_values: npt.NDArray[np.float64]
    p_adjusted: npt.NDArray[np.float64]
    alpha_threshold: npt.NDArray[np.float64]
    significant: npt.NDArray[np.bool_]
    alpha: float
    alpha_per_test: float
    correction: str

    @property
    def n_comparisons(self) -> int:
        """Number of hypotheses m."""
        return len(self.items)

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form: ``items`` (each ``item``, ``p_value``, ``p_adjusted``,
        ``alpha_threshold``, ``significant``), ``alpha``, ``alpha_per_test``, ``correction``,
        ``n_comparisons``."""
        return {
            "items": [
                {
                    "item": name,
                    "p_value": float(self.p_values[i]),
                    "p_adjusted": float(self.p_adjusted[i]),
                    "alpha_threshold": float(self.alpha_threshold[i]),
                    "significant": bool(self.significant[i]),
                }
                for i, name in enumerate(self.items)
            ],
            "alpha": self.alpha,
            "alpha_per_test": self.alpha_per_test,
            "correction": self.correction,
            "n_comparisons": self.n_comparisons,
        }


def decisions_from_p_values(
    p: dict[str, float], alpha: float = 0.05, correction: Correction = "bonferroni"
) -> Decisions:
    """Corrected decisions from named raw p-values alone.

    Parameters
    ----------
    p
        Hypothesis name -> raw p-value, e.g. Table 3 of Zabala et al. (2022): its six items.
    alpha
        Family-wise significance level.
    correction
        ``"bonferroni"`` (default) or ``"holm"``.

    Examples
    --------
    >>> d = decisions_from_p_values({"naturalness": 0.013, "fluency": 0.0007,
    ...     "appropriateness": 0.12, "variability": 7.71e-5, "synchronization": 0.41,
    ...     "liking": 0.042})
    >>> [n for n, s in zip(d.items, d.significant) if s]
    ['fluency', 'variability']
    """
    if not p:
        raise StatsError("no p-values given", field="p")
    alpha = _check_alpha(alpha)
    names = tuple(p)
    raw = _check_p([p[n] for n in names])
    adjusted = adjust_p_values(raw, correction)
    return Decisions(
        items=names,
        p_values=raw,
        p_adjusted=adjusted,
        alpha_threshold=thresholds(raw, alpha, correction),
        significant=adjusted < alpha,
        alpha=alpha,
        alpha_per_test=alpha / len(names),
        correction=correction,
    )
