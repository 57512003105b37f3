"""JSON shapes of the report document's own sections (the evaluation's are in
:mod:`gesturedata.evaluation.document`): keys fixed and checked by the type checker, values as
``json`` reads them back."""

from __future__ import annotations

from typing import TypedDict

__all__ = ["QuestionnaireItem", "QuestionnaireRecord"]


class QuestionnaireItem(TypedDict):
    """One questionnaire item of Table 3 (:meth:`gesturedata.metrics.stats.ItemResult.to_dict`):
    participants who rated both systems, each system's mean and sample SD, the Wilcoxon
    signed-rank V (``statistic``), p before and after the correction, the threshold, effect
    sizes, the method, zero and tie counts, who was dropped and why a result is degenerate."""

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


class QuestionnaireRecord(TypedDict):
    """``questionnaire`` of ``metrics.json`` (Table 3): the comparison of two systems
    (:meth:`gesturedata.metrics.stats.StatsReport.to_dict`: the items, α family-wise and per
    test, the correction, the method, the zero handling, the rating scale and the columns as
    understood), the two systems compared (``a - b``), the ratings files and a note (the
    ratings declared simulated, else ``""``)."""

    items: list[QuestionnaireItem]
    alpha: float
    alpha_per_test: float
    correction: str
    n_comparisons: int
    method: str
    zero_method: str
    system_a: str
    system_b: str
    scale: list[float] | None
    columns: list[str]
    systems: list[str]
    files: list[str]
    note: str
