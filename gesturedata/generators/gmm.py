"""A Gaussian mixture over flattened units as a gesture generator.

Each unit (L poses × J joints) is one point in R^(L·J); a Gaussian mixture fitted by EM
(:class:`gesturedata.metrics.mixture.GaussianMixture`, numpy) models their density, and new
units are drawn from it. The seed notes that, as generators, GMMs rank second after GANs.

References
----------
Zabala U. et al. "Modeling and evaluating beat gestures for social robots", section 5,
citing the authors' earlier comparison of generative models.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar, Self

import numpy as np
import numpy.typing as npt

from gesturedata.errors import ModelError
from gesturedata.generators.base import (
    GeneratorBase,
    check_units,
    read_versioned_json,
    unit_shape,
    write_unit_meta,
)
from gesturedata.types import UnitSet

__all__ = ["GMMGenerator"]

_FORMAT = 1
_META = "gmm_generator.json"
_MIXTURE = "mixture"
_COVARIANCE_TYPES = ("full", "tied", "diag", "spherical")


class GMMGenerator(GeneratorBase):
    """Gaussian mixture generator over flattened units.

    Parameters
    ----------
    n_components
        Mixture components; capped at the number of training units (the log says when).
    covariance_type
        ``"full"``, ``"tied"``, ``"diag"`` or ``"spherical"``.
    reg_covar
        Added to covariance diagonals, in squared joint units (rad²).
    tol
        EM stops when the mean log-likelihood per unit gains less than this (nats).
    max_iter
        EM iterations per initialisation.
    n_init
        Initialisations; the best log-likelihood wins.
    """

    name: ClassVar[str] = "gmm"
    defaults: ClassVar[dict[str, Any]] = {
        "n_components": 16,
        "covariance_type": "full",
        "reg_covar": 1e-6,
        "tol": 1e-3,
        "max_iter": 100,
        "n_init": 1,
    }

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        p = self.params
        if p["covariance_type"] not in _COVARIANCE_TYPES:
            raise ModelError(
                f"gmm covariance_type must be one of {', '.join(_COVARIANCE_TYPES)}, "
                f"got {p['covariance_type']!r}",
                field="covariance_type",
                value=p["covariance_type"],
            )
        for key in ("n_components", "max_iter", "n_init"):
            if p[key] < 1:
                raise ModelError(
                    f"gmm parameter {key} must be at least 1, got {p[key]}", field=key, value=p[key]
                )
        if not (p["reg_covar"] >= 0 and p["tol"] >= 0):
            raise ModelError(
                f"gmm reg_covar and tol must be >= 0, got {p['reg_covar']} and {p['tol']}",
                field="reg_covar",
                value=p["reg_covar"],
            )
        self._mixture: Any = None
        self._shape: tuple[int, int] | None = None

    def fit(self, units: UnitSet, rng: np.random.Generator) -> dict[str, Any]:
        """Fit the mixture on ``units.flat()`` ((N, L·J)); initialisation draws from ``rng``.

        Returns
        -------
        dict
            ``n_components`` used (and ``n_components_requested`` when capped), ``converged``,
            ``n_iter``, ``lower_bound`` (mean log-likelihood per unit at the end) and
            ``mean_log_likelihood`` of the training units.
        """
        from gesturedata.metrics.mixture import GaussianMixture

        arr = check_units(self.name, units)
        n, length, n_joints = arr.shape
        x = arr.reshape(n, length * n_joints).astype(np.float64)
        p = self.params
        k = min(p["n_components"], n)
        mixture = GaussianMixture(
            k,
            covariance_type=p["covariance_type"],
            reg_covar=p["reg_covar"],
            tol=p["tol"],
            max_iter=p["max_iter"],
            n_init=p["n_init"],
            random_state=rng,
        )
        mixture.fit(x)
        self._mixture = mixture
        self._shape = (length, n_joints)
        log: dict[str, Any] = {"n_components": k}
        if k != p["n_components"]:
            log["n_components_requested"] = p["n_components"]
        for key, attr in (("converged", "converged_"), ("n_iter", "n_iter_")):
            if hasattr(mixture, attr):
                log[key] = getattr(mixture, attr)
        if hasattr(mixture, "lower_bound_"):
            log["lower_bound"] = float(mixture.lower_bound_)
        log["mean_log_likelihood"] = float(np.mean(mixture.score_samples(x)))
        return _plain(log)

    def sample(self, n: int, rng: np.random.Generator) -> npt.NDArray[np.float32]:
        """``n`` units, (n, L, J) float32, drawn from the mixture with ``rng``."""
        if self._mixture is None or self._shape is None:
            raise ModelError("the gmm generator is not trained; call fit or load first")
        if n < 0:
            raise ModelError(f"cannot sample {n} units", field="n", value=n)
        if n == 0:
            return np.zeros((0, *self._shape), dtype=np.float32)
        x, _labels = self._mixture.sample(n, rng=rng)
        return np.asarray(x, dtype=np.float32).reshape(n, *self._shape)

    def save(self, folder: Path) -> None:
        """Write ``gmm_generator.json`` and the mixture's own folder ``mixture/``."""
        if self._mixture is None or self._shape is None:
            raise ModelError("the gmm generator is not trained; nothing to save")
        folder = Path(folder)
        self._mixture.save(folder / _MIXTURE)
        write_unit_meta(folder / _META, _FORMAT, self.params, self._shape)

    @classmethod
    def load(cls, folder: Path) -> Self:
        """Read what :meth:`save` wrote."""
        from gesturedata.metrics.mixture import GaussianMixture

        folder = Path(folder)
        meta = read_versioned_json(folder / _META, "the gmm model", _FORMAT)
        model = cls(**meta["params"])
        model._shape = unit_shape(meta)
        model._mixture = GaussianMixture.load(folder / _MIXTURE)
        return model


def _plain(doc: dict[str, Any]) -> dict[str, Any]:
    """numpy scalars -> Python scalars, for JSON."""
    return {k: v.item() if isinstance(v, np.generic) else v for k, v in doc.items()}
