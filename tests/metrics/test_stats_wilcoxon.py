"""Paired Wilcoxon signed-rank test against R's wilcox.test, scipy and a brute-force enumeration.

Every R value below is real output of R 4.2.2 (Debian bookworm ``r-base-core``), pasted with the
command that printed it: the line ``print(wilcox.test(...))`` shows, then the p-value to 15
significant digits (``sprintf("%.15g", t$p.value)``). R is not a dependency: it was installed once
to take these values, the tests only compare with them.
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
    # R 4.2.2> wilcox.test(x, y, paired = TRUE)
    #   Wilcoxon signed rank exact test
    #   V = 40, p-value = 0.03906                    (%.15g: 0.0390625)
    # R 4.2.2> wilcox.test(x, y, paired = TRUE, alternative = "greater")   # the help page's call
    #   V = 40, p-value = 0.01953                    (%.15g: 0.01953125; two-sided doubles it)
    res = paired_wilcoxon(X_HW, Y_HW)
    assert res.statistic == 40
    assert res.method == "exact"
    assert res.n == 9 and res.n_zeros == 0 and not res.ties
    assert res.p_value == pytest.approx(0.0390625, abs=1e-12)  # = 20 / 512
    assert res.p_value == pytest.approx(0.03906, abs=5e-6)


def test_r_ties_and_zero_normal_approximation() -> None:
    # R 4.2.2> wilcox.test(c(1, 1, 2, 2, 2, -3, 4, 0), mu = 0)   # = paired with these differences
    #   Wilcoxon signed rank test with continuity correction
    #   V = 22, p-value = 0.2008                     (%.15g: 0.200825122695145)
    #   Warnings: cannot compute exact p-value with ties / with zeroes
    # R drops the zero (n = 7): ranks of |d| = 1.5 1.5 4 4 4 6 7, V = 22, mean 14,
    # var = 7 * 8 * 15 / 24 - ((2^3 - 2) + (3^3 - 3)) / 48 = 34.375, z = 7.5 / sqrt(34.375)
    d = np.array([1, 1, 2, 2, 2, -3, 4, 0])
    res = paired_wilcoxon(d)
    assert res.statistic == 22
    assert res.n == 7 and res.n_zeros == 1 and res.ties
    assert res.method == "normal approximation with continuity correction"
    assert res.z == pytest.approx(1.2792042981336624, rel=1e-12)
    assert res.p_value == pytest.approx(0.20082512269514552, rel=1e-12)
    assert res.p_value == pytest.approx(0.200825122695145, rel=1e-6)  # R's printed value


def test_r_zero_without_ties_uses_normal_approximation() -> None:
    # R 4.2.2> wilcox.test(c(3, 1, -2, 0, 5), mu = 0)
    #   Wilcoxon signed rank test with continuity correction
    #   V = 8, p-value = 0.3613                      (%.15g: 0.361310428526179)
    #   Warning: cannot compute exact p-value with zeroes
    # zero dropped: d = 3 1 -2 5, n = 4, no ties, mean 5, var 7.5, z = (8 - 5 - 0.5) / sqrt(7.5)
    res = paired_wilcoxon([3, 1, -2, 0, 5])
    assert res.statistic == 8
    assert res.method.startswith("normal approximation")
    assert res.p_value == pytest.approx(2 * scipy.stats.norm.sf(2.5 / math.sqrt(7.5)), rel=1e-12)
    assert res.p_value == pytest.approx(0.361310428526179, rel=1e-6)


def test_r_small_exact_all_positive() -> None:
    # R 4.2.2> wilcox.test(c(1, 2, 3, 4, 5), mu = 0)
    #   Wilcoxon signed rank exact test
    #   V = 15, p-value = 0.0625                     (%.15g: 0.0625 = 2 * 1 / 2^5)
    res = paired_wilcoxon([2, 3, 4, 5, 6], [1, 1, 1, 1, 1])
    assert res.statistic == 15 and res.method == "exact"
    assert res.p_value == pytest.approx(0.0625, abs=1e-15)
    assert res.rank_biserial == 1.0


# Likert ratings (1-5) of two systems by the same participants
LIKERT_X = [4, 5, 3, 4, 2, 5, 4, 3, 5, 4, 3, 4, 5, 2]
LIKERT_Y = [3, 4, 1, 2, 1, 4, 5, 2, 3, 3, 1, 2, 4, 3]
LIKERT_X0 = [5, 4, 4, 3, 5, 2, 4, 3, 4, 5, 3, 4]
LIKERT_Y0 = [5, 3, 4, 1, 2, 2, 3, 3, 4, 1, 2, 4]
STEP_50 = [
    -k if k % 3 == 0 else k for k in range(1, 51)
]  # R: k <- 1:50; ifelse(k %% 3 == 0, -k, k)
STEP_60 = [-k / 10 if k % 4 == 0 else k / 10 for k in range(1, 61)]  # ifelse(k %% 4 == 0, ...)

EXACT = "exact"
NORMAL_CC = "normal approximation with continuity correction"
NORMAL = "normal approximation"


@pytest.mark.parametrize(
    ("a", "b", "correction", "v", "p", "method"),
    [
        # R 4.2.2> wilcox.test(c(-1.2, 0.4, -2.7, -0.9, 1.6, -3.1, -0.25, -1.85, 0.7, -2.2,
        #                        -0.05, -1.45), mu = 0)
        #   Wilcoxon signed rank exact test
        #   V = 15, p-value = 0.06396                  (%.15g: 0.06396484375)
        pytest.param(
            [-1.2, 0.4, -2.7, -0.9, 1.6, -3.1, -0.25, -1.85, 0.7, -2.2, -0.05, -1.45],
            None,
            True,
            15,
            0.06396484375,
            EXACT,
            id="exact-n12-V-below-mean",
        ),
        # R 4.2.2> wilcox.test(x, y, paired = TRUE)            # x, y = LIKERT_X, LIKERT_Y
        #   Wilcoxon signed rank test with continuity correction
        #   V = 95, p-value = 0.006285                 (%.15g: 0.00628518164338448)
        #   Warning: cannot compute exact p-value with ties
        pytest.param(LIKERT_X, LIKERT_Y, True, 95, 0.00628518164338448, NORMAL_CC, id="ties"),
        # R 4.2.2> wilcox.test(x, y, paired = TRUE, correct = FALSE)
        #   Wilcoxon signed rank test
        #   V = 95, p-value = 0.005691                 (%.15g: 0.00569140352421993)
        pytest.param(LIKERT_X, LIKERT_Y, False, 95, 0.00569140352421993, NORMAL, id="ties-no-cc"),
        # R 4.2.2> wilcox.test(x2, y2, paired = TRUE)          # x2, y2 = LIKERT_X0, LIKERT_Y0
        #   Wilcoxon signed rank test with continuity correction
        #   V = 21, p-value = 0.03401                  (%.15g: 0.034006402864387)
        #   Warnings: cannot compute exact p-value with ties / with zeroes
        pytest.param(LIKERT_X0, LIKERT_Y0, True, 21, 0.034006402864387, NORMAL_CC, id="zeros"),
        # R 4.2.2> wilcox.test(d[1:49], mu = 0)                # d = STEP_50
        #   Wilcoxon signed rank exact test
        #   V = 817, p-value = 0.0417                  (%.15g: 0.0417038542324235)
        pytest.param(STEP_50[:49], None, True, 817, 0.0417038542324235, EXACT, id="exact-n49"),
        # R 4.2.2> wilcox.test(d, mu = 0)
        #   Wilcoxon signed rank test with continuity correction
        #   V = 867, p-value = 0.02706                 (%.15g: 0.0270634921760479)
        pytest.param(STEP_50, None, True, 867, 0.0270634921760479, NORMAL_CC, id="normal-n50"),
        # R 4.2.2> wilcox.test(d, mu = 0, correct = FALSE)
        #   Wilcoxon signed rank test
        #   V = 867, p-value = 0.02673                 (%.15g: 0.0267307385473927)
        pytest.param(STEP_50, None, False, 867, 0.0267307385473927, NORMAL, id="normal-n50-no-cc"),
        # R 4.2.2> k <- 1:60; wilcox.test(ifelse(k %% 4 == 0, -k / 10, k / 10), mu = 0)
        #   Wilcoxon signed rank test with continuity correction
        #   V = 1350, p-value = 0.001381               (%.15g: 0.0013808872498144)
        pytest.param(STEP_60, None, True, 1350, 0.0013808872498144, NORMAL_CC, id="normal-n60"),
        # R 4.2.2> wilcox.test(c(1, 2, -3), mu = 0)
        #   Wilcoxon signed rank exact test
        #   V = 3, p-value = 1                         (V at the mean: min(2 * P(V <= 3), 1))
        pytest.param([1, 2, -3], None, True, 3, 1.0, EXACT, id="exact-V-at-mean"),
    ],
)
def test_matches_r_output(
    a: list[float], b: list[float] | None, correction: bool, v: float, p: float, method: str
) -> None:
    res = paired_wilcoxon(a, b, correction=correction)
    assert res.statistic == v
    assert res.method == method
    assert res.p_value == pytest.approx(p, rel=1e-6)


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


def test_r_rule_at_fifty_differences_not_scipys_auto() -> None:
    """R uses the exact distribution below n = 50 only; scipy's "auto" is exact up to 50. At 49
    and 50 untied differences the method follows R, and the p-values equal an independent
    enumeration (``signed_rank_cdf``) and the normal approximation written out here."""
    import math

    for n in (49, 50):
        d = np.arange(1, n + 1) * np.where(np.arange(n) % 3 == 0, -1, 1)
        res = paired_wilcoxon(d)
        v = float(d[d > 0].sum())
        assert res.statistic == v
        if n == 49:
            assert res.method == "exact"
            mean = n * (n + 1) / 4
            tail = 1 - signed_rank_cdf(v - 1, n) if v > mean else signed_rank_cdf(v, n)
            assert res.p_value == pytest.approx(min(1.0, 2 * tail), rel=1e-12)
        else:
            assert res.method == "normal approximation with continuity correction"
            mean, var = n * (n + 1) / 4, n * (n + 1) * (2 * n + 1) / 24
            z = (v - mean - math.copysign(0.5, v - mean)) / math.sqrt(var)
            assert res.p_value == pytest.approx(math.erfc(abs(z) / math.sqrt(2)), rel=1e-12)
