"""The noise floor's interval against replicate talks: more demo talks of one speaker (same person,
same capture, other seeds) are the independent oracle of how far two halves of a talk lie apart."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.slow


def _floor_and_bounds(
    fitted: object, windows: np.ndarray, blocks: np.ndarray
) -> tuple[float, float, float]:
    from gesturedata.evaluation.scoring import _boot_fd, _boot_stats, block_counts, fd_of_features
    from gesturedata.evaluation.space_runs import summary

    f = fitted.transform(windows)  # type: ignore[attr-defined]
    half = f.shape[0] // 2
    fa, fb = f[:half], f[half : 2 * half]
    floor = fd_of_features(fa, fb)
    boot = _boot_fd(
        _boot_stats(fa, block_counts(blocks[:half], 400, 2)),
        fb,
        block_counts(blocks[half : 2 * half], 400, 3),
    )
    lo, hi = summary([floor], boot)["ci95"]
    return floor, float(lo), float(hi)


def test_bias_shifted_floor_interval_holds_other_talks(tmp_path: Path) -> None:
    from gesturedata.demo._writer import _speaker_file
    from gesturedata.evaluation.evaluate import windows_and_blocks
    from gesturedata.evaluation.spaces import make_space, space_window
    from gesturedata.pipeline import recording_to_trajectory

    talks = []
    for seed in range(1, 9):
        out = tmp_path / str(seed)
        out.mkdir()
        _speaker_file(out, "speaker_c", seed, 120.0)
        folder = next(p for p in out.iterdir() if p.is_dir())
        talks.append(recording_to_trajectory(folder, fps=30.0, rate_hz=15.0).trajectory)
    space = make_space("kinematic", rate_hz=15.0, unit_length=4)  # the default space
    window = space_window(space)
    assert window is not None
    # 6-s blocks of 4-frame strides, as evaluate's block bootstrap
    items = [windows_and_blocks([t], window, 4, block_frames=90) for t in talks]
    fitted = space.fit(items[0][0], np.random.default_rng(0))
    rows = [_floor_and_bounds(fitted, w, b) for w, b in items[1:]]
    floors = np.array([r[0] for r in rows])
    above = [np.mean(np.delete(floors, i) > r[2]) for i, r in enumerate(rows)]
    below = [np.mean(np.delete(floors, i) < r[1]) for i, r in enumerate(rows)]
    # a 95 % interval: another talk's floor falls outside on either side rarely (nominal 2.5 %)
    assert np.mean(above) <= 0.1 and np.mean(below) <= 0.15, (floors, rows)
    # and it is not vacuous: its upper bound is within 3x the floor (the plain percentile bound
    # of the same draws was 2.6-3.5x on the demo)
    assert all(hi < 3.0 * fl for fl, _, hi in rows), rows
