"""FGD scoring as pure tasks: one task per (feature space, fit seed).

A task fits the space on the reference with its fit seed, maps the human test part, every system's
matched sample and the battery's degraded copies into it, and computes

- the point FGD of every system (its ``matched_n`` items against the whole test part),
- ``n_boot`` paired block-bootstrap FGDs: draw ``b`` resamples the test part's contiguous
  stretches (blocks, :func:`block_counts`) with one stream shared by every system, and every
  system's matched sample by blocks with a second stream, the same for every system; resampling
  whole stretches keeps the dependence between overlapping windows, so two stretches of one
  person are not called different (an item-wise bootstrap called them so 29 % of the time);
- the noise floor (the first half of the test part in time against the second) with its block
  bootstrap,
- with ``battery=True``, the sanity battery's FGDs (degraded copies of test half A against test
  half B) and their bootstrap standard errors, and the human train part against half B.

Every random draw comes from the seeds in the task, so a task gives the same numbers in any
process: the tasks can be mapped by any executor (``map_fn``) and give identical results.
"""

from __future__ import annotations

import traceback
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gesturedata.evaluation.document import SpaceDiagnostics
from gesturedata.evaluation.sanity import DEGRADATIONS, degrade
from gesturedata.metrics.frechet import frechet_terms
from gesturedata.types import F64, I64

__all__ = [
    "SpaceTask",
    "SpaceTaskResult",
    "block_counts",
    "bootstrap_draws",
    "fd_of_features",
    "frechet_batch",
    "matched_sample",
    "run_space_task",
    "sqrt_psd",
    "time_blocks",
]


def bootstrap_draws(seed: int, n: int, n_boot: int) -> I64:
    """(n_boot, n) indices drawn with replacement from ``range(n)`` by ``default_rng(seed)``."""
    return np.random.default_rng(seed).integers(0, n, size=(n_boot, n), dtype=np.int64)


def time_blocks(n_items: int, block: int) -> I64:
    """(n_items,) block ids of items in time order: ``block`` consecutive items per block
    (the last block takes the remainder; at least 1 item per block)."""
    return (np.arange(n_items, dtype=np.int64) // max(1, int(block))).astype(np.int64)


def block_counts(blocks: I64, n_boot: int, seed: int) -> F64:
    """(n_boot, n) how often each item is drawn in a block bootstrap.

    Draw ``b`` picks as many blocks as there are, with replacement (``default_rng(seed)``), and
    takes every item of each picked block: contiguous stretches are resampled whole, so the
    bootstrap keeps the dependence between neighbouring items (overlapping windows, one gesture
    over several windows) that an item-wise bootstrap would treat as independent evidence.
    Blocks of one item each give the ordinary bootstrap.

    Parameters
    ----------
    blocks
        (n,) block id of every item (any integers; items of one id form one block).
    n_boot
        Draws.
    seed
        Seed of the draws.
    """
    _, inverse = np.unique(blocks, return_inverse=True)
    k = int(inverse.max()) + 1 if inverse.size else 0
    picks = np.random.default_rng(seed).integers(0, max(k, 1), size=(n_boot, k))
    rows = np.repeat(np.arange(n_boot), k)
    per_block = np.bincount(rows * k + picks.ravel(), minlength=n_boot * k).reshape(n_boot, k)
    out: F64 = per_block[:, inverse].astype(np.float64)
    return out


def matched_sample(seed: int, n_items: int, matched_n: int) -> I64:
    """The ``matched_n`` items (without replacement) of a system that it is scored with:
    ``default_rng(seed).permutation(n_items)[:matched_n]`` (sorted)."""
    return np.sort(np.random.default_rng(seed).permutation(n_items)[:matched_n])


def _stats(f: F64) -> tuple[F64, F64]:
    return f.mean(axis=0), np.atleast_2d(np.cov(f, rowvar=False))


def fd_of_features(a: F64, b: F64) -> float:
    """Fréchet distance between Gaussian fits (mean, ``ddof=1`` covariance) of two feature sets."""
    ma, sa = _stats(a)
    mb, sb = _stats(b)
    return frechet_terms(ma, sa, mb, sb).value


def _boot_stats(f: F64, counts: F64) -> tuple[F64, F64]:
    """Means (B, d) and covariances (B, d, d) of the resamples given by ``counts`` (B, n): how
    often each of the n rows of ``f`` is drawn in each resample."""
    n, d = f.shape
    m = counts.sum(axis=1)  # (B,)
    centre = f.mean(axis=0)
    fc = f - centre  # centred first: the moments below then lose no precision to the mean
    mu = counts @ fc / m[:, None]
    outer = (fc[:, :, None] * fc[:, None, :]).reshape(n, d * d)
    s2 = (counts @ outer).reshape(-1, d, d)
    cov = (s2 - m[:, None, None] * mu[:, :, None] * mu[:, None, :]) / (m - 1.0)[:, None, None]
    return mu + centre, 0.5 * (cov + cov.transpose(0, 2, 1))


def index_counts(draws: I64, n: int) -> F64:
    """(B, n) counts of the index draws (B, m) (each row a resample of ``range(n)``)."""
    n_boot, m = draws.shape
    rows = np.repeat(np.arange(n_boot), m)
    counts = np.bincount(rows * n + draws.ravel(), minlength=n_boot * n).reshape(n_boot, n)
    out: F64 = counts.astype(np.float64)
    return out


def frechet_batch(mu1: F64, s1: F64, mu2: F64, s2: F64, *, root1: F64 | None = None) -> F64:
    """Fréchet distances of B pairs of Gaussians at once: (B, d) means, (B, d, d) covariances.

    The formula of :func:`~gesturedata.metrics.frechet_terms` (``|mu1 - mu2|² + Tr S1 + Tr S2
    - 2 Σ sqrt(eig(S1^½ S2 S1^½))``), batched through numpy's stacked ``eigh``; eigenvalues
    negative by round-off count as 0, a distance negative by round-off as 0. ``root1``
    (:func:`sqrt_psd` of ``s1``) may be given when the same ``s1`` is used for several ``s2``.
    """
    root = sqrt_psd(s1) if root1 is None else root1
    inner = root @ s2 @ root
    w = np.linalg.eigvalsh(0.5 * (inner + inner.transpose(0, 2, 1)))
    tr = np.sqrt(np.maximum(w, 0.0)).sum(axis=1)
    diff = mu1 - mu2
    value = (diff * diff).sum(axis=1) + np.trace(s1, axis1=1, axis2=2)
    value = value + np.trace(s2, axis1=1, axis2=2) - 2.0 * tr
    out: F64 = np.maximum(value, 0.0)
    return out


def sqrt_psd(s: F64) -> F64:
    """(B, d, d) symmetric square roots of stacked positive semi-definite matrices (eigenvalues
    negative by round-off count as 0)."""
    w, v = np.linalg.eigh(s)
    out: F64 = (v * np.sqrt(np.maximum(w, 0.0))[:, None, :]) @ v.transpose(0, 2, 1)
    return out


def _boot_fd(test_stats: tuple[F64, F64], f: F64, counts: F64, root: F64 | None = None) -> F64:
    mu_t, cov_t = test_stats
    mu, cov = _boot_stats(f, counts)
    return frechet_batch(mu_t, cov_t, mu, cov, root1=root)


@dataclass(frozen=True, eq=False)
class SpaceTask:
    """Inputs of one (feature space, fit seed) task (all arrays flat: items × values).

    Attributes
    ----------
    space_name, recipe
        The space's name and its :class:`~gesturedata.metrics.FeatureSpace` recipe.
    fit_index, fit_seed
        Which fit and its seed (shared by every system).
    reference, test, train
        Reference items, human test items (in time order), human train items, (N, W*J) rad.
    systems
        Name → the system's matched sample (matched_n, W*J), in time order.
    test_blocks, system_blocks
        Block id of every test item, and of every item of each system's matched sample
        (contiguous stretches resampled whole by the block bootstrap, :func:`block_counts`).
    n_boot, boot_seed
        Bootstrap draws and their seed: the test part's draws come from ``boot_seed``, every
        system's from ``boot_seed + 1`` (the same stream for every system: paired).
    battery
        Run the sanity battery.
    item_shape
        (W, J) of one item.
    lower, upper
        (J,) joint limits (noise clipping, uniform random).
    sanity_seed
        Seed of the degradations.
    rate_hz, joints
        Frame rate (Hz) and joint names of the items (the sine and mirror degradations).
    fitted
        The space already fitted on this reference with this seed (another fold's fit: the
        reference is the same in every fold), or None to fit it here.
    """

    space_name: str
    recipe: Any
    fit_index: int
    fit_seed: int
    reference: F64
    test: F64
    train: F64
    systems: Mapping[str, F64]
    test_blocks: I64
    system_blocks: Mapping[str, I64]
    n_boot: int
    boot_seed: int
    battery: bool
    item_shape: tuple[int, int]
    lower: F64
    upper: F64
    sanity_seed: int
    rate_hz: float = 15.0
    joints: tuple[str, ...] = ()
    fitted: Any = None


@dataclass(frozen=True, eq=False)
class SpaceTaskResult:
    """Outputs of :func:`run_space_task` (``error`` set, the rest empty, when the space failed)."""

    space_name: str
    fit_index: int
    point: dict[str, float] = field(default_factory=dict)
    boot: dict[str, F64] = field(default_factory=dict)
    floor: float = float("nan")
    floor_boot: F64 = field(default_factory=lambda: np.zeros(0))
    battery: dict[str, float] = field(default_factory=dict)
    battery_boot: dict[str, F64] = field(default_factory=dict)
    diagnostics: SpaceDiagnostics = field(default_factory=lambda: SpaceDiagnostics())
    description: dict[str, Any] = field(default_factory=dict)
    error: str | None = None
    fitted: Any = None


class _SpaceFailedError(Exception):
    pass


def _features(fitted: Any, x: F64, what: str, space: str) -> F64:
    f = np.asarray(fitted.transform(x), dtype=np.float64)
    if f.ndim != 2 or f.shape[0] != x.shape[0]:
        raise _SpaceFailedError(
            f"feature space {space!r} returned shape {f.shape} for {x.shape[0]} {what} items; "
            "it must return (N, F)"
        )
    if not np.isfinite(f).all():
        bad = int((~np.isfinite(f).all(axis=1)).sum())
        raise _SpaceFailedError(
            f"feature space {space!r} returned NaN or infinite features for {bad} of "
            f"{x.shape[0]} {what} items"
        )
    return f


def run_space_task(task: SpaceTask) -> SpaceTaskResult:
    """Run one task (module docstring). A failing or NaN-returning space gives a result with
    ``error`` set (reported, not raised), so one plug-in cannot sink the others."""
    from threadpoolctl import threadpool_limits

    try:
        # small matrices (d <= ~50): one BLAS thread; several threads fighting over 2 shared
        # cores made each eigh ~30x slower
        with threadpool_limits(1):
            return _run(task)
    except _SpaceFailedError as err:
        return SpaceTaskResult(task.space_name, task.fit_index, error=str(err))
    except Exception as err:  # a plug-in space may fail in any way: report it
        tb = traceback.format_exception_only(type(err), err)[-1].strip()
        return SpaceTaskResult(
            task.space_name, task.fit_index, error=f"feature space {task.space_name!r}: {tb}"
        )


def _run(task: SpaceTask) -> SpaceTaskResult:
    fitted = task.fitted
    if fitted is None:
        fitted = task.recipe.fit(task.reference, np.random.default_rng(task.fit_seed))
    name = task.space_name
    f_test = _features(fitted, task.test, "test", name)
    n_boot = int(task.n_boot)
    test_boot = _boot_stats(f_test, block_counts(task.test_blocks, n_boot, task.boot_seed))
    test_root = sqrt_psd(test_boot[1])  # shared by every system's draws
    point: dict[str, float] = {}
    boot: dict[str, F64] = {}
    feats: dict[str, F64] = {}
    for sys_name, items in task.systems.items():
        f = _features(fitted, items, sys_name, name)
        feats[sys_name] = f
        point[sys_name] = fd_of_features(f_test, f)
        counts = block_counts(task.system_blocks[sys_name], n_boot, task.boot_seed + 1)
        boot[sys_name] = _boot_fd(test_boot, f, counts, test_root)
    # the noise floor: the first half of the test part (in time) against the second half
    half = f_test.shape[0] // 2
    fa, fb = f_test[:half], f_test[half : 2 * half]
    blocks_a, blocks_b = task.test_blocks[:half], task.test_blocks[half : 2 * half]
    floor = fd_of_features(fa, fb)
    floor_boot = _boot_fd(
        _boot_stats(fa, block_counts(blocks_a, n_boot, task.boot_seed + 2)),
        fb,
        block_counts(blocks_b, n_boot, task.boot_seed + 3),
    )
    battery: dict[str, float] = {}
    battery_boot: dict[str, F64] = {}
    if task.battery:
        battery, battery_boot = _battery(task, fitted, fb, blocks_a, half)
    diagnostics = _posterior_diagnostics(task, fitted)
    return SpaceTaskResult(
        name,
        task.fit_index,
        point,
        boot,
        floor,
        floor_boot,
        battery,
        battery_boot,
        diagnostics,
        dict(fitted.describe()),
        fitted=fitted,
    )


def _battery(
    task: SpaceTask, fitted: Any, fb: F64, blocks_a: I64, half: int
) -> tuple[dict[str, float], dict[str, F64]]:
    """The sanity battery's FGDs and their bootstrap draws (:func:`run_space_task`).

    Degraded copies of test half A against test half B: the same person and sample sizes as the
    noise floor (A against B), so the battery measures what the space sees, not the gap between
    train and test speakers (docs/metrics.md); and the human train part against half B.
    """
    name = task.space_name
    fb_stats = _stats(fb)
    nb = min(int(task.n_boot), 200)
    rng = np.random.default_rng(task.sanity_seed)
    items_a = task.test[:half].reshape(half, *task.item_shape)
    counts_a = block_counts(blocks_a, nb, task.boot_seed + 4)
    battery = {"human_train": float("nan")}  # no train part (split none): not compared
    battery_boot: dict[str, F64] = {}
    if task.train.shape[0]:
        pick = np.random.default_rng(task.sanity_seed).permutation(task.train.shape[0])
        f_train = _features(fitted, task.train[np.sort(pick[:half])], "train", name)
        battery["human_train"] = frechet_terms(*_stats(f_train), *fb_stats).value
    for kind in DEGRADATIONS:
        bad = degrade(
            items_a, kind, lower=task.lower, upper=task.upper, rng=rng,
            rate_hz=task.rate_hz, joints=task.joints,
        )  # fmt: skip
        f_bad = _features(fitted, bad.reshape(half, -1), kind, name)
        battery[kind] = frechet_terms(*_stats(f_bad), *fb_stats).value
        mu, cov = _boot_stats(f_bad, counts_a)
        battery_boot[kind] = frechet_batch(
            mu,
            cov,
            np.broadcast_to(fb_stats[0], mu.shape),
            np.broadcast_to(fb_stats[1], cov.shape),
        )
    return battery, battery_boot


def _posterior_diagnostics(task: SpaceTask, fitted: Any) -> SpaceDiagnostics:
    """How informative a posterior space's features are (empty for other spaces)."""
    if not hasattr(fitted, "posteriors"):
        return {}
    from gesturedata.metrics.feature_spaces import posterior_diagnostics

    pooled = np.concatenate([task.test, *task.systems.values()])
    return {
        "test": posterior_diagnostics(fitted.posteriors(task.test)),
        "systems": {
            s: posterior_diagnostics(fitted.posteriors(x)) for s, x in task.systems.items()
        },
        "all": posterior_diagnostics(fitted.posteriors(pooled)),
    }
