"""The one orchestration of an evaluation over folds: every fold scored, the folds pooled.

``gesturedata evaluate`` and ``gesturedata report`` both call :func:`evaluate_cross_validated`.
What differs between them is how a fold obtains its systems (the CLI reads datasets, the report
trains generators on the fold's train part) and where a fold runs (here, or in a worker process):
the caller passes ``run_fold``, which builds the fold's systems and scores them with a
:class:`FoldEvaluator` (the one place :func:`~gesturedata.evaluation.evaluate_systems` is called
per fold), and ``map_folds``, which maps it over the folds in order. The folds' evaluations are
pooled by :func:`~gesturedata.evaluation.cross_validated_document` into the metrics document
(``metrics.json``'s ``systems`` … ``folds``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Generic, Protocol, TypeVar

from gesturedata.evaluation.document import (
    MetricsDocument,
    ReferenceDescription,
    SplitDescription,
)
from gesturedata.evaluation.evaluate import EvaluationResult, ProgressFn, evaluate_systems
from gesturedata.evaluation.evaluate import Protocol as ScoringProtocol
from gesturedata.evaluation.folds import cross_validated_document
from gesturedata.evaluation.motion_scores import SystemMotion
from gesturedata.evaluation.space_runs import FitCache
from gesturedata.evaluation.split import Split
from gesturedata.types import JointTrajectory

__all__ = [
    "CrossValidation",
    "EvaluatedFold",
    "FoldEvaluation",
    "FoldEvaluator",
    "evaluate_cross_validated",
]


class EvaluatedFold(Protocol):
    """What a fold's run gives back: its split's description and its evaluation (a
    :class:`FoldEvaluation`, or a caller's record that holds one, such as the report's)."""

    @property
    def description(self) -> SplitDescription:
        """The fold's split description (:attr:`~gesturedata.evaluation.Split.description`)."""
        ...

    @property
    def result(self) -> EvaluationResult:
        """The fold's evaluation (:func:`~gesturedata.evaluation.evaluate_systems`)."""
        ...


FoldT = TypeVar("FoldT")
OutT = TypeVar("OutT", bound=EvaluatedFold)


@dataclass(frozen=True)
class FoldEvaluation:
    """One fold's evaluation.

    Attributes
    ----------
    description
        The fold's split description.
    result
        Every system of the fold scored against its test part.
    """

    description: SplitDescription
    result: EvaluationResult


def _identity(items: Iterable[Any], _desc: str, _total: int) -> Iterable[Any]:
    return items


@dataclass(frozen=True, eq=False)
class FoldEvaluator:
    """Scores one fold's systems against the fold's test part; the same for every fold
    (picklable: a fold may run in a worker process).

    Attributes
    ----------
    reference
        Reference trajectories (independent robot animations) at the data's rate and joints.
    protocol
        Scoring parameters.
    reference_description
        Where the reference came from (recorded in ``parameters.reference``).
    """

    reference: Sequence[JointTrajectory]
    protocol: ScoringProtocol
    reference_description: ReferenceDescription | None = None

    def __call__(
        self,
        split: Split,
        systems: Mapping[str, SystemMotion],
        *,
        map_fn: Callable[..., Iterable[Any]] = map,
        progress: ProgressFn = _identity,
        fit_cache: FitCache | None = None,
    ) -> FoldEvaluation:
        """:func:`~gesturedata.evaluation.evaluate_systems` of ``systems`` in ``split``
        (``map_fn``, ``progress`` and ``fit_cache`` as there)."""
        result = evaluate_systems(
            split, systems, self.reference, self.protocol,
            reference_description=self.reference_description, map_fn=map_fn,
            progress=progress, fit_cache=fit_cache,
        )  # fmt: skip
        return FoldEvaluation(split.description, result)


@dataclass(frozen=True)
class CrossValidation(Generic[OutT]):
    """What :func:`evaluate_cross_validated` found.

    Attributes
    ----------
    folds
        Every fold's run as ``run_fold`` returned it, in fold order.
    document
        The folds pooled: the metrics document (``systems``, ``protocol``, ``sanity``,
        ``spaces``, ``pairwise``, ``pairwise_spaces``, ``parameters``, ``folds``).
    """

    folds: tuple[OutT, ...]
    document: MetricsDocument


def evaluate_cross_validated(
    folds: Sequence[FoldT],
    run_fold: Callable[[FoldT], OutT],
    protocol: ScoringProtocol,
    *,
    map_folds: Callable[[Callable[[FoldT], OutT], Sequence[FoldT]], Iterable[OutT]] = map,
) -> CrossValidation[OutT]:
    """Run every fold and pool their evaluations into the metrics document.

    Parameters
    ----------
    folds
        The folds, in order (splits, or the caller's jobs that name one each).
    run_fold
        ``run_fold(fold)`` → the fold's systems scored (a :class:`FoldEvaluation` from a
        :class:`FoldEvaluator`, or a record holding one: :class:`EvaluatedFold`).
    protocol
        The scoring parameters the folds used (its default space and ``alpha`` pool them).
    map_folds
        ``map_folds(run_fold, folds)`` → the runs in fold order (default: the built-in
        :func:`map`; a process pool's ordered map runs the folds at once, same numbers: every
        seed is fixed in the fold).

    Returns
    -------
    CrossValidation
        The folds' runs and the pooled document
        (:func:`~gesturedata.evaluation.cross_validated_document`).
    """
    runs = tuple(map_folds(run_fold, folds))
    document = cross_validated_document(
        [(r.description, r.result) for r in runs],
        default_space=protocol.default_space,
        alpha=protocol.alpha,
    )
    return CrossValidation(runs, document)
