"""The evaluation's document, as ``metrics.json`` holds it: its sections by name.

``gesturedata evaluate`` writes :func:`~gesturedata.evaluation.cross_validated_document`'s
:class:`MetricsDocument`; ``gesturedata report`` writes the same sections and its own (the data,
the configuration, figures, audits, timings). The renderers read either. JSON-shaped
(:class:`typing.TypedDict`): the keys are fixed and checked by the type checker, the values are
what ``json`` reads back.
"""

from __future__ import annotations

from typing import Any, TypedDict

__all__ = ["FoldRecord", "MetricsDocument", "ProtocolRecord"]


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
    noise_floor: Any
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
    spaces: Any
    pairwise: list[Any]
    questionnaire: Any
    parameters: Any
    figures: dict[str, str]
    audits: dict[str, str]
    timings_s: dict[str, float]
    versions: dict[str, str]
    gesturedata_version: str
    tables: dict[str, str]
    folds: list[FoldRecord]
    pairwise_spaces: dict[str, list[Any]]
    warnings: list[str]
