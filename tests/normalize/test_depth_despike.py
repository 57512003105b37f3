"""Depth despiking after the lift: brute-force running statistics, spikes removed, real motion
kept, and on the demo's depth-camera speaker the error against the generator's true points."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from gesturedata.errors import NormalizeError
from gesturedata.normalize import despike_depth
from gesturedata.normalize.despike import _running_median_and_mad
from gesturedata.types import KeypointSequence, Provenance


def _seq(points: np.ndarray, rate_hz: float = 30.0) -> KeypointSequence:
    t = points.shape[0]
    return KeypointSequence(
        points=points.astype(np.float32),
        confidence=np.ones(points.shape[:2], dtype=np.float32),
        layout="BODY_25",
        space="metric",
        times=np.arange(t) / rate_hz,
        frame_id="camera_color_optical_frame",
        provenance=Provenance("synthetic.mcap"),
        start_ns=0,
    )


def _on_rays(z: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """(T, K, 3) points at depths ``z`` (T, K) on fixed rays through random pixels."""
    rays = np.concatenate(
        [rng.uniform(-0.4, 0.4, (1, z.shape[1], 2)), np.ones((1, z.shape[1], 1))], 2
    )
    out: np.ndarray = rays * z[..., None]
    return out


def test_running_median_and_mad_match_brute_force() -> None:
    rng = np.random.default_rng(0)
    z = rng.normal(2.0, 0.1, (300, 5))
    z[rng.random(z.shape) < 0.1] = np.nan
    z[40:60, 2] = np.nan  # a gap longer than the window
    med, mad = _running_median_and_mad(z, 7)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN windows
        want_med = np.array(
            [[np.nanmedian(z[max(0, i - 7) : i + 8, k]) for k in range(5)] for i in range(300)]
        )
        want_mad = np.array(
            [
                [
                    np.nanmedian(np.abs(z[max(0, i - 7) : i + 8, k] - want_med[i, k]))
                    for k in range(5)
                ]
                for i in range(300)
            ]
        )
    np.testing.assert_array_equal(np.isnan(med), np.isnan(want_med))
    np.testing.assert_allclose(med, want_med, atol=1e-12, equal_nan=True)
    np.testing.assert_allclose(mad, want_mad, atol=1e-12, equal_nan=True)


def test_spikes_return_to_the_true_depth_and_the_rest_is_untouched() -> None:
    rng = np.random.default_rng(1)
    t = np.arange(900) / 30.0
    truth = 2.0 + 0.15 * np.sin(2 * np.pi * 0.4 * t[:, None] + rng.uniform(0, 6, (1, 6)))
    measured = truth + rng.normal(0.0, 0.004, truth.shape)  # 4 mm depth noise
    spikes = np.zeros(truth.shape, dtype=bool)
    for k in range(6):  # runs of 1-2 frames that hit the wall 1.5 m behind, or a nearer limb,
        # at least 8 frames apart (a median filter cannot undo spikes that are most of a window)
        starts = np.cumsum(rng.integers(8, 60, 40)) + int(rng.integers(0, 8))
        for start in starts[starts < 895]:
            spikes[start : start + rng.integers(1, 3), k] = True
    jump = rng.choice([1.5, -0.25], truth.shape)
    measured = np.where(spikes, measured + jump, measured)
    points = _on_rays(measured, rng)
    out = despike_depth(_seq(points))
    z = out.points[..., 2].astype(np.float64)
    back = np.abs(z - truth) < 0.04  # the median of the neighbours: noise and slope
    assert back[spikes & (jump > 0)].all()  # the wall: always
    # a nearer limb 25 cm in front: 9 in 10 (a 2-frame one on the steepest stretch of
    # the 0.3 m/s motion is within the window's own spread and is kept)
    assert back[spikes & (jump < 0)].mean() > 0.9
    clean = ~spikes
    moved = np.abs(z - measured) > 1e-6
    assert moved[clean].mean() < 0.01  # the noise is not a spike
    step = out.provenance.steps[-1]
    assert step["step"] == "despike_depth" and step["window_frames"] == 7
    assert step["points_moved"] == int(moved.sum())
    # points stay on their rays: x / z and y / z unchanged
    np.testing.assert_allclose(
        out.points[..., :2] / out.points[..., 2:], points[..., :2] / points[..., 2:], rtol=1e-5
    )


@pytest.mark.parametrize("rate_hz", [30.0, 60.0])
def test_fast_real_motion_towards_the_camera_is_kept(rate_hz: float) -> None:
    # a hand pushed 30 cm towards the camera and back in 0.3 s, and a 1 m/s approach
    t = np.arange(int(3 * rate_hz)) / rate_hz
    push = 2.0 - 0.3 * np.clip(1 - np.abs(t - 1.0) / 0.15, 0, None)
    approach = 2.5 - np.clip(t - 1.5, 0, 1.0)
    z = np.stack([push, approach], 1)
    out = despike_depth(_seq(_on_rays(z, np.random.default_rng(2)), rate_hz))
    np.testing.assert_allclose(out.points[..., 2], z, atol=1e-6)
    assert out.provenance.steps[-1]["points_moved"] == 0


def test_bad_input_is_refused() -> None:
    flat = _seq(np.zeros((10, 3, 3)))
    with pytest.raises(NormalizeError, match="window_s"):
        despike_depth(flat, window_s=0.0)
    from dataclasses import replace

    with pytest.raises(NormalizeError, match="metric points"):
        despike_depth(replace(flat, space="pixel"))


@pytest.mark.slow
def test_demo_depth_camera_speaker_against_the_true_points(demo_recordings: Path) -> None:
    from gesturedata.demo._writer import true_keypoints
    from gesturedata.ingest import read
    from gesturedata.layouts import layout_points
    from gesturedata.normalize import lift_to_3d, mask_low_confidence, pick_speaker

    rec = read(demo_recordings / "speaker_a.mcap")
    assert rec.people is not None and rec.depth is not None and rec.camera_info is not None
    seq = mask_low_confidence(pick_speaker(rec.people), 0.3)
    lifted = lift_to_3d(seq, rec.depth, rec.camera_info)
    fixed = despike_depth(lifted)
    times, truth = true_keypoints("speaker_a")
    manifest_start = json.loads((demo_recordings / "demo_manifest.json").read_text())["start_ns"]
    frame = np.clip(
        np.rint(((lifted.start_ns - manifest_start) * 1e-9 + lifted.times) * 30), 0, len(times) - 1
    )
    true_z = truth[frame.astype(int), :, 2]
    names = layout_points("BODY_25+HANDS")

    def p99(points: np.ndarray, name: str) -> float:
        e = points[:, names.index(name), 2] - true_z[:, names.index(name)]
        e = e[np.isfinite(e)]
        return float(np.percentile(np.abs(e - np.median(e)), 99))

    found = {n: (p99(lifted.points, n), p99(fixed.points, n)) for n in names[:8] + names[25:]}
    for name in names[:8]:  # body points never worse (the elbow hidden behind the hand is
        before, after = found[name]  # not a spike: kept; fingertips' depth is chaos either way)
        assert after <= before + 0.002, (name, before, after)
    for name in ("RWrist", "RHand.Wrist", "RHand.Middle1", "LHand.Middle1"):  # 0.35-1.9 m before
        before, after = found[name]
        assert after < 0.12 and after < 0.25 * before, (name, before, after)
