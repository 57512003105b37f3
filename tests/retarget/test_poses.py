"""Known human poses → expected robot joint values and the sign conventions of docs/retarget.md."""

from __future__ import annotations

import numpy as np
import pytest
from retarget_helpers import build_seq, head_points

from gesturedata.retarget import retarget
from gesturedata.robots import get_robot

SHOULDER = 0.2  # m, half shoulder width of the synthetic person
DELTA_PEPPER = np.degrees(np.arctan2(0.015, 0.1812))  # 4.73°, elbow offset angle


def _unit(v: tuple[float, float, float]) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    return a / np.linalg.norm(a)


def _arm(side: str, upper: np.ndarray, fore: np.ndarray) -> dict[str, np.ndarray]:
    """Shoulder, elbow, wrist (T, 3) from unit directions (T, 3) given in the LEFT arm's terms;
    the right arm is the sagittal mirror image."""
    sign = 1.0 if side == "L" else -1.0
    flip = np.array([1.0, sign, 1.0])
    s = np.array([0.0, sign * SHOULDER, 0.0])
    e = s + 0.28 * upper * flip
    w = e + 0.25 * fore * flip
    return {f"{side}Shoulder": np.broadcast_to(s, e.shape).copy(), f"{side}Elbow": e,
            f"{side}Wrist": w}  # fmt: skip


def _pose(upper: tuple[float, float, float], fore: tuple[float, float, float], n: int = 10,
          **kw: object) -> dict[str, float]:  # fmt: skip
    u, f = np.tile(_unit(upper), (n, 1)), np.tile(_unit(fore), (n, 1))
    pts = {**_arm("L", u, f), **_arm("R", u, f)}
    pts.update(head_points(np.zeros(n), np.zeros(n), np.array([0.0, 0.0, 0.2])))
    traj = retarget(build_seq(pts), head_neutral_pitch=0.0, **kw)  # type: ignore[arg-type]
    return {j: float(np.degrees(np.median(traj.column(j)))) for j in traj.joints}


def test_arms_hanging() -> None:
    d = _pose((0, 0, -1), (0, 0, -1))
    assert d["LShoulderPitch"] == pytest.approx(90.0, abs=0.5)
    assert d["RShoulderPitch"] == pytest.approx(90.0, abs=0.5)
    # the elbow offset asks for −4.7° roll: clipped to the inner limit ±0.5°
    assert d["LShoulderRoll"] == pytest.approx(0.5, abs=0.01)
    assert d["RShoulderRoll"] == pytest.approx(-0.5, abs=0.01)
    # a straight human arm: Pepper bends by its fixed 9° elbow tilt and 4.7° offset only
    assert -11.0 < d["LElbowRoll"] < 0 and 0 < d["RElbowRoll"] < 11.0


def test_arms_forward() -> None:
    d = _pose((1, 0, 0), (1, 0, 0))
    assert d["LShoulderPitch"] == pytest.approx(0.0, abs=0.5)
    assert d["RShoulderPitch"] == pytest.approx(0.0, abs=0.5)
    assert -11.0 < d["LElbowRoll"] < 0 and 0 < d["RElbowRoll"] < 11.0


def test_arms_out_to_the_side() -> None:
    tilt = np.radians(10.0)  # 10° below horizontal, so ShoulderPitch is defined
    d = _pose((0, np.cos(tilt), -np.sin(tilt)), (0, np.cos(tilt), -np.sin(tilt)))
    assert d["LShoulderPitch"] == pytest.approx(90.0, abs=0.5)
    assert d["LShoulderRoll"] == pytest.approx(80.0 - DELTA_PEPPER, abs=0.5)
    assert d["RShoulderRoll"] == pytest.approx(-(80.0 - DELTA_PEPPER), abs=0.5)


def test_arms_raised() -> None:
    d = _pose((0, 0, 1), (0, 0, 1))
    assert d["LShoulderPitch"] == pytest.approx(-90.0, abs=0.5)
    assert d["RShoulderPitch"] == pytest.approx(-90.0, abs=0.5)


def test_hands_on_hips() -> None:
    # elbows out and back, forearms down and in to the hips
    d = _pose((-0.3, 0.45, -0.8), (0.3, -0.6, -0.7))
    assert 20 < d["LShoulderRoll"] < 45 and -45 < d["RShoulderRoll"] < -20
    assert 40 < d["LShoulderPitch"] < 120 and 40 < d["RShoulderPitch"] < 120
    assert d["LElbowRoll"] < -50 and d["RElbowRoll"] > 50
    # left and right are mirror images
    for j in ("ShoulderPitch", "ShoulderRoll", "ElbowYaw", "ElbowRoll"):
        sign = 1.0 if j == "ShoulderPitch" else -1.0
        assert d[f"R{j}"] == pytest.approx(sign * d[f"L{j}"], abs=0.5)


def test_wave() -> None:
    n, rate = 90, 30.0
    t = np.arange(n) / rate
    theta = np.radians(20.0) * np.sin(2 * np.pi * 1.5 * t)  # forearm swinging in the frontal plane
    # elbow out to the side, a little forward, at shoulder height; forearm up and 20° outward
    upper = np.tile(_unit((0.4, 0.9, 0.1)), (n, 1))
    swing = theta + np.radians(20.0)
    fore = np.stack([np.zeros(n), np.sin(swing), np.cos(swing)], 1)
    pts = {**_arm("L", upper, fore), **_arm("R", np.tile(_unit((0, 0, -1)), (n, 1)),
                                            np.tile(_unit((0, 0, -1)), (n, 1)))}  # fmt: skip
    pts.update(head_points(np.zeros(n), np.zeros(n), np.array([0.0, 0.0, 0.2])))
    traj = retarget(build_seq(pts, times=t))
    er = traj.column("LElbowRoll")
    # the elbow bends less as the forearm swings outward: ElbowRoll follows the swing
    assert abs(np.corrcoef(er, theta)[0, 1]) > 0.95
    assert 25.0 < np.ptp(np.degrees(er)) < 45.0
    assert np.degrees(np.std(traj.column("LShoulderPitch"))) < 0.01  # the upper arm is still
    # the robot's forearm points where the person's does
    model = get_robot("pepper")
    fk = model.forward_kinematics(traj.q)
    f_robot = fk["LWrist"] - fk["LElbow"]
    f_robot /= np.linalg.norm(f_robot, axis=1, keepdims=True)
    assert np.degrees(np.arccos(np.clip(np.sum(f_robot * fore, 1), -1, 1))).max() < 1.0
    assert traj.clipped is not None and not traj.clipped[:, 2:6].any()


def test_head_signs() -> None:
    n = 20
    yaw = np.radians(np.r_[np.full(10, 20.0), np.zeros(10)])
    pitch = np.radians(np.r_[np.zeros(10), np.full(10, 15.0)])
    u = np.tile(_unit((0, 0, -1)), (n, 1))
    pts = {**_arm("L", u, u), **_arm("R", u, u)}
    pts.update(head_points(yaw, pitch, np.array([0.0, 0.0, 0.2])))
    traj = retarget(build_seq(pts, times=np.arange(n) * 1.0), head_neutral_pitch=0.0)
    hy, hp = np.degrees(traj.column("HeadYaw")), np.degrees(traj.column("HeadPitch"))
    assert hy[:10] == pytest.approx(20.0, abs=0.1)  # turned to the left: HeadYaw > 0
    assert hp[10:] == pytest.approx(15.0, abs=0.1)  # looking down: HeadPitch > 0
    # with the default neutral (the speaker's median pitch) the median pose is straight ahead
    traj2 = retarget(build_seq(pts, times=np.arange(n) * 1.0))
    assert np.median(traj2.column("HeadPitch")) == pytest.approx(0.0, abs=1e-6)


def test_left_stays_left_and_mirror_swaps() -> None:
    n = 10
    down = np.tile(_unit((0, 0, -1)), (n, 1))
    tilt = np.radians(10.0)
    side = np.tile([0.0, np.cos(tilt), -np.sin(tilt)], (n, 1))
    pts = {**_arm("L", side, side), **_arm("R", down, down)}  # the person raises the LEFT arm
    pts.update(head_points(np.full(n, 0.3), np.zeros(n), np.array([0.0, 0.0, 0.2])))
    plain = retarget(build_seq(pts), head_neutral_pitch=0.0)
    mirrored = retarget(build_seq(pts), head_neutral_pitch=0.0, mirror=True)
    assert np.degrees(plain.column("LShoulderRoll")[0]) > 70
    assert np.degrees(plain.column("RShoulderRoll")[0]) > -1
    assert np.degrees(mirrored.column("RShoulderRoll")[0]) < -70
    assert np.degrees(mirrored.column("LShoulderRoll")[0]) < 1
    assert plain.column("HeadYaw")[0] == pytest.approx(0.3, abs=1e-3)
    assert mirrored.column("HeadYaw")[0] == pytest.approx(-0.3, abs=1e-3)
    assert mirrored.provenance.steps[-1]["mirror"] is True
