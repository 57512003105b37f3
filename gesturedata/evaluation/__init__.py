"""Evaluation protocol: held-out split, one playback, feature spaces, sanity battery, uncertainty.

Used by ``gesturedata evaluate`` and ``gesturedata report``. The human data are split
(:func:`make_folds`: one fold per speaker, or one split by speaker or by time, or none: the whole
dataset is the test part, for systems trained elsewhere); in every fold the
generators train on the train part and every system — generators, baselines, the
``human (units shuffled)`` control and the human train part as the real-data row — is scored
against the human test part at one matched sample size (:func:`evaluate_systems`, per fold by a
:class:`FoldEvaluator`); the folds are pooled with the speaker as the unit (:func:`pool_folds`).
:func:`evaluate_cross_validated` is the one orchestration of both verbs: every fold run, then
pooled into the metrics document. :func:`overlap_warning` says when a
generated system was trained on recordings of the test part (from the manifests' hashes). See
docs/metrics.md for why each choice was made.
"""

from __future__ import annotations

from gesturedata.evaluation.cross_validation import (
    CrossValidation,
    EvaluatedFold,
    FoldEvaluation,
    FoldEvaluator,
    evaluate_cross_validated,
)
from gesturedata.evaluation.evaluate import EvaluationResult, Protocol, evaluate_systems
from gesturedata.evaluation.folds import cross_validated_document, kendall_tau_b, pool_folds
from gesturedata.evaluation.motion_scores import SystemMotion, run_motion_task
from gesturedata.evaluation.provenance import overlap_warning
from gesturedata.evaluation.reference import (
    concat_trajectories,
    load_reference_trajectories,
    load_reference_units,
)
from gesturedata.evaluation.spaces import available_spaces, make_space, register_space
from gesturedata.evaluation.split import Split, SplitSpec, make_folds, split_dataset, write_part
from gesturedata.evaluation.systems import (
    continuous_system,
    played_system,
    random_units,
    shuffled_units,
    system_from_dataset,
    write_units_dataset,
)

__all__ = [
    "CrossValidation",
    "EvaluatedFold",
    "EvaluationResult",
    "FoldEvaluation",
    "FoldEvaluator",
    "Protocol",
    "Split",
    "SplitSpec",
    "SystemMotion",
    "available_spaces",
    "concat_trajectories",
    "continuous_system",
    "cross_validated_document",
    "evaluate_cross_validated",
    "evaluate_systems",
    "kendall_tau_b",
    "load_reference_trajectories",
    "load_reference_units",
    "make_folds",
    "make_space",
    "overlap_warning",
    "played_system",
    "pool_folds",
    "random_units",
    "register_space",
    "run_motion_task",
    "shuffled_units",
    "split_dataset",
    "system_from_dataset",
    "write_part",
    "write_units_dataset",
]
