"""The evaluation's document, as ``metrics.json`` holds it: its sections by name.

``gesturedata evaluate`` writes :func:`~gesturedata.evaluation.evaluate_cross_validated`'s
:class:`MetricsDocument` (:func:`~gesturedata.evaluation.cross_validated_document` of the
folds); ``gesturedata report`` writes the same sections and its own (the data, the
configuration, figures, audits, timings). The renderers read either. JSON-shaped
(:class:`typing.TypedDict`): the keys are fixed and checked by the type checker, the values are
what ``json`` reads back.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, NotRequired, TypedDict

__all__ = [
    "Diversity",
    "FoldRecord",
    "FoldSystemScores",
    "MemorisationRecord",
    "MetricsDocument",
    "PairwiseRow",
    "ParametersRecord",
    "PooledFolds",
    "PooledSanity",
    "ProtocolRecord",
    "RankAgreement",
    "ReferenceDescription",
    "SanityVerdict",
    "ScoreSummary",
    "SpaceDiagnostics",
    "SpaceRecord",
    "SplitDescription",
    "SynchronyRecord",
    "SystemInfo",
    "SystemRecord",
    "Table1Fold",
    "Table1Record",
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


class ReferenceDescription(TypedDict, total=False):
    """Where the reference set came from (:func:`~gesturedata.evaluation.
    load_reference_trajectories`): its ``source`` (``"builtin"``, a dataset folder or the
    animation files) and ``kind``, hashes (a dataset's, or per animation file), the library's
    ``seed``, how many ``files`` and ``frames``, the joints it does not move
    (``filled_joints``, held at the rest pose); as units also ``units`` and ``unit_stride``."""

    source: str | list[str]
    kind: str
    sha256: str | dict[str, str]
    seed: int
    files: int
    filled_joints: list[str]
    frames: int
    units: int
    unit_stride: int


class Diversity(TypedDict):
    """A system's diversity: the mean distance between its items (rad) and how many there
    were; pooled over folds, the folds' values instead of ``items``."""

    mean_pairwise_distance: float
    items: NotRequired[int]
    fold_values: NotRequired[list[float]]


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
    flagged_in_folds: list[str]
    per_fold: dict[str, MemorisationRecord]


class ScoreSummary(TypedDict, total=False):
    """A score over fit seeds with its bootstrap interval (a system's FGD in one space, a noise
    floor); a system's also says how many items it had and was scored with. Pooled over folds
    (``fold_values`` … ``fold_ci95``): the mean of the folds' scores with Student's t interval
    over folds, ``matched_n`` per fold."""

    mean: float
    std: float
    values: list[float]
    ci95: list[float]
    se_bootstrap: float
    bootstrap_bias: float
    n_items: int
    matched_n: int | list[int]
    n_boot: int
    space: str
    fold_values: list[float]
    folds: list[str]
    sd_over_folds: float
    n_folds: int
    interval: str
    fold_ci95: list[list[float]]


class SystemInfo(TypedDict, total=False):
    """How a system's motion was made (:attr:`~gesturedata.evaluation.SystemMotion.info`):
    ``motion`` (``"as recorded"`` or ``"played units"``) and, for played units, the transition,
    its frames and the values clipped to the limits."""

    motion: str
    transition: str
    transition_frames: int | None
    clipped_values: int | None


class Table1Record(TypedDict, total=False):
    """Table 1 of a system (:func:`~gesturedata.evaluation.run_motion_task`): per effector
    (``LHand`` …) its measures (``jerk`` m/s³, ``path_length`` m, ``jerk_within`` …), the head's
    angular jerks (rad/s³), the time covered (s), the frame rate (Hz), the battery's parameters,
    the number of units and whether they were played."""

    effectors: dict[str, dict[str, float]]
    head: dict[str, float]
    duration_s: float
    fps: float
    parameters: dict[str, Any]
    n_units: float
    played: bool


class Table1Fold(TypedDict):
    """One fold's Table 1 measures of a pooled system (``table1_folds``)."""

    effectors: dict[str, dict[str, float]] | None
    head: dict[str, float] | None


class SynchronyRecord(TypedDict, total=False):
    """Speech-gesture synchrony of a system (``status`` ``"ok"`` or ``"no speech"``): the beat
    alignment (0..1) and that of the shifted-speech control, the hand-speed lag behind the
    speech envelope (s, None without envelopes), counts, the beat kernel's width (s) and the
    control's seed; ``over`` says which recordings the human's covers."""

    status: str
    beat_alignment: float
    control_beat_alignment: float
    lag_s: float | None
    recordings: int
    motion_beats: int
    speech_beats: int
    sigma_s: float
    seed: int
    over: str


class SpaceDiagnostics(TypedDict, total=False):
    """How informative a posterior space's features are
    (:func:`~gesturedata.metrics.feature_spaces.posterior_diagnostics`) on the test part, on
    each system's items and on all of them."""

    test: Mapping[str, Any]
    systems: dict[str, Mapping[str, Any]]
    all: Mapping[str, Any]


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
    diagnostics: SpaceDiagnostics
    fold_status: list[str | None]


SanityVerdict = TypedDict(
    "SanityVerdict",
    {
        # every degradation's FGD against test half B (the names of sanity.DEGRADATIONS)
        "noise_0.01": float,
        "noise_0.02": float,
        "noise_0.05": float,
        "noise_0.1": float,
        "noise_0.2": float,
        "time_reversed": float,
        "lr_swapped": float,
        "shuffled_poses": float,
        "sine": float,
        "frozen_first_pose": float,
        "mean_pose": float,
        "uniform_random": float,
        "noise_floor": float,
        "noise_floor_ci95": list[float],
        "human_train": float,
        "worse_than_human_train": dict[str, bool],
        "above_floor": dict[str, bool],
        "standard_errors": dict[str, float],
        "monotonic_in_noise": bool,
        "gross": list[str],
        "subtle": list[str],
        "failed": list[str],
        "passed": bool,
        "not_judged": list[str],
        "n_boot": int,
        "status": str,
    },
    total=False,
)
"""The sanity battery's verdict of one space in one fold (:func:`~gesturedata.evaluation.
sanity.judge_battery`): every degradation's score, the noise floor and its interval, the human
train part's score, per degradation whether it scores worse than the train part and above the
floor, and their standard errors, ``monotonic_in_noise``, the ``gross`` and ``subtle`` names,
``failed`` (the reasons, in words) and ``passed``; a space that failed to run: ``passed``
False, ``failed`` its error, ``status`` ``"failed"``."""


class PooledSanity(TypedDict):
    """The sanity battery of one space pooled over folds: ``passed`` in every fold, the
    reasons it ``failed`` (each naming its fold), the folds it passed in, every fold's verdict
    (None: not run in that fold)."""

    passed: bool
    failed: list[str]
    folds_passed: list[str]
    per_fold: dict[str, SanityVerdict | None]


class RankAgreement(TypedDict):
    """How alike the folds rank the systems in one space: the mean Kendall τ-b over every two
    folds (NaN with none defined), each pair's τ, the systems ranked and every fold's ranking
    (best first)."""

    mean_kendall_tau: float
    pairs: dict[str, float]
    systems: list[str]
    rankings: dict[str, list[str]]


class SystemRecord(Table1Record, SystemInfo, total=False):
    """One entry of ``systems``: what the system is (``kind``), ``status`` (``"ok"`` or
    ``"failed"`` with the ``error``), Table 1 (:class:`Table1Record`) and how its motion was
    made (:class:`SystemInfo`), its FGD per space and in the default space, diversity, the
    leakage check; pooled over folds also each fold's Table 1 and ``n_folds``; in the report
    the synchrony and, for a generator, the units it was trained on per fold."""

    kind: str
    status: str
    error: str
    fgd_spaces: dict[str, ScoreSummary]
    fgd: ScoreSummary
    diversity: Diversity
    memorisation: MemorisationRecord
    table1_folds: dict[str, Table1Fold]
    n_folds: int
    synchrony: SynchronyRecord
    trained_on_units: list[int]


class FoldSystemScores(TypedDict):
    """One system in one fold (``folds[k].systems``): its FGD and interval per space, and its
    diversity (None when not computed)."""

    fgd: dict[str, float]
    fgd_ci95: dict[str, list[float]]
    diversity: float | None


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
    reference: ReferenceDescription


class PooledFolds(TypedDict):
    """:func:`~gesturedata.evaluation.pool_folds`: the folds pooled."""

    systems: dict[str, SystemRecord]
    sanity: dict[str, PooledSanity]
    pairwise: list[PairwiseRow]
    pairwise_spaces: dict[str, list[PairwiseRow]]
    ranking_spaces: list[str]
    rank_agreement: float | None
    rank_agreement_spaces: dict[str, RankAgreement]
    folds: list[FoldRecord]


class ProtocolRecord(TypedDict, total=False):
    """``protocol``: how the systems were scored (one evaluation's, and the pooled keys of a
    cross-validated one: ``scheme`` … ``pooling``)."""

    split: SplitDescription
    matched_n: int | list[int]
    transition: str
    default_space: str
    scored_against: str
    fit_seeds: list[int]
    n_boot: int
    n_boot_requested: int
    n_boot_spaces: dict[str, int]
    bootstrap: str
    noise_floor: dict[str, ScoreSummary]
    test_diversity: Diversity
    ranking_spaces: list[str]
    spaces: list[str]
    space_params: Any
    fits: int
    seed: int
    sanity: bool
    alpha: float
    block_s: float
    scheme: str | None
    n_folds: int
    folds: list[str]
    rank_agreement: float | None
    rank_agreement_spaces: dict[str, RankAgreement]
    pooling: str


class FoldRecord(TypedDict):
    """One entry of ``folds``: the fold's speakers, split, protocol numbers, every system's score
    per space, the fold's sanity battery and pairwise tables."""

    name: str
    test_speakers: list[str]
    train_speakers: list[str]
    split: SplitDescription
    matched_n: int | list[int] | None
    n_boot: int | None
    noise_floor: dict[str, ScoreSummary] | None
    test_diversity: Diversity | None
    systems: dict[str, FoldSystemScores]
    sanity: dict[str, SanityVerdict]
    pairwise: dict[str, list[PairwiseRow]]


class MetricsDocument(TypedDict, total=False):
    """``metrics.json``: every section either verb writes (``evaluate``: ``systems`` …
    ``folds`` and ``warnings``; ``report``: those and ``generated_by`` … ``tables``)."""

    generated_by: str
    config: Any
    data: Any
    reference: Any
    protocol: ProtocolRecord
    # systems: name → SystemRecord; sanity: space → PooledSanity (SanityVerdict in one
    # EvaluationResult.to_dict); PooledFolds has them typed. Any here until the readers in
    # report/ (render.py, fold_battery.py) stop reading them with ``(x or {}).get``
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
