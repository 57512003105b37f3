"""Wilcoxon signed-rank test for paired samples, matching R's ``wilcox.test(x, y, paired = TRUE)``.

R's choice of method (``wilcox.test.default``): with ``n`` non-zero differences, the exact null
distribution is used when ``n < 50`` and there are neither ties nor zeros; otherwise the normal
approximation with a tie-corrected variance and (by default) a continuity correction of 0.5. The
statistic ``V`` is the sum of the ranks of the positive differences. Zeros are dropped before
ranking (``zero_method="wilcox"``, R's only behaviour); Pratt's method (rank with the zeros, then
drop their ranks) and the zero-split method (half of each zero's rank to each sign) are offered as
in :func:`scipy.stats.wilcoxon`; both use the normal approximation when zeros are present.

The p-value comes from :func:`scipy.stats.wilcoxon` with the method R would choose (scipy's own
``"auto"`` differs at n = 50); ``V``, ``z`` and the effect sizes are computed here as R reports
them. :func:`signed_rank_cdf` (R's ``psignrank``) is an independent enumeration kept for checks.

References
----------
Zabala et al. (2022), "Modeling and evaluating beat gestures for social robots", section 4.2:
Wilcoxon signed-rank tests on Likert ratings of two systems, Table 3.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass
from functools import lru_cache
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
from scipy.stats import rankdata
from scipy.stats import wilcoxon as scipy_wilcoxon

from gesturedata.errors import StatsError

__all__ = ["WilcoxonResult", "ZeroMethod", "paired_wilcoxon", "signed_rank_cdf"]

ZeroMethod = Literal["wilcox", "pratt", "zsplit"]
MethodChoice = Literal["auto", "exact", "approx"]

EXACT_MAX_N = 50
"""R uses the exact distribution for fewer than this many non-zero differences (no ties/zeros)."""

METHOD_EXACT = "exact"
METHOD_NORMAL_CC = "normal approximation with continuity correction"
METHOD_NORMAL = "normal approximation"
METHOD_NONE = "none (all differences are zero)"


@dataclass(frozen=True)
class WilcoxonResult:
    """Result of :func:`paired_wilcoxon`.

    Attributes
    ----------
    statistic
        ``V``: sum of the ranks of the positive differences ``a - b`` (R's ``V``); for
        ``zsplit`` half of the zeros' ranks are added.
    p_value
        Two-sided p-value (1.0 when every difference is zero).
    method
        ``"exact"``, ``"normal approximation with continuity correction"``, ``"normal
        approximation"`` or ``"none (all differences are zero)"``.
    n
        Number of differences the test used (non-zero ones for ``wilcox``; all for ``pratt`` and
        ``zsplit``).
    n_zeros
        Number of zero differences in the input.
    ties
        True when absolute non-zero differences are tied (ranks averaged).
    z
        Standardised statistic of the normal approximation (with continuity correction when the
        approximation uses it), also given for the exact method; NaN when all differences are 0.
    effect_size_r
        ``r = z / sqrt(n)`` (NaN when all differences are zero).
    rank_biserial
        Matched-pairs rank-biserial correlation ``(R+ - R-) / (R+ + R-)`` in [-1, 1] (0 when all
        differences are zero).
    zero_method
        The zero handling used.
    note
        Why a result is degenerate (e.g. all differences zero), else ``""``.
    """

    statistic: float
    p_value: float
    method: str
    n: int
    n_zeros: int
    ties: bool
    z: float
    effect_size_r: float
    rank_biserial: float
    zero_method: str
    note: str = ""

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form of the result."""
        return asdict(self)


@lru_cache(maxsize=64)
def _signed_rank_counts(n: int) -> tuple[float, ...]:
    """Number of subsets of {1..n} with each sum 0..n(n+1)/2 (exact in float64 for n < 50)."""
    counts = np.zeros(n * (n + 1) // 2 + 1, dtype=np.float64)
    counts[0] = 1.0
    top = 0
    for k in range(1, n + 1):
        # each rank k is either in the positive set (shift by k) or not
        counts[k : top + k + 1] += counts[: top + 1].copy()
        top += k
    return tuple(counts.tolist())


def signed_rank_cdf(v: float, n: int) -> float:
    """P(V <= v) under H0 for the signed-rank statistic of ``n`` untied non-zero differences.

    Equals R's ``psignrank(v, n)``. The distribution is enumerated exactly (2**n outcomes counted
    by dynamic programming).
    """
    counts = np.asarray(_signed_rank_counts(n))
    k = math.floor(v)
    if k < 0:
        return 0.0
    return float(counts[: k + 1].sum() / 2.0**n)


def _check_pairs(
    a: npt.ArrayLike, b: npt.ArrayLike | None
) -> npt.NDArray[np.float64] | npt.NDArray[np.int64]:
    arr_a = np.asarray(a)
    if b is None:
        d = arr_a
    else:
        arr_b = np.asarray(b)
        if arr_a.shape != arr_b.shape:
            raise StatsError(
                f"paired samples must have the same length; got {arr_a.shape} and {arr_b.shape}",
                field="b",
                value=arr_b.shape,
            )
        both_int = np.issubdtype(arr_a.dtype, np.integer) and np.issubdtype(arr_b.dtype, np.integer)
        d = arr_a.astype(np.int64) - arr_b.astype(np.int64) if both_int else arr_a - arr_b
    if d.ndim != 1:
        raise StatsError(f"paired samples must be 1-D, got shape {d.shape}", field="a")
    if not (np.issubdtype(d.dtype, np.integer) or np.issubdtype(d.dtype, np.floating)):
        raise StatsError(f"paired samples must be numeric, got dtype {d.dtype}", field="a")
    if np.issubdtype(d.dtype, np.floating) and not np.all(np.isfinite(d)):
        bad = np.flatnonzero(~np.isfinite(d))
        raise StatsError(
            f"paired differences are not finite at positions {bad[:10].tolist()}; drop "
            "incomplete pairs before testing",
            field="a",
            value=bad.tolist(),
        )
    if d.size == 0:
        raise StatsError("no pairs to test (empty samples)", field="a")
    if np.issubdtype(d.dtype, np.integer):
        return d.astype(np.int64)
    return d.astype(np.float64)


def paired_wilcoxon(
    a: npt.ArrayLike,
    b: npt.ArrayLike | None = None,
    *,
    zero_method: ZeroMethod = "wilcox",
    correction: bool = True,
    method: MethodChoice = "auto",
) -> WilcoxonResult:
    """Two-sided Wilcoxon signed-rank test of paired samples ``a`` and ``b``.

    Parameters
    ----------
    a, b
        (n,) paired observations (e.g. one participant's Likert rating of system A and of system
        B). With ``b`` omitted, ``a`` holds the differences. Pass integer ratings as integers: the
        differences are then exact, so round-off cannot break ties.
    zero_method
        ``"wilcox"`` (drop zeros, R's behaviour, default), ``"pratt"`` or ``"zsplit"``.
    correction
        Apply the continuity correction (0.5 towards the mean) in the normal approximation
        (R's ``correct = TRUE``, default).
    method
        ``"auto"`` (R's rule: exact for n < 50 without ties or zeros), ``"exact"`` (refused with
        ties or zeros, where the enumerated distribution does not hold) or ``"approx"``.

    Returns
    -------
    WilcoxonResult
        Statistic ``V``, two-sided p-value, method used, counts and effect sizes. When every
        difference is zero the result is ``p = 1`` with the reason in ``note``.

    Examples
    --------
    R's ``wilcox.test(x, y, paired = TRUE)`` on its help-page data gives ``V = 40, p-value =
    0.03906``; so does ``paired_wilcoxon(x, y)``.
    """
    if zero_method not in ("wilcox", "pratt", "zsplit"):
        raise StatsError(
            f"zero_method must be 'wilcox', 'pratt' or 'zsplit', got {zero_method!r}",
            field="zero_method",
            value=zero_method,
        )
    if method not in ("auto", "exact", "approx"):
        raise StatsError(
            f"method must be 'auto', 'exact' or 'approx', got {method!r}",
            field="method",
            value=method,
        )
    d = _check_pairs(a, b)
    zeros = d == 0
    n_zeros = int(zeros.sum())
    if n_zeros == d.size:
        return WilcoxonResult(
            statistic=0.0,
            p_value=1.0,
            method=METHOD_NONE,
            n=0 if zero_method == "wilcox" else int(d.size),
            n_zeros=n_zeros,
            ties=False,
            z=float("nan"),
            effect_size_r=float("nan"),
            rank_biserial=0.0,
            zero_method=zero_method,
            note=f"all {d.size} paired differences are zero: no evidence of a difference, p = 1",
        )
    used = d[~zeros] if zero_method == "wilcox" else d
    n = int(used.size)
    absd = np.abs(used)
    ranks = rankdata(absd, method="average")
    _, tie_counts = np.unique(absd, return_counts=True)
    nonzero_groups = tie_counts if zero_method == "wilcox" else _nonzero_groups(absd)
    ties = bool(np.any(nonzero_groups > 1))
    r_plus = float(ranks[used > 0].sum())
    r_minus = float(ranks[used < 0].sum())
    r_zero = float(ranks[used == 0].sum())

    mean = n * (n + 1) / 4.0
    var = n * (n + 1) * (2 * n + 1) / 24.0
    groups = tie_counts.astype(np.float64)
    if zero_method == "pratt" and n_zeros:
        mean -= n_zeros * (n_zeros + 1) / 4.0
        var -= n_zeros * (n_zeros + 1) * (2 * n_zeros + 1) / 24.0
        groups = nonzero_groups.astype(np.float64)
    var -= float(np.sum(groups**3 - groups)) / 48.0
    statistic = r_plus + (r_zero / 2.0 if zero_method == "zsplit" else 0.0)

    diff = statistic - mean
    cc = 0.5 * math.copysign(1.0, diff) if (correction and diff != 0) else 0.0
    sigma = math.sqrt(var)
    z = (diff - cc) / sigma

    can_exact = n < EXACT_MAX_N and not ties and n_zeros == 0
    if method == "exact" and (ties or n_zeros):
        raise StatsError(
            "the exact signed-rank distribution needs untied, non-zero differences; these have "
            f"{'ties' if ties else ''}{' and ' if ties and n_zeros else ''}"
            f"{f'{n_zeros} zeros' if n_zeros else ''}; use method='approx' or 'auto'",
            field="method",
            value=method,
        )
    use_exact = method == "exact" or (method == "auto" and can_exact)
    # the p-value is scipy's, with the method chosen by R's rule above (scipy's own "auto" picks
    # the exact distribution up to n = 50 inclusive, R below 50); V, z and the effect sizes are
    # R's and computed here (scipy's two-sided statistic is min(R+, R-), not V)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # scipy's "sample size too small" note
        res = scipy_wilcoxon(
            d.astype(np.float64),
            zero_method=zero_method,
            correction=correction,
            alternative="two-sided",
            method="exact" if use_exact else "asymptotic",
        )
    p_value = float(res.pvalue)
    used_method = METHOD_NORMAL_CC if correction else METHOD_NORMAL
    if use_exact:
        used_method = METHOD_EXACT
    total = r_plus + r_minus
    return WilcoxonResult(
        statistic=statistic,
        p_value=min(1.0, p_value),
        method=used_method,
        n=n,
        n_zeros=n_zeros,
        ties=ties,
        z=float(z),
        effect_size_r=float(z / math.sqrt(n)),
        rank_biserial=(r_plus - r_minus) / total if total > 0 else 0.0,
        zero_method=zero_method,
    )


def _nonzero_groups(absd: npt.NDArray[Any]) -> npt.NDArray[np.int64]:
    """Tie-group sizes among the non-zero absolute differences."""
    _, counts = np.unique(absd[absd != 0], return_counts=True)
    return counts.astype(np.int64)
