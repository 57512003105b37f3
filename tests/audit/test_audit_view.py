"""The audit opens on the person and the robot together: recordings of people come first (the
first is the open tab), and the 3-D view's starting camera sees both whole, head to feet."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from gesturedata.audit import AuditItem
from gesturedata.audit.skeleton import robot_skeleton
from gesturedata.audit.write import EYE_POSITION_M, EYE_TARGET_M, ROBOT_OFFSET_M, audit_blueprint
from gesturedata.robots import get_robot

HALF_FOV_DEG = 27.0  # a conservative half of the viewer's default vertical field of view


def test_people_first_and_open() -> None:
    logged = [
        {"prefix": "/robot_joint_states", "name": "robot_joint_states", "groups": ["head"],
         "has_human": False, "has_image": False},
        {"prefix": "/speaker_a", "name": "speaker_a", "groups": ["head"], "has_human": True,
         "has_image": False},
    ]  # fmt: skip
    bp = audit_blueprint(logged)
    tabs = bp.root_container
    names = [str(c.name) for c in tabs.contents]
    assert names == ["speaker_a", "robot_joint_states"]
    assert tabs.active_tab == 0 or str(tabs.active_tab) == "0"


@pytest.mark.filterwarnings("ignore::gesturedata.errors.GestureDataWarning")
def test_the_starting_camera_sees_person_and_robot_whole(demo_recordings: Path) -> None:
    from gesturedata.pipeline import recording_to_trajectory

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = recording_to_trajectory(demo_recordings / "speaker_a.mcap")
    kp = res.keypoints
    assert kp is not None
    person = kp.points.reshape(-1, 3)
    person = person[np.isfinite(person).all(axis=1)]
    model = get_robot("pepper")
    traj = res.trajectory
    fk = model.forward_kinematics(traj.q, traj.joints)
    robot = robot_skeleton(fk).reshape(-1, 3) + np.asarray(ROBOT_OFFSET_M)
    # feet: the person's keypoints may stop at the hips; the floor is ~1.45 m below the neck
    feet = np.array([[0.0, 0.1, -1.45], [0.0, -0.1, -1.45]])
    pts = np.vstack([person, robot, feet])
    eye, target = np.asarray(EYE_POSITION_M), np.asarray(EYE_TARGET_M)
    fwd = (target - eye) / np.linalg.norm(target - eye)
    rays = pts - eye
    cos = rays @ fwd / np.linalg.norm(rays, axis=1)
    angles = np.degrees(np.arccos(np.clip(cos, -1, 1)))
    assert np.all(rays @ fwd > 0), "everything is in front of the camera"
    assert np.percentile(angles, 99.9) < HALF_FOV_DEG, angles.max()


def test_audit_item_names_are_not_reordered_in_the_file(tmp_path: Path) -> None:
    """The file keeps every recording; only the viewer's tab order changes."""
    import rerun as rr

    from gesturedata.audit import write_items
    from gesturedata.types import JointTrajectory

    model = get_robot("pepper")
    j = tuple(model.unit_joints)
    lo, hi, _ = model.limits(j)
    t = np.arange(10) / 15.0
    traj = JointTrajectory(t, np.tile((lo + hi) / 2, (10, 1)), j, "pepper")
    out = write_items([AuditItem("b_robot", traj), AuditItem("a_robot", traj)], tmp_path / "x.rrd")
    paths = {c.entity_path for c in rr.chunk.RrdReader(out).stream()}
    assert any(p.startswith("/a_robot/") for p in paths) and any(
        p.startswith("/b_robot/") for p in paths
    )
