"""Bonferroni and Holm corrections (R's p.adjust) and Zabala et al. (2022) Table 3's decisions.

The R values are real output of R 4.2.2 (``print(p.adjust(...), digits = 15)``), pasted with the
command that printed them. R is not a dependency; it was installed once to take them.
"""

from __future__ import annotations

import numpy as np
import pytest

from gesturedata.errors import StatsError
from gesturedata.metrics import adjust_p_values
from gesturedata.metrics.stats import decisions_from_p_values

# Zabala et al. (2022), Table 3 (Wilcoxon p-values, OpenPose GAN vs OpenNI GAN)
TABLE3 = {
    "naturalness": 0.013,
    "fluency": 0.0007,
    "appropriateness": 0.12,
    "variability": 7.71e-5,
    "synchronization": 0.41,
    "liking": 0.042,
}


def test_bonferroni_known_values() -> None:
    # R 4.2.2> p.adjust(c(0.01, 0.02, 0.03, 0.04, 0.05), "bonferroni")
    # [1] 0.05 0.10 0.15 0.20 0.25
    out = adjust_p_values([0.01, 0.02, 0.03, 0.04, 0.05], "bonferroni")
    np.testing.assert_allclose(out, [0.05, 0.10, 0.15, 0.20, 0.25])
    # R 4.2.2> p.adjust(c(0.5, 0.3), "bonferroni")
    # [1] 1.0 0.6
    np.testing.assert_allclose(adjust_p_values([0.5, 0.3]), [1.0, 0.6])


def test_holm_known_values() -> None:
    # R 4.2.2> p.adjust(c(0.01, 0.02, 0.03, 0.04, 0.05), "holm")
    # [1] 0.05 0.08 0.09 0.09 0.09
    out = adjust_p_values([0.01, 0.02, 0.03, 0.04, 0.05], "holm")
    np.testing.assert_allclose(out, [0.05, 0.08, 0.09, 0.09, 0.09])
    # R 4.2.2> p.adjust(c(0.04, 0.001, 0.03, 0.5), "holm")
    # [1] 0.090 0.004 0.090 0.500   (sorted: 4 * 0.001, 3 * 0.03, max(2 * 0.04, 0.09), 0.5)
    out = adjust_p_values([0.04, 0.001, 0.03, 0.5], "holm")
    np.testing.assert_allclose(out, [0.09, 0.004, 0.09, 0.5])
    # tied p-values: R 4.2.2> p.adjust(c(0.02, 0.02, 0.5, 0.01), "holm")
    # [1] 0.06 0.06 0.50 0.04
    out = adjust_p_values([0.02, 0.02, 0.5, 0.01], "holm")
    np.testing.assert_allclose(out, [0.06, 0.06, 0.5, 0.04])


def test_table3_adjusted_values_match_r() -> None:
    p = list(TABLE3.values())
    # R 4.2.2> p <- c(0.013, 0.0007, 0.12, 7.71e-5, 0.41, 0.042)
    # R 4.2.2> print(p.adjust(p, "bonferroni"), digits = 15)
    # [1] 0.0780000 0.0042000 0.7200000 0.0004626 1.0000000 0.2520000
    np.testing.assert_allclose(
        adjust_p_values(p, "bonferroni"), [0.078, 0.0042, 0.72, 0.0004626, 1.0, 0.252], rtol=1e-6
    )
    # R 4.2.2> print(p.adjust(p, "holm"), digits = 15)
    # [1] 0.0520000 0.0035000 0.2400000 0.0004626 0.4100000 0.1260000
    np.testing.assert_allclose(
        adjust_p_values(p, "holm"), [0.052, 0.0035, 0.24, 0.0004626, 0.41, 0.126], rtol=1e-6
    )


def test_holm_never_below_raw_and_at_most_bonferroni() -> None:
    p = np.random.default_rng(3).uniform(size=20) ** 3
    holm = adjust_p_values(p, "holm")
    assert np.all(holm >= p) and np.all(holm <= adjust_p_values(p) + 1e-15)


def test_table3_bonferroni_decisions() -> None:
    d = decisions_from_p_values(TABLE3, alpha=0.05, correction="bonferroni")
    assert [n for n, s in zip(d.items, d.significant, strict=True) if s] == [
        "fluency",
        "variability",
    ]
    assert d.alpha_per_test == pytest.approx(0.05 / 6)
    assert round(d.alpha_per_test, 4) == 0.0083  # the seed's threshold (its 0.083 is a misprint)
    # naturalness p = 0.013 passes 0.05 but not 0.0083
    assert TABLE3["naturalness"] < 0.05 and not d.significant[d.items.index("naturalness")]
    doc = d.to_dict()
    assert doc["n_comparisons"] == 6 and doc["correction"] == "bonferroni"


def test_table3_holm_decisions() -> None:
    d = decisions_from_p_values(TABLE3, correction="holm")
    assert {n for n, s in zip(d.items, d.significant, strict=True) if s} == {
        "fluency",
        "variability",
    }
    # Holm's thresholds: smallest p against alpha/6, next against alpha/5, ...
    thr = dict(zip(d.items, d.alpha_threshold, strict=True))
    assert thr["variability"] == pytest.approx(0.05 / 6)
    assert thr["fluency"] == pytest.approx(0.05 / 5)
    assert thr["naturalness"] == pytest.approx(0.05 / 4)


@pytest.mark.parametrize(
    ("p", "method", "message"),
    [
        ([0.1, 1.2], "bonferroni", "in \\[0, 1\\]"),
        ([0.1, float("nan")], "holm", "in \\[0, 1\\]"),
        ([], "holm", "non-empty"),
        ([0.1], "hochberg", "correction"),
    ],
)
def test_bad_p_values(p: list[float], method: str, message: str) -> None:
    with pytest.raises(StatsError, match=message):
        adjust_p_values(p, method)  # type: ignore[arg-type]


def test_bad_alpha() -> None:
    with pytest.raises(StatsError, match="alpha"):
        decisions_from_p_values(TABLE3, alpha=1.5)


def test_holm_rejections_by_brute_force() -> None:
    """Against the definition: a hypothesis is rejected when it and every hypothesis of smaller
    p are at most alpha / (m - rank) (exact thresholds count as rejections; ties by position)."""
    from gesturedata.metrics.stats.correction import holm_rejections

    rng = np.random.default_rng(11)
    alpha = 0.05
    for m in (1, 2, 5, 9):
        for _ in range(40):
            p = rng.choice([alpha / k for k in range(1, m + 1)] + list(rng.uniform(0, 0.2, m)), m)
            order = sorted(range(m), key=lambda i: (p[i], i))
            want = [False] * m
            for rank, i in enumerate(order):
                if all(p[order[j]] <= alpha / (m - j) for j in range(rank + 1)):
                    want[i] = True
            assert holm_rejections(p, alpha).tolist() == want, p
    assert holm_rejections([], alpha).size == 0
