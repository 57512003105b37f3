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

import hashlib
from collections.abc import Callable, Iterable, Mapping, MutableMapping, Sequence
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from gesturedata.errors import GestureDataError, MetricsError
from gesturedata.evaluation.motion_scores import SystemMotion, run_motion_task
from gesturedata.evaluation.pairwise import (
    holdout_units,
    mean_pairwise_distance,
    memorisation,
    nearest_distances,
    pairwise_table,
)
from gesturedata.evaluation.sanity import DEGRADATIONS, judge_battery
from gesturedata.evaluation.scoring import (
    SpaceTask,
    SpaceTaskResult,
    matched_sample,
    run_space_task,
    time_blocks,
)
from gesturedata.evaluation.spaces import DEFAULT_SPACE, DEFAULT_SPACES, make_space, space_window
from gesturedata.evaluation.split import Split
from gesturedata.types import JointTrajectory

__all__ = ["EvaluationResult", "Protocol", "evaluate_systems", "windows_of"]

T = TypeVar("T")
R = TypeVar("R")
MapFn = Callable[[Callable[[T], R], Iterable[T]], Iterable[R]]
ProgressFn = Callable[[Iterable[Any], str, int], Iterable[Any]]
F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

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

    def to_dict(self) -> dict[str, Any]:
        """JSON-able view."""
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

    systems: dict[str, dict[str, Any]]
    protocol: dict[str, Any]
    sanity: dict[str, Any]
    spaces: dict[str, Any]
    pairwise: list[dict[str, Any]]
    parameters: dict[str, Any]
    pairwise_spaces: dict[str, list[dict[str, Any]]] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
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


def windows_of(trajs: Sequence[JointTrajectory], window: int, stride: int) -> F64:
    """(N, window*J) windows of ``window`` consecutive frames inside segments, every ``stride``
    frames."""
    return windows_and_blocks(trajs, window, stride, block_frames=1)[0]


def windows_and_blocks(
    trajs: Sequence[JointTrajectory], window: int, stride: int, *, block_frames: int
) -> tuple[F64, I64]:
    """Windows (:func:`windows_of`) and the block each falls in, in time order.

    A block is a stretch of ``block_frames`` frames of one segment of one trajectory (by the
    window's first frame); the block bootstrap resamples blocks whole.

    Returns
    -------
    windows
        (N, window*J) rad.
    blocks
        (N,) int64 block ids, non-decreasing.
    """
    from gesturedata.dataset.units import unit_starts

    parts, blocks, offset = [], [], 0
    for t in trajs:
        seg = t.segment_ids()
        starts, _ = unit_starts(seg, length=window, stride=stride)
        if starts.size:
            idx = starts[:, None] + np.arange(window)[None, :]
            parts.append(t.q[idx].reshape(starts.size, -1))
            seg_first = np.r_[0, np.flatnonzero(np.diff(seg) != 0) + 1]
            which = np.searchsorted(seg_first, starts, side="right") - 1
            local = (starts - seg_first[which]) // max(1, block_frames)
            key = which.astype(np.int64) * (int(local.max()) + 1) + local
            _, ids = np.unique(key, return_inverse=True)
            blocks.append(ids.astype(np.int64) + offset)
            offset += int(ids.max()) + 1
    if not parts:
        width = window * (trajs[0].q.shape[1] if trajs else 0)
        return np.zeros((0, width)), np.zeros(0, dtype=np.int64)
    out = np.ascontiguousarray(np.concatenate(parts).astype(np.float64))
    return out, np.concatenate(blocks)


def _identity(items: Iterable[Any], _desc: str, _total: int) -> Iterable[Any]:
    return items


def _summary(values: list[float], boot: F64) -> dict[str, Any]:
    """Mean/std/values over fits and the bias-shifted percentile interval of the bootstrap.

    Resampling with replacement repeats items, which inflates a Fréchet distance (fewer distinct
    items): the bootstrap distribution sits above the point estimate. The interval is the
    bootstrap's 2.5-97.5 % percentiles shifted by that bias (``mean(boot) - point``), floored
    at 0.
    """
    arr = np.asarray(values)
    bias = float(boot.mean() - arr.mean())
    lo, hi = np.maximum(np.percentile(boot, [2.5, 97.5]) - bias, 0.0)
    return {
        "mean": float(arr.mean()),
        "std": float(arr.std(ddof=1)) if arr.size > 1 else float("nan"),
        "values": [float(v) for v in values],
        "ci95": [float(lo), float(hi)],
        "se_bootstrap": float(boot.std(ddof=1)),
        "bootstrap_bias": bias,
    }


def evaluate_systems(
    split: Split,
    systems: Mapping[str, SystemMotion],
    reference: Sequence[JointTrajectory],
    protocol: Protocol | None = None,
    *,
    reference_description: Mapping[str, Any] | None = None,
    map_fn: Callable[..., Iterable[Any]] = map,
    progress: ProgressFn = _identity,
    fit_cache: MutableMapping[tuple[str, ...], Any] | None = None,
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
    from gesturedata.robots import get_robot

    p = protocol or Protocol()
    if p.default_space not in p.spaces:
        raise MetricsError(
            f"the default feature space {p.default_space!r} is not among the spaces scored "
            f"({list(p.spaces)})",
            field="fgd.default_space",
        )
    test_u = split.test_units
    length, rate = test_u.unit_length, float(test_u.rate_hz)
    joints, robot = test_u.joints, test_u.robot
    results: dict[str, dict[str, Any]] = {}
    names = list(systems)
    motion = progress(map_fn(_safe_motion, [systems[n] for n in names]), "Table 1", len(names))
    for name, res in zip(names, motion, strict=True):
        results[name] = {"kind": systems[name].kind, **res, **systems[name].info}
    ok = [n for n in names if results[n]["status"] == "ok"]

    # items of every space
    recipes: dict[str, Any] = {}
    space_errors: dict[str, str] = {}
    for s in p.spaces:
        try:
            recipes[s] = make_space(
                s, rate_hz=rate, unit_length=length, params=p.space_params.get(s, {})
            )
        except GestureDataError as err:
            space_errors[s] = str(err)
    if p.default_space in space_errors:
        raise MetricsError(
            f"the default feature space cannot be used: {space_errors[p.default_space]}",
            field="fgd.default_space",
        )
    block_frames = max(1, round(p.block_s * rate))
    block_units = max(1, block_frames // length)
    items: dict[str, dict[str, F64]] = {}
    blocks: dict[str, dict[str, I64]] = {}
    ref_items: dict[str, F64] = {}
    test_items: dict[str, F64] = {}
    test_blocks: dict[str, I64] = {}
    train_items: dict[str, F64] = {}
    for s, recipe in recipes.items():
        w = space_window(recipe)
        if w is None:
            from gesturedata.dataset.units import cut_units

            ref_items[s] = np.concatenate(
                [cut_units(t, length=length, stride=1)[0].flat() for t in reference]
            ).astype(np.float64)
            test_items[s] = test_u.flat().astype(np.float64)
            test_blocks[s] = time_blocks(test_items[s].shape[0], block_units)
            train_items[s] = split.train_units.flat().astype(np.float64)
            items[s] = {n: systems[n].units.reshape(systems[n].units.shape[0], -1) for n in ok}
            blocks[s] = {n: time_blocks(items[s][n].shape[0], block_units) for n in ok}
        else:
            ref_items[s] = windows_of(reference, w, 1)
            test_items[s], test_blocks[s] = windows_and_blocks(
                list(split.test.values()), w, length, block_frames=block_frames
            )
            train_items[s] = windows_of(list(split.train.values()), w, length)
            items[s], blocks[s] = {}, {}
            for n in ok:
                items[s][n], blocks[s][n] = windows_and_blocks(
                    systems[n].trajectories, w, length, block_frames=block_frames
                )
    counts = {s: {n: int(x.shape[0]) for n, x in d.items()} for s, d in items.items()}
    halves_n = {s: test_items[s].shape[0] // 2 for s in recipes}
    candidates = [v for s in recipes for v in counts[s].values()] + list(halves_n.values())
    matched_n = int(min(candidates)) if candidates else 0
    if matched_n < MIN_MATCHED:
        small = {s: {"test_half": halves_n[s], **counts[s]} for s in recipes}
        raise MetricsError(
            f"matched sample size {matched_n} is below {MIN_MATCHED}: items per space and system "
            f"{small}; generate more seconds, use longer recordings or a larger test fraction",
            field="matched_n",
            value=matched_n,
        )
    n_boot = bootstrap_size(p.n_boot, len(ok), p.alpha)
    # with the battery, every space is scored with the requested draws first; only the spaces
    # that pass it can rank systems, and only their pairwise decisions need B large enough for
    # Holm: they are scored again with n_boot draws (same fits, same items)
    first_boot = int(p.n_boot) if p.sanity else n_boot

    lower, upper, _ = get_robot(robot).limits(joints)
    fit_seeds = np.random.default_rng(p.seed).integers(0, 2**31 - 1, size=p.fits).tolist()
    keys: dict[tuple[str, int], tuple[str, ...]] = {}
    fitted: dict[tuple[str, int], Any] = {}

    def make_tasks(names: Sequence[str], draws: int, battery: bool) -> list[SpaceTask]:
        tasks: list[SpaceTask] = []
        for s in names:
            recipe = recipes[s]
            w = space_window(recipe) or length
            picks = {n: matched_sample(p.seed + 4, x.shape[0], matched_n)
                     for n, x in items[s].items()}  # fmt: skip
            # a space whose fit uses no random numbers gives the same features for every fit
            # seed: fitted once
            n_fits = 1 if getattr(recipe, "deterministic", False) else len(fit_seeds)
            ref_hash = hashlib.sha256(np.ascontiguousarray(ref_items[s]).tobytes()).hexdigest()
            for f, fit_seed in enumerate(fit_seeds[:n_fits]):
                keys[(s, f)] = (s, repr(recipe), str(int(fit_seed)), ref_hash)
                known = fitted.get((s, f))
                if known is None and fit_cache is not None:
                    known = fit_cache.get(keys[(s, f)])
                tasks.append(
                    SpaceTask(
                        space_name=s, recipe=recipe, fit_index=f, fit_seed=int(fit_seed),
                        reference=ref_items[s], test=test_items[s], train=train_items[s],
                        systems={n: x[picks[n]] for n, x in items[s].items()},
                        test_blocks=test_blocks[s],
                        system_blocks={n: b[picks[n]] for n, b in blocks[s].items()},
                        n_boot=draws, boot_seed=p.seed + 1, battery=battery,
                        item_shape=(w, len(joints)), lower=lower, upper=upper,
                        sanity_seed=p.seed + 5, rate_hz=rate, joints=tuple(joints),
                        fitted=known,
                    )
                )  # fmt: skip
        return tasks

    def run_tasks(tasks: list[SpaceTask], what: str) -> dict[str, list[SpaceTaskResult]]:
        outs = list(progress(map_fn(run_space_task, tasks), what, len(tasks)))
        grouped: dict[str, list[SpaceTaskResult]] = {}
        for o in outs:
            grouped.setdefault(o.space_name, []).append(o)
            if o.error is None and o.fitted is not None:
                fitted[(o.space_name, o.fit_index)] = o.fitted
                if fit_cache is not None:
                    fit_cache[keys[(o.space_name, o.fit_index)]] = o.fitted
        for s, lst in grouped.items():
            errs = [o.error for o in lst if o.error]
            if errs:
                space_errors[s] = errs[0] or ""
        return {s: sorted(lst, key=lambda o: o.fit_index) for s, lst in grouped.items()}

    by_space = run_tasks(make_tasks(list(recipes), first_boot, p.sanity),
                         "feature spaces × fit seeds")  # fmt: skip
    sanity: dict[str, Any] = {}
    if p.sanity:
        for s, lst in by_space.items():
            if s in space_errors:
                continue
            floor_first = _summary([o.floor for o in lst],
                                   np.mean([o.floor_boot for o in lst], axis=0))  # fmt: skip
            vals = {k: float(np.mean([o.battery[k] for o in lst])) for k in DEGRADATIONS}
            ses = {
                k: float(np.mean([o.battery_boot[k] for o in lst], axis=0).std(ddof=1))
                for k in DEGRADATIONS
            }
            sanity[s] = judge_battery(
                vals, ses, floor_first["mean"], floor_first["ci95"],
                float(np.mean([o.battery["human_train"] for o in lst])),
            )  # fmt: skip
            sanity[s]["n_boot"] = first_boot
        ranking = [s for s in by_space if s not in space_errors and sanity[s]["passed"]]
        if ranking and n_boot > first_boot:
            again = run_tasks(make_tasks(ranking, n_boot, False), "ranking spaces, more draws")
            for s in ranking:
                if s not in space_errors:
                    by_space[s] = again[s]
    boot_of = {s: (n_boot if not p.sanity or sanity.get(s, {}).get("passed") else first_boot)
               for s in by_space}  # fmt: skip

    spaces_doc: dict[str, Any] = {}
    point_boot: dict[str, dict[str, F64]] = {}
    for s, lst in by_space.items():
        if s in space_errors:
            continue
        floor_boot = np.mean([o.floor_boot for o in lst], axis=0)
        floor = _summary([o.floor for o in lst], floor_boot)
        spaces_doc[s] = {
            "status": "ok",
            "description": lst[0].description,
            "per_fit": [{"fit_seed": int(fit_seeds[o.fit_index]), **{k: v for k, v in
                         o.description.items() if k.startswith(("gmm_", "ae_"))}} for o in lst],
            "noise_floor": floor,
            "n_test_items": int(test_items[s].shape[0]),
            "n_test_blocks": int(np.unique(test_blocks[s]).size),
            "n_reference_items": int(ref_items[s].shape[0]),
            "window": space_window(recipes[s]),
            "items": "units" if space_window(recipes[s]) is None else "windows",
            "n_boot": boot_of[s],
        }  # fmt: skip
        if lst[0].diagnostics:
            spaces_doc[s]["diagnostics"] = lst[0].diagnostics
        point_boot[s] = {}
        for n in items[s]:
            boot = np.mean([o.boot[n] for o in lst], axis=0)
            point_boot[s][n] = boot
            entry = _summary([o.point[n] for o in lst], boot)
            entry.update(n_items=counts[s][n], matched_n=matched_n)
            entry.update(n_boot=boot_of[s])
            results[n].setdefault("fgd_spaces", {})[s] = entry
    for s, message in space_errors.items():
        spaces_doc[s] = {"status": "failed", "error": message}
        if p.sanity:
            sanity[s] = {"passed": False, "failed": [message], "status": "failed"}
    if p.default_space in space_errors:
        raise MetricsError(
            f"the default feature space failed: {space_errors[p.default_space]}",
            field="fgd.default_space",
        )
    for n in ok:
        results[n]["fgd"] = dict(results[n]["fgd_spaces"][p.default_space])
        results[n]["fgd"]["space"] = p.default_space

    # diversity: average pairwise distance of each system's windows (default space's items)
    d_items = items[p.default_space]
    picks_d = {n: matched_sample(p.seed + 4, x.shape[0], matched_n) for n, x in d_items.items()}
    for n in ok:
        results[n]["diversity"] = mean_pairwise_distance(d_items[n][picks_d[n]])
    test_diversity = mean_pairwise_distance(
        test_items[p.default_space][matched_sample(p.seed + 4, halves_n[p.default_space] * 2,
                                                   matched_n)]
    )  # fmt: skip

    # leakage, calibrated on new motion of the train speakers
    train_flat = split.train_units.flat().astype(np.float64)
    early, late = holdout_units(split, length)
    calibration = nearest_distances(late, early) if early.size and late.size else np.zeros(0)
    for n in ok:
        if not train_flat.shape[0]:
            results[n]["memorisation"] = {
                "flagged": False,
                "statement": "not checked: no train part (split none; trained elsewhere)",
            }
        elif systems[n].played or n != "human":
            u = systems[n].units.reshape(systems[n].units.shape[0], -1)
            results[n]["memorisation"] = memorisation(u, train_flat, calibration)
        else:
            results[n]["memorisation"] = {"flagged": False, "statement": "is the train part"}

    ranked = {s: {n: results[n]["fgd_spaces"][s]["mean"] for n in point_boot[s]}
              for s in point_boot}  # fmt: skip
    pairwise = {
        s: pairwise_table(point_boot[s], ranked[s], alpha=p.alpha)
        for s in point_boot
        if not p.sanity or sanity.get(s, {}).get("passed")
    }
    protocol_doc = {
        "split": split.description,
        "matched_n": matched_n,
        "transition": p.transition,
        "default_space": p.default_space,
        "scored_against": "human test part (all its items); each system: matched_n items drawn "
        "without replacement",
        "fit_seeds": [int(x) for x in fit_seeds],
        "n_boot": n_boot,
        "n_boot_requested": p.n_boot,
        "n_boot_spaces": boot_of,
        "bootstrap": f"paired block bootstrap: stretches of {p.block_s:g} s of the test part and "
        "of every system's matched sample are resampled whole (the test part's draws shared by "
        "every system); p = min(1, 2 (k + 1) / (B + 1)), k the draws on the minority side; B "
        "draws for the spaces that pass the battery (enough for Holm's first threshold), the "
        "requested number for the others (they do not rank)",
        "noise_floor": {s: d["noise_floor"] for s, d in spaces_doc.items() if d["status"] == "ok"},
        "test_diversity": test_diversity,
        "ranking_spaces": sorted(pairwise),
        **{k: v for k, v in p.to_dict().items() if k != "n_boot"},
    }
    parameters = {
        "units": {"jerk": "m/s^3", "path_length": "m", "head_jerk": "rad/s^3",
                  "fgd": "squared feature units", "diversity": "rad"},
        "frame": "torso",
        "rate_hz": rate,
        "unit_length": length,
        "joints": list(joints),
        "reference": dict(reference_description or {}),
    }  # fmt: skip
    return EvaluationResult(
        results, protocol_doc, sanity, spaces_doc, pairwise.get(p.default_space, []), parameters,
        pairwise,
    )  # fmt: skip


def bootstrap_size(requested: int, n_systems: int, alpha: float) -> int:
    """Bootstrap draws B: at least ``requested``, and enough that Holm's first threshold over
    every pair of ``n_systems`` can be reached by the smallest two-sided bootstrap p value,
    2 / (B + 1) <= alpha / m (with a margin of 1.5, rounded up to hundreds)."""
    m = max(1, n_systems * (n_systems - 1) // 2)
    need = int(np.ceil(1.5 * 2.0 * m / alpha / 100.0)) * 100
    return int(max(requested, need))


def _safe_motion(system: SystemMotion) -> dict[str, Any]:
    try:
        return {"status": "ok", **run_motion_task(system)}
    except GestureDataError as err:
        return {"status": "failed", "error": f"{type(err).__name__}: {err}"}
