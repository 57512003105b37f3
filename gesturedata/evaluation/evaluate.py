"""The evaluation stage: every system scored against the held-out human test part.

Steps (each a pure function of its inputs and seeds, mapped with ``map_fn``):

1. Table 1 per system (:func:`~gesturedata.evaluation.motion_scores.run_motion_task`).
2. Per feature space and fit seed, one :class:`~gesturedata.evaluation.scoring.SpaceTask`: fit the
   space on the reference set with the fit seed (shared by all systems), score every system's
   ``matched_n`` items against the test part, with a paired bootstrap over test items (the same
   draws for every system), the noise floor and the sanity battery.
3. Aggregation: per system and space ``mean``/``std``/``values`` over fit seeds (the metric's own
   instability), ``ci95`` from the paired bootstrap (the sampling uncertainty of the score);
   the battery's verdict; the pairwise table (Holm) in the default space; the leakage check.

``map_fn(fn, items)`` defaults to the built-in :func:`map`; any executor's map that returns the
results in order (a process pool, Ray) gives identical numbers, because every seed is fixed in
the task.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, TypeVar, cast

import numpy as np

from gesturedata.errors import GestureDataError, MetricsError
from gesturedata.evaluation.document import (
    Diversity,
    MemorisationRecord,
    MetricsDocument,
    PairwiseRow,
    ParametersRecord,
    ProtocolRecord,
    ReferenceDescription,
    SanityVerdict,
    SpaceRecord,
    SystemRecord,
)
from gesturedata.evaluation.motion_scores import SystemMotion, run_motion_task
from gesturedata.evaluation.pairwise import (
    holdout_units,
    mean_pairwise_distance,
    memorisation,
    nearest_distances,
    pairwise_table,
)
from gesturedata.evaluation.scoring import SpaceTaskResult, matched_sample
from gesturedata.evaluation.space_runs import (
    FitCache,
    SeedStreams,
    SpaceItems,
    SpaceRunner,
    TaskContext,
    battery_verdict,
    space_items,
    summary,
    windows_and_blocks,
    windows_of,
)
from gesturedata.evaluation.spaces import DEFAULT_SPACE, DEFAULT_SPACES, make_space
from gesturedata.evaluation.split import Split
from gesturedata.metrics.feature_spaces import FeatureSpace
from gesturedata.types import F64, JointTrajectory

__all__ = [
    "EvaluationResult",
    "Protocol",
    "SeedStreams",
    "evaluate_systems",
    "windows_and_blocks",
    "windows_of",
]

T = TypeVar("T")
R = TypeVar("R")
MapFn = Callable[[Callable[[T], R], Iterable[T]], Iterable[R]]
ProgressFn = Callable[[Iterable[Any], str, int], Iterable[Any]]

#: Fewest items per system and per half of the test part a feature space needs.
MIN_MATCHED = 10


@dataclass(frozen=True)
class Protocol:
    """How systems are scored (``[split]``, ``[fgd]`` and ``[playback]`` of report.toml).

    Attributes
    ----------
    transition
        Playback of unit-based systems: ``"minjerk"`` (default) or ``"none"``.
    spaces
        Feature spaces to score in (names of :mod:`gesturedata.evaluation.spaces`).
    default_space
        The space of ``systems.NAME.fgd`` and the pairwise table.
    space_params
        Per space, parameters of its factory.
    fits
        Fit seeds of every space (shared by all systems).
    n_boot
        Paired bootstrap draws asked for; raised where needed so that the smallest p value,
        2 / (B + 1), can pass Holm's first threshold (:func:`bootstrap_size`).
    seed
        Seed of the fit seeds, draws, matched samples and degradations.
    sanity
        Run the sanity battery.
    alpha
        Family-wise level of the pairwise table.
    block_s
        Length of the block bootstrap's stretches, s.
    """

    transition: str = "minjerk"
    spaces: tuple[str, ...] = DEFAULT_SPACES
    default_space: str = DEFAULT_SPACE
    space_params: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    fits: int = 3
    n_boot: int = 200
    seed: int = 0
    sanity: bool = True
    alpha: float = 0.05
    block_s: float = 6.0

    @property
    def seeds(self) -> SeedStreams:
        """The named seed streams of :attr:`seed` (:class:`SeedStreams`)."""
        return SeedStreams.of(self.seed)

    def to_dict(self) -> ProtocolRecord:
        """JSON-able view (the ``protocol`` keys that are the protocol's fields)."""
        return {
            "transition": self.transition,
            "spaces": list(self.spaces),
            "default_space": self.default_space,
            "space_params": {k: dict(v) for k, v in self.space_params.items()},
            "fits": self.fits,
            "n_boot": self.n_boot,
            "seed": self.seed,
            "sanity": self.sanity,
            "alpha": self.alpha,
            "block_s": self.block_s,
        }


@dataclass(frozen=True)
class EvaluationResult:
    """Everything the evaluation found (the ``systems``, ``protocol``, ``sanity``, ``spaces``,
    ``pairwise`` and ``parameters`` sections of ``metrics.json``).

    ``pairwise`` is the default space's pairwise table, empty when that space fails the sanity
    battery (a space that fails never ranks); ``pairwise_spaces`` has the table of every space
    that passes."""

    systems: dict[str, SystemRecord]
    protocol: ProtocolRecord
    sanity: dict[str, SanityVerdict]
    spaces: dict[str, SpaceRecord]
    pairwise: list[PairwiseRow]
    parameters: ParametersRecord
    pairwise_spaces: dict[str, list[PairwiseRow]] = field(default_factory=dict)

    def to_dict(self) -> MetricsDocument:
        """JSON-ready view."""
        return {
            "protocol": self.protocol,
            "systems": self.systems,
            "sanity": self.sanity,
            "spaces": self.spaces,
            "pairwise": self.pairwise,
            "pairwise_spaces": self.pairwise_spaces,
            "parameters": self.parameters,
        }


def _identity(items: Iterable[Any], _desc: str, _total: int) -> Iterable[Any]:
    return items


def evaluate_systems(
    split: Split,
    systems: Mapping[str, SystemMotion],
    reference: Sequence[JointTrajectory],
    protocol: Protocol | None = None,
    *,
    reference_description: ReferenceDescription | None = None,
    map_fn: Callable[..., Iterable[Any]] = map,
    progress: ProgressFn = _identity,
    fit_cache: FitCache | None = None,
) -> EvaluationResult:
    """Tables 1 and 2, the sanity battery, the pairwise table and the leakage check.

    Parameters
    ----------
    split
        The human data split (:func:`~gesturedata.evaluation.split_dataset`).
    systems
        Name → :class:`SystemMotion` (the human train part included as the real-data row).
    reference
        Reference trajectories (independent robot animations) at the data's rate and joints.
    protocol
        Scoring parameters.
    reference_description
        Where the reference came from (recorded).
    map_fn
        ``map_fn(fn, items)`` → results in order (default: built-in ``map``).
    progress
        ``progress(iterable, description, total)`` wrapping the results (e.g. a tqdm bar).
    fit_cache
        Fitted feature spaces by (space, recipe, fit seed, reference hash), filled and reused:
        pass one dict to every fold of a cross-validation, whose reference is the same, and
        each space is fitted once per seed instead of once per fold (same numbers).

    Raises
    ------
    MetricsError
        Too few items for the matched sample, or an unknown default space.
    """
    p = protocol or Protocol()
    _check_default_space(p)
    results = _motion_rows(systems, map_fn, progress)
    ok = [n for n in systems if results[n]["status"] == "ok"]
    recipes, space_errors = _recipes(p, split.test_units.rate_hz, split.test_units.unit_length)
    scored = {n: systems[n] for n in ok}
    spaces = {
        s: space_items(recipe, split, scored, reference, block_s=p.block_s)
        for s, recipe in recipes.items()
    }
    runner = SpaceRunner(
        _task_context(p, split, spaces), spaces, map_fn, progress, fit_cache, space_errors
    )
    n_boot = bootstrap_size(p.n_boot, len(ok), p.alpha)
    by_space, sanity, boot_of = _run_spaces(runner, p, n_boot)
    spaces_doc, point_boot = _score_spaces(by_space, runner, results, boot_of)
    _record_failed_spaces(space_errors, spaces_doc, sanity, p)
    test_diversity = _default_space_rows(results, ok, p, spaces[p.default_space], runner.context)
    for n, entry in _memorisation(split, systems, ok).items():
        results[n]["memorisation"] = entry
    pairwise = {
        s: pairwise_table(
            point_boot[s], {n: results[n]["fgd_spaces"][s]["mean"] for n in point_boot[s]},
            alpha=p.alpha,
        )
        for s in point_boot
        if not p.sanity or sanity.get(s, {}).get("passed")
    }  # fmt: skip
    protocol_doc = _protocol_doc(
        p, split, runner.context, n_boot, boot_of, spaces_doc, test_diversity, sorted(pairwise)
    )
    return EvaluationResult(
        results, protocol_doc, sanity, spaces_doc, pairwise.get(p.default_space, []),
        _parameters(split, reference_description), pairwise,
    )  # fmt: skip


def _motion_rows(
    systems: Mapping[str, SystemMotion], map_fn: Callable[..., Iterable[Any]], progress: ProgressFn
) -> dict[str, SystemRecord]:
    """Table 1 of every system (``status`` ``failed`` with the error where it failed)."""
    names = list(systems)
    motion = progress(map_fn(_safe_motion, [systems[n] for n in names]), "Table 1", len(names))
    # a SystemRecord: the keys of its parts (mypy cannot merge partial TypedDicts with **)
    return {
        name: cast(SystemRecord, {"kind": systems[name].kind, **res, **systems[name].info})
        for name, res in zip(names, motion, strict=True)
    }


def _record_failed_spaces(
    errors: Mapping[str, str],
    spaces_doc: dict[str, SpaceRecord],
    sanity: dict[str, SanityVerdict],
    p: Protocol,
) -> None:
    """Each failed space's entry of ``spaces`` (and of ``sanity``, with the battery); raises when
    the default space failed."""
    for s, message in errors.items():
        spaces_doc[s] = {"status": "failed", "error": message}
        if p.sanity:
            sanity[s] = {"passed": False, "failed": [message], "status": "failed"}
    if p.default_space in errors:
        raise MetricsError(
            f"the default feature space failed: {errors[p.default_space]}",
            field="fgd.default_space",
        )


def _check_default_space(p: Protocol) -> None:
    if p.default_space not in p.spaces:
        raise MetricsError(
            f"the default feature space {p.default_space!r} is not among the spaces scored "
            f"({list(p.spaces)})",
            field="fgd.default_space",
        )


def _recipes(
    p: Protocol, rate_hz: float, unit_length: int
) -> tuple[dict[str, FeatureSpace], dict[str, str]]:
    """Every space's recipe, and the error of each space that cannot be made (raised for the
    default space)."""
    recipes: dict[str, FeatureSpace] = {}
    errors: dict[str, str] = {}
    for s in p.spaces:
        try:
            recipes[s] = make_space(
                s, rate_hz=float(rate_hz), unit_length=unit_length,
                params=p.space_params.get(s, {}),
            )  # fmt: skip
        except GestureDataError as err:
            errors[s] = str(err)
    if p.default_space in errors:
        raise MetricsError(
            f"the default feature space cannot be used: {errors[p.default_space]}",
            field="fgd.default_space",
        )
    return recipes, errors


def _task_context(p: Protocol, split: Split, spaces: Mapping[str, SpaceItems]) -> TaskContext:
    """The matched sample size (checked), the fit seeds and the limits every task shares."""
    from gesturedata.robots import get_robot

    counts = {s: it.counts for s, it in spaces.items()}
    halves_n = {s: it.test.shape[0] // 2 for s, it in spaces.items()}
    candidates = [v for s in spaces for v in counts[s].values()] + list(halves_n.values())
    matched_n = int(min(candidates)) if candidates else 0
    if matched_n < MIN_MATCHED:
        small = {s: {"test_half": halves_n[s], **counts[s]} for s in spaces}
        raise MetricsError(
            f"matched sample size {matched_n} is below {MIN_MATCHED}: items per space and system "
            f"{small}; generate more seconds, use longer recordings or a larger test fraction",
            field="matched_n",
            value=matched_n,
        )
    test_u = split.test_units
    seeds = p.seeds
    lower, upper, _ = get_robot(test_u.robot).limits(test_u.joints)
    fit_seeds = np.random.default_rng(seeds.fits).integers(0, 2**31 - 1, size=p.fits).tolist()
    return TaskContext(
        seeds=seeds, fit_seeds=tuple(int(x) for x in fit_seeds), matched_n=matched_n,
        unit_length=test_u.unit_length, rate_hz=float(test_u.rate_hz),
        joints=tuple(test_u.joints), lower=lower, upper=upper,
    )  # fmt: skip


def _run_spaces(
    runner: SpaceRunner, p: Protocol, n_boot: int
) -> tuple[dict[str, list[SpaceTaskResult]], dict[str, SanityVerdict], dict[str, int]]:
    """Score every space; with the battery, its verdicts, and the spaces that pass it scored again
    with ``n_boot`` draws.

    With the battery, every space is scored with the requested draws first; only the spaces that
    pass it can rank systems, and only their pairwise decisions need B large enough for Holm:
    they are scored again with ``n_boot`` draws (same fits, same items).

    Returns
    -------
    by_space
        Per space that ran, its fits' results.
    sanity
        Per space that did not fail, the battery's verdict (empty without the battery).
    boot_of
        Per space, the draws its scores have.
    """
    first_boot = int(p.n_boot) if p.sanity else n_boot
    errors = runner.errors
    first = runner.tasks(list(runner.spaces), first_boot, p.sanity)
    by_space = runner.run(first, "feature spaces × fit seeds")
    sanity: dict[str, SanityVerdict] = {}
    if p.sanity:
        for s, lst in by_space.items():
            if s not in errors:
                sanity[s] = battery_verdict(lst, first_boot)
        ranking = [s for s in by_space if s not in errors and sanity[s]["passed"]]
        if ranking and n_boot > first_boot:
            again = runner.run(runner.tasks(ranking, n_boot, False), "ranking spaces, more draws")
            for s in ranking:
                if s not in errors:
                    by_space[s] = again[s]
    boot_of = {s: (n_boot if not p.sanity or sanity.get(s, {}).get("passed") else first_boot)
               for s in by_space}  # fmt: skip
    return by_space, sanity, boot_of


def _score_spaces(
    by_space: Mapping[str, list[SpaceTaskResult]],
    runner: SpaceRunner,
    results: dict[str, SystemRecord],
    boot_of: Mapping[str, int],
) -> tuple[dict[str, SpaceRecord], dict[str, dict[str, F64]]]:
    """Each space's entry of ``spaces`` and every system's score in it (into
    ``results[name]["fgd_spaces"]``), with the bootstrap distributions of the scores."""
    spaces_doc: dict[str, SpaceRecord] = {}
    point_boot: dict[str, dict[str, F64]] = {}
    for s, lst in by_space.items():
        if s in runner.errors:
            continue
        it = runner.spaces[s]
        spaces_doc[s] = _space_doc(lst, it, runner.context.fit_seeds, boot_of[s])
        point_boot[s] = {}
        counts = it.counts
        for n in it.systems:
            boot = np.mean([o.boot[n] for o in lst], axis=0)
            point_boot[s][n] = boot
            entry = summary([o.point[n] for o in lst], boot)
            entry["n_items"] = counts[n]
            entry["matched_n"] = runner.context.matched_n
            entry["n_boot"] = boot_of[s]
            results[n].setdefault("fgd_spaces", {})[s] = entry
    return spaces_doc, point_boot


def _space_doc(
    lst: Sequence[SpaceTaskResult], it: SpaceItems, fit_seeds: Sequence[int], n_boot: int
) -> SpaceRecord:
    """One space's entry of ``spaces``: its description, fits, noise floor and item counts."""
    floor = summary([o.floor for o in lst], np.mean([o.floor_boot for o in lst], axis=0))
    doc: SpaceRecord = {
        "status": "ok",
        "description": lst[0].description,
        "per_fit": [{"fit_seed": int(fit_seeds[o.fit_index]), **{k: v for k, v in
                     o.description.items() if k.startswith(("gmm_", "ae_"))}} for o in lst],
        "noise_floor": floor,
        "n_test_items": int(it.test.shape[0]),
        "n_test_blocks": int(np.unique(it.test_blocks).size),
        "n_reference_items": int(it.reference.shape[0]),
        "window": it.window,
        "items": "units" if it.window is None else "windows",
        "n_boot": n_boot,
    }  # fmt: skip
    if lst[0].diagnostics:
        doc["diagnostics"] = lst[0].diagnostics
    return doc


def _default_space_rows(
    results: dict[str, SystemRecord],
    ok: Sequence[str],
    p: Protocol,
    it: SpaceItems,
    c: TaskContext,
) -> Diversity:
    """Every scored system's ``fgd`` (its default space's score) and ``diversity``; returns the
    test part's diversity."""
    for n in ok:
        results[n]["fgd"] = results[n]["fgd_spaces"][p.default_space].copy()
        results[n]["fgd"]["space"] = p.default_space
    diversity, test_diversity = _diversity(it, c)
    for n in ok:
        results[n]["diversity"] = diversity[n]
    return test_diversity


def _diversity(it: SpaceItems, c: TaskContext) -> tuple[dict[str, Diversity], Diversity]:
    """Average pairwise distance of each system's matched sample (the default space's items),
    and of the test part's."""
    per_system = {
        n: mean_pairwise_distance(x[matched_sample(c.seeds.matched, x.shape[0], c.matched_n)])
        for n, x in it.systems.items()
    }
    halves = it.test.shape[0] // 2
    test = mean_pairwise_distance(it.test[matched_sample(c.seeds.matched, halves * 2, c.matched_n)])
    return per_system, test


def _memorisation(
    split: Split, systems: Mapping[str, SystemMotion], ok: Sequence[str]
) -> dict[str, MemorisationRecord]:
    """The leakage check of every scored system, calibrated on new motion of the train
    speakers."""
    train_flat = split.train_units.flat().astype(np.float64)
    early, late = holdout_units(split, split.test_units.unit_length)
    calibration = nearest_distances(late, early) if early.size and late.size else np.zeros(0)
    out: dict[str, MemorisationRecord] = {}
    for n in ok:
        if not train_flat.shape[0]:
            out[n] = {
                "flagged": False,
                "statement": "not checked: no train part (split none; trained elsewhere)",
            }
        elif systems[n].played or n != "human":
            u = systems[n].units.reshape(systems[n].units.shape[0], -1)
            out[n] = memorisation(u, train_flat, calibration)
        else:
            out[n] = {"flagged": False, "statement": "is the train part"}
    return out


def _protocol_doc(
    p: Protocol,
    split: Split,
    c: TaskContext,
    n_boot: int,
    boot_of: Mapping[str, int],
    spaces_doc: Mapping[str, SpaceRecord],
    test_diversity: Diversity,
    ranking_spaces: list[str],
) -> ProtocolRecord:
    """The ``protocol`` section of one evaluation (the :class:`Protocol`'s fields after the
    numbers it gave; ``transition`` and ``default_space`` among those)."""
    return {
        "split": split.description,
        "matched_n": c.matched_n,
        "transition": p.transition,
        "default_space": p.default_space,
        "scored_against": "human test part (all its items); each system: matched_n items drawn "
        "without replacement",
        "fit_seeds": [int(x) for x in c.fit_seeds],
        "n_boot": n_boot,
        "n_boot_requested": p.n_boot,
        "n_boot_spaces": dict(boot_of),
        "bootstrap": f"paired block bootstrap: stretches of {p.block_s:g} s of the test part and "
        "of every system's matched sample are resampled whole (the test part's draws shared by "
        "every system); p = min(1, 2 (k + 1) / (B + 1)), k the draws on the minority side; B "
        "draws for the spaces that pass the battery (enough for Holm's first threshold), the "
        "requested number for the others (they do not rank)",
        "noise_floor": {s: d["noise_floor"] for s, d in spaces_doc.items() if d["status"] == "ok"},
        "test_diversity": test_diversity,
        "ranking_spaces": ranking_spaces,
        "spaces": list(p.spaces),
        "space_params": {k: dict(v) for k, v in p.space_params.items()},
        "fits": p.fits,
        "seed": p.seed,
        "sanity": p.sanity,
        "alpha": p.alpha,
        "block_s": p.block_s,
    }


def _parameters(
    split: Split, reference_description: ReferenceDescription | None
) -> ParametersRecord:
    """The ``parameters`` section: units, frame, rate, unit length, joints, the reference."""
    test_u = split.test_units
    return {
        "units": {"jerk": "m/s^3", "path_length": "m", "head_jerk": "rad/s^3",
                  "fgd": "squared feature units", "diversity": "rad"},
        "frame": "torso",
        "rate_hz": float(test_u.rate_hz),
        "unit_length": test_u.unit_length,
        "joints": list(test_u.joints),
        "reference": reference_description.copy() if reference_description else {},
    }  # fmt: skip


def bootstrap_size(requested: int, n_systems: int, alpha: float) -> int:
    """Bootstrap draws B: at least ``requested``, and enough that Holm's first threshold over
    every pair of ``n_systems`` can be reached by the smallest two-sided bootstrap p value,
    2 / (B + 1) <= alpha / m (with a margin of 1.5, rounded up to hundreds)."""
    m = max(1, n_systems * (n_systems - 1) // 2)
    need = int(np.ceil(1.5 * 2.0 * m / alpha / 100.0)) * 100
    return int(max(requested, need))


def _safe_motion(system: SystemMotion) -> SystemRecord:
    try:
        # a SystemRecord: Table 1's keys and the status (mypy cannot merge partial TypedDicts)
        return cast(SystemRecord, {"status": "ok", **run_motion_task(system)})
    except GestureDataError as err:
        return {"status": "failed", "error": f"{type(err).__name__}: {err}"}
