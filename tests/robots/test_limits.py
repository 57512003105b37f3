"""Joint limits, coupled limits, the velocity limiter, and robot lookup."""

from __future__ import annotations

import numpy as np
import pytest

from gesturedata.errors import RetargetError
from gesturedata.robots import KNOWN_ROBOTS, UNIT_JOINTS, get_robot


def test_known_robots_and_unit_joints() -> None:
    assert KNOWN_ROBOTS == ("pepper", "nao")
    for name in KNOWN_ROBOTS:
        model = get_robot(name)
        assert model.unit_joints == UNIT_JOINTS
        assert set(UNIT_JOINTS) <= set(model.joints)
        lo, hi, _ = model.limits()
        neutral = np.array([model.neutral[j] for j in UNIT_JOINTS])
        assert np.all((neutral >= lo) & (neutral <= hi))
    assert {"HipRoll", "HipPitch", "KneePitch"} <= set(get_robot("pepper").joints)


def test_unknown_robot_lists_known() -> None:
    with pytest.raises(RetargetError, match="known robots: pepper, nao"):
        get_robot("r2d2")
    with pytest.raises(RetargetError, match="no joint 'Tail'"):
        get_robot("pepper").limits(("Tail",))


def test_pepper_limit_values_and_signs() -> None:
    lo, hi, v = get_robot("pepper").limits(("LShoulderRoll", "RShoulderRoll", "LHand", "HeadYaw"))
    np.testing.assert_allclose(lo, [0.00872665, -1.56207, 0.02, -2.08567])
    np.testing.assert_allclose(hi, [1.56207, -0.00872665, 0.98, 2.08567])
    np.testing.assert_allclose(v, [9.22756, 9.22756, 12.56, 7.33998])


def test_clip_plain_and_coupled() -> None:
    model = get_robot("pepper")
    joints = ("HeadYaw", "HeadPitch", "LElbowYaw", "LElbowRoll", "RElbowYaw", "RElbowRoll")
    q = np.array(
        [
            [0.0, 0.6, 0.0, -1.7, 0.0, 1.7],  # head pitch above the 25.5° coupled bound
            [np.radians(119.5), 0.3, np.radians(-119.5), -1.5, np.radians(119.5), 1.5],
            [np.radians(47.45), 0.0, np.radians(-90.0), -1.0, np.radians(90.0), 1.0],
            [3.0, -1.0, 3.0, 0.5, -3.0, -0.5],  # plain limits
        ]
    )
    out, mask = model.clip(q, joints)
    deg = np.degrees(out)
    assert deg[0, 1] == pytest.approx(25.5)
    assert deg[0, 3] == pytest.approx(-89.5, abs=1e-3) and deg[0, 5] == pytest.approx(
        89.5, abs=1e-3
    )
    assert deg[1, 1] == pytest.approx(13.5)
    assert deg[1, 3] == pytest.approx(-78.0) and deg[1, 5] == pytest.approx(78.0)
    # at |yaw| 47.45° (halfway 33.3 … 61.6) the head range is halfway, too
    assert not mask[2, 1]
    lo, hi = model.coupled_bounds("HeadPitch", np.radians(np.array([47.45])))
    assert np.degrees(hi[0]) == pytest.approx((25.5 + 20.9) / 2)
    assert np.degrees(lo[0]) == pytest.approx((-40.5 - 35.2) / 2)
    assert not mask[2].any()
    np.testing.assert_allclose(out[3, [0, 2, 4]], [2.08567, 2.08567, -2.08567])
    assert out[3, 3] == pytest.approx(np.radians(-0.5)) and out[3, 5] == pytest.approx(
        np.radians(0.5)
    )
    assert mask[0].tolist() == [False, True, False, True, False, True]
    assert q[0, 1] == 0.6  # input untouched


def test_limit_velocity_forward_pass() -> None:
    model = get_robot("pepper")
    times = np.arange(6) / 10.0  # 10 Hz
    q = np.zeros((6, 1))
    q[2:, 0] = 2.0  # a 2 rad step at frame 2; HeadYaw may move 0.734 rad per frame
    out, mask = model.limit_velocity(q, times, ("HeadYaw",))
    step = 7.33998 * 0.1
    np.testing.assert_allclose(out[:, 0], [0, 0, step, 2 * step, 2.0, 2.0])
    assert mask[:, 0].tolist() == [False, False, True, True, False, False]
    # a segment boundary resets the limiter
    out2, _ = model.limit_velocity(
        q, times, ("HeadYaw",), segments=np.array([0, 0, 1, 1, 1, 1], np.int32)
    )
    np.testing.assert_allclose(out2[:, 0], q[:, 0])


def test_enforce_limits_keeps_both_limits() -> None:
    model = get_robot("pepper")
    rng = np.random.default_rng(3)
    n = 3000
    times = np.cumsum(rng.uniform(0.01, 0.05, n))
    lo, hi, vmax = model.limits()
    q = np.cumsum(rng.normal(0, 0.3, (n, 14)), axis=0) * 0.2
    out, mask = model.enforce_limits(q, times)
    assert np.all(out >= lo - 1e-12) and np.all(out <= hi + 1e-12)
    speed = np.abs(np.diff(out, axis=0)) / np.diff(times)[:, None]
    assert np.all(speed <= vmax * (1 + 1e-9))
    joints = model.unit_joints
    for dep, ind in (("HeadPitch", "HeadYaw"), ("LElbowRoll", "LElbowYaw"),
                     ("RElbowRoll", "RElbowYaw")):  # fmt: skip
        blo, bhi = model.coupled_bounds(dep, out[:, joints.index(ind)])
        col = out[:, joints.index(dep)]
        assert np.all(col >= blo - 1e-9) and np.all(col <= bhi + 1e-9)
    assert mask.any() and not mask.all()
    # where nothing was changed the output equals the input
    np.testing.assert_array_equal(out[~mask], q[~mask])
