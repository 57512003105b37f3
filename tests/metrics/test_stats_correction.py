"""Bonferroni and Holm corrections (R's p.adjust) and seed 000 Table 3's decisions."""

from __future__ import annotations

import numpy as np
import pytest

from gesturedata.errors import StatsError
from gesturedata.metrics import adjust_p_values
from gesturedata.metrics.stats import decisions_from_p_values

# seed 000, Table 3 (Wilcoxon p-values, OpenPose GAN vs OpenNI GAN)
TABLE3 = {
    "naturalness": 0.013,
    "fluency": 0.0007,
    "appropriateness": 0.12,
    "variability": 7.71e-5,
    "synchronization": 0.41,
    "liking": 0.042,
}


def test_bonferroni_known_values() -> None:
    # R> p.adjust(c(0.01, 0.02, 0.03, 0.04, 0.05), "bonferroni")
    # [1] 0.05 0.10 0.15 0.20 0.25
    out = adjust_p_values([0.01, 0.02, 0.03, 0.04, 0.05], "bonferroni")
    np.testing.assert_allclose(out, [0.05, 0.10, 0.15, 0.20, 0.25])
    # R> p.adjust(c(0.5, 0.3), "bonferroni")  ->  1.0 0.6
    np.testing.assert_allclose(adjust_p_values([0.5, 0.3]), [1.0, 0.6])


def test_holm_known_values() -> None:
    # R> p.adjust(c(0.01, 0.02, 0.03, 0.04, 0.05), "holm")
    # [1] 0.05 0.08 0.09 0.09 0.09
    out = adjust_p_values([0.01, 0.02, 0.03, 0.04, 0.05], "holm")
    np.testing.assert_allclose(out, [0.05, 0.08, 0.09, 0.09, 0.09])
    # R> p.adjust(c(0.04, 0.001, 0.03, 0.5), "holm")
    # [1] 0.090 0.004 0.090 0.500   (sorted: 4 * 0.001, 3 * 0.03, max(2 * 0.04, 0.09), 0.5)
    out = adjust_p_values([0.04, 0.001, 0.03, 0.5], "holm")
    np.testing.assert_allclose(out, [0.09, 0.004, 0.09, 0.5])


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
