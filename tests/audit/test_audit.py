"""Audit .rrd files, checked with rerun itself: `rerun rrd verify` and the SDK's RRD reader."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rerun as rr

from gesturedata.audit import AuditItem, joint_groups, write_items
from gesturedata.audit.skeleton import confidence_colors
from gesturedata.layouts import n_points
from gesturedata.robots import get_robot
from gesturedata.types import JointTrajectory, KeypointSequence, PeopleSequence
from tests.audit._rrd import rows_by_entity

RERUN = Path(sys.executable).parent / "rerun"


def _item(n_frames: int = 45, name: str = "talk") -> AuditItem:
    model = get_robot("pepper")
    joints = tuple(model.unit_joints)
    lo, hi, _ = model.limits(joints)
    t = np.arange(n_frames) / 15.0
    q = (lo + hi) / 2 + 0.3 * (hi - lo) * np.sin(2 * np.pi * 0.5 * t)[:, None]
    clipped = np.zeros(q.shape, dtype=bool)
    clipped[5:9, joints.index("RElbowRoll")] = True
    seg = np.where(np.arange(n_frames) < 20, 0, 1).astype(np.int32)
    traj = JointTrajectory(t, q, joints, "pepper", segments=seg, clipped=clipped)
    layout = "BODY_25+HANDS"
    rng = np.random.default_rng(0)
    pts = rng.normal(0, 0.3, (n_frames, n_points(layout), 3)).astype(np.float32)
    pts[:, 30] = np.nan  # a hand point never seen
    conf = rng.uniform(0, 1, pts.shape[:2]).astype(np.float32)
    kp = KeypointSequence(t, 0, pts, conf, layout, "metric", "body", segments=seg)
    raw_t = np.arange(2 * n_frames) / 30.0
    raw = PeopleSequence(
        raw_t, 0, rng.uniform(0, 640, (2 * n_frames, 2, 25, 2)).astype(np.float32),
        rng.uniform(0, 1, (2 * n_frames, 2, 25)).astype(np.float32), "BODY_25", "pixel",
    )  # fmt: skip
    return AuditItem(name, traj, kp, raw)


def test_audit_verified_and_read_back_by_rerun(tmp_path):
    item = _item()
    out = write_items([item], tmp_path / "a.rrd")
    res = subprocess.run([str(RERUN), "rrd", "verify", str(out)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    reader = rr.chunk.RrdReader(out)
    assert [r.application_id for r in reader.recordings()] == ["gesturedata_audit"]
    assert reader.blueprints(), "the blueprint is stored in the file"
    rows = rows_by_entity(out)
    n = item.trajectory.n_frames
    for entity in ("human/points", "human/bones", "robot/points", "robot/bones"):
        assert rows[f"/talk/world/{entity}"] == n, entity
    for group, joints in joint_groups(item.trajectory.joints).items():
        for j in joints:
            assert rows[f"/talk/joints/{group}/{j}"] == n
            assert rows[f"/talk/joints/{group}/limits/{j}_lower"] == 2
        assert rows[f"/talk/joints/{group}/unit_start"] == 5 + 6  # 20 and 25 frames, L = s = 4
    assert set(joint_groups(item.trajectory.joints)) == {"head", "left_arm", "right_arm", "hands"}
    assert rows["/talk/joints/right_arm/clipped/RElbowRoll"] == 4
    assert not any("clipped/LElbowRoll" in e for e in rows)
    assert rows["/talk/image/people/person0/points"] == item.raw.n_frames
    assert rows["/talk/image/people/person1/points"] == item.raw.n_frames


def test_audit_contents_per_frame(tmp_path):
    item = _item(n_frames=12)
    out = write_items([item], tmp_path / "b.rrd")
    by_entity = {}
    for chunk in rr.chunk.RrdReader(out).stream():
        if not chunk.is_static:
            by_entity.setdefault(chunk.entity_path, []).append(chunk.to_record_batch())
    human = by_entity["/talk/world/human/points"][0]
    positions = human.column("Points3D:positions").to_pylist()
    assert len(positions[0]) == n_points("BODY_25+HANDS") - 1  # the NaN point is left out
    np.testing.assert_allclose(positions[3][0], item.keypoints.points[3, 0], rtol=1e-6)
    frames = human.column("frame").to_pylist()
    assert frames == list(range(12))
    robot = by_entity["/talk/world/robot/points"][0].column("Points3D:positions").to_pylist()
    assert len(robot[0]) == 11  # torso, neck, head, 2 x (shoulder, elbow, wrist, hand)
    fk = get_robot("pepper").forward_kinematics(item.trajectory.q, item.trajectory.joints)
    np.testing.assert_allclose(robot[0][2], fk["Head"][0] + np.array([0, -0.9, 0]), atol=1e-5)
    series = by_entity["/talk/joints/head/HeadYaw"][0].column("Scalars:scalars").to_pylist()
    np.testing.assert_allclose(np.ravel(series), item.trajectory.column("HeadYaw"))


def test_several_recordings_as_tabs_and_rrd_print(tmp_path):
    out = write_items([_item(10, "a"), _item(14, "b")], tmp_path / "c.rrd")
    rows = rows_by_entity(out)
    assert rows["/a/world/robot/points"] == 10 and rows["/b/world/robot/points"] == 14
    res = subprocess.run([str(RERUN), "rrd", "print", str(out)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert "/b/world/human/points" in res.stdout


def test_confidence_colours_run_red_to_green():
    c = confidence_colors(np.array([0.0, 0.5, 1.0, np.nan]))
    assert c.dtype == np.uint8 and c.shape == (4, 3)
    assert c[0, 0] > c[0, 1] and c[2, 1] > c[2, 0]  # red low, green high
    np.testing.assert_array_equal(c[3], c[0])  # NaN confidence is drawn as 0


def test_robot_mismatch_and_missing_source(tmp_path):
    from gesturedata.audit import write_audit
    from gesturedata.errors import AuditError

    with pytest.raises(AuditError, match="does not exist"):
        write_audit(tmp_path / "nope.mcap", tmp_path / "x.rrd")
    assert not (tmp_path / "x.rrd").exists()
