"""Paired Wilcoxon signed-rank test against R's wilcox.test, scipy and a brute-force enumeration.

R is not installed where these tests run. The R values below come from two sources, each said at
the case: R's own help page (?wilcox.test, data of Hollander & Wolfe), and hand evaluations of the
formulas of R's ``wilcox.test.default`` (stats package), written out step by step.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import scipy.stats

from gesturedata.errors import StatsError
from gesturedata.metrics import paired_wilcoxon
from gesturedata.metrics.stats import signed_rank_cdf

# ?wilcox.test, "Hollander & Wolfe (1973), 29f. Hamilton depression scale factor measurements"
X_HW = [1.83, 0.50, 1.62, 2.48, 1.68, 1.88, 1.55, 3.06, 1.30]
Y_HW = [0.878, 0.647, 0.598, 2.05, 1.06, 1.29, 1.06, 3.14, 1.29]


def test_r_help_page_example_exact() -> None:
    # R> wilcox.test(x, y, paired = TRUE)
    #   Wilcoxon signed rank exact test
    #   V = 40, p-value = 0.03906
    # (the help page runs alternative = "greater": V = 40, p-value = 0.01953; two-sided doubles it)
    res = paired_wilcoxon(X_HW, Y_HW)
    assert res.statistic == 40
    assert res.method == "exact"
    assert res.n == 9 and res.n_zeros == 0 and not res.ties
    assert res.p_value == pytest.approx(0.0390625, abs=1e-12)  # = 20 / 512
    assert res.p_value == pytest.approx(0.03906, abs=5e-6)


def test_r_ties_and_zero_normal_approximation() -> None:
    # R> wilcox.test(c(1, 1, 2, 2, 2, -3, 4, 0), mu = 0)   # same as paired with these differences
    # R drops the zero (n = 7) and, with ties, uses the normal approximation:
    #   ranks of |d| = 1.5 1.5 4 4 4 6 7; V = 1.5 + 1.5 + 4 + 4 + 4 + 7 = 22
    #   mean = 7 * 8 / 4 = 14; var = 7 * 8 * 15 / 24 - ((2^3 - 2) + (3^3 - 3)) / 48 = 34.375
    #   z = (22 - 14 - 0.5) / sqrt(34.375) = 1.279204; p = 2 * pnorm(-1.279204) = 0.2008
    #   V = 22, p-value = 0.2008   (with warnings: cannot compute exact p-value with ties/zeroes)
    d = np.array([1, 1, 2, 2, 2, -3, 4, 0])
    res = paired_wilcoxon(d)
    assert res.statistic == 22
    assert res.n == 7 and res.n_zeros == 1 and res.ties
    assert res.method == "normal approximation with continuity correction"
    assert res.z == pytest.approx(1.2792042981336624, rel=1e-12)
    assert res.p_value == pytest.approx(0.20082512269514552, rel=1e-12)


def test_r_zero_without_ties_uses_normal_approximation() -> None:
    # R> wilcox.test(c(3, 1, -2, 0, 5), mu = 0)
    #   zero dropped: d = 3 1 -2 5, n = 4, ranks 3 1 2 4, V = 8, no ties
    #   mean = 5, var = 4 * 5 * 9 / 24 = 7.5, z = (8 - 5 - 0.5) / sqrt(7.5) = 0.912871
    #   V = 8, p-value = 0.3613
    res = paired_wilcoxon([3, 1, -2, 0, 5])
    assert res.statistic == 8
    assert res.method.startswith("normal approximation")
    assert res.p_value == pytest.approx(2 * scipy.stats.norm.sf(2.5 / math.sqrt(7.5)), rel=1e-12)
    assert res.p_value == pytest.approx(0.3613, abs=5e-5)


def test_r_small_exact_all_positive() -> None:
    # R> wilcox.test(c(1, 2, 3, 4, 5), mu = 0)
    #   V = 15, p-value = 0.0625   (2 * 1 / 2^5)
    res = paired_wilcoxon([2, 3, 4, 5, 6], [1, 1, 1, 1, 1])
    assert res.statistic == 15 and res.method == "exact"
    assert res.p_value == pytest.approx(0.0625, abs=1e-15)
    assert res.rank_biserial == 1.0


@pytest.mark.parametrize("n", range(1, 13))
def test_exact_distribution_matches_enumeration(n: int) -> None:
    sums = [sum(c) for r in range(n + 1) for c in itertools.combinations(range(1, n + 1), r)]
    counts = np.bincount(sums, minlength=n * (n + 1) // 2 + 1)
    cdf = np.cumsum(counts) / 2**n
    for v in range(n * (n + 1) // 2 + 1):
        assert signed_rank_cdf(v, n) == pytest.approx(cdf[v], abs=1e-15)


@pytest.mark.parametrize("seed", range(6))
def test_exact_matches_scipy_without_ties(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(5, 49))
    a = rng.normal(size=n)
    b = a + rng.normal(0.3, 1.0, size=n)
    res = paired_wilcoxon(a, b)
    ref = scipy.stats.wilcoxon(a, b, method="exact")
    assert res.method == "exact"
    assert min(res.statistic, n * (n + 1) / 2 - res.statistic) == ref.statistic
    assert res.p_value == pytest.approx(ref.pvalue, rel=1e-10)


@pytest.mark.parametrize("zero_method", ["wilcox", "pratt", "zsplit"])
@pytest.mark.parametrize("seed", range(4))
def test_approx_matches_scipy_with_ties_and_zeros(zero_method: str, seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    a = rng.integers(1, 6, size=40)
    b = np.clip(a + rng.integers(-2, 3, size=40), 1, 5)
    res = paired_wilcoxon(a, b, zero_method=zero_method)  # type: ignore[arg-type]
    ref = scipy.stats.wilcoxon(a, b, zero_method=zero_method, correction=True, method="asymptotic")
    assert res.ties and res.n_zeros > 0
    assert res.p_value == pytest.approx(ref.pvalue, rel=1e-10)
    assert abs(res.z) == pytest.approx(abs(ref.zstatistic), rel=1e-10)


def test_large_n_uses_normal_approximation_like_r() -> None:
    rng = np.random.default_rng(7)
    a = rng.normal(size=80)
    b = a + rng.normal(0.2, 1.0, size=80)
    res = paired_wilcoxon(a, b)
    ref = scipy.stats.wilcoxon(a, b, correction=True, method="asymptotic")
    assert res.method == "normal approximation with continuity correction" and not res.ties
    assert res.p_value == pytest.approx(ref.pvalue, rel=1e-10)
    no_cc = paired_wilcoxon(a, b, correction=False)
    assert no_cc.method == "normal approximation"
    ref2 = scipy.stats.wilcoxon(a, b, correction=False, method="asymptotic")
    assert no_cc.p_value == pytest.approx(ref2.pvalue, rel=1e-10)


def test_effect_sizes() -> None:
    res = paired_wilcoxon(X_HW, Y_HW)
    # r = Z / sqrt(n) with the continuity-corrected Z; rank-biserial (R+ - R-) / (R+ + R-)
    assert res.effect_size_r == pytest.approx(res.z / 3.0)
    assert res.rank_biserial == pytest.approx((40 - 5) / 45)
    flipped = paired_wilcoxon(Y_HW, X_HW)
    assert flipped.rank_biserial == pytest.approx(-res.rank_biserial)
    assert flipped.p_value == pytest.approx(res.p_value)


def test_all_differences_zero_is_p_one_with_reason() -> None:
    res = paired_wilcoxon([3, 4, 5], [3, 4, 5])
    assert res.p_value == 1.0
    assert "all 3 paired differences are zero" in res.note
    assert res.method.startswith("none")


def test_integer_ratings_keep_ties_exact() -> None:
    # as floats, 0.3 - 0.1 and 0.2 - 0.0 differ in the last bit and would not tie
    a = np.array([3, 2, 5, 4, 1])
    b = np.array([1, 0, 3, 1, 2])
    res = paired_wilcoxon(a, b)
    assert res.ties  # three differences of 2
    assert res.method.startswith("normal approximation")


@pytest.mark.parametrize(
    ("a", "b", "kwargs", "message"),
    [
        ([1, 2, 3], [1, 2], {}, "same length"),
        ([1.0, float("nan")], [1.0, 2.0], {}, "not finite"),
        ([], [], {}, "no pairs"),
        ([1, 2, 2, 3], [0, 0, 0, 0], {"method": "exact"}, "ties"),
        ([1, 2], [0, 0], {"zero_method": "drop"}, "zero_method"),
        ([1, 2], [0, 0], {"method": "permutation"}, "method"),
    ],
)
def test_bad_input(a: list[float], b: list[float], kwargs: dict[str, str], message: str) -> None:
    with pytest.raises(StatsError, match=message):
        paired_wilcoxon(a, b, **kwargs)  # type: ignore[arg-type]
