"""The feature-space part of the evaluation: every space's items, its (space, fit seed) tasks,
running them (fits remembered across passes and folds) and the sanity battery's verdict.

:func:`~gesturedata.evaluation.evaluate_systems` wires these together; each is a function of
its inputs and of the named seeds of :class:`SeedStreams`.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Iterable, Mapping, MutableMapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gesturedata.evaluation.document import SanityVerdict, ScoreSummary
from gesturedata.evaluation.motion_scores import SystemMotion
from gesturedata.evaluation.sanity import DEGRADATIONS, judge_battery
from gesturedata.evaluation.scoring import (
    SpaceTask,
    SpaceTaskResult,
    matched_sample,
    run_space_task,
    time_blocks,
)
from gesturedata.evaluation.spaces import space_window
from gesturedata.evaluation.split import Split
from gesturedata.types import F64, I64, JointTrajectory

__all__ = [
    "FitCache",
    "SeedStreams",
    "SpaceItems",
    "SpaceRunner",
    "TaskContext",
    "battery_verdict",
    "space_items",
    "summary",
    "windows_and_blocks",
    "windows_of",
]

ProgressFn = Callable[[Iterable[Any], str, int], Iterable[Any]]
FitCache = MutableMapping[tuple[str, ...], Any]
"""Fitted feature spaces by (space, recipe, fit seed, reference hash)."""


@dataclass(frozen=True)
class SeedStreams:
    """The seeds of one evaluation, each named by what it draws (all from the protocol's seed).

    Attributes
    ----------
    fits
        Seed of the fit seeds (``default_rng(fits).integers(...)``): ``seed``.
    bootstrap
        Seed of the test part's bootstrap draws (every system's: ``bootstrap + 1``):
        ``seed + 1``.
    matched
        Seed of every system's matched sample (and of the test part's for its diversity):
        ``seed + 4``.
    sanity
        Seed of the battery's degradations: ``seed + 5``.
    """

    fits: int
    bootstrap: int
    matched: int
    sanity: int

    @classmethod
    def of(cls, seed: int) -> SeedStreams:
        """The streams of protocol seed ``seed`` (the integers the evaluation always used)."""
        return cls(fits=seed, bootstrap=seed + 1, matched=seed + 4, sanity=seed + 5)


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


@dataclass(frozen=True, eq=False)
class SpaceItems:
    """The items of one feature space (flat: items × values, rad), in time order.

    Attributes
    ----------
    recipe
        The space's recipe (:func:`~gesturedata.evaluation.make_space`).
    window
        Frames per window, or None for a space of units.
    reference, test, train
        Reference, human test part and human train part items.
    test_blocks
        Block id of every test item (the block bootstrap's stretches).
    systems, blocks
        Every scored system's items and their block ids.
    """

    recipe: Any
    window: int | None
    reference: F64
    test: F64
    test_blocks: I64
    train: F64
    systems: dict[str, F64]
    blocks: dict[str, I64]

    @property
    def counts(self) -> dict[str, int]:
        """Items per system."""
        return {n: int(x.shape[0]) for n, x in self.systems.items()}


def space_items(
    recipe: Any,
    split: Split,
    systems: Mapping[str, SystemMotion],
    reference: Sequence[JointTrajectory],
    *,
    block_s: float,
) -> SpaceItems:
    """The items of one space: units for a space of units, windows (every unit length, the
    reference's every frame) for a windowed space; ``systems`` are those that are scored."""
    test_u = split.test_units
    length, rate = test_u.unit_length, float(test_u.rate_hz)
    block_frames = max(1, round(block_s * rate))
    w = space_window(recipe)
    items: dict[str, F64] = {}
    blocks: dict[str, I64] = {}
    if w is None:
        from gesturedata.dataset.units import cut_units

        block_units = max(1, block_frames // length)
        ref = np.concatenate(
            [cut_units(t, length=length, stride=1)[0].flat() for t in reference]
        ).astype(np.float64)
        test = test_u.flat().astype(np.float64)
        test_blocks = time_blocks(test.shape[0], block_units)
        train = split.train_units.flat().astype(np.float64)
        for n, s in systems.items():
            items[n] = s.units.reshape(s.units.shape[0], -1)
            blocks[n] = time_blocks(items[n].shape[0], block_units)
    else:
        ref = windows_of(reference, w, 1)
        test, test_blocks = windows_and_blocks(
            list(split.test.values()), w, length, block_frames=block_frames
        )
        train = windows_of(list(split.train.values()), w, length)
        for n, s in systems.items():
            items[n], blocks[n] = windows_and_blocks(
                s.trajectories, w, length, block_frames=block_frames
            )
    return SpaceItems(recipe, w, ref, test, test_blocks, train, items, blocks)


@dataclass(frozen=True)
class TaskContext:
    """What every (space, fit seed) task of one evaluation shares.

    Attributes
    ----------
    seeds
        The named seed streams.
    fit_seeds
        The fit seeds (shared by every system).
    matched_n
        Items each system is scored with.
    unit_length, rate_hz, joints
        Frames per unit, frame rate (Hz) and joint names of the data.
    lower, upper
        (J,) joint limits, rad.
    """

    seeds: SeedStreams
    fit_seeds: tuple[int, ...]
    matched_n: int
    unit_length: int
    rate_hz: float
    joints: tuple[str, ...]
    lower: F64
    upper: F64


@dataclass(eq=False)
class SpaceRunner:
    """Builds and runs the tasks of every space, remembering fitted spaces and failures.

    ``fitted`` keeps this evaluation's fits (the ranking spaces' second pass reuses them);
    ``fit_cache`` (optional) keeps them across folds, whose reference is the same; ``errors``
    collects, per space, the first error a task met.
    """

    context: TaskContext
    spaces: Mapping[str, SpaceItems]
    map_fn: Callable[..., Iterable[Any]]
    progress: ProgressFn
    fit_cache: FitCache | None
    errors: dict[str, str]
    fitted: dict[tuple[str, int], Any] = field(default_factory=dict)
    keys: dict[tuple[str, int], tuple[str, ...]] = field(default_factory=dict)

    def tasks(self, names: Sequence[str], draws: int, battery: bool) -> list[SpaceTask]:
        """One task per space of ``names`` and fit seed (one for a deterministic space)."""
        c = self.context
        out: list[SpaceTask] = []
        for s in names:
            it = self.spaces[s]
            picks = {
                n: matched_sample(c.seeds.matched, x.shape[0], c.matched_n)
                for n, x in it.systems.items()
            }
            # a space whose fit uses no random numbers gives the same features for every fit
            # seed: fitted once
            n_fits = 1 if getattr(it.recipe, "deterministic", False) else len(c.fit_seeds)
            ref_hash = hashlib.sha256(np.ascontiguousarray(it.reference).tobytes()).hexdigest()
            for f, fit_seed in enumerate(c.fit_seeds[:n_fits]):
                self.keys[(s, f)] = (s, repr(it.recipe), str(int(fit_seed)), ref_hash)
                out.append(self._task(s, it, f, int(fit_seed), picks, draws, battery))
        return out

    def _task(
        self,
        s: str,
        it: SpaceItems,
        f: int,
        fit_seed: int,
        picks: Mapping[str, I64],
        draws: int,
        battery: bool,
    ) -> SpaceTask:
        c = self.context
        known = self.fitted.get((s, f))
        if known is None and self.fit_cache is not None:
            known = self.fit_cache.get(self.keys[(s, f)])
        return SpaceTask(
            space_name=s, recipe=it.recipe, fit_index=f, fit_seed=fit_seed,
            reference=it.reference, test=it.test, train=it.train,
            systems={n: x[picks[n]] for n, x in it.systems.items()},
            test_blocks=it.test_blocks,
            system_blocks={n: b[picks[n]] for n, b in it.blocks.items()},
            n_boot=draws, boot_seed=c.seeds.bootstrap, battery=battery,
            item_shape=(it.window or c.unit_length, len(c.joints)), lower=c.lower, upper=c.upper,
            sanity_seed=c.seeds.sanity, rate_hz=c.rate_hz, joints=c.joints, fitted=known,
        )  # fmt: skip

    def run(self, tasks: list[SpaceTask], what: str) -> dict[str, list[SpaceTaskResult]]:
        """Run ``tasks`` (``what`` names the progress bar); per space, its results in fit order."""
        outs = list(self.progress(self.map_fn(run_space_task, tasks), what, len(tasks)))
        grouped: dict[str, list[SpaceTaskResult]] = {}
        for o in outs:
            grouped.setdefault(o.space_name, []).append(o)
            if o.error is None and o.fitted is not None:
                self.fitted[(o.space_name, o.fit_index)] = o.fitted
                if self.fit_cache is not None:
                    self.fit_cache[self.keys[(o.space_name, o.fit_index)]] = o.fitted
        for s, lst in grouped.items():
            errs = [o.error for o in lst if o.error]
            if errs:
                self.errors[s] = errs[0] or ""
        return {s: sorted(lst, key=lambda o: o.fit_index) for s, lst in grouped.items()}


def summary(values: list[float], boot: F64) -> ScoreSummary:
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


def battery_verdict(results: Sequence[SpaceTaskResult], n_boot: int) -> SanityVerdict:
    """The sanity battery's verdict of one space from its fits' results (means over fits of the
    degradations' scores and of their bootstrap spreads, against the noise floor)."""
    floor = summary([o.floor for o in results], np.mean([o.floor_boot for o in results], axis=0))
    vals = {k: float(np.mean([o.battery[k] for o in results])) for k in DEGRADATIONS}
    ses = {
        k: float(np.mean([o.battery_boot[k] for o in results], axis=0).std(ddof=1))
        for k in DEGRADATIONS
    }
    verdict = judge_battery(
        vals, ses, floor["mean"], floor["ci95"],
        float(np.mean([o.battery["human_train"] for o in results])),
    )  # fmt: skip
    verdict["n_boot"] = n_boot
    return verdict
