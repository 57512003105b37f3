"""The sanity battery: does a feature space see motion get worse?

Each degradation turns half A of the human test items (units or windows, (N, W, J) radians) into
a worse copy, scored against the other half B; a feature space fit to rank systems must score
every copy further than the noise floor (A against B, undegraded) by more than the copy's own
standard error, and must score Gaussian noise monotonically worse as it grows.

Why against the other half and not against the train part: under a by-speaker split the train
speakers differ from the test speaker, and noise that widens the test distribution moves it
*towards* a wider train distribution — on the demo data every space's FGD against the train part
fell with noise (posvel 263 → 254 → 222 → 160 → 98 for 0 → 0.2 rad), which says nothing about the
space. Against half B only the degradation differs.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from typing import Any, Final

import numpy as np
from numpy.typing import NDArray

__all__ = ["DEGRADATIONS", "NOISE_LEVELS", "degrade", "judge_battery"]

F64 = NDArray[np.float64]

NOISE_LEVELS: Final = (0.02, 0.05, 0.1, 0.2)
DEGRADATIONS: Final = (
    *(f"noise_{s:g}" for s in NOISE_LEVELS),
    "shuffled_poses",
    "frozen_first_pose",
    "mean_pose",
    "uniform_random",
)


def degrade(items: F64, kind: str, *, lower: F64, upper: F64, rng: np.random.Generator) -> F64:
    """A degraded copy of ``items`` (N, W, J): see :data:`DEGRADATIONS`.

    ``noise_S``: Gaussian noise of S rad on every value, clipped to the joint limits;
    ``shuffled_poses``: the W poses of each item in a random order; ``frozen_first_pose``: each
    item holds its first pose; ``mean_pose``: every pose is the mean pose of all items;
    ``uniform_random``: values uniform within the joint limits.
    """
    n, w, _j = items.shape
    if kind.startswith("noise_"):
        sigma = float(kind.removeprefix("noise_"))
        return np.clip(items + rng.normal(0.0, sigma, size=items.shape), lower, upper)
    if kind == "shuffled_poses":
        order = np.argsort(rng.random((n, w)), axis=1)
        return np.take_along_axis(items, order[:, :, None], axis=1)
    if kind == "frozen_first_pose":
        return np.repeat(items[:, :1, :], w, axis=1)
    if kind == "mean_pose":
        return np.broadcast_to(items.mean(axis=(0, 1)), items.shape).copy()
    if kind == "uniform_random":
        return rng.uniform(lower, upper, size=items.shape)
    raise ValueError(f"unknown degradation {kind!r}")


def judge_battery(
    values: Mapping[str, float], errors: Mapping[str, float], floor: float, human_train: float
) -> dict[str, Any]:
    """Pass or fail a space on the battery's values.

    Parameters
    ----------
    values, errors
        Degradation → FGD against test half B, and its bootstrap standard error.
    floor
        FGD of two disjoint halves of the human test part.
    human_train
        FGD of the human train part (same size) against half B, for comparison.

    Returns
    -------
    dict
        Every value, ``noise_floor``, ``standard_errors``, ``monotonic_in_noise``,
        ``above_floor`` (per degradation), ``failed`` (the reasons) and ``passed``.
    """
    noise = [values[f"noise_{s:g}"] for s in NOISE_LEVELS]
    monotonic = all(a < b for a, b in itertools.pairwise(noise))
    above = {k: bool(values[k] - errors[k] > floor) for k in DEGRADATIONS}
    failed = [] if monotonic else ["FGD does not rise monotonically with the noise level"]
    failed += [
        f"{k}: {values[k]:.4g} is not above the noise floor {floor:.4g} by its standard error "
        f"{errors[k]:.2g}"
        for k, ok in above.items()
        if not ok
    ]
    return {
        **{k: float(values[k]) for k in DEGRADATIONS},
        "noise_floor": float(floor),
        "human_train": float(human_train),
        "worse_than_human_train": {k: bool(values[k] > human_train) for k in DEGRADATIONS},
        "standard_errors": {k: float(errors[k]) for k in DEGRADATIONS},
        "monotonic_in_noise": monotonic,
        "above_floor": above,
        "failed": failed,
        "passed": not failed,
    }
