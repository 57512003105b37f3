"""The project's kinematic tables and FK against the public URDF files (parsed with xml.etree)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from gesturedata.robots import KNOWN_ROBOTS, get_robot

URDF = {"pepper": "pepper/pepper.urdf", "nao": "nao/nao.urdf"}
LINKS = {  # FK point → URDF link whose origin it is
    "LShoulder": "LShoulder",
    "LElbow": "LElbow",
    "LWrist": "l_wrist",
    "LHand": "l_gripper",
    "RShoulder": "RShoulder",
    "RElbow": "RElbow",
    "RWrist": "r_wrist",
    "RHand": "r_gripper",
    "Head": "CameraTop_frame",
}


def _floats(text: str | None) -> tuple[float, ...]:
    return tuple(float(v) for v in (text or "0 0 0").split())


def _parse(path: Path) -> dict[str, dict[str, object]]:
    joints: dict[str, dict[str, object]] = {}
    for j in ET.parse(path).getroot().findall("joint"):
        origin, axis, limit = j.find("origin"), j.find("axis"), j.find("limit")
        joints[str(j.get("name"))] = {
            "type": j.get("type"),
            "parent": j.find("parent").get("link"),  # type: ignore[union-attr]
            "child": j.find("child").get("link"),  # type: ignore[union-attr]
            "xyz": _floats(origin.get("xyz") if origin is not None else None),
            "rpy": _floats(origin.get("rpy") if origin is not None else None),
            "axis": _floats(axis.get("xyz") if axis is not None else "1 0 0"),
            "limit": None
            if limit is None
            else tuple(float(limit.get(k, "nan")) for k in ("lower", "upper", "velocity")),
            "mimic": j.find("mimic") is not None,
        }
    return joints


def _rpy(r: float, p: float, y: float) -> np.ndarray:
    rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
    ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx


def _axis_angle(axis: tuple[float, ...], angle: float) -> np.ndarray:
    a = np.asarray(axis) / np.linalg.norm(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def _urdf_chain(joints: dict[str, dict[str, object]], link: str, q: dict[str, float]) -> np.ndarray:
    """4×4 pose of ``link`` in ``torso`` by walking the URDF's joints up to the root."""
    by_child = {str(j["child"]): j for name, j in joints.items() for _ in [name]}
    names = {str(j["child"]): name for name, j in joints.items()}
    chain = []
    while link != "torso":
        chain.append(names[link])
        link = str(by_child[link]["parent"])
    t = np.eye(4)
    for name in reversed(chain):
        j = joints[name]
        step = np.eye(4)
        step[:3, :3] = _rpy(*j["rpy"])  # type: ignore[misc]
        step[:3, 3] = j["xyz"]
        if j["type"] in ("revolute", "continuous"):
            rot = np.eye(4)
            rot[:3, :3] = _axis_angle(j["axis"], q.get(name, 0.0))  # type: ignore[arg-type]
            step = step @ rot
        t = t @ step
    return t


@pytest.mark.parametrize("robot", KNOWN_ROBOTS)
def test_table_matches_urdf(robot: str, shared_robots: Path) -> None:
    urdf = _parse(shared_robots / URDF[robot])
    model = get_robot(robot)
    for spec in model.table:
        u = urdf[spec.name]
        assert u["type"] == "revolute", spec.name
        assert (spec.parent, spec.child) == (u["parent"], u["child"]), spec.name
        np.testing.assert_allclose(spec.xyz, u["xyz"], atol=1e-12, err_msg=spec.name)
        np.testing.assert_allclose(spec.rpy, u["rpy"], atol=1e-12, err_msg=spec.name)
        np.testing.assert_allclose(spec.axis, u["axis"], atol=1e-12, err_msg=spec.name)
        np.testing.assert_allclose(
            (spec.lower, spec.upper, spec.velocity), u["limit"], rtol=1e-12, err_msg=spec.name
        )
    # every actuated, non-mimic revolute joint of the URDF is modelled (fingers mimic the hand)
    actuated = {n for n, j in urdf.items() if j["type"] == "revolute" and not j["mimic"]}
    assert actuated <= set(model.joints)
    # the head point is the forehead camera of the URDF
    cam = next(j for j in urdf.values() if j["child"] == "CameraTop_frame")
    assert model.points["Head"] == ("Head", cam["xyz"])


@pytest.mark.parametrize("robot", KNOWN_ROBOTS)
def test_fk_matches_urdf_chain(robot: str, shared_robots: Path) -> None:
    urdf = _parse(shared_robots / URDF[robot])
    model = get_robot(robot)
    rng = np.random.default_rng(7)
    lo, hi, _ = model.limits(model.joints)
    q = rng.uniform(lo, hi, size=(40, len(model.joints)))
    fk = model.forward_kinematics(q, model.joints)
    poses = model.link_poses(q, model.joints)
    for t in range(q.shape[0]):
        qd = dict(zip(model.joints, q[t], strict=True))
        for point, link in LINKS.items():
            ref = _urdf_chain(urdf, link, qd)
            np.testing.assert_allclose(fk[point][t], ref[:3, 3], atol=1e-6, err_msg=point)
            if point not in ("LHand", "RHand"):  # the hand value is an opening, not an angle
                # orientation is the point's link's (the head camera frame itself is tilted)
                ref_r = _urdf_chain(urdf, model.points[point][0], qd)[:3, :3]
                np.testing.assert_allclose(poses[point][0][t], ref_r, atol=1e-9, err_msg=point)


def test_fk_unit_joints_missing_at_zero() -> None:
    model = get_robot("pepper")
    q = np.zeros((1, 2))
    fk = model.forward_kinematics(q, ("LShoulderPitch", "LElbowRoll"))
    np.testing.assert_allclose(fk["LElbow"][0], [-0.057 + 0.1812, 0.14974 + 0.015, 0.08695])
    assert set(fk) == set(LINKS)
    assert fk["Head"].shape == (1, 3)
    # columns the model does not have (wheels of a /joint_states recording) are ignored
    fk2 = model.forward_kinematics(np.array([[0.0, 5.0]]), ("LShoulderPitch", "WheelFL"))
    np.testing.assert_allclose(fk2["LElbow"], fk["LElbow"])
