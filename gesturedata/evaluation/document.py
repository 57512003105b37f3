"""The evaluation's document, as ``metrics.json`` holds it: its sections by name.

``gesturedata evaluate`` writes :func:`~gesturedata.evaluation.cross_validated_document`'s
:class:`MetricsDocument`; ``gesturedata report`` writes the same sections and its own (the data,
the configuration, figures, audits, timings). The renderers read either. JSON-shaped
(:class:`typing.TypedDict`): the keys are fixed and checked by the type checker, the values are
what ``json`` reads back.
"""

from __future__ import annotations

from typing import Any, TypedDict

__all__ = [
    "Diversity",
    "FoldRecord",
    "MemorisationRecord",
    "MetricsDocument",
    "PairwiseRow",
    "ParametersRecord",
    "PooledFolds",
    "ProtocolRecord",
    "ScoreSummary",
    "SpaceRecord",
    "SplitDescription",
]


class SplitDescription(TypedDict, total=False):
    """A split's description (:attr:`~gesturedata.evaluation.Split.description`): how it was
    made, who is in each part, how much, and the dataset it split; a fold's also says which
    fold it is (``fold``, ``n_folds``, ``scheme``, ``fallback``); pooled, ``folds`` has every
    fold's."""

    method: str
    requested: str
    fraction: float | None
    seed: int
    speakers: list[str]
    train_speakers: list[str]
    test_speakers: list[str]
    train_units: int
    test_units: int
    train_frames: int
    test_frames: int
    why: str
    dataset_manifest_sha256: str
    dataset: str
    fold: int
    n_folds: int
    scheme: str
    fallback: str
    folds: list[SplitDescription]


class Diversity(TypedDict):
    """A system's diversity: the mean distance between its items (rad) and how many there
    were."""

    mean_pairwise_distance: float
    items: int


class MemorisationRecord(TypedDict, total=False):
    """The leakage check of one system: its median nearest-neighbour distance to the train part
    against new motion of the train speakers, and the verdict in words."""

    median_nn_to_train: float
    median_nn_new_motion: float
    threshold: float
    ratio: float
    copies: float
    flagged: bool
    statement: str


class ScoreSummary(TypedDict, total=False):
    """A score over fit seeds with its bootstrap interval (a system's FGD in one space, a noise
    floor); a system's also says how many items it had and was scored with."""

    mean: float
    std: float
    values: list[float]
    ci95: list[float]
    se_bootstrap: float
    bootstrap_bias: float
    n_items: int
    matched_n: int
    n_boot: int
    space: str


class SpaceRecord(TypedDict, total=False):
    """One entry of ``spaces``: a space that ran (``status`` ``ok``: its description, fits, noise
    floor, items and draws) or failed (``error``); pooled, ``fold_status`` per fold."""

    status: str
    error: str
    description: Any
    per_fit: list[Any]
    noise_floor: ScoreSummary
    n_test_items: int
    n_test_blocks: int
    n_reference_items: int
    window: int | None
    items: str
    n_boot: int
    diagnostics: Any
    fold_status: list[Any]


class PairwiseRow(TypedDict, total=False):
    """One row of a pairwise table: systems ``a`` and ``b``, FGD(a) − FGD(b), its interval, the
    bootstrap p and the decision (pooled over folds: every fold's too)."""

    a: str
    b: str
    difference: float
    ci95: list[float]
    p_bootstrap: float
    distinguishable: bool
    decision: str
    correction: str
    alpha: float
    unresolved: bool
    fold_differences: list[float]
    folds: list[str]
    fold_p_bootstrap: list[float]
    fold_distinguishable: list[bool]


class ParametersRecord(TypedDict):
    """``parameters``: the units of the measures, the frame, the rate, the unit length, the
    joints and the reference set's description."""

    units: dict[str, str]
    frame: str
    rate_hz: float
    unit_length: int
    joints: list[str]
    reference: Any


class PooledFolds(TypedDict):
    """:func:`~gesturedata.evaluation.pool_folds`: the folds pooled."""

    systems: Any
    sanity: Any
    pairwise: list[PairwiseRow]
    pairwise_spaces: dict[str, list[PairwiseRow]]
    ranking_spaces: list[str]
    rank_agreement: Any
    rank_agreement_spaces: Any
    folds: list[FoldRecord]


class ProtocolRecord(TypedDict, total=False):
    """``protocol``: how the systems were scored (one evaluation's, and the pooled keys of a
    cross-validated one: ``scheme`` … ``pooling``)."""

    split: Any
    matched_n: Any
    transition: str
    default_space: str
    scored_against: str
    fit_seeds: list[int]
    n_boot: int
    n_boot_requested: int
    n_boot_spaces: dict[str, int]
    bootstrap: str
    noise_floor: dict[str, ScoreSummary]
    test_diversity: Any
    ranking_spaces: list[str]
    spaces: list[str]
    space_params: Any
    fits: int
    seed: int
    sanity: bool
    alpha: float
    block_s: float
    scheme: Any
    n_folds: int
    folds: list[str]
    rank_agreement: Any
    rank_agreement_spaces: Any
    pooling: str


class FoldRecord(TypedDict):
    """One entry of ``folds``: the fold's speakers, split, protocol numbers, every system's score
    per space, the fold's sanity battery and pairwise tables."""

    name: str
    test_speakers: list[str]
    train_speakers: list[str]
    split: Any
    matched_n: Any
    n_boot: Any
    noise_floor: Any
    test_diversity: Any
    systems: Any
    sanity: Any
    pairwise: Any


class MetricsDocument(TypedDict, total=False):
    """``metrics.json``: every section either verb writes (``evaluate``: ``systems`` …
    ``folds`` and ``warnings``; ``report``: those and ``generated_by`` … ``tables``)."""

    generated_by: str
    config: Any
    data: Any
    reference: Any
    protocol: ProtocolRecord
    systems: Any
    sanity: Any
    spaces: dict[str, SpaceRecord]
    pairwise: list[PairwiseRow]
    questionnaire: Any
    parameters: ParametersRecord
    figures: dict[str, str]
    audits: dict[str, str]
    timings_s: dict[str, float]
    versions: dict[str, str]
    gesturedata_version: str
    tables: dict[str, str]
    folds: list[FoldRecord]
    pairwise_spaces: dict[str, list[PairwiseRow]]
    warnings: list[str]
