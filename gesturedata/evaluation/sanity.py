"""The sanity battery: does a feature space see motion get worse, and does it rank real people
above motion that is plainly not a person's?

Each degradation turns half A of the human test items (windows, (N, W, J) radians) into a worse
copy, scored against the other half B (the two halves are split in time: A is the first half of
the test part, B the second, so that the floor is the distance between two stretches of one
person's talk, not between interleaved near-copies). A space is fit to rank systems when

1. every *gross* degradation (:data:`GROSS`: a frozen first pose, the mean pose, Gaussian noise of
   0.05 rad and more, poses shuffled within windows, a sine wave at the human's per-joint
   amplitude, uniform random values) scores further from half B than real human motion of other
   people (the human train part, same number of items) does — a space in which a statue beats a
   person cannot rank gesture generators;
2. every degradation, the *subtle* ones included (:data:`SUBTLE`: time-reversed windows, the
   left and right arms swapped, noise of 0.01 rad), scores above the noise floor (A against B)
   beyond the floor's 95 % interval;
3. the score rises monotonically with the noise level.

Why against the other half and not against the train part: under a by-speaker split the train
speakers differ from the test speaker, and noise that widens the test distribution can move it
*towards* a wider train distribution; against half B only the degradation differs.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from typing import Final, cast

import numpy as np
from numpy.typing import NDArray

from gesturedata.evaluation.document import SanityVerdict
from gesturedata.types import F64

__all__ = [
    "DEGRADATIONS",
    "GROSS",
    "NOISE_LEVELS",
    "SINE_HZ",
    "SUBTLE",
    "degrade",
    "judge_battery",
    "mirror_map",
]


NOISE_LEVELS: Final = (0.01, 0.02, 0.05, 0.1, 0.2)
#: Frequency of the ``sine`` degradation, Hz.
SINE_HZ: Final = 0.5
DEGRADATIONS: Final = (
    *(f"noise_{s:g}" for s in NOISE_LEVELS),
    "time_reversed",
    "lr_swapped",
    "shuffled_poses",
    "sine",
    "frozen_first_pose",
    "mean_pose",
    "uniform_random",
)
#: Degradations that must score worse than real motion of other people.
GROSS: Final = (
    "frozen_first_pose",
    "mean_pose",
    "noise_0.05",
    "noise_0.1",
    "noise_0.2",
    "shuffled_poses",
    "sine",
    "uniform_random",
)
#: Degradations that need only score above the noise floor beyond its 95 % interval.
SUBTLE: Final = ("time_reversed", "lr_swapped", "noise_0.01", "noise_0.02")


def mirror_map(joints: Sequence[str]) -> tuple[NDArray[np.int64], F64]:
    """The left/right mirror of a pose: ``mirrored[:, i] = sign[i] * q[:, source[i]]``.

    Every ``L*`` joint takes its ``R*`` partner's value and vice versa; roll and yaw angles change
    sign under a mirror in the sagittal plane (``LShoulderRoll`` ↔ ``-RShoulderRoll``,
    ``HeadYaw`` → ``-HeadYaw``), pitch angles and hand openings do not.

    Parameters
    ----------
    joints
        Joint names (Pepper's and NAO's naming).

    Returns
    -------
    source
        (J,) index of the joint each column is taken from.
    sign
        (J,) ±1.
    """
    index = {n: i for i, n in enumerate(joints)}
    source = np.arange(len(joints), dtype=np.int64)
    sign = np.ones(len(joints))
    for i, name in enumerate(joints):
        if name[:1] in ("L", "R") and name[1:2].isupper():
            partner = ("R" if name[0] == "L" else "L") + name[1:]
            if partner in index:
                source[i] = index[partner]
        if "Roll" in name or "Yaw" in name:
            sign[i] = -1.0
    return source, sign


def degrade(
    items: F64,
    kind: str,
    *,
    lower: F64,
    upper: F64,
    rng: np.random.Generator,
    rate_hz: float = 15.0,
    joints: Sequence[str] = (),
) -> F64:
    """A degraded copy of ``items`` (N, W, J) radians: see :data:`DEGRADATIONS`.

    ``noise_S``: Gaussian noise of S rad on every value, clipped to the joint limits;
    ``time_reversed``: each item's W poses in reverse order; ``lr_swapped``: the left and right
    arms exchanged (:func:`mirror_map`, clipped to the limits); ``shuffled_poses``: the W poses
    of each item in a random order; ``sine``: per joint a :data:`SINE_HZ` sine wave about the
    items' mean with the items' amplitude (√2 × the standard deviation over all poses), a random
    phase per item and joint; ``frozen_first_pose``: each item holds its first pose;
    ``mean_pose``: every pose is the mean pose of all items; ``uniform_random``: values uniform
    within the joint limits.

    Parameters
    ----------
    items
        (N, W, J) windows, rad.
    kind
        One of :data:`DEGRADATIONS`.
    lower, upper
        (J,) joint limits, rad.
    rng
        Every random choice.
    rate_hz
        Frame rate of the items, Hz (``sine``).
    joints
        Joint names (``lr_swapped``).
    """
    n, w, j = items.shape
    if kind.startswith("noise_"):
        sigma = float(kind.removeprefix("noise_"))
        return np.clip(items + rng.normal(0.0, sigma, size=items.shape), lower, upper)
    if kind == "time_reversed":
        return items[:, ::-1, :].copy()
    if kind == "lr_swapped":
        if len(joints) != j:
            raise ValueError(f"lr_swapped needs the {j} joint names, got {len(joints)}")
        source, sign = mirror_map(joints)
        return np.clip(items[:, :, source] * sign, lower, upper)
    if kind == "shuffled_poses":
        order = np.argsort(rng.random((n, w)), axis=1)
        return np.take_along_axis(items, order[:, :, None], axis=1)
    if kind == "sine":
        mean = items.mean(axis=(0, 1))
        amp = np.sqrt(2.0) * items.std(axis=(0, 1))
        t = np.arange(w) / float(rate_hz)
        phase = rng.uniform(0.0, 2.0 * np.pi, size=(n, 1, j))
        wave = np.sin(2.0 * np.pi * SINE_HZ * t[None, :, None] + phase)
        sine: F64 = np.clip(mean + amp * wave, lower, upper)
        return sine
    if kind == "frozen_first_pose":
        return np.repeat(items[:, :1, :], w, axis=1)
    if kind == "mean_pose":
        return np.broadcast_to(items.mean(axis=(0, 1)), items.shape).copy()
    if kind == "uniform_random":
        return rng.uniform(lower, upper, size=items.shape)
    raise ValueError(f"unknown degradation {kind!r}")


def judge_battery(
    values: Mapping[str, float],
    errors: Mapping[str, float],
    floor: float,
    floor_ci95: Sequence[float],
    human_train: float,
) -> SanityVerdict:
    """Pass or fail a space on the battery's values (module docstring).

    Parameters
    ----------
    values, errors
        Degradation → FGD against test half B, and its bootstrap standard error.
    floor, floor_ci95
        FGD of the two halves of the human test part, and its 95 % (block-bootstrap) interval.
    human_train
        FGD of the human train part (other people, as many items as half A) against half B;
        NaN when there is no train part (split ``none``): the gross degradations are then
        judged against the noise floor only (``worse_than_human_train`` all True, and
        ``not_judged`` says why).

    Returns
    -------
    SanityVerdict
        Every value, ``noise_floor``, ``noise_floor_ci95``, ``human_train``,
        ``worse_than_human_train`` and ``above_floor`` (per degradation), ``standard_errors``,
        ``monotonic_in_noise``, ``failed`` (the reasons, in words) and ``passed``.
    """
    hi = float(floor_ci95[1])
    noise = [values[f"noise_{s:g}"] for s in NOISE_LEVELS]
    monotonic = all(a < b for a, b in itertools.pairwise(noise))
    above = {k: bool(values[k] > hi) for k in DEGRADATIONS}
    compared = bool(np.isfinite(human_train))
    worse = {k: bool(values[k] > human_train) or not compared for k in DEGRADATIONS}
    failed = [] if monotonic else ["the FGD does not rise monotonically with the noise level"]
    failed += [
        f"{k.replace('_', ' ')} ({values[k]:.4g}) scores closer to the test speaker than real "
        f"motion of other people (human train part, {human_train:.4g})"
        for k in GROSS
        if not worse[k]
    ]
    failed += [
        f"{k.replace('_', ' ')} ({values[k]:.4g}) is within the noise floor's 95 % interval "
        f"(floor {floor:.4g}, up to {hi:.4g})"
        for k in DEGRADATIONS
        if not above[k]
    ]
    # SanityVerdict names every degradation of DEGRADATIONS (tests/evaluation/test_document.py)
    verdict = cast(SanityVerdict, {k: float(values[k]) for k in DEGRADATIONS})
    verdict["noise_floor"] = float(floor)
    verdict["noise_floor_ci95"] = [float(floor_ci95[0]), hi]
    verdict["human_train"] = float(human_train)
    verdict["worse_than_human_train"] = worse
    verdict["above_floor"] = above
    verdict["standard_errors"] = {k: float(errors[k]) for k in DEGRADATIONS}
    verdict["monotonic_in_noise"] = monotonic
    verdict["gross"] = list(GROSS)
    verdict["subtle"] = list(SUBTLE)
    verdict["failed"] = failed
    verdict["passed"] = not failed
    if not compared:
        verdict["not_judged"] = ["worse than other people: no train part (split none)"]
    return verdict
