"""Feature spaces for the Fréchet Gesture Distance: GMM posteriors (sum-to-zero projection), raw,
and windowed joint positions + velocities.

Spaces that read units take (N, L*J) arrays; spaces with a ``window`` attribute (an int, frames)
take windows of that many consecutive frames of the played motion, flattened to (N, W*J), which
may span unit boundaries (so they see what playback does between units).

A feature space is a recipe (:class:`FeatureSpace`: ``fit(reference, rng)``, ``describe()``) whose
``fit`` returns a fitted extractor (:class:`FittedSpace`: ``transform(X) -> (N, F)``,
``describe()``). Units come in as (N, L*J) float64 arrays (joint angles in radians).

References
----------
Zabala et al. (2022), "Modeling and evaluating beat gestures for social robots", section 4.1
(GMM posteriors as the features of the FGD, the GMM fitted on Choregraphe animations).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np
from threadpoolctl import threadpool_limits

from gesturedata.errors import MetricsError
from gesturedata.metrics.mixture import GaussianMixture
from gesturedata.types import F64

__all__ = [
    "FeatureSpace",
    "FittedSpace",
    "GMMPosteriorSpace",
    "KinematicSpace",
    "PosVelSpace",
    "RawSpace",
    "posterior_diagnostics",
    "sum_to_zero_basis",
]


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


@dataclass(frozen=True)
class _Fitted:
    """What every fitted space of this package keeps for :meth:`FittedSpace.describe`: the
    ``info`` of its fit (a keyword-only field, after the subclass's own)."""

    info: dict[str, Any] = field(kw_only=True)

    def describe(self) -> dict[str, Any]:
        return dict(self.info)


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
class _FittedPosteriors(_Fitted):
    model: GaussianMixture
    basis: F64

    def transform(self, X: F64) -> F64:
        with threadpool_limits(1):
            projected: F64 = self.model.predict_proba(X) @ self.basis
        return projected

    def posteriors(self, X: F64) -> F64:
        """(N, K) posterior component probabilities."""
        with threadpool_limits(1):
            post: F64 = self.model.predict_proba(X)
        return post


def posterior_diagnostics(post: F64) -> dict[str, Any]:
    """How informative GMM posteriors are as features.

    Parameters
    ----------
    post
        (N, K) posterior probabilities.

    Returns
    -------
    dict
        ``mean_max_posterior`` (1.0: every unit is assigned to one component with certainty, the
        feature is a one-hot histogram), ``components_used`` (components that are the most
        probable one for at least one unit), ``n_components``, ``mean_entropy`` (nats; 0 for
        one-hot), ``degenerate`` (mean max posterior > 0.95 or fewer than half the components
        used) and ``warning`` (a sentence, or "").
    """
    k = int(post.shape[1])
    mmp = float(post.max(axis=1).mean())
    used = int(np.unique(post.argmax(axis=1)).size)
    with np.errstate(divide="ignore", invalid="ignore"):
        ent = -np.where(post > 0, post * np.log(post), 0.0).sum(axis=1)
    degenerate = mmp > 0.95 or used < k / 2
    warning = (
        f"the GMM-posterior space is degenerate on these data (mean max posterior {mmp:.3f}, "
        f"{used} of {k} components used): its feature is close to a one-hot histogram and "
        "cannot see motion within a component"
        if degenerate
        else ""
    )
    return {
        "mean_max_posterior": mmp,
        "components_used": used,
        "n_components": k,
        "mean_entropy": float(ent.mean()),
        "degenerate": bool(degenerate),
        "warning": warning,
    }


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
        # one BLAS thread: the mixture's matrices are small (K x D x D, D = 56), and on a loaded
        # 2-core machine OpenBLAS threads fighting over the cores made the fit 4x slower
        with threadpool_limits(1):
            model = self._fit_model(reference, seed)
        info = self.describe() | {
            "gmm_seed": seed,
            "gmm_converged": bool(model.converged_),
            "gmm_n_iter": int(model.n_iter_),
            "gmm_lower_bound": float(model.lower_bound_),
        }
        return _FittedPosteriors(model, sum_to_zero_basis(self.n_components), info=info)

    def _fit_model(self, reference: F64, seed: int) -> GaussianMixture:
        return GaussianMixture(
            self.n_components,
            covariance_type=self.covariance_type,
            reg_covar=self.reg_covar,
            tol=self.tol,
            max_iter=self.max_iter,
            n_init=self.n_init,
            init_params=self.init_params,
            random_state=seed,
        ).fit(reference)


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


def posvel_features(X: F64, window: int, rate_hz: float) -> tuple[F64, F64]:
    """Joint positions and motion statistics of windows.

    Parameters
    ----------
    X
        (N, W*J) windows of W frames, radians.
    window
        W.
    rate_hz
        Frame rate, Hz.

    Returns
    -------
    positions
        (N, W*J) the positions, rad.
    motion
        (N, 2*J): per joint the RMS velocity (rad/s) and RMS acceleration (rad/s²) over the
        window.
    """
    n = X.shape[0]
    w = X.reshape(n, window, -1)
    vel = np.diff(w, axis=1) * rate_hz
    acc = np.diff(w, n=2, axis=1) * rate_hz**2
    motion = np.concatenate([np.sqrt((vel**2).mean(axis=1)), np.sqrt((acc**2).mean(axis=1))], 1)
    return w.reshape(n, -1), motion


def _zscore(x: F64) -> tuple[F64, F64]:
    mean = x.mean(axis=0)
    scale = x.std(axis=0)
    return mean, np.where(scale > 1e-9, scale, 1.0)


def _posture_axes(pos: F64, n_dims: int) -> tuple[F64, F64, F64, float]:
    """Standardisation (mean, scale) of the posture features and their first ``n_dims``
    principal axes (columns, the largest loading of each positive so fits are reproducible),
    with the share of variance those axes explain."""
    pm, ps = _zscore(pos)
    with threadpool_limits(1):
        _, sv, vt = np.linalg.svd((pos - pm) / ps, full_matrices=False)
    k = min(n_dims, vt.shape[0])
    comp = vt[:k].T
    signs = np.sign(comp[np.argmax(np.abs(comp), axis=0), np.arange(k)])
    comp = comp * np.where(signs == 0, 1.0, signs)
    var = sv**2
    explained = float(var[:k].sum() / var.sum()) if var.sum() > 0 else 0.0
    return pm, ps, comp, explained


@dataclass(frozen=True)
class _PostureMotionScales:
    """The reference's standardisation of posture (then its principal axes) and motion."""

    pos_mean: F64
    pos_scale: F64
    components: F64
    mot_mean: F64
    mot_scale: F64
    explained: float

    @classmethod
    def fit(cls, pos: F64, mot: F64, n_dims: int) -> _PostureMotionScales:
        pm, ps, comp, explained = _posture_axes(pos, n_dims)
        mm, ms = _zscore(mot)
        return cls(pm, ps, comp, mm, ms, explained)

    @property
    def dim(self) -> int:
        """Posture axes plus motion values."""
        return int(self.components.shape[1] + self.mot_mean.shape[0])

    def apply(self, pos: F64, mot: F64) -> list[F64]:
        """The projected posture and the standardised motion features."""
        p = ((pos - self.pos_mean) / self.pos_scale) @ self.components
        m = (mot - self.mot_mean) / self.mot_scale
        return [p, m]


@dataclass(frozen=True)
class _FittedPosVel(_Fitted):
    window: int
    rate_hz: float
    scales: _PostureMotionScales

    def transform(self, X: F64) -> F64:
        pos, mot = posvel_features(X, self.window, self.rate_hz)
        return np.concatenate(self.scales.apply(pos, mot), axis=1)


@dataclass(frozen=True)
class PosVelSpace:
    """Joint positions plus velocities over windows of the played motion (GENEA's raw and
    velocity FGDs in one space).

    Features of a window of W frames of J joints: its W*J positions, standardised per value on
    the reference windows and projected on the reference's first ``n_dims`` principal axes (an
    orthonormal map that keeps the covariance estimable from a few hundred windows), followed by
    per joint the RMS velocity (rad/s) and RMS acceleration (rad/s²) over the window,
    standardised on the reference. The motion statistics are what make the space see noise,
    freezing and shuffled poses; positions alone (or their principal axes) barely move under
    0.02 rad of noise (docs/metrics.md has the battery's numbers).

    Parameters
    ----------
    window
        Frames per window W (default 12: 0.8 s at 15 Hz, three 4-pose units, so most windows
        span unit boundaries).
    rate_hz
        Frame rate, Hz.
    n_dims
        Principal axes of the positions kept.
    """

    window: int = 12
    rate_hz: float = 15.0
    n_dims: int = 16
    #: The fit uses no random numbers (fitted once whatever the fit seeds).
    deterministic = True

    def describe(self) -> dict[str, Any]:
        return {
            "kind": "posvel_windows",
            "window": self.window,
            "rate_hz": self.rate_hz,
            "n_dims": self.n_dims,
            "features": "reference-PCA of standardised positions + per-joint RMS velocity and "
            "RMS acceleration (standardised on the reference)",
        }

    def fit(self, reference: F64, rng: np.random.Generator) -> FittedSpace:
        if len(reference) < max(3, self.n_dims + 1):
            raise MetricsError(
                f"the reference set has {len(reference)} windows of {self.window} frames, too few "
                f"for {self.n_dims} principal axes; use a larger reference set, a shorter window "
                "or fewer dimensions",
                field="reference",
                value=len(reference),
            )
        pos, mot = posvel_features(reference, self.window, self.rate_hz)
        scales = _PostureMotionScales.fit(pos, mot, self.n_dims)
        info = self.describe() | {
            "feature_dim": scales.dim,
            "explained_variance": scales.explained,
        }
        return _FittedPosVel(self.window, self.rate_hz, scales, info=info)


def kinematic_features(
    X: F64, window: int, lag: int, rate_hz: float, v_floor: float, a_floor: float
) -> tuple[F64, F64, F64]:
    """Posture, log-scaled motion statistics and velocity skewness of windows.

    Every derivative is a difference over ``lag`` frames (a fixed time step of ``lag / rate_hz``
    seconds whatever the frame rate), so noise and motion weigh the same at 15 and 30 Hz.

    Parameters
    ----------
    X
        (N, W*J) windows of W frames, rad.
    window
        W.
    lag
        Frames per time step (>= 1).
    rate_hz
        Frame rate, Hz.
    v_floor, a_floor
        Added to the RMS velocity (rad/s) and acceleration (rad/s²) before the logarithm: motion
        well below them counts as none.

    Returns
    -------
    posture
        (N, ceil(W / lag) * J) the window's poses every ``lag`` frames, rad.
    motion
        (N, 2*J) per joint log(RMS velocity + v_floor) and log(RMS acceleration + a_floor).
    skew
        (N, J) per joint mean(v³) / (mean(v²) + v_floor²)^1.5: the sign of a fast stroke
        followed by a slow return, which time reversal flips.
    """
    n = X.shape[0]
    w = X.reshape(n, window, -1)
    dt = lag / float(rate_hz)
    vel = (w[:, lag:] - w[:, :-lag]) / dt
    acc = (w[:, 2 * lag :] - 2.0 * w[:, lag:-lag] + w[:, : -2 * lag]) / dt**2
    v2 = (vel**2).mean(axis=1)
    motion = np.concatenate(
        [np.log(np.sqrt(v2) + v_floor), np.log(np.sqrt((acc**2).mean(axis=1)) + a_floor)], axis=1
    )
    skew = (vel**3).mean(axis=1) / (v2 + v_floor**2) ** 1.5
    return w[:, ::lag].reshape(n, -1), motion, skew


@dataclass(frozen=True)
class _FittedKinematic(_Fitted):
    window: int
    lag: int
    rate_hz: float
    v_floor: float
    a_floor: float
    scales: _PostureMotionScales
    skew_scale: float

    def transform(self, X: F64) -> F64:
        pos, mot, skew = kinematic_features(
            X, self.window, self.lag, self.rate_hz, self.v_floor, self.a_floor
        )
        return np.concatenate([*self.scales.apply(pos, mot), skew / self.skew_scale], axis=1)


@dataclass(frozen=True)
class KinematicSpace:
    """Posture, log-scaled motion and stroke asymmetry over windows set in seconds (the default
    space).

    Features of a window of ``window_s`` seconds (docs/metrics.md has why each is there):

    - posture: the poses every ``step_s`` seconds, standardised on the reference windows and
      projected on the reference's first ``n_dims`` principal axes;
    - motion: per joint log(RMS velocity + ``v_floor``) and log(RMS acceleration + ``a_floor``),
      derivatives over ``step_s`` (so the space reads 15 and 30 Hz of the same motion alike),
      standardised on the reference. On a log scale a still robot is far from a person who moves
      less than another (RMS acceleration 7 against 21 rad/s² is a step of 1.1; 0.05 against 7
      is 5);
    - stroke asymmetry: per joint the velocity skewness (fast strokes, slow returns), which time
      reversal flips and RMS statistics cannot see.

    Parameters
    ----------
    window_s
        Window length, s (0.8 s: three 4-pose units at 15 Hz).
    rate_hz
        Frame rate of the items, Hz.
    step_s
        Time step of the poses and derivatives, s (rounded to whole frames, at least 1).
    n_dims
        Principal axes of the posture kept.
    v_floor, a_floor
        Motion below these counts as none: rad/s and rad/s².
    """

    window_s: float = 0.8
    rate_hz: float = 15.0
    step_s: float = 1.0 / 15.0
    n_dims: int = 0
    v_floor: float = 0.02
    a_floor: float = 0.2
    #: The fit uses no random numbers (fitted once whatever the fit seeds).
    deterministic = True

    @property
    def window(self) -> int:
        """Frames per window."""
        return max(3, round(self.window_s * self.rate_hz))

    @property
    def lag(self) -> int:
        """Frames per time step."""
        return max(1, round(self.step_s * self.rate_hz))

    def describe(self) -> dict[str, Any]:
        return {
            "kind": "kinematic_windows",
            "window_s": self.window_s,
            "window": self.window,
            "rate_hz": self.rate_hz,
            "step_s": self.step_s,
            "lag_frames": self.lag,
            "n_dims": self.n_dims,
            "v_floor_rad_s": self.v_floor,
            "a_floor_rad_s2": self.a_floor,
            "features": "reference-PCA of standardised poses every step_s + per-joint "
            "log(RMS velocity + v_floor) and log(RMS acceleration + a_floor) (standardised on "
            "the reference) + per-joint velocity skewness",
        }

    def fit(self, reference: F64, rng: np.random.Generator) -> FittedSpace:
        if self.window <= 2 * self.lag:
            raise MetricsError(
                f"a window of {self.window} frames is too short for time steps of {self.lag} "
                f"frames (window_s {self.window_s}, step_s {self.step_s:.4g} at "
                f"{self.rate_hz:g} Hz); use a longer window or a shorter step",
                field="window_s",
                value=self.window_s,
            )
        if len(reference) < max(3, self.n_dims + 1):
            raise MetricsError(
                f"the reference set has {len(reference)} windows of {self.window} frames, too few "
                f"for {self.n_dims} principal axes and the motion statistics; use a larger "
                "reference set or a shorter window",
                field="reference",
                value=len(reference),
            )
        pos, mot, skew = kinematic_features(
            reference, self.window, self.lag, self.rate_hz, self.v_floor, self.a_floor
        )
        scales = _PostureMotionScales.fit(pos, mot, self.n_dims)
        # one scale for every joint's skewness (a per-joint scale would blow up a joint whose
        # reference motion is symmetric)
        skew_scale = float(max(np.sqrt((skew**2).mean()), 0.1))
        info = self.describe() | {
            "feature_dim": scales.dim + int(skew.shape[1]),
            "explained_variance": scales.explained,
        }
        return _FittedKinematic(
            self.window, self.lag, self.rate_hz, self.v_floor, self.a_floor, scales, skew_scale,
            info=info,
        )  # fmt: skip
