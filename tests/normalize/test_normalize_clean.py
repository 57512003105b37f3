"""Confidence masking, gap filling and segment splitting."""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
import pytest
from normalize_synth import LAYOUT, make_seq

from gesturedata import layouts
from gesturedata.errors import DroppedFramesWarning, NormalizeError
from gesturedata.normalize import fill_gaps, mask_low_confidence

FS = 30.0


def _linear_seq(n: int = 120):
    t = np.arange(n) / FS
    rng = np.random.default_rng(1)
    start = rng.normal(size=(67, 3))
    vel = rng.normal(size=(67, 3))
    pts = start[None] + vel[None] * t[:, None, None]  # linear in time: interpolation is exact
    return make_seq(pts, t), pts


def test_mask_low_confidence_counts() -> None:
    seq, _ = _linear_seq(10)
    conf = seq.confidence.copy()
    conf[2, 4] = 0.1
    conf[3, :5] = 0.29
    conf[4, 6] = np.nan
    out = mask_low_confidence(replace(seq, confidence=conf), threshold=0.3)
    assert np.isnan(out.points[2, 4]).all() and np.isnan(out.points[3, :5]).all()
    assert np.isnan(out.points[4, 6]).all()
    assert np.isfinite(out.points[3, 5:]).all()
    assert out.provenance.steps[-1] == {
        "step": "mask_low_confidence",
        "threshold": 0.3,
        "masked_points": 7,
    }
    assert np.isfinite(seq.points).all()  # the input is not modified
    with pytest.raises(NormalizeError, match="threshold"):
        mask_low_confidence(seq, threshold=1.5)


def test_short_gaps_filled_long_core_gap_splits() -> None:
    seq, truth = _linear_seq(120)
    pts = seq.points.copy()
    nose = layouts.index(LAYOUT, "Nose")
    lwrist = layouts.index(LAYOUT, "LWrist")
    thumb = layouts.index(LAYOUT, "LHand.ThumbTip")
    pts[10:15, nose] = np.nan  # 5 frames: span 6/30 = 0.2 s → filled
    pts[30:36, nose] = np.nan  # 6 frames: span 0.233 s → stays NaN (non-core: frame kept)
    pts[60:70, lwrist] = np.nan  # core point, 10 frames → frames dropped, new segment
    pts[100:103, thumb] = np.nan  # 3 frames → filled
    pts[119, nose] = np.nan  # at the end: never extrapolated
    with pytest.warns(DroppedFramesWarning, match="dropped 10 of 120 frames"):
        out = fill_gaps(replace(seq, points=pts), max_gap_s=0.2)
    assert out.n_frames == 110
    kept = np.r_[0:60, 70:120]
    np.testing.assert_array_equal(out.times, seq.times[kept])
    np.testing.assert_array_equal(out.segments, np.r_[np.zeros(60), np.ones(50)].astype(np.int32))
    np.testing.assert_allclose(out.points[10:15, nose], truth[10:15, nose], atol=1e-5)
    np.testing.assert_allclose(out.points[60 + 30 : 60 + 33, thumb], truth[100:103, thumb], 1e-5)
    assert np.isnan(out.points[30:36, nose]).all()
    assert np.isnan(out.points[-1, nose]).all()
    step = out.provenance.steps[-1]
    assert step == {
        "step": "fill_gaps",
        "max_gap_s": 0.2,
        "filled_points": 8,
        "dropped_frames": 10,
        "segments": 2,
    }


def test_fill_never_crosses_segments_or_time_jumps() -> None:
    seq, _ = _linear_seq(60)
    t = seq.times.copy()
    t[30:] += 1.0  # messages lost for one second
    pts = seq.points.copy()
    nose = layouts.index(LAYOUT, "Nose")
    pts[29:31, nose] = np.nan  # straddles the jump
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing dropped: no warning
        out = fill_gaps(replace(seq, times=t, points=pts), max_gap_s=0.2)
    assert out.n_frames == 60
    np.testing.assert_array_equal(out.segments[:30], 0)
    np.testing.assert_array_equal(out.segments[30:], 1)
    assert np.isnan(out.points[29:31, nose]).all()  # the gap spans 1.07 s: not filled
    # an existing segment boundary is respected even without a time jump
    seg = np.r_[np.zeros(30), np.ones(30)].astype(np.int32)
    out2 = fill_gaps(replace(seq, points=pts, segments=seg), max_gap_s=0.2)
    assert np.isnan(out2.points[29:31, nose]).all()
    assert out2.provenance.steps[-1]["segments"] == 2


def test_no_frame_with_core_points_is_an_error() -> None:
    seq, _ = _linear_seq(20)
    pts = seq.points.copy()
    pts[:, layouts.index(LAYOUT, "RElbow")] = np.nan
    with pytest.raises(NormalizeError, match="RElbow"):
        fill_gaps(replace(seq, points=pts))
    with pytest.raises(NormalizeError, match="max_gap_s"):
        fill_gaps(seq, max_gap_s=-1)


def test_missing_runs_match_a_frame_by_frame_scan() -> None:
    from gesturedata.normalize._arrays import missing_runs

    rng = np.random.default_rng(5)
    for _ in range(200):
        t, c = int(rng.integers(1, 40)), int(rng.integers(1, 5))
        missing = rng.random((t, c)) < rng.random()
        seg = np.cumsum(rng.random(t) < 0.2).astype(np.int32)
        want = []
        for j in range(c):  # runs in column order, then time: what the vectorised code returns
            i = 0
            while i < t:
                if not missing[i, j]:
                    i += 1
                    continue
                k = i
                while k + 1 < t and missing[k + 1, j] and seg[k + 1] == seg[i]:
                    k += 1
                prev = i - 1 if i > 0 and seg[i - 1] == seg[i] else -1
                nxt = k + 1 if k + 1 < t and seg[k + 1] == seg[k] else -1
                want.append((j, i, k + 1, prev, nxt))
                i = k + 1
        got = list(zip(*(a.tolist() for a in missing_runs(missing, seg)), strict=True))
        assert got == want
