"""LeRobot export: the q01 … q99 statistics LeRobot 0.4's QUANTILES normalisation needs, checked
against values worked out by hand and against an independent sorting-and-counting formulation
of LeRobot's histogram estimate."""

from __future__ import annotations

import json
import math

import numpy as np
import polars as pl
import pytest

from gesturedata.dataset.lerobot import export_lerobot, lerobot_quantiles

KEYS = ("q01", "q10", "q50", "q90", "q99")
LEVELS = (0.01, 0.10, 0.50, 0.90, 0.99)
BINS = 5000


def test_quantiles_of_0_to_99_worked_by_hand():
    # 100 values 0, 1, …, 99: 5000 bins of width 99/5000 = 0.0198 from min - 1e-10 to max.
    # q50: the cumulative count reaches 0.5 * 100 = 50 in the bin of the value 49
    # (49 / 0.0198 = 2474.7 -> bin 2474), which holds only that value: 49 values before it,
    # fraction (50 - 49) / 1 = 1, so the upper edge of bin 2474: 2475 * 0.0198 = 49.005.
    # Likewise q10 -> value 9, bin 454, 455 * 0.0198 = 9.009; q90 -> value 89, bin 4494,
    # 4495 * 0.0198 = 89.001; q99 -> value 98, bin 4949, 4950 * 0.0198 = 98.01; q01 -> value 0
    # in the first bin, whose lower edge LeRobot returns: min - 1e-10.
    got = lerobot_quantiles(np.arange(100, dtype=np.float32)[:, None])
    expect = {"q01": -1e-10, "q10": 9.009, "q50": 49.005, "q90": 89.001, "q99": 98.01}
    for key, value in expect.items():
        assert got[key].shape == (1,)
        assert got[key][0] == pytest.approx(value, abs=1e-5), key


def test_constant_and_single_frame_values():
    # all bins but the last are empty: the last bin interpolates between equal edges
    assert {
        k: v.tolist() for k, v in lerobot_quantiles(np.full((7, 2), 0.5, np.float32)).items()
    } == {k: [0.5, 0.5] for k in KEYS}
    # one frame: LeRobot gives every quantile the mean
    one = lerobot_quantiles(np.array([[3.0, -1.0]], np.float32))
    assert all(v.tolist() == [3.0, -1.0] for v in one.values())


def _by_sorting(v: np.ndarray, q: float) -> tuple[float, float]:
    """LeRobot's estimate restated by sorting and counting: the value of rank ceil(q * n) lies in
    some bin b of width w = (max - min) / 5000; the estimate is that bin's lower edge plus the
    fraction (q * n - values below the bin) / values in the bin of a width (the lower edge of
    the whole range for b = 0). Returns (estimate, the order statistic)."""
    v = v.astype(np.float64)
    n, lo, hi = v.size, float(v.min()), float(v.max())
    w = (hi - lo) / BINS
    target = q * n
    s = np.sort(v)
    x = s[math.ceil(target) - 1]
    b = min(int((x - lo) / w), BINS - 1)
    if b == 0:
        return lo, x
    below = int((v < lo + b * w).sum())
    inside = int(((v >= lo + b * w) & (v < lo + (b + 1) * w)).sum()) if b < BINS - 1 else n - below
    return lo + b * w + (target - below) / inside * w, x


def test_export_writes_lerobot_quantiles_for_episodes_and_the_dataset(dataset, tmp_path):
    out = export_lerobot(dataset, tmp_path / "lr")
    data = pl.read_parquet(out / "data" / "chunk-000" / "file-000.parquet")
    episodes = pl.read_parquet(out / "meta" / "episodes" / "chunk-000" / "file-000.parquet")
    stats = json.loads((out / "meta" / "stats.json").read_text())
    for feature in stats.values():  # every feature has them (QUANTILES needs q01 and q99)
        assert set(KEYS) <= set(feature) and {"mean", "std", "min", "max", "count"} <= set(feature)
    counts, per_episode = [], []
    for row in episodes.iter_rows(named=True):
        part = data.filter(pl.col("episode_index") == row["episode_index"])
        state = np.stack(part["observation.state"].to_numpy())  # (T, 14) float32 as stored
        counts.append(state.shape[0])
        hand = {}
        for key, q in zip(KEYS, LEVELS, strict=True):
            col = []
            for d in range(state.shape[1]):
                est, order_stat = _by_sorting(state[:, d], q)
                col.append(est)
                width = (state[:, d].max() - state[:, d].min()) / BINS
                # within one bin width of the order statistic of rank ceil(q n)
                assert abs(row[f"stats/observation.state/{key}"][d] - order_stat) <= width + 1e-7
            hand[key] = np.array(col)
            np.testing.assert_allclose(row[f"stats/observation.state/{key}"], hand[key], atol=1e-6)
        per_episode.append(hand)
        assert row["stats/observation.state/count"] == [state.shape[0]]
    assert counts == [31, 17]
    # stats.json: LeRobot 0.4's aggregate_stats, the frame-count-weighted mean of the episodes'
    for key in KEYS:
        weighted = sum(e[key] * n for e, n in zip(per_episode, counts, strict=True)) / sum(counts)
        np.testing.assert_allclose(stats["observation.state"][key], weighted, atol=1e-6)
    assert stats["observation.state"]["count"] == [48]
