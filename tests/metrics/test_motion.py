"""Motion measures: finite-difference derivatives with fps, path length, histograms, battery."""

from __future__ import annotations

import numpy as np
import pytest

from gesturedata.errors import MetricsError
from gesturedata.metrics import (
    hellinger_distance,
    mean_acceleration,
    mean_jerk,
    mean_speed,
    motion_battery,
    path_length,
    speed_histogram,
)
from gesturedata.types import JointTrajectory


@pytest.mark.parametrize("fps", [20.0, 25.0, 60.0])
def test_derivatives_of_a_cubic_are_exact(fps: float) -> None:
    # x(t) = (t^3, 2 t^2, 3 t) m: the third finite difference of a cubic is exact, jerk = 6 m/s^3
    t = np.arange(40) / fps
    x = np.stack([t**3, np.zeros_like(t), np.zeros_like(t)], axis=1)
    assert mean_jerk(x, fps) == pytest.approx(6.0, rel=1e-6)
    y = np.stack([2 * t**2, np.zeros_like(t)], axis=1)
    assert mean_acceleration(y, fps) == pytest.approx(4.0, rel=1e-9)
    z = (3 * t)[:, None]
    assert mean_speed(z, fps) == pytest.approx(3.0, rel=1e-12)


def test_jerk_scales_with_fps_cubed() -> None:
    x = np.random.default_rng(0).normal(size=(50, 3))
    assert mean_jerk(x, 30.0) == pytest.approx(mean_jerk(x, 15.0) * 8)


def test_points_norm_over_xyz_then_mean_over_points() -> None:
    rng = np.random.default_rng(1)
    x = rng.normal(size=(30, 4, 3))
    expected = np.mean([mean_jerk(x[:, p], 25.0) for p in range(4)])
    assert mean_jerk(x, 25.0) == pytest.approx(expected)
    expected_len = np.mean([path_length(x[:, p]) for p in range(4)])
    assert path_length(x) == pytest.approx(expected_len)


def test_path_length_of_a_square() -> None:
    corners = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 0]], dtype=float)
    assert path_length(corners) == pytest.approx(4.0)
    assert path_length(corners[:1]) == 0.0


@pytest.mark.parametrize(
    ("func", "x", "fps", "message"),
    [
        (mean_jerk, np.zeros((3, 3)), 25.0, "at least 4 frames"),
        (mean_acceleration, np.zeros((2, 3)), 25.0, "at least 3 frames"),
        (mean_jerk, np.zeros((10, 3)), 0.0, "fps must be a positive"),
        (mean_jerk, np.zeros((10, 3)), float("nan"), "fps must be a positive"),
        (mean_jerk, np.zeros((10,)), 25.0, r"shape \(T, D\) or \(T, P, 3\)"),
        (mean_jerk, np.zeros((10, 2, 2)), 25.0, r"shape \(T, D\) or \(T, P, 3\)"),
    ],
)
def test_bad_input(func: object, x: np.ndarray, fps: float, message: str) -> None:
    with pytest.raises(MetricsError, match=message):
        func(x, fps)  # type: ignore[operator]


def test_nan_is_an_error_naming_frames() -> None:
    x = np.zeros((10, 3))
    x[4, 1] = np.nan
    with pytest.raises(MetricsError, match=r"1 frames hold NaN.*\[4\]"):
        mean_jerk(x, 25.0)
    with pytest.raises(MetricsError, match="NaN"):
        path_length(x)


def test_speed_histogram_overflow_and_hellinger() -> None:
    fps = 10.0
    # steps of 0.05, 0.15, 0.25 and 2.0 m per frame -> 0.5, 1.5, 2.5, 20 m/s
    steps = np.array([0.05, 0.15, 0.25, 2.0])
    x = np.concatenate([[0.0], np.cumsum(steps)])[:, None]
    h = speed_histogram(x, fps, [0.0, 1.0, 2.0, 3.0])
    assert h.counts.tolist() == [1, 1, 1, 1]  # the 20 m/s step is in the overflow bin, not lost
    h2 = speed_histogram(x, fps, 3, max_speed=3.0)
    np.testing.assert_array_equal(h2.edges, h.edges)
    assert h.frequencies.sum() == pytest.approx(1.0)
    assert hellinger_distance(h, h2) == pytest.approx(0.0, abs=1e-12)
    assert hellinger_distance([1, 0], [0, 1]) == pytest.approx(1.0)
    # H^2 = 1 - sum sqrt(p q) for p = (0.5, 0.5), q = (0.9, 0.1)
    expected = np.sqrt(1 - (np.sqrt(0.45) + np.sqrt(0.05)))
    assert hellinger_distance([5, 5], [9, 1]) == pytest.approx(expected)
    with pytest.raises(MetricsError, match="different bin edges"):
        hellinger_distance(h, speed_histogram(x, fps, [0.0, 1.0, 5.0]))
    with pytest.raises(MetricsError, match="starting at 0"):
        speed_histogram(x, fps, [0.5, 1.0])
    with pytest.raises(MetricsError, match="max_speed"):
        speed_histogram(x, fps, 4)


class _TinyArm:
    """Test-only kinematics: each point moves with one joint, positions = joint values (m)."""

    name = "tiny"

    def forward_kinematics(
        self, q: np.ndarray, joints: tuple[str, ...] | list[str] | None = None
    ) -> dict[str, np.ndarray]:
        assert joints is not None
        cols = {j: q[:, i] for i, j in enumerate(joints)}
        zero = np.zeros(q.shape[0])
        return {
            p: np.stack([cols[f"{p}X"], zero, zero], axis=1)
            for p in ("LHand", "RHand", "LElbow", "RElbow")
        }


def _tiny_traj(fps: float = 20.0) -> JointTrajectory:
    n1, n2 = 30, 50
    t1 = np.arange(n1) / fps
    t2 = 10.0 + np.arange(n2) / fps  # a gap of several seconds between segments
    times = np.r_[t1, t2]
    joints = ("LHandX", "RHandX", "LElbowX", "RElbowX", "HeadPitch", "HeadYaw")
    q = np.zeros((n1 + n2, len(joints)))
    q[:n1, 0] = t1**3  # jerk 6 in segment 0
    q[n1:, 0] = 100.0 + 0.5 * (t2 - 10.0) ** 3  # jerk 3 in segment 1, offset jump at the gap
    q[:, 1] = np.r_[2 * t1, 2 * (t2 - 10.0)]  # constant speed 2 m/s, no jerk
    q[:, 4] = np.r_[t1**3, (t2 - 10.0) ** 3]  # head pitch: angular jerk 6 rad/s^3
    segments = np.r_[np.zeros(n1), np.ones(n2)].astype(np.int32)
    return JointTrajectory(times=times, q=q, joints=joints, robot="tiny", segments=segments)


def test_battery_per_segment_never_differences_across_the_gap() -> None:
    traj = _tiny_traj()
    b = motion_battery(traj, robot=_TinyArm())
    # jerk combined over segments, weighted by their (T_s - 3) jerk terms: (27 * 6 + 47 * 3) / 74
    assert b.effectors["LHand"]["jerk"] == pytest.approx((27 * 6 + 47 * 3) / 74, rel=1e-6)
    assert b.effectors["RHand"]["jerk"] == pytest.approx(0.0, abs=1e-6)
    assert b.effectors["RHand"]["speed"] == pytest.approx(2.0)
    # path length summed over segments, the 100 m jump at the gap is not travelled
    lhand = (29 / 20) ** 3 + 0.5 * (49 / 20) ** 3
    assert b.effectors["LHand"]["path_length"] == pytest.approx(lhand)
    assert b.duration_s == pytest.approx(29 / 20 + 49 / 20)
    assert b.effectors["RHand"]["path_length_per_min"] == pytest.approx(120.0)
    assert b.head["pitch_jerk"] == pytest.approx(6.0, rel=1e-6)
    assert b.head["yaw_jerk"] == pytest.approx(0.0, abs=1e-9)
    assert b.fps == pytest.approx(20.0)
    doc = b.to_dict()
    assert set(doc) == {"effectors", "head", "duration_s", "fps", "parameters"}
    assert doc["parameters"]["units"]["jerk"] == "m/s^3" and doc["parameters"]["segments"] == 2
    assert doc["parameters"]["frame"] == "torso"


def test_battery_fps_comes_from_the_timestamps() -> None:
    slow, fast = _tiny_traj(10.0), _tiny_traj(40.0)
    arm = _TinyArm()
    assert motion_battery(slow, robot=arm).fps == pytest.approx(10.0)
    # same cubic in time, sampled 4x faster: the jerk is unchanged (fps is not hard-coded)
    assert motion_battery(fast, robot=arm).head["pitch_jerk"] == pytest.approx(6.0, rel=1e-6)


def test_battery_rejects_uneven_sampling_and_nan() -> None:
    traj = _tiny_traj()
    times = traj.times.copy()
    times[5] += 0.02
    uneven = JointTrajectory(times, traj.q, traj.joints, "tiny", segments=traj.segments)
    with pytest.raises(MetricsError, match=r"not evenly spaced.*resample"):
        motion_battery(uneven, robot=_TinyArm())
    q = traj.q.copy()
    q[3, 0] = np.nan
    with pytest.raises(MetricsError, match="NaN"):
        motion_battery(
            JointTrajectory(traj.times, q, traj.joints, "tiny", segments=traj.segments),
            robot=_TinyArm(),
        )


def test_battery_with_the_pepper_model() -> None:
    from gesturedata.robots import UNIT_JOINTS, get_robot

    fps = 25.0
    t = np.arange(int(10 * fps)) / fps
    model = get_robot("pepper")
    q = np.tile([model.neutral[j] for j in UNIT_JOINTS], (t.size, 1))
    i = UNIT_JOINTS.index("LShoulderPitch")
    q[:, i] += 0.3 * np.sin(2 * np.pi * 0.5 * t)
    traj = JointTrajectory(times=t, q=q, joints=UNIT_JOINTS, robot="pepper")
    b = motion_battery(traj)
    # only the left arm moves; the right arm and the head stay still
    assert b.effectors["LHand"]["path_length"] > b.effectors["LElbow"]["path_length"] > 0.1
    assert b.effectors["RHand"]["path_length"] == pytest.approx(0.0, abs=1e-9)
    assert b.head["pitch_jerk"] == pytest.approx(0.0, abs=1e-9)
    # the hand's path equals the FK positions' path length computed directly
    lhand = model.forward_kinematics(q, UNIT_JOINTS)["LHand"]
    assert b.effectors["LHand"]["path_length"] == pytest.approx(path_length(lhand))
    assert b.effectors["LHand"]["jerk"] == pytest.approx(mean_jerk(lhand, fps))
    assert b.parameters["robot"] == "pepper"
