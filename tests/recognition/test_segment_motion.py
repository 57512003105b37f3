"""Rest-relative hysteresis segmentation: against a frame-by-frame oracle, units, gaps, holds."""

from __future__ import annotations

import numpy as np
import pytest

from gesturedata.errors import RecognitionError
from gesturedata.recognition import ARM_JOINTS, moving_segments, segment_trajectory
from gesturedata.recognition.motion import SegmentParams, bridge_gaps, motion_intervals, smooth
from gesturedata.recognition.segment import DEFAULT_JOINT_PARAMS
from gesturedata.types import JointTrajectory


def _oracle(t: np.ndarray, s: np.ndarray, p: SegmentParams) -> tuple[list[tuple[int, int]], float]:
    """The segmentation rules of motion.py written as a plain loop over frames (no smoothing,
    no holds): an independent second implementation."""
    n = len(t)
    stretch = [0]
    for i in range(1, n):
        stretch.append(stretch[-1] + int(t[i] - t[i - 1] > p.max_gap_s + 1e-9))
    steps = [t[i + 1] - t[i] for i in range(n - 1) if stretch[i + 1] == stretch[i]]
    dt = float(np.median(steps))
    srt = sorted(s)

    # numpy's default quantile is linear interpolation between order statistics
    def q(x: float) -> float:
        h = (n - 1) * x
        lo = int(np.floor(h))
        return float(srt[lo] + (h - lo) * (srt[min(lo + 1, n - 1)] - srt[lo]))

    rest = max(q(p.rest_quantile), 0.02 * q(0.99))
    if p.max_rest_level is not None:
        rest = min(rest, p.max_rest_level)
    rest = max(rest, p.min_rest_level)
    enter, leave = p.enter * rest, p.leave * rest
    runs: list[list[int]] = []
    i = 0
    while i < n:
        if s[i] > leave:
            j = i
            while j + 1 < n and s[j + 1] > leave and stretch[j + 1] == stretch[i]:
                j += 1
            if max(s[i : j + 1]) > enter:
                runs.append([i, j + 1])
            i = j + 1
        else:
            i += 1
    merged: list[list[int]] = []
    for r in runs:
        if merged and stretch[r[0]] == stretch[merged[-1][1] - 1]:
            still = 0.0
            for k in range(merged[-1][1], r[0]):
                still += min(t[k + 1] - t[k], dt)
            if still < p.min_rest_s - 1e-9:
                merged[-1][1] = r[1]
                continue
        merged.append(list(r))
    out = []
    for a, b in merged:
        end = t[b - 1] + (min(t[b] - t[b - 1], dt) if b < n else dt)
        if end - t[a] >= p.min_length_s - 1e-9:
            out.append((a, b))
    return out, enter


def _signal(seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.arange(0, 30, 1 / 30)
    s = np.abs(rng.normal(0.05, 0.03, t.size))
    for _ in range(rng.integers(3, 9)):
        a = rng.uniform(0, 28)
        d = rng.uniform(0.1, 2.5)
        m = (t >= a) & (t < a + d)
        s[m] += rng.uniform(0.2, 2.0) * np.sin(np.pi * (t[m] - a) / d)
    keep = np.ones(t.size, bool)
    for _ in range(rng.integers(0, 4)):  # timestamp gaps, some bridged, some not
        a = int(rng.integers(0, t.size - 40))
        keep[a : a + int(rng.integers(3, 25))] = False
    return t[keep], s[keep]


@pytest.mark.parametrize("seed", range(12))
def test_intervals_match_a_frame_by_frame_oracle(seed: int) -> None:
    t, s = _signal(seed)
    p = SegmentParams(smooth_s=0.0, min_rest_s=0.6, min_length_s=0.2, max_gap_s=0.4)
    got, levels = motion_intervals(t, s, p)
    want, enter = _oracle(t, s, p)
    assert got == want
    assert levels["enter"] == pytest.approx(enter)


def test_relative_thresholds_do_not_depend_on_units() -> None:
    t, s = _signal(3)
    p = SegmentParams()
    base, lv = motion_intervals(t, s, p)
    assert base
    deg, lv_deg = motion_intervals(t, s * 180 / np.pi, p)  # rad/s → °/s
    assert deg == base
    assert lv_deg["enter"] == pytest.approx(lv["enter"] * 180 / np.pi)
    # an absolute threshold is the speed that starts a movement, in the input's units
    _, lv_abs = motion_intervals(t, s, SegmentParams(threshold=0.7))
    assert lv_abs["enter"] == 0.7 and lv_abs["leave"] == pytest.approx(0.7 * 2.5 / 5.0)


def test_hysteresis_extends_to_the_leave_level_and_ignores_weak_bumps() -> None:
    t = np.arange(0, 10, 0.01)
    s = np.full(t.size, 0.1)
    s[(t >= 2.0) & (t < 2.5)] = 0.3  # above leave (0.25), never above enter (0.5)
    s[(t >= 5.0) & (t < 6.0)] = 0.3
    s[(t >= 5.4) & (t < 5.6)] = 1.0
    p = SegmentParams(threshold=0.5, smooth_s=0.0, min_length_s=0.0)
    got, _ = motion_intervals(t, s, p)
    assert [(round(t[a], 2), round(t[b - 1] + 0.01, 2)) for a, b in got] == [(5.0, 6.0)]


def test_smoothing_is_a_centred_moving_average_within_stretches() -> None:
    v = np.arange(10.0)
    ids = np.array([0] * 5 + [1] * 5, np.int32)
    out = smooth(v, ids, 3)
    want = [
        np.mean(v[max(i - 1, 0 if i < 5 else 5) : min(i + 2, 5 if i < 5 else 10)])
        for i in range(10)
    ]
    np.testing.assert_allclose(out, want)
    np.testing.assert_array_equal(
        bridge_gaps(np.array([0, 0.1, 0.2, 0.9, 1.0]), None, 0.5), [0, 0, 0, 1, 1]
    )


def _traj(t: np.ndarray, q: np.ndarray) -> JointTrajectory:
    return JointTrajectory(t, q, ARM_JOINTS, "pepper")


def _bump(t: np.ndarray, a: float, b: float, amp: float) -> np.ndarray:
    u = np.clip((t - a) / (b - a), 0, 1)
    return amp * (0.5 - 0.5 * np.cos(np.pi * u))  # a ramp from 0 to amp


def _noisy(t: np.ndarray, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).normal(0, 0.002, (t.size, 8))


def test_a_hold_away_from_rest_stays_inside_the_gesture() -> None:
    t = np.arange(0, 12, 1 / 30)
    q = _noisy(t)
    # raise the arm (1.0–1.6 s), hold it 1.4 s, lower it (3.0–3.6 s); later a rest of 1.4 s
    # at the rest pose between two short beats
    q[:, 5] += _bump(t, 1.0, 1.6, 1.2) - _bump(t, 3.0, 3.6, 1.2)
    for a in (6.0, 8.0):
        q[:, 5] += _bump(t, a, a + 0.3, 0.4) - _bump(t, a + 0.3, a + 0.6, 0.4)
    found = segment_trajectory(_traj(t, q))
    spans = [(round(g.start_s, 1), round(g.stop_s, 1)) for g in found]
    assert len(found) == 3, spans
    assert abs(found[0].start_s - 1.0) < 0.15 and abs(found[0].stop_s - 3.6) < 0.15
    # without hold detection the raised, still arm is a rest and the gesture splits in two
    no_hold = segment_trajectory(_traj(t, q), DEFAULT_JOINT_PARAMS.with_(max_hold_s=0.5))
    assert len(no_hold) == 4


def test_timestamp_gaps_inside_a_gesture_are_bridged() -> None:
    t = np.arange(0, 10, 1 / 30)
    q = _noisy(t, 1)
    q[:, 1] += 0.5 * np.sin(2 * np.pi * 1.5 * t) * ((t > 2) & (t < 6))
    full = segment_trajectory(_traj(t, q))
    keep = ~(((t > 3.0) & (t < 3.3)) | ((t > 4.5) & (t < 4.8)))  # two 0.3 s holes
    gappy = segment_trajectory(_traj(t[keep], q[keep]))
    assert len(full) == len(gappy) == 1
    assert gappy[0].start_s == pytest.approx(full[0].start_s, abs=1 / 30)
    assert gappy[0].stop_s == pytest.approx(full[0].stop_s, abs=1 / 30)
    # a gap in a rest does not start a gesture
    rest = ~((t > 7.5) & (t < 7.8))
    assert len(segment_trajectory(_traj(t[rest], q[rest]))) == 1


def test_moving_only_uses_the_segmentation_defaults() -> None:
    t = np.arange(0, 8, 1 / 30)
    q = _noisy(t, 2)
    q[:, 0] += _bump(t, 2.0, 2.6, 0.8) - _bump(t, 3.0, 3.6, 0.8)
    kept = moving_segments(_traj(t, q))
    step = kept.provenance.steps[-1]
    for k, v in DEFAULT_JOINT_PARAMS.as_dict().items():
        assert step[k] == v
    assert kept.n_frames == sum(
        b - a for a, b in [(g.start_index, g.stop_index) for g in segment_trajectory(_traj(t, q))]
    )


@pytest.mark.parametrize(
    "bad",
    [
        {"enter": 0.0},
        {"leave": 6.0},
        {"rest_quantile": 1.0},
        {"min_rest_s": float("nan")},
        {"threshold": -1.0},
        {"hold_distance": -0.1},
    ],
)
def test_bad_parameters_are_clear_errors(bad: dict[str, float]) -> None:
    name = next(iter(bad))
    with pytest.raises(RecognitionError, match=f"parameter {name} "):
        SegmentParams(**bad)
