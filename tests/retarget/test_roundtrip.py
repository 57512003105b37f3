"""Round trip: random in-limit joint vectors → FK → body-frame points → retarget → joint vectors."""

from __future__ import annotations

import numpy as np
import pytest
from retarget_helpers import body_points_from_q, build_seq, sample_in_limits

from gesturedata.retarget import arm_angles, retarget
from gesturedata.robots import KNOWN_ROBOTS, get_robot

ARM = ("ShoulderPitch", "ShoulderRoll", "ElbowYaw", "ElbowRoll")
TOL = {"pepper": (0.5, 2.0), "nao": (0.01, 0.01)}  # median, 95th percentile, degrees


def _errors_deg(model_name: str, q: np.ndarray, out: np.ndarray) -> dict[str, np.ndarray]:
    joints = get_robot(model_name).unit_joints
    return {
        f"{s}{a}": np.degrees(
            np.abs(out[:, joints.index(f"{s}{a}")] - q[:, joints.index(f"{s}{a}")])
        )
        for s in "LR"
        for a in ARM
    }


def _check(robot: str, errors: dict[str, np.ndarray]) -> None:
    med_tol, p95_tol = TOL[robot]
    for joint, e in errors.items():
        assert np.median(e) < med_tol, (robot, joint, np.median(e))
        assert np.percentile(e, 95) < p95_tol, (robot, joint, np.percentile(e, 95))


def _body_frame(points: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The body frame of docs/normalize.md built from (camera-frame) points, per frame."""
    neck, hip = points["Neck"], points["MidHip"]
    z = neck - hip
    z /= np.linalg.norm(z, axis=1, keepdims=True)
    y = points["LShoulder"] - points["RShoulder"]
    y -= np.sum(y * z, axis=1, keepdims=True) * z
    y /= np.linalg.norm(y, axis=1, keepdims=True)
    x = np.cross(y, z)
    rot = np.stack([x, y, z], axis=1)  # rows: body axes in camera coordinates
    return {k: np.einsum("tij,tj->ti", rot, p - neck) for k, p in points.items()}


@pytest.mark.parametrize("robot", KNOWN_ROBOTS)
def test_arm_angles_round_trip(robot: str) -> None:
    model = get_robot(robot)
    q = sample_in_limits(model, 2000, np.random.default_rng(11))
    pts = body_points_from_q(model, q)
    joints = model.unit_joints
    errors = {}
    for side in "LR":
        a = arm_angles(pts[f"{side}Shoulder"], pts[f"{side}Elbow"], pts[f"{side}Wrist"],
                       side=side, robot=model)  # type: ignore[arg-type]  # fmt: skip
        for k, name in enumerate(ARM):
            ref = q[:, joints.index(f"{side}{name}")]
            errors[f"{side}{name}"] = np.degrees(np.abs(a[:, k] - ref))
    _check(robot, errors)


@pytest.mark.parametrize("robot", KNOWN_ROBOTS)
@pytest.mark.parametrize("camera", [False, True])
def test_retarget_round_trip(robot: str, camera: bool) -> None:
    model = get_robot(robot)
    rng = np.random.default_rng(5 if camera else 6)
    q = sample_in_limits(model, 2000, rng)
    pts = body_points_from_q(model, q)
    if camera:
        # a random rigid camera pose, then back into the body frame from the points alone
        a = rng.normal(size=(3, 3))
        rot, _ = np.linalg.qr(a)
        rot *= np.sign(np.linalg.det(rot))
        t = rng.normal(size=3) * 2.0
        pts = _body_frame({k: p @ rot.T + t for k, p in pts.items()})
    # frames 10 s apart: independent random poses are not velocity limited
    seq = build_seq(pts, times=np.arange(q.shape[0]) * 10.0)
    traj = retarget(seq, robot=robot, head_neutral_pitch=0.0)
    assert traj.joints == model.unit_joints
    _check(robot, _errors_deg(robot, q, traj.q))
    # the head follows the synthetic nose and ears
    for j in ("HeadYaw", "HeadPitch"):
        e = np.degrees(np.abs(traj.column(j) - q[:, model.unit_joints.index(j)]))
        assert np.median(e) < 0.01
    # the robot's arm points of the retargeted pose match the ones retargeted from
    back = body_points_from_q(model, traj.q)
    for side in "LR":
        for p in ("Elbow", "Wrist"):
            d = np.linalg.norm(back[f"{side}{p}"] - pts[f"{side}{p}"], axis=1)
            assert np.percentile(d, 95) < 0.005, (side, p)
