"""Fréchet Gesture Distance: feature spaces fitted on a reference set, and FGD with repeats.

Zabala et al. (2022) (section 4.1) builds the FGD like FID, with a Gaussian mixture fitted on an
independent reference set (robot animations) in the role of Inception: the feature of a unit is its
vector of posterior component probabilities. Those sum to one, so their covariance is singular (rank
K - 1); :class:`GMMPosteriorSpace` projects them onto an orthonormal basis of the sum-to-zero
subspace (K x (K - 1)), which leaves the Fréchet distance unchanged (it is invariant under
orthonormal maps) and removes the singular direction. Dropping a component instead is not an
orthonormal map of the posteriors' affine hull and changes the value. :class:`RawSpace` uses the
units themselves (GENEA reports both). Any object with ``fit(reference, rng)`` returning something
with ``transform(X)`` and ``describe()`` plugs in (see :class:`FeatureSpace`).

Inputs are units flattened to (N, L*J) (joint angles in radians, L poses of J joints), or (N, L, J)
arrays, which are flattened here.

References
----------
Zabala et al. (2022), "Modeling and evaluating beat gestures for social robots", section 4.1 and
Table 2.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any, Final

import numpy as np
from numpy.typing import ArrayLike

from gesturedata.errors import MetricsError
from gesturedata.metrics.feature_spaces import (
    FeatureSpace,
    FittedSpace,
    GMMPosteriorSpace,
    RawSpace,
    sum_to_zero_basis,
)
from gesturedata.metrics.frechet import (
    FrechetTerms,
    frechet_distance,
    frechet_distance_from_stats,
    frechet_terms,
)
from gesturedata.types import F64

__all__ = [
    "FGDResult",
    "FeatureSpace",
    "FittedSpace",
    "FrechetTerms",
    "GMMPosteriorSpace",
    "RawSpace",
    "fgd",
    "frechet_distance",
    "frechet_distance_from_stats",
    "frechet_terms",
    "sum_to_zero_basis",
]


_CACHE_SIZE: Final = 32
_fitted_cache: OrderedDict[tuple[object, str, int], FittedSpace] = OrderedDict()


@dataclass(frozen=True)
class FGDResult:
    """FGD over repeats.

    Attributes
    ----------
    mean, std
        Mean and sample standard deviation (``ddof=1``; NaN for a single repeat) of ``values``,
        in squared feature units (dimensionless for posteriors).
    values
        The FGD of every repeat.
    parameters
        Everything the value depends on (JSON-able): the feature space and its parameters
        (``K``, ``covariance_type``, ``feature_dim``), ``n_real``, ``n_generated``,
        ``n_reference``, ``unit_length``, ``sample_size``, ``repeats``, ``seed``, ``repeated``
        (what changes between repeats) and ``per_repeat`` (seeds and fit diagnostics).
    """

    mean: float
    std: float
    values: tuple[float, ...]
    parameters: dict[str, Any] = field(default_factory=dict)


def _as_units(x: ArrayLike, name: str) -> tuple[F64, int | None]:
    arr = np.asarray(x, dtype=np.float64)
    length = None
    if arr.ndim == 3:
        length = int(arr.shape[1])
        arr = arr.reshape(arr.shape[0], -1)
    if arr.ndim != 2:
        raise MetricsError(
            f"{name} must be units (N, L*J) or (N, L, J); got shape {arr.shape}", field=name
        )
    if arr.shape[0] < 2:
        raise MetricsError(f"{name} has {arr.shape[0]} units; FGD needs at least 2", field=name)
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        raise MetricsError(
            f"{name} has {int(bad.sum())} units with NaN or infinite values (first: "
            f"{np.flatnonzero(bad)[:5].tolist()}); drop or repair them first",
            field=name,
        )
    return np.ascontiguousarray(arr), length


def _check_fgd_inputs(
    real: ArrayLike,
    generated: ArrayLike,
    reference: ArrayLike,
    repeats: int,
    sample_size: int | None,
) -> tuple[F64, F64, F64, int | None]:
    r, len_r = _as_units(real, "real")
    g, len_g = _as_units(generated, "generated")
    ref, len_ref = _as_units(reference, "reference")
    dims = {"real": r.shape[1], "generated": g.shape[1], "reference": ref.shape[1]}
    if len(set(dims.values())) != 1:
        raise MetricsError(
            f"unit sizes differ: {dims} values per unit; all three sets need the same joints "
            "and unit length",
            field="generated",
            value=dims,
        )
    lengths = {v for v in (len_r, len_g, len_ref) if v is not None}
    if len(lengths) > 1:
        raise MetricsError(f"unit lengths differ: {sorted(lengths)} poses", field="unit_length")
    if not isinstance(repeats, int) or repeats < 1:
        raise MetricsError(f"repeats={repeats!r} is invalid: give an integer >= 1", field="repeats")
    if sample_size is not None and not 2 <= sample_size <= min(len(r), len(g)):
        raise MetricsError(
            f"sample_size={sample_size} must be between 2 and min(n_real, n_generated) = "
            f"{min(len(r), len(g))}",
            field="sample_size",
        )
    return r, g, ref, lengths.pop() if lengths else None


def _resolve_space(space: FeatureSpace | str) -> FeatureSpace:
    if isinstance(space, str):
        named: dict[str, FeatureSpace] = {
            "gmm": GMMPosteriorSpace(),
            "gmm_posterior": GMMPosteriorSpace(),
            "raw": RawSpace(),
        }
        if space not in named:
            raise MetricsError(
                f"space={space!r} is unknown: use 'gmm_posterior' (alias 'gmm'), 'raw' or a "
                "FeatureSpace"
            )
        return named[space]
    if not isinstance(space, FeatureSpace):
        raise MetricsError(
            f"space {space!r} has no fit(reference, rng) and describe(): it is not a FeatureSpace"
        )
    return space


def _fitted(space: FeatureSpace, reference: F64, seed: int) -> FittedSpace:
    """Fit ``space`` on ``reference`` with ``seed``; the built-in (frozen) spaces reuse a fit made
    with equal parameters, reference and seed (so systems compared one call at a time share it)."""
    if not isinstance(space, GMMPosteriorSpace | RawSpace):
        return space.fit(reference, np.random.default_rng(seed))
    digest = hashlib.sha1(reference.tobytes(), usedforsecurity=False)
    digest.update(repr(reference.shape).encode())
    key = (space, digest.hexdigest(), seed)
    if key in _fitted_cache:
        _fitted_cache.move_to_end(key)
        return _fitted_cache[key]
    fitted = space.fit(reference, np.random.default_rng(seed))
    _fitted_cache[key] = fitted
    while len(_fitted_cache) > _CACHE_SIZE:
        _fitted_cache.popitem(last=False)
    return fitted


def fgd(
    real: ArrayLike,
    generated: ArrayLike,
    *,
    reference: ArrayLike,
    space: FeatureSpace | str = "gmm",
    repeats: int = 10,
    seed: int = 0,
    sample_size: int | None = None,
) -> FGDResult:
    """Fréchet Gesture Distance between real and generated units, in a space fitted on a reference.

    Each repeat ``i`` draws two seeds from ``numpy.random.default_rng(seed)``: ``fit_seed`` fits
    the feature space on ``reference`` (for the GMM space: the mixture's initialisation), and
    ``draw_seed`` draws the units compared: with ``sample_size=None`` a bootstrap resample (with
    replacement, ``n_generated`` units) of the generated units against all real units; with
    ``sample_size=n`` a subsample of ``n`` units without replacement from each of real and
    generated. The FGD is the Fréchet distance between Gaussian fits of the two feature sets.

    Parameters
    ----------
    real, generated, reference
        Units (N, L*J) or (N, L, J), joint angles in radians, all with the same joints and length.
    space
        A :class:`FeatureSpace`, ``"gmm"`` (``GMMPosteriorSpace()``: K = 16, full covariance) or
        ``"raw"``.
    repeats
        Number of repeats (>= 1).
    seed
        Seed of the repeats' seeds (recorded per repeat in ``parameters["per_repeat"]``).
    sample_size
        See above.

    Returns
    -------
    FGDResult
        Mean, standard deviation and values over repeats, with every parameter.

    References
    ----------
    Zabala et al. (2022), section 4.1 and Table 2 (E ± σ of the FGD).
    """
    r, g, ref, unit_length = _check_fgd_inputs(real, generated, reference, repeats, sample_size)
    recipe = _resolve_space(space)
    seeds = np.random.default_rng(seed).integers(0, 2**31 - 1, size=(repeats, 2))
    values: list[float] = []
    per_repeat: list[dict[str, Any]] = []
    desc: dict[str, Any] = {}
    for fit_seed, draw_seed in seeds.tolist():
        fitted = _fitted(recipe, ref, int(fit_seed))
        draw = np.random.default_rng(int(draw_seed))
        if sample_size is None:
            real_units, gen_units = r, g[draw.integers(0, len(g), size=len(g))]
        else:
            real_units = r[draw.choice(len(r), size=sample_size, replace=False)]
            gen_units = g[draw.choice(len(g), size=sample_size, replace=False)]
        f_real, f_gen = fitted.transform(real_units), fitted.transform(gen_units)
        terms = frechet_terms(
            f_real.mean(axis=0),
            np.atleast_2d(np.cov(f_real, rowvar=False)),
            f_gen.mean(axis=0),
            np.atleast_2d(np.cov(f_gen, rowvar=False)),
        )
        values.append(terms.value)
        described = fitted.describe()
        info = {k: v for k, v in described.items() if k.startswith("gmm_")}
        desc = {k: v for k, v in described.items() if not k.startswith("gmm_")}
        per_repeat.append(
            {
                "fit_seed": int(fit_seed),
                "draw_seed": int(draw_seed),
                "value": terms.value,
                "n_clamped": terms.n_clamped,
                **info,
            }
        )
    arr = np.asarray(values)
    what = (
        "bootstrap resample of the generated units (all real units kept)"
        if sample_size is None
        else f"subsample of {sample_size} units from each of real and generated"
    )
    if desc.get("kind") == "gmm_posteriors":
        what = f"GMM fit seed and {what}"
    parameters: dict[str, Any] = {
        "space": desc,
        "K": desc.get("n_components"),
        "covariance_type": desc.get("covariance_type"),
        "feature_dim": desc.get("feature_dim"),
        "n_real": len(r),
        "n_generated": len(g),
        "n_reference": len(ref),
        "unit_size": int(r.shape[1]),
        "unit_length": unit_length,
        "sample_size": sample_size,
        "repeats": repeats,
        "seed": seed,
        "repeated": what,
        "per_repeat": per_repeat,
    }
    return FGDResult(
        mean=float(arr.mean()),
        std=float(arr.std(ddof=1)) if repeats > 1 else float("nan"),
        values=tuple(values),
        parameters=parameters,
    )
