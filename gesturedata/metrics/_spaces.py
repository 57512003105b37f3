"""Feature spaces for the Fréchet Gesture Distance: GMM posteriors (sum-to-zero projection), raw.

A feature space is a recipe (:class:`FeatureSpace`: ``fit(reference, rng)``, ``describe()``) whose
``fit`` returns a fitted extractor (:class:`FittedSpace`: ``transform(X) -> (N, F)``,
``describe()``). Units come in as (N, L*J) float64 arrays (joint angles in radians).

References
----------
Seed 000: Zabala et al., "Modeling and evaluating beat gestures for social robots", section 4.1
(GMM posteriors as the features of the FGD, the GMM fitted on Choregraphe animations).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from gesturedata.errors import MetricsError
from gesturedata.metrics.gmm import GaussianMixture

__all__ = ["FeatureSpace", "FittedSpace", "GMMPosteriorSpace", "RawSpace", "sum_to_zero_basis"]

F64 = NDArray[np.float64]


@runtime_checkable
class FittedSpace(Protocol):
    """A feature extractor fitted on a reference set."""

    def transform(self, X: F64) -> F64:
        """Features (N, F) of units (N, L*J)."""
        ...

    def describe(self) -> dict[str, Any]:
        """JSON-able description (kind, parameters, feature dimension)."""
        ...


@runtime_checkable
class FeatureSpace(Protocol):
    """A recipe for a feature extractor: ``fit(reference, rng)`` returns a :class:`FittedSpace`."""

    def fit(self, reference: F64, rng: np.random.Generator) -> FittedSpace:
        """Fit on reference units (N, L*J); every random choice from ``rng``."""
        ...

    def describe(self) -> dict[str, Any]:
        """JSON-able description of the recipe (its parameters)."""
        ...


def sum_to_zero_basis(k: int) -> F64:
    """Orthonormal basis (K, K-1) of ``{p : sum(p) = 0}`` (normalised Helmert contrasts).

    Column ``j`` (0-based) is ``(1, ..., 1, -(j+1), 0, ..., 0) / sqrt((j+1)(j+2))`` with ``j + 1``
    leading ones; the columns are orthonormal and orthogonal to the all-ones vector.
    """
    if k < 2:
        raise MetricsError(f"a sum-to-zero basis needs K >= 2 components, got {k}", field="K")
    basis = np.zeros((k, k - 1))
    for j in range(k - 1):
        basis[: j + 1, j] = 1.0
        basis[j + 1, j] = -(j + 1.0)
        basis[:, j] /= np.sqrt((j + 1.0) * (j + 2.0))
    return basis


@dataclass(frozen=True)
class _FittedPosteriors:
    model: GaussianMixture
    basis: F64
    info: dict[str, Any]

    def transform(self, X: F64) -> F64:
        projected: F64 = self.model.predict_proba(X) @ self.basis
        return projected

    def describe(self) -> dict[str, Any]:
        return dict(self.info)


@dataclass(frozen=True)
class GMMPosteriorSpace:
    """Posteriors of a Gaussian mixture fitted on the reference, on the sum-to-zero subspace.

    Parameters
    ----------
    n_components, covariance_type, reg_covar, tol, max_iter, n_init, init_params
        Of the :class:`~gesturedata.metrics.GaussianMixture` fitted on the reference units
        (seeded per repeat by :func:`fgd`). Features have dimension ``n_components - 1``.
    """

    n_components: int = 16
    covariance_type: str = "full"
    reg_covar: float = 1e-6
    tol: float = 1e-3
    max_iter: int = 100
    n_init: int = 1
    init_params: str = "kmeans"

    def describe(self) -> dict[str, Any]:
        return {
            "kind": "gmm_posteriors",
            "projection": "sum-to-zero orthonormal basis (K x (K-1))",
            "n_components": self.n_components,
            "covariance_type": self.covariance_type,
            "reg_covar": self.reg_covar,
            "tol": self.tol,
            "max_iter": self.max_iter,
            "n_init": self.n_init,
            "init_params": self.init_params,
            "feature_dim": self.n_components - 1,
        }

    def fit(self, reference: F64, rng: np.random.Generator) -> FittedSpace:
        if len(reference) < max(2, self.n_components):
            raise MetricsError(
                f"the reference set has {len(reference)} units, too few for a "
                f"{self.n_components}-component Gaussian mixture; use a larger reference set or "
                "fewer components (GMMPosteriorSpace(n_components=...))",
                field="reference",
                value=len(reference),
            )
        seed = int(rng.integers(2**31 - 1))
        model = GaussianMixture(
            self.n_components,
            covariance_type=self.covariance_type,
            reg_covar=self.reg_covar,
            tol=self.tol,
            max_iter=self.max_iter,
            n_init=self.n_init,
            init_params=self.init_params,
            random_state=seed,
        ).fit(reference)
        info = self.describe() | {
            "gmm_seed": seed,
            "gmm_converged": bool(model.converged_),
            "gmm_n_iter": int(model.n_iter_),
            "gmm_lower_bound": float(model.lower_bound_),
        }
        return _FittedPosteriors(model, sum_to_zero_basis(self.n_components), info)


@dataclass(frozen=True)
class _FittedRaw:
    dim: int

    def transform(self, X: F64) -> F64:
        return X

    def describe(self) -> dict[str, Any]:
        return {"kind": "raw", "feature_dim": self.dim}


@dataclass(frozen=True)
class RawSpace:
    """The units themselves as features (no fitting; the reference only fixes the dimension)."""

    def describe(self) -> dict[str, Any]:
        return {"kind": "raw"}

    def fit(self, reference: F64, rng: np.random.Generator) -> FittedSpace:
        return _FittedRaw(int(reference.shape[1]))
