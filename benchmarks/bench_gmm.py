"""GMM EM against scikit-learn, and FGD timing (``python -m benchmarks gmm``).

Targets (issues 5 and 16), every ratio measured in the same run against scikit-learn's
``GaussianMixture`` with the same settings and identical initial parameters:

- whole fit, timed end to end as a user calls ``fit(X)``, of 50,000 x 56, K = 16, full covariance,
  8 iterations (``tol = 0``), on well-separated blobs and on heavily overlapping data (every row
  active in every component): at least 3x faster, the same lower bound;
- per EM iteration on 100,000 x 56, K = 16, full covariance: at least 4x faster, the same final
  lower bound;
- FGD of 10,000 vs 10,000 units (K = 16) under 1 s once the GMM is fitted.

The machine is shared: both libraries run interleaved, ``REPEATS`` times (environment variable
``GESTUREDATA_BENCH_REPEATS``, default 3), and the median of the per-repeat ratios counts.

Time per iteration is measured without the set-up both libraries do around EM (validation,
initial parameters, the final E-step): each library fits from the same initial parameters with
``max_iter = 1`` and with ``max_iter = 1 + ITERS`` (``tol = 0``, so no early stop; scikit-learn
1.9 fails on ``max_iter = 0`` with ``precisions_init``); the per-iteration
time is the difference divided by ``ITERS``. The plain ``total / n_iter_`` is printed too.
"""

from __future__ import annotations

import os
import time
import warnings
from typing import Any

import numpy as np

from gesturedata.errors import ConvergenceWarning
from gesturedata.metrics import GaussianMixture
from gesturedata.metrics.gesture_distance import GMMPosteriorSpace, fgd

N, D, K = 100_000, 56, 16
ITERS = 4
REPEATS = max(1, int(os.environ.get("GESTUREDATA_BENCH_REPEATS", "3")))
TARGET_RATIO = 4.0
FIT_N, FIT_ITERS, FIT_TARGET = 50_000, 8, 3.0
FGD_UNITS = 10_000
FGD_TARGET_S = 1.0


def _data(rng: np.random.Generator) -> tuple[np.ndarray, dict[str, Any]]:
    centres = rng.normal(0.0, 3.0, size=(K, D))
    labels = rng.integers(0, K, size=N)
    mix = rng.normal(0.0, 0.4, size=(K, D, D))
    X = centres[labels] + np.einsum("nd,nde->ne", rng.standard_normal((N, D)), mix[labels])
    X += rng.normal(0.0, 0.5, size=(N, D))
    init = {
        "weights_init": np.full(K, 1.0 / K),
        "means_init": X[rng.choice(N, size=K, replace=False)],
        "precisions_init": np.broadcast_to(np.eye(D) / X.var(axis=0).mean(), (K, D, D)).copy(),
    }
    return X, init


def _overlapping(rng: np.random.Generator, n: int) -> np.ndarray:
    """One broad Gaussian cloud with small offsets: every component overlaps every other."""
    mix = rng.normal(0.0, 0.3, size=(D, D)) + np.eye(D)
    centres = rng.normal(0.0, 0.1, size=(K, D))
    return centres[rng.integers(0, K, size=n)] + rng.standard_normal((n, D)) @ mix


def _initial(X: np.ndarray, rng: np.random.Generator) -> dict[str, Any]:
    return {
        "weights_init": np.full(K, 1.0 / K),
        "means_init": X[rng.choice(len(X), size=K, replace=False)],
        "precisions_init": np.broadcast_to(np.eye(D) / X.var(axis=0).mean(), (K, D, D)).copy(),
    }


def _timed_fit(cls: Any, X: np.ndarray, max_iter: int, init: dict[str, Any]) -> tuple[float, Any]:
    model = cls(
        K,
        covariance_type="full",
        tol=0.0,
        max_iter=max_iter,
        init_params="random_from_data",
        random_state=0,
        **init,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t0 = time.perf_counter()
        model.fit(X)
        return time.perf_counter() - t0, model


def bench_whole_fit(name: str, X: np.ndarray, init: dict[str, Any]) -> bool:
    """Whole ``fit(X)`` of both libraries, ``FIT_ITERS`` iterations from ``init``."""
    from sklearn.mixture import GaussianMixture as SkGaussianMixture

    libraries = {"gesturedata": GaussianMixture, "sklearn": SkGaussianMixture}
    ratios, models, times = [], {}, {}
    for _ in range(REPEATS):
        for lib, cls in libraries.items():
            times[lib], models[lib] = _timed_fit(cls, X, FIT_ITERS, init)
        ratios.append(times["sklearn"] / times["gesturedata"])
        print(
            f"   fit {name}: gesturedata {times['gesturedata']:.2f} s, scikit-learn "
            f"{times['sklearn']:.2f} s, ratio {ratios[-1]:.2f}x",
            flush=True,
        )
    ours, theirs = models["gesturedata"], models["sklearn"]
    rel = abs(ours.lower_bound_ - theirs.lower_bound_) / abs(theirs.lower_bound_)
    active = float((ours.predict_proba(X) > 1e-12).mean())
    ratio = float(np.median(ratios))
    print(
        f"   whole fit {name} {X.shape[0]} x {D}, K={K}, {FIT_ITERS} iterations: median ratio "
        f"{ratio:.2f}x of {len(ratios)} (target >= {FIT_TARGET:.1f}x); lower bound relative "
        f"difference {rel:.2e} (target <= 1e-8); responsibilities > 1e-12: {active:.1%}"
    )
    return ratio >= FIT_TARGET and rel <= 1e-8


def bench_em(X: np.ndarray, init: dict[str, Any]) -> bool:
    from sklearn.mixture import GaussianMixture as SkGaussianMixture

    libraries = {"gesturedata": GaussianMixture, "sklearn": SkGaussianMixture}
    per_iter = {name: np.inf for name in libraries}
    models: dict[str, Any] = {}
    ratios = []
    # interleaved and repeated (the machine is shared): the median of the per-repeat ratios
    for _ in range(REPEATS):
        this: dict[str, float] = {}
        for name, cls in libraries.items():
            setup, _ = _timed_fit(cls, X, 1, init)
            total, model = _timed_fit(cls, X, 1 + ITERS, init)
            this[name] = (total - setup) / ITERS
            per_iter[name] = min(per_iter[name], this[name])
            models[name] = model
            print(
                f"   EM {name:>11}: {this[name] * 1e3:7.1f} ms/iteration "
                f"(total/n_iter {total / model.n_iter_ * 1e3:7.1f} ms, n_iter {model.n_iter_}, "
                f"lower bound {model.lower_bound_:.10f})",
                flush=True,
            )
        ratios.append(this["sklearn"] / this["gesturedata"])
    ours, theirs = models["gesturedata"], models["sklearn"]
    rel = abs(ours.lower_bound_ - theirs.lower_bound_) / abs(theirs.lower_bound_)
    ratio = float(np.median(ratios))
    print(
        f"   EM per iteration (best of {REPEATS}): gesturedata {per_iter['gesturedata'] * 1e3:.1f} "
        f"ms, scikit-learn {per_iter['sklearn'] * 1e3:.1f} ms"
    )
    print(
        f"   EM per iteration {N} x {D}, K={K}: median speed-up vs scikit-learn {ratio:.2f}x of "
        f"{len(ratios)} (target >= {TARGET_RATIO:.1f}x)"
    )
    print(f"   lower bound relative difference: {rel:.2e} (target <= 1e-8)")
    return ratio >= TARGET_RATIO and rel <= 1e-8 and ours.n_iter_ == theirs.n_iter_


def bench_fgd(rng: np.random.Generator) -> bool:
    reference = rng.normal(size=(3000, D))
    real = rng.normal(size=(FGD_UNITS, D))
    generated = rng.normal(0.1, 1.1, size=(FGD_UNITS, D))
    space = GMMPosteriorSpace(n_components=K)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        t0 = time.perf_counter()
        fgd(real, generated, reference=reference, space=space, repeats=1, seed=0)
        first = time.perf_counter() - t0
        t0 = time.perf_counter()
        result = fgd(real, generated, reference=reference, space=space, repeats=1, seed=0)
        after_fit = time.perf_counter() - t0
    print(
        f"   FGD {FGD_UNITS} vs {FGD_UNITS} units, K={K}: {after_fit:.3f} s with the GMM fitted "
        f"(first call incl. GMM fit on 3000 units: {first:.3f} s); value {result.mean:.4f} "
        f"(target < {FGD_TARGET_S:.1f} s)"
    )
    return after_fit < FGD_TARGET_S


def _environment() -> None:
    from threadpoolctl import threadpool_info

    print(f"   load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    for lib in threadpool_info():
        if lib.get("user_api") == "blas":
            print(
                f"   BLAS {lib.get('internal_api')} {lib.get('version')}: kernel "
                f"{lib.get('architecture')}, {lib.get('num_threads')} threads"
            )
    for var in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"):
        if var in os.environ:
            print(f"   {var}={os.environ[var]} (both libraries run under it)")


def main() -> bool:
    _environment()
    rng = np.random.default_rng(0)
    X, init = _data(rng)
    blobs = X[:FIT_N]
    ok = [bench_whole_fit("blobs", blobs, _initial(blobs, rng))]
    overlapping = _overlapping(rng, FIT_N)
    ok.append(bench_whole_fit("overlapping", overlapping, _initial(overlapping, rng)))
    ok.append(bench_em(X, init))
    ok.append(bench_fgd(rng))
    return all(ok)


if __name__ == "__main__":
    raise SystemExit(0 if main() else 1)
