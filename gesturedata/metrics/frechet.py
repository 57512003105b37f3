"""The Fréchet distance between two Gaussians, from feature arrays or from their statistics.

``d^2 = ||mu_1 - mu_2||^2 + Tr(S_1 + S_2 - 2 (S_1 S_2)^{1/2})`` (the 2-Wasserstein distance squared
between N(mu_1, S_1) and N(mu_2, S_2), the formula of FID and FGD).

The trace of ``(S_1 S_2)^{1/2}`` is computed from symmetric matrices only: ``S_1 S_2`` is similar
to ``S_1^{1/2} S_2 S_1^{1/2}``, which is symmetric positive semi-definite, so the trace is the sum
of the square roots of its eigenvalues (``numpy.linalg.eigvalsh``). No ``scipy.linalg.sqrtm``
(which warns on the singular covariances of posteriors and whose ``disp`` argument is deprecated),
no complex round-off to discard. Eigenvalues that are negative only by round-off are clamped to
zero and counted; a clearly negative one means an input was not a covariance, which is an error.

References
----------
M. Heusel et al., "GANs trained by a two time-scale update rule converge to a local Nash
equilibrium", NeurIPS 2017 (FID). Zabala et al. (2022), section 4.1 (FGD).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np
from numpy.typing import ArrayLike

from gesturedata.errors import MetricsError
from gesturedata.types import F64

__all__ = ["FrechetTerms", "frechet_distance", "frechet_distance_from_stats", "frechet_terms"]


#: Relative size (to the largest eigenvalue) below which a negative eigenvalue is round-off.
_ROUNDOFF: Final = 1e-9


@dataclass(frozen=True)
class FrechetTerms:
    """The parts of a Fréchet distance, in squared feature units.

    Attributes
    ----------
    value
        The distance ``mean_term + trace_term`` (clamped at 0 if negative by round-off).
    mean_term
        ``||mu_1 - mu_2||^2``.
    trace_term
        ``Tr(S_1) + Tr(S_2) - 2 Tr((S_1 S_2)^{1/2})``.
    n_clamped
        How many eigenvalues (of ``S_1`` and of ``S_1^{1/2} S_2 S_1^{1/2}``, plus the final value)
        were negative by round-off and set to 0. Eigenvalues below ``D * eps * max`` (numerically
        zero: singular covariances such as those of posteriors) are set to 0 too.
    most_negative
        The most negative of those clamped values (0.0 when none was clamped).
    """

    value: float
    mean_term: float
    trace_term: float
    n_clamped: int
    most_negative: float


def _check_stats(mu: object, sigma: object, which: str) -> tuple[F64, F64]:
    m = np.asarray(mu, dtype=np.float64)
    s = np.asarray(sigma, dtype=np.float64)
    if m.ndim != 1:
        raise MetricsError(f"mu{which} must be 1-D (D,); got shape {m.shape}", field=f"mu{which}")
    if s.shape != (m.size, m.size):
        raise MetricsError(
            f"sigma{which} must have shape ({m.size}, {m.size}) to match mu{which}; got {s.shape}",
            field=f"sigma{which}",
        )
    for name, arr in ((f"mu{which}", m), (f"sigma{which}", s)):
        if not np.isfinite(arr).all():
            raise MetricsError(
                f"{name} has NaN or infinite values; the feature set it came from is not finite",
                field=name,
            )
    scale = max(float(np.abs(s).max(initial=0.0)), np.finfo(np.float64).tiny)
    if np.abs(s - s.T).max(initial=0.0) > 1e-8 * scale:
        raise MetricsError(
            f"sigma{which} is not symmetric (largest asymmetry "
            f"{np.abs(s - s.T).max():.3g}); pass a covariance matrix",
            field=f"sigma{which}",
        )
    return m, 0.5 * (s + s.T)


def _clamp(values: F64, name: str) -> tuple[F64, int, float]:
    """Clamp round-off negatives of PSD eigenvalues; error on clearly negative ones."""
    scale = max(float(np.abs(values).max(initial=0.0)), np.finfo(np.float64).tiny)
    negative = values < 0.0
    lowest = float(values.min(initial=0.0))
    if lowest < -_ROUNDOFF * scale:
        raise MetricsError(
            f"{name} has eigenvalue {lowest:.3g} (largest magnitude {scale:.3g}); it is not "
            "positive semi-definite, so it is not a covariance matrix",
            field=name,
            value=lowest,
        )
    # Below ``D * eps * max`` an eigenvalue is not resolved (numerical null space); its square
    # root would otherwise add up to sqrt(eps)-sized errors, so it is set to 0 as well.
    floor = values.size * np.finfo(np.float64).eps * scale
    return np.where(values < floor, 0.0, values), int(negative.sum()), min(lowest, 0.0)


def frechet_terms(
    mu1: ArrayLike, sigma1: ArrayLike, mu2: ArrayLike, sigma2: ArrayLike
) -> FrechetTerms:
    """The Fréchet distance between N(mu1, sigma1) and N(mu2, sigma2), with its parts.

    Parameters
    ----------
    mu1, mu2
        Means, shape (D,), feature units.
    sigma1, sigma2
        Covariances, shape (D, D), squared feature units; symmetric positive semi-definite
        (singular is fine).

    Raises
    ------
    MetricsError
        Mismatched shapes, non-finite inputs, a non-symmetric or clearly indefinite covariance, or
        a non-finite result (the reason is in the message).
    """
    m1, s1 = _check_stats(mu1, sigma1, "1")
    m2, s2 = _check_stats(mu2, sigma2, "2")
    if m1.shape != m2.shape:
        raise MetricsError(
            f"the two feature sets have different dimensions ({m1.size} and {m2.size})",
            field="mu2",
        )
    w1, v1 = np.linalg.eigh(s1)
    w1, n1, low1 = _clamp(w1, "sigma1")
    root1 = (v1 * np.sqrt(w1)) @ v1.T
    inner = root1 @ s2 @ root1
    w, n2, low2 = _clamp(
        np.linalg.eigvalsh(0.5 * (inner + inner.T)), "sigma1^1/2 sigma2 sigma1^1/2"
    )
    diff = m1 - m2
    with np.errstate(over="ignore", invalid="ignore"):  # overflow is reported just below
        mean_term = float(diff @ diff)
        trace_term = float(np.trace(s1) + np.trace(s2) - 2.0 * np.sqrt(w).sum())
    value = mean_term + trace_term
    if not np.isfinite(value):
        raise MetricsError(
            f"the Fréchet distance is not finite (mean term {mean_term}, trace term "
            f"{trace_term}); the features overflow: rescale them",
            field="frechet_distance",
        )
    n3, low3 = 0, 0.0
    if value < 0.0:
        scale = max(float(np.trace(s1) + np.trace(s2)) + mean_term, np.finfo(np.float64).tiny)
        if value < -_ROUNDOFF * scale:
            raise MetricsError(
                f"the Fréchet distance came out negative ({value:.3g}) beyond round-off",
                field="frechet_distance",
                value=value,
            )
        n3, low3, value = 1, value, 0.0
    return FrechetTerms(
        value=value,
        mean_term=mean_term,
        trace_term=trace_term,
        n_clamped=n1 + n2 + n3,
        most_negative=min(low1, low2, low3),
    )


def frechet_distance_from_stats(
    mu1: ArrayLike, sigma1: ArrayLike, mu2: ArrayLike, sigma2: ArrayLike
) -> float:
    """The Fréchet distance (squared feature units) between two Gaussians.

    See :func:`frechet_terms` for the parameters and errors.
    """
    return frechet_terms(mu1, sigma1, mu2, sigma2).value


def _feature_stats(x: object, name: str) -> tuple[F64, F64]:
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim != 2:
        raise MetricsError(f"{name} must be 2-D (N, D) features; got shape {arr.shape}", field=name)
    if arr.shape[0] < 2:
        raise MetricsError(
            f"{name} has {arr.shape[0]} rows; a covariance needs at least 2", field=name
        )
    if not np.isfinite(arr).all():
        rows = np.flatnonzero(~np.isfinite(arr).all(axis=1))
        raise MetricsError(
            f"{name} has NaN or infinite values in rows {rows[:5].tolist()}", field=name
        )
    return arr.mean(axis=0), np.atleast_2d(np.cov(arr, rowvar=False))


def frechet_distance(a: ArrayLike, b: ArrayLike) -> float:
    """The Fréchet distance between Gaussian fits of two feature sets.

    Parameters
    ----------
    a, b
        Features, shapes (N, D) and (M, D), N, M >= 2 (covariances with ``N - 1`` normalisation).

    Returns
    -------
    float
        ``||mu_a - mu_b||^2 + Tr(S_a + S_b - 2 (S_a S_b)^{1/2})``, squared feature units.
    """
    mu_a, s_a = _feature_stats(a, "a")
    mu_b, s_b = _feature_stats(b, "b")
    if mu_a.shape != mu_b.shape:
        raise MetricsError(
            f"a has {mu_a.size} features and b {mu_b.size}; they must be in the same space",
            field="b",
        )
    return frechet_terms(mu_a, s_a, mu_b, s_b).value
