"""Questionnaire statistics: 1,000 participants × 10 items, read + test + correct under 1 s.

The whole path is timed: writing is not, reading the wide CSV (polars), validation, the per-item
Wilcoxon tests with tie-corrected normal approximation and the Bonferroni correction are. The
baseline is a loop of ``scipy.stats.wilcoxon`` (same settings) over the items on arrays already
in memory, measured in the same run.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np
import polars as pl
import scipy.stats

from gesturedata.metrics.stats import compare_systems, paired_wilcoxon, read_questionnaire

N_PARTICIPANTS = 1000
N_ITEMS = 10
TARGET_S = 1.0


def _write(path: Path, rng: np.random.Generator) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    cols: dict[str, object] = {"participant": [f"p{i}" for i in range(N_PARTICIPANTS)]}
    arrays = {}
    for k in range(N_ITEMS):
        a = rng.integers(1, 6, N_PARTICIPANTS)
        b = np.clip(a + rng.integers(-2, 2, N_PARTICIPANTS), 1, 5)
        cols[f"item{k}_A"] = a
        cols[f"item{k}_B"] = b
        arrays[f"item{k}"] = (a, b)
    pl.DataFrame(cols).write_csv(path)
    return arrays


def main() -> bool:
    rng = np.random.default_rng(0)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "q.csv"
        arrays = _write(path, rng)
        best = float("inf")
        for _ in range(3):
            t0 = time.perf_counter()
            report = compare_systems(read_questionnaire(path), "A", "B")
            best = min(best, time.perf_counter() - t0)
    t0 = time.perf_counter()
    ref = [
        scipy.stats.wilcoxon(a, b, correction=True, method="asymptotic").pvalue
        for a, b in arrays.values()
    ]
    scipy_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    for a, b in arrays.values():
        paired_wilcoxon(a, b)
    tests_s = time.perf_counter() - t0
    ours = [it.p_value for it in report.items]
    agree = np.allclose(ours, ref, rtol=1e-10)
    print(
        f"   stats {N_PARTICIPANTS} participants x {N_ITEMS} items (CSV read + tests + "
        f"correction): {best * 1e3:.1f} ms (target < {TARGET_S * 1e3:.0f} ms); scipy.wilcoxon "
        f"loop on in-memory arrays: {scipy_s * 1e3:.1f} ms (ratio {best / scipy_s:.2f}); "
        f"paired_wilcoxon loop alone: {tests_s * 1e3:.1f} ms (ratio {tests_s / scipy_s:.2f}); "
        f"p-values agree with scipy: {agree}"
    )
    return best < TARGET_S and agree


if __name__ == "__main__":
    raise SystemExit(0 if main() else 1)
