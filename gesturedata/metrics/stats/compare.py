"""Paired comparison of two systems over questionnaire items (Zabala et al. (2022), Table 3).

For each item: the participants who rated both systems, mean ± SD of each system's ratings over
those pairs (sample SD, ddof = 1), the Wilcoxon signed-rank test of the paired differences
``rating_a - rating_b`` (integers when the ratings are whole numbers) and an effect size; then a
multiple-comparison correction across items (Bonferroni by default, Holm as an option).

References
----------
Zabala et al. (2022), section 4.2 and Table 3.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any, TypedDict

import numpy as np
import polars as pl

from gesturedata.errors import GestureDataWarning, StatsError
from gesturedata.metrics.stats.correction import Correction, adjust_p_values, thresholds
from gesturedata.metrics.stats.questionnaire import QuestionnaireTable
from gesturedata.metrics.stats.wilcoxon import MethodChoice, ZeroMethod, paired_wilcoxon

__all__ = ["ItemRecord", "ItemResult", "StatsReport", "compare_systems", "format_table"]


class ItemRecord(TypedDict):
    """One item's row as JSON (:meth:`ItemResult.to_dict`; Table 3 of ``metrics.json``): the
    fields of :class:`ItemResult`, ``dropped`` as a list."""

    item: str
    n: int
    mean_a: float
    sd_a: float
    mean_b: float
    sd_b: float
    statistic: float
    p_value: float
    p_adjusted: float
    alpha_threshold: float
    significant: bool
    effect_size: float
    rank_biserial: float
    method: str
    n_zeros: int
    ties: bool
    dropped: list[str]
    note: str


@dataclass(frozen=True)
class ItemResult:
    """One item's row of the comparison.

    Attributes
    ----------
    item
        Item name.
    n
        Number of complete pairs (participants who rated both systems).
    mean_a, sd_a, mean_b, sd_b
        Mean and sample SD of each system's ratings over the pairs (NaN SD for one pair).
    statistic
        Wilcoxon ``V`` (sum of ranks of positive ``a - b``), as R reports it.
    p_value
        Two-sided raw p-value.
    p_adjusted
        p-value adjusted for the number of items.
    alpha_threshold
        The α the raw p-value is compared with (α/m, or Holm's step threshold).
    significant
        Whether the adjusted p-value is below α.
    effect_size
        ``r = Z / sqrt(n)`` (positive when system A is rated higher).
    rank_biserial
        Matched-pairs rank-biserial correlation.
    method
        Test method used (exact, or normal approximation with continuity correction).
    n_zeros
        Pairs with equal ratings.
    ties
        Whether non-zero differences were tied.
    dropped
        Participants dropped for rating only one system of this item.
    note
        Why a result is degenerate (all differences zero), else ``""``.
    """

    item: str
    n: int
    mean_a: float
    sd_a: float
    mean_b: float
    sd_b: float
    statistic: float
    p_value: float
    p_adjusted: float
    alpha_threshold: float
    significant: bool
    effect_size: float
    rank_biserial: float
    method: str
    n_zeros: int
    ties: bool
    dropped: tuple[str, ...]
    note: str

    def to_dict(self) -> ItemRecord:
        """Plain-JSON form (:class:`ItemRecord`)."""
        return {
            "item": self.item,
            "n": self.n,
            "mean_a": self.mean_a,
            "sd_a": self.sd_a,
            "mean_b": self.mean_b,
            "sd_b": self.sd_b,
            "statistic": self.statistic,
            "p_value": self.p_value,
            "p_adjusted": self.p_adjusted,
            "alpha_threshold": self.alpha_threshold,
            "significant": self.significant,
            "effect_size": self.effect_size,
            "rank_biserial": self.rank_biserial,
            "method": self.method,
            "n_zeros": self.n_zeros,
            "ties": self.ties,
            "dropped": list(self.dropped),
            "note": self.note,
        }


@dataclass(frozen=True)
class StatsReport:
    """Comparison of two systems over all items.

    Attributes
    ----------
    system_a, system_b
        The compared systems (differences are ``a - b``).
    items
        One :class:`ItemResult` per item, in the table's item order.
    alpha
        Family-wise significance level.
    alpha_per_test
        α / m.
    correction
        ``"bonferroni"`` or ``"holm"``.
    method
        Description of the test and its settings.
    zero_method
        Zero-difference handling.
    scale
        Declared rating range, or None.
    columns
        How the CSV columns were understood.
    """

    system_a: str
    system_b: str
    items: tuple[ItemResult, ...]
    alpha: float
    alpha_per_test: float
    correction: str
    method: str
    zero_method: str
    scale: tuple[float, float] | None
    columns: tuple[str, ...]

    @property
    def n_comparisons(self) -> int:
        """Number of items tested, m."""
        return len(self.items)

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form with keys ``items``, ``alpha``, ``alpha_per_test``, ``correction``,
        ``n_comparisons``, ``method`` (and the systems, zero method, scale and column report)."""
        return {
            "items": [it.to_dict() for it in self.items],
            "alpha": self.alpha,
            "alpha_per_test": self.alpha_per_test,
            "correction": self.correction,
            "n_comparisons": self.n_comparisons,
            "method": self.method,
            "zero_method": self.zero_method,
            "system_a": self.system_a,
            "system_b": self.system_b,
            "scale": None if self.scale is None else list(self.scale),
            "columns": list(self.columns),
        }


def _check_request(
    table: QuestionnaireTable, system_a: str, system_b: str, alpha: float, correction: str
) -> None:
    if len(table.systems) < 2:
        raise StatsError(
            f"the questionnaire has one system only ({list(table.systems)}); a paired comparison "
            "needs ratings of two systems by the same participants",
            field="system",
            value=list(table.systems),
        )
    for s in (system_a, system_b):
        if s not in table.systems:
            raise StatsError(
                f"system {s!r} is not in the questionnaire; it has {list(table.systems)}",
                field="system",
                value=s,
            )
    if system_a == system_b:
        raise StatsError(f"compare two different systems, got {system_a!r} twice", field="system")
    if not (np.isfinite(alpha) and 0 < alpha < 1):
        raise StatsError(f"alpha must lie in (0, 1), got {alpha!r}", field="alpha", value=alpha)
    if correction not in ("bonferroni", "holm"):
        raise StatsError(
            f"correction must be 'bonferroni' or 'holm', got {correction!r}",
            field="correction",
            value=correction,
        )


def compare_systems(
    table: QuestionnaireTable,
    system_a: str,
    system_b: str,
    *,
    alpha: float = 0.05,
    correction: Correction = "bonferroni",
    zero_method: ZeroMethod = "wilcox",
    continuity: bool = True,
    method: MethodChoice = "auto",
) -> StatsReport:
    """Wilcoxon signed-rank test of system A vs B per item, corrected across items.

    Parameters
    ----------
    table
        Ratings from :func:`~gesturedata.metrics.stats.read_questionnaire`.
    system_a, system_b
        Systems to compare; differences are ``a - b``.
    alpha
        Family-wise significance level (0.05 in Zabala et al. (2022)).
    correction
        ``"bonferroni"`` (Zabala et al. (2022)) or ``"holm"``.
    zero_method, continuity, method
        Passed to :func:`~gesturedata.metrics.stats.paired_wilcoxon` (R's defaults).

    Returns
    -------
    StatsReport
        One row per item with means, SDs, statistic, raw and adjusted p, decision, effect size.

    Warns
    -----
    GestureDataWarning
        When participants rated only one of the two systems for an item (they are dropped for
        that item; the warning names them).
    """
    _check_request(table, system_a, system_b, alpha, correction)
    data = table.data.filter(pl.col("system").is_in([system_a, system_b]))
    rows: list[dict[str, Any]] = []
    for item in table.items:
        sub = data.filter(pl.col("item") == item)
        wide = sub.pivot(on="system", index="participant", values="rating")
        for s in (system_a, system_b):
            if s not in wide.columns:
                wide = wide.with_columns(pl.lit(None, dtype=pl.Float64).alias(s))
        complete = wide.filter(pl.col(system_a).is_not_null() & pl.col(system_b).is_not_null())
        dropped = tuple(
            wide.filter(pl.col(system_a).is_null() | pl.col(system_b).is_null())[
                "participant"
            ].to_list()
        )
        if dropped:
            shown = ", ".join(repr(p) for p in dropped[:10])
            more = f" and {len(dropped) - 10} more" if len(dropped) > 10 else ""
            warnings.warn(
                f"item {item!r}: {len(dropped)} participants rated only one of {system_a!r} and "
                f"{system_b!r} and are left out of its paired test: {shown}{more}",
                GestureDataWarning,
                stacklevel=2,
            )
        if complete.height == 0:
            raise StatsError(
                f"item {item!r} has no participant who rated both {system_a!r} and {system_b!r}; "
                "a paired test needs the same participants rating both systems",
                field="item",
                value=item,
            )
        a = complete[system_a].to_numpy()
        b = complete[system_b].to_numpy()
        if table.integer:
            a, b = np.rint(a).astype(np.int64), np.rint(b).astype(np.int64)
        res = paired_wilcoxon(a, b, zero_method=zero_method, correction=continuity, method=method)
        n = complete.height
        rows.append(
            {
                "item": item,
                "n": n,
                "mean_a": float(np.mean(a)),
                "sd_a": float(np.std(a, ddof=1)) if n > 1 else float("nan"),
                "mean_b": float(np.mean(b)),
                "sd_b": float(np.std(b, ddof=1)) if n > 1 else float("nan"),
                "res": res,
                "dropped": dropped,
            }
        )
    p = np.array([r["res"].p_value for r in rows])
    p_adj = adjust_p_values(p, correction)
    thr = thresholds(p, alpha, correction)
    items = tuple(
        ItemResult(
            item=r["item"],
            n=r["n"],
            mean_a=r["mean_a"],
            sd_a=r["sd_a"],
            mean_b=r["mean_b"],
            sd_b=r["sd_b"],
            statistic=r["res"].statistic,
            p_value=r["res"].p_value,
            p_adjusted=float(p_adj[i]),
            alpha_threshold=float(thr[i]),
            significant=bool(p_adj[i] < alpha),
            effect_size=r["res"].effect_size_r,
            rank_biserial=r["res"].rank_biserial,
            method=r["res"].method,
            n_zeros=r["res"].n_zeros,
            ties=r["res"].ties,
            dropped=r["dropped"],
            note=r["res"].note,
        )
        for i, r in enumerate(rows)
    )
    return StatsReport(
        system_a=system_a,
        system_b=system_b,
        items=items,
        alpha=float(alpha),
        alpha_per_test=float(alpha) / len(items),
        correction=correction,
        method=(
            "Wilcoxon signed-rank test, paired, two-sided (R wilcox.test rules: exact for n < 50 "
            f"without ties or zeros, else normal approximation"
            f"{' with continuity correction' if continuity else ''}); zero_method={zero_method}; "
            f"{correction} correction over {len(items)} items"
        ),
        zero_method=zero_method,
        scale=table.scale,
        columns=table.columns,
    )


def _fmt_p(p: float) -> str:
    return f"{p:.3g}" if p >= 1e-3 else f"{p:.2e}"


def format_table(report: StatsReport) -> str:
    """The report as a text table shaped like Zabala et al. (2022), Table 3, with the zero
    differences of each item beside its n (dropped by ``wilcox``, kept by ``pratt``/``zsplit``)."""
    dropped = report.zero_method == "wilcox"
    head = [
        "item",
        f"{report.system_a} (mean ± SD)",
        f"{report.system_b} (mean ± SD)",
        "n",
        "zeros dropped" if dropped else "zeros kept",
        "V",
        "p",
        "p adj.",
        "r",
        "sig.",
    ]
    body = [
        [
            it.item,
            f"{it.mean_a:.2f} ± {it.sd_a:.2f}",
            f"{it.mean_b:.2f} ± {it.sd_b:.2f}",
            str(it.n),
            str(it.n_zeros),
            f"{it.statistic:g}",
            _fmt_p(it.p_value),
            _fmt_p(it.p_adjusted),
            f"{it.effect_size:.2f}",
            "*" if it.significant else "",
        ]
        for it in report.items
    ]
    widths = [max(len(r[i]) for r in [head, *body]) for i in range(len(head))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) for r in [head, *body]]
    lines.insert(1, "  ".join("-" * w for w in widths))
    lines.append("")
    lines.append(
        f"* significant at alpha = {report.alpha:g} with {report.correction} correction over "
        f"m = {report.n_comparisons} items (alpha per test = {report.alpha_per_test:.4g})"
    )
    lines.append(
        "n: rating pairs; zeros: pairs with equal ratings, "
        + (
            "left out of the test (zero_method=wilcox, as R's wilcox.test): it ran on n - zeros"
            if dropped
            else f"kept in the test (zero_method={report.zero_method})"
        )
    )
    methods = sorted({it.method for it in report.items})
    lines.append(f"test: {report.method}; used: {', '.join(methods)}")
    notes = [f"{it.item}: {it.note}" for it in report.items if it.note]
    lines.extend(notes)
    return "\n".join(lines)
