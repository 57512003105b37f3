"""Questionnaire statistics: Wilcoxon signed-rank tests of two systems with a correction.

Reads Likert questionnaires (CSV, long or wide form), tests each item with the paired Wilcoxon
signed-rank test (matching R's ``wilcox.test(x, y, paired = TRUE)``), corrects across items
(Bonferroni, as Zabala et al. (2022) do, or Holm) and reports Table 3 of Zabala et al. (2022).

Public names
------------
paired_wilcoxon, WilcoxonResult, signed_rank_cdf
    The test.
adjust_p_values, decisions_from_p_values, Decisions
    Multiple-comparison corrections and decisions (also from p-values alone).
read_questionnaire, QuestionnaireTable, parse_scale
    CSV readers and validation.
compare_systems, StatsReport, ItemResult, format_table
    The per-item comparison and its Table 3.
write_example_questionnaire
    A deterministic simulated example questionnaire.
"""

from __future__ import annotations

from gesturedata.metrics.stats.compare import (
    ItemResult,
    StatsReport,
    compare_systems,
    format_table,
)
from gesturedata.metrics.stats.correction import (
    Decisions,
    adjust_p_values,
    decisions_from_p_values,
)
from gesturedata.metrics.stats.example import write_example_questionnaire
from gesturedata.metrics.stats.questionnaire import (
    QuestionnaireTable,
    parse_scale,
    read_questionnaire,
)
from gesturedata.metrics.stats.wilcoxon import WilcoxonResult, paired_wilcoxon, signed_rank_cdf

__all__ = [
    "Decisions",
    "ItemResult",
    "QuestionnaireTable",
    "StatsReport",
    "WilcoxonResult",
    "adjust_p_values",
    "compare_systems",
    "decisions_from_p_values",
    "format_table",
    "paired_wilcoxon",
    "parse_scale",
    "read_questionnaire",
    "signed_rank_cdf",
    "write_example_questionnaire",
]
