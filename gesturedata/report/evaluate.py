"""Moved to :mod:`gesturedata.evaluation` (kept so existing imports keep working)."""

from __future__ import annotations

from gesturedata.evaluation import (
    EvaluationResult,
    concat_trajectories,
    evaluate_systems,
    load_reference_units,
)

__all__ = ["EvaluationResult", "concat_trajectories", "evaluate_systems", "load_reference_units"]
