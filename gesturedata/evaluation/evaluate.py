"""The evaluation stage: every system scored against the held-out human test part.

Steps (each a pure function of its inputs and seeds, mapped with ``map_fn``):

1. Table 1 per system (:func:`~gesturedata.evaluation.motion.run_motion_task`).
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
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from gesturedata.errors import GestureDataError, MetricsError
from gesturedata.evaluation.compare import memorisation, nearest_distances, pairwise_table
from gesturedata.evaluation.motion import SystemMotion, run_motion_task
from gesturedata.evaluation.sanity import DEGRADATIONS, judge_battery
from gesturedata.evaluation.scoring import (
    SpaceTask,
    SpaceTaskResult,
    bootstrap_draws,
    matched_sample,
    run_space_task,
)
from gesturedata.evaluation.spaces import DEFAULT_SPACE, make_space, space_window
from gesturedata.evaluation.split import Split
from gesturedata.types import JointTrajectory

__all__ = ["EvaluationResult", "Protocol", "evaluate_systems", "windows_of"]

T = TypeVar("T")
R = TypeVar("R")
MapFn = Callable[[Callable[[T], R], Iterable[T]], Iterable[R]]
ProgressFn = Callable[[Iterable[Any], str, int], Iterable[Any]]
F64 = NDArray[np.float64]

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
        Paired bootstrap draws.
    seed
        Seed of the fit seeds, draws, matched samples and degradations.
    sanity
        Run the sanity battery.
    alpha
        Family-wise level of the pairwise table.
    """

    transition: str = "minjerk"
    spaces: tuple[str, ...] = ("posvel", "gmm_posterior", "autoencoder")
    default_space: str = DEFAULT_SPACE
    space_params: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    fits: int = 3
    n_boot: int = 200
    seed: int = 0
    sanity: bool = True
    alpha: float = 0.05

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
        }


@dataclass(frozen=True)
class EvaluationResult:
    """Everything the evaluation found (the ``systems``, ``protocol``, ``sanity``, ``spaces``,
    ``pairwise`` and ``parameters`` sections of ``metrics.json``)."""

    systems: dict[str, dict[str, Any]]
    protocol: dict[str, Any]
    sanity: dict[str, Any]
    spaces: dict[str, Any]
    pairwise: list[dict[str, Any]]
    parameters: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready view."""
        return {
            "protocol": self.protocol,
            "systems": self.systems,
            "sanity": self.sanity,
            "spaces": self.spaces,
            "pairwise": self.pairwise,
            "parameters": self.parameters,
        }


def windows_of(trajs: Sequence[JointTrajectory], window: int, stride: int) -> F64:
    """(N, window*J) windows of ``window`` consecutive frames inside segments, every ``stride``
    frames."""
    from gesturedata.dataset.units import unit_starts

    parts = []
    for t in trajs:
        starts, _ = unit_starts(t.segment_ids(), length=window, stride=stride)
        if starts.size:
            idx = starts[:, None] + np.arange(window)[None, :]
            parts.append(t.q[idx].reshape(starts.size, -1))
    if not parts:
        return np.zeros((0, window * (trajs[0].q.shape[1] if trajs else 0)))
    return np.ascontiguousarray(np.concatenate(parts).astype(np.float64))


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
    items: dict[str, dict[str, F64]] = {}
    ref_items: dict[str, F64] = {}
    test_items: dict[str, F64] = {}
    train_items: dict[str, F64] = {}
    for s, recipe in recipes.items():
        w = space_window(recipe)
        if w is None:
            from gesturedata.dataset.units import cut_units

            ref_items[s] = np.concatenate(
                [cut_units(t, length=length, stride=1)[0].flat() for t in reference]
            ).astype(np.float64)
            test_items[s] = test_u.flat().astype(np.float64)
            train_items[s] = split.train_units.flat().astype(np.float64)
            items[s] = {n: systems[n].units.reshape(systems[n].units.shape[0], -1) for n in ok}
        else:
            ref_items[s] = windows_of(reference, w, 1)
            test_items[s] = windows_of(list(split.test.values()), w, length)
            train_items[s] = windows_of(list(split.train.values()), w, length)
            items[s] = {n: windows_of(systems[n].trajectories, w, length) for n in ok}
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

    # tasks
    lower, upper, _ = get_robot(robot).limits(joints)
    fit_seeds = np.random.default_rng(p.seed).integers(0, 2**31 - 1, size=p.fits).tolist()
    tasks: list[SpaceTask] = []
    for s, recipe in recipes.items():
        n_test = test_items[s].shape[0]
        w = space_window(recipe) or length
        halves = np.random.default_rng(p.seed + 3).permutation(n_test)[: 2 * (n_test // 2)]
        matched = {
            n: x[matched_sample(p.seed + 4, x.shape[0], matched_n)] for n, x in items[s].items()
        }
        for f, fit_seed in enumerate(fit_seeds):
            tasks.append(
                SpaceTask(
                    s,
                    recipe,
                    f,
                    int(fit_seed),
                    ref_items[s],
                    test_items[s],
                    train_items[s],
                    matched,
                    bootstrap_draws(p.seed + 1, n_test, p.n_boot),
                    bootstrap_draws(p.seed + 2, matched_n, p.n_boot),
                    halves.reshape(2, -1),
                    p.sanity,
                    (w, len(joints)),
                    lower,
                    upper,
                    p.seed + 5,
                )
            )
    outs: list[SpaceTaskResult] = list(
        progress(map_fn(run_space_task, tasks), "feature spaces × fit seeds", len(tasks))
    )
    by_space: dict[str, list[SpaceTaskResult]] = {}
    for o in outs:
        by_space.setdefault(o.space_name, []).append(o)
    for s, lst in by_space.items():
        errs = [o.error for o in lst if o.error]
        if errs:
            space_errors[s] = errs[0] or ""

    spaces_doc: dict[str, Any] = {}
    sanity: dict[str, Any] = {}
    point_boot: dict[str, dict[str, F64]] = {}
    for s, lst in by_space.items():
        if s in space_errors:
            spaces_doc[s] = {"status": "failed", "error": space_errors[s]}
            continue
        lst = sorted(lst, key=lambda o: o.fit_index)
        floor_boot = np.mean([o.floor_boot for o in lst], axis=0)
        floor = _summary([o.floor for o in lst], floor_boot)
        spaces_doc[s] = {
            "status": "ok",
            "description": lst[0].description,
            "per_fit": [{"fit_seed": int(fit_seeds[o.fit_index]), **{k: v for k, v in
                         o.description.items() if k.startswith(("gmm_", "ae_"))}} for o in lst],
            "noise_floor": floor,
            "n_test_items": int(test_items[s].shape[0]),
            "n_reference_items": int(ref_items[s].shape[0]),
            "window": space_window(recipes[s]),
            "items": "units" if space_window(recipes[s]) is None else "windows",
        }  # fmt: skip
        if lst[0].diagnostics:
            spaces_doc[s]["diagnostics"] = lst[0].diagnostics
        point_boot[s] = {}
        for n in items[s]:
            boot = np.mean([o.boot[n] for o in lst], axis=0)
            point_boot[s][n] = boot
            entry = _summary([o.point[n] for o in lst], boot)
            entry.update(n_items=counts[s][n], matched_n=matched_n)
            results[n].setdefault("fgd_spaces", {})[s] = entry
        if p.sanity:
            vals = {k: float(np.mean([o.battery[k] for o in lst])) for k in DEGRADATIONS}
            ses = {
                k: float(np.mean([o.battery_boot[k] for o in lst], axis=0).std(ddof=1))
                for k in DEGRADATIONS
            }
            sanity[s] = judge_battery(
                vals, ses, floor["mean"], float(np.mean([o.battery["human_train"] for o in lst]))
            )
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

    # leakage
    train_flat = split.train_units.flat().astype(np.float64)
    test_flat = test_u.flat().astype(np.float64)
    t2t = nearest_distances(test_flat, train_flat)
    for n in ok:
        if systems[n].played or n != "human":
            u = systems[n].units.reshape(systems[n].units.shape[0], -1)
            results[n]["memorisation"] = memorisation(u, train_flat, test_flat, t2t)
        else:
            results[n]["memorisation"] = {"flagged": False, "statement": "is the train part"}

    pairwise = pairwise_table(
        point_boot[p.default_space],
        {n: results[n]["fgd"]["mean"] for n in point_boot[p.default_space]},
        alpha=p.alpha,
    )
    protocol_doc = {
        "split": split.description,
        "matched_n": matched_n,
        "transition": p.transition,
        "default_space": p.default_space,
        "scored_against": "human test part (all its items); each system: matched_n items drawn "
        "without replacement",
        "fit_seeds": [int(x) for x in fit_seeds],
        "n_boot": p.n_boot,
        "bootstrap": "paired over test items: draw b resamples the test part and every system's "
        "matched sample with the same indices for every system",
        "noise_floor": {s: d["noise_floor"] for s, d in spaces_doc.items() if d["status"] == "ok"},
        **p.to_dict(),
    }
    parameters = {
        "units": {"jerk": "m/s^3", "path_length": "m", "head_jerk": "rad/s^3",
                  "fgd": "squared feature units"},
        "frame": "torso",
        "rate_hz": rate,
        "unit_length": length,
        "joints": list(joints),
        "reference": dict(reference_description or {}),
    }  # fmt: skip
    return EvaluationResult(results, protocol_doc, sanity, spaces_doc, pairwise, parameters)


def _safe_motion(system: SystemMotion) -> dict[str, Any]:
    try:
        return {"status": "ok", **run_motion_task(system)}
    except GestureDataError as err:
        return {"status": "failed", "error": f"{type(err).__name__}: {err}"}
