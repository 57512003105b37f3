"""Fitting a feature space on 3,000 reference units (target: under 2 s for the GMM-posterior space).

Baseline measured in the same run: the same mixture fitted the way ``gesture_distance`` called it
before (default BLAS threads). The fix is in how the mixture is called — one BLAS thread for its
small matrices — not in the mixture itself; both fits give the same model (checked here).
"""

from __future__ import annotations

import time

import numpy as np

TARGET_S = 2.0


def _units(n: int) -> np.ndarray:
    from gesturedata.evaluation import load_reference_units
    from gesturedata.robots import UNIT_JOINTS

    parts: list[np.ndarray] = []
    seed = 0
    while sum(int(p.shape[0]) for p in parts) < n:
        ref, _ = load_reference_units(
            "builtin", rate_hz=15.0, unit_length=4, joints=UNIT_JOINTS, seed=seed
        )
        parts.append(ref.flat().astype(np.float64))
        seed += 1
    return np.concatenate(parts)[:n]


def main() -> bool:
    from gesturedata.metrics.feature_spaces import GMMPosteriorSpace, PosVelSpace
    from gesturedata.metrics.mixture import GaussianMixture

    x = _units(3000)
    space = GMMPosteriorSpace()
    t0 = time.perf_counter()
    fitted = space.fit(x, np.random.default_rng(0))
    t_new = time.perf_counter() - t0
    seed = fitted.describe()["gmm_seed"]
    t0 = time.perf_counter()
    base = GaussianMixture(16, covariance_type="full", random_state=seed).fit(x)
    t_base = time.perf_counter() - t0
    same = np.allclose(base.means_, fitted.model.means_, atol=1e-8)  # type: ignore[attr-defined]
    windows = np.concatenate([x, x[::-1], np.roll(x, 1, axis=0)], axis=1)  # 3 units: 12 frames
    t0 = time.perf_counter()
    PosVelSpace(window=12).fit(windows, np.random.default_rng(0))
    t_pv = time.perf_counter() - t0
    print(
        f"   3000 units x 56 values: GMM-posterior fit {t_new:.2f} s (one BLAS thread) vs "
        f"{t_base:.2f} s as called before -> {t_base / t_new:.1f}x; same model: {same}"
    )
    print(f"   posvel fit (3000 windows of 12 frames) {t_pv:.2f} s; target < {TARGET_S} s")
    return t_new < TARGET_S and same
