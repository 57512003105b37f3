"""Robot trajectories written as BVH read back (our parser + FK) onto the robot model's own
forward kinematics (gesturedata.robots, an independent implementation)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gesturedata.dataset.trajectory_bvh import write_bvh
from gesturedata.ingest._bvh_fk import forward_kinematics
from gesturedata.ingest._bvh_parse import parse_bvh
from gesturedata.robots import get_robot
from gesturedata.types import JointTrajectory


@pytest.mark.parametrize("robot", ["pepper", "nao"])
def test_written_bvh_joint_positions_are_the_robots(tmp_path: Path, robot: str) -> None:
    model = get_robot(robot)
    joints = tuple(model.unit_joints)
    lo, hi, _ = model.limits(joints)
    rng = np.random.default_rng(3)
    n = 200
    q = rng.uniform(lo, hi, (n, len(joints)))
    traj = JointTrajectory(np.arange(n) / 15.0, q, joints, robot)
    path = write_bvh(traj, tmp_path / "robot.bvh", units="cm")
    bvh = parse_bvh(path)
    assert bvh.n_frames == n and bvh.frame_time == pytest.approx(1 / 15.0)
    pos, _ = forward_kinematics(bvh.hierarchy, bvh.motion)
    pos_m = pos / 100.0
    names = bvh.hierarchy.names
    want = model.forward_kinematics(q, joints)
    for point, joint in (("LElbow", "LElbowYaw"), ("RElbow", "RElbowYaw"),
                         ("LWrist", "LWristYaw"), ("RWrist", "RWristYaw"),
                         ("LHand", "LHand"), ("RHand", "RHand"),
                         ("LShoulder", "LShoulderPitch")):  # fmt: skip
        np.testing.assert_allclose(pos_m[:, names.index(joint)], want[point], atol=1e-6)
    ends = bvh.hierarchy.end_site_names()
    head = len(names) + ends.index("HeadPitch_End")
    np.testing.assert_allclose(pos_m[:, head], want["Head"], atol=1e-6)
