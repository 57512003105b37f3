"""Segmentation by joint speed and FFT features, on hand-built signals and real MediaPipe data."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gesturedata.errors import RecognitionError
from gesturedata.recognition import (
    ARM_JOINTS,
    fft_features,
    moving_segments,
    segment_speeds,
    segment_trajectory,
)
from gesturedata.types import JointTrajectory


def _traj(q: np.ndarray, fps: float, segments: np.ndarray | None = None) -> JointTrajectory:
    t = np.arange(q.shape[0]) / fps
    return JointTrajectory(t, q, ARM_JOINTS, "pepper", segments=segments)


def _bump(t: np.ndarray, a: float, b: float, amp: float) -> np.ndarray:
    u = np.clip((t - a) / (b - a), 0, 1)
    return amp * (0.5 - 0.5 * np.cos(2 * np.pi * u))


def test_segments_are_half_open_with_peak_speed() -> None:
    fps = 50.0
    t = np.arange(0, 6, 1 / fps)
    speeds = np.zeros((t.size, 2))
    speeds[(t >= 1.0) & (t < 2.0), 1] = 2.0
    speeds[(t >= 1.5) & (t < 1.52), 1] = 3.0
    found = segment_speeds(t, speeds, threshold=1.0, min_rest_s=0.5, channels=["a", "b"])
    assert len(found) == 1
    g = found[0]
    assert (g.start_index, g.stop_index) == (50, 100)  # frames [50, 100)
    assert g.start_s == pytest.approx(1.0) and g.stop_s == pytest.approx(2.0)
    assert g.peak_speed == 3.0 and g.peak_channel == "b"


def test_short_pauses_stay_inside_a_gesture_and_long_rests_split() -> None:
    fps = 30.0
    t = np.arange(0, 10, 1 / fps)
    speeds = np.zeros((t.size, 1))
    for a, b in ((1.0, 2.0), (2.4, 3.0), (5.0, 6.0)):  # 0.4 s pause, then a 2 s rest
        speeds[(t >= a) & (t < b)] = 1.0
    found = segment_speeds(t, speeds, threshold=0.5, min_rest_s=1.0)
    assert [(round(g.start_s, 2), round(g.stop_s, 2)) for g in found] == [(1.0, 3.0), (5.0, 6.0)]
    # a blip shorter than min_length_s is noise
    speeds[(t >= 8.0) & (t < 8.05)] = 1.0
    assert len(segment_speeds(t, speeds, threshold=0.5, min_rest_s=1.0, min_length_s=0.2)) == 2


def test_trajectory_segmentation_and_moving_only() -> None:
    fps = 30.0
    t = np.arange(0, 12, 1 / fps)
    q = np.zeros((t.size, 8))
    q[:, 6] = _bump(t, 2.0, 3.5, 1.0)  # RElbowYaw gesture
    q[:, 0] = _bump(t, 7.0, 8.0, 0.8)  # LShoulderPitch gesture
    traj = _traj(q, fps)
    found = segment_trajectory(traj, threshold_rad_s=0.3, min_rest_s=1.0)
    assert [g.peak_channel for g in found] == ["RElbowYaw", "LShoulderPitch"]
    for g, (a, b) in zip(found, ((2.0, 3.5), (7.0, 8.0)), strict=True):
        assert abs(g.start_s - a) < 0.2 and abs(g.stop_s - b) < 0.2
        # the peak of a cosine bump of amplitude A over D seconds is π A / D
        assert g.peak_speed == pytest.approx(np.pi * (1.0 if a == 2.0 else 0.8) / (b - a), rel=0.02)
    kept = moving_segments(traj, threshold_rad_s=0.3, min_rest_s=1.0)
    assert kept.n_frames == sum(g.stop_index - g.start_index for g in found)
    assert np.unique(kept.segments).tolist() == [0, 1]
    assert kept.provenance.steps[-1]["step"] == "moving_segments"
    # a gap in the input (segment ids) is never bridged
    ids = (t >= 2.75).astype(np.int32)
    split = segment_trajectory(_traj(q, fps, ids), threshold_rad_s=0.3, min_rest_s=1.0)
    assert len(split) == 3


def test_no_movement_is_said_plainly() -> None:
    traj = _traj(np.zeros((100, 8)), 30.0)
    assert segment_trajectory(traj) == []
    with pytest.raises(RecognitionError, match="no movement above"):
        moving_segments(traj)


def test_fft_features_are_the_first_m_dft_coefficients_over_n() -> None:
    rng = np.random.default_rng(1)
    q = rng.normal(size=(40, 3))
    m = 5
    f = fft_features(q, m)
    assert f.shape == (2 * m * 3,)
    n = np.arange(40)
    for j in range(3):
        c = np.array([(q[:, j] * np.exp(-2j * np.pi * k * n / 40)).sum() / 40 for k in range(m)])
        np.testing.assert_allclose(f[j * 2 * m : j * 2 * m + m], c.real, atol=1e-12)
        np.testing.assert_allclose(f[j * 2 * m + m : (j + 1) * 2 * m], c.imag, atol=1e-12)
    np.testing.assert_allclose(f[0], q[:, 0].mean())  # c_0 is the mean angle


def test_segment_too_short_for_the_fft_is_a_clear_error() -> None:
    with pytest.raises(RecognitionError, match="need at least 19 frames"):
        fft_features(np.zeros((12, 8)), 10)
    with pytest.raises(RecognitionError, match="non-finite"):
        fft_features(np.full((30, 2), np.nan), 10)


@pytest.mark.filterwarnings("ignore::gesturedata.errors.GestureDataWarning")
def test_real_mediapipe_recordings_segment(shared_data: Path) -> None:
    from gesturedata.pipeline import PipelineOptions, recording_to_trajectory

    files = sorted((shared_data / "keypoints/mediapipe_flesh").glob("*_body_world.csv"))
    assert len(files) == 7
    report = {}
    for p in files:
        traj = recording_to_trajectory(
            p, PipelineOptions(method="pantilt"), rate_hz=30.0
        ).trajectory
        found = segment_trajectory(traj)
        report[p.name.split("_p0_")[1].split("_")[0]] = [(g.start_s, g.stop_s) for g in found]
        for g in found:
            assert 0 <= g.start_s < g.stop_s <= traj.times[-1] + 0.05
            assert g.peak_speed > 0.8
    print("segments per trial (s):", report)
    # people gesture a concept word in every trial: every trial has movement
    assert all(report.values())
