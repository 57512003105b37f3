"""JSON shapes of the report document's own sections (the evaluation's are in
:mod:`gesturedata.evaluation.document`): keys fixed and checked by the type checker, values as
``json`` reads them back. An item of Table 3 (:class:`QuestionnaireItem`) is the record of
:meth:`gesturedata.metrics.stats.ItemResult.to_dict`, defined beside it."""

from __future__ import annotations

from typing import TypedDict

from gesturedata.metrics.stats.compare import ItemRecord as QuestionnaireItem

__all__ = ["QuestionnaireItem", "QuestionnaireRecord"]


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
