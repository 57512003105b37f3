"""BVH through normalise → retarget → dataset → audit, checked against the BVH's own joint
positions (forward kinematics in the file's frame, independent of the body frame code)."""

from __future__ import annotations

import warnings
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

from gesturedata import layouts
from gesturedata.ingest import ReadOptions, read
from gesturedata.ingest._bvh import resolve
from gesturedata.ingest._bvh_fk import forward_kinematics
from gesturedata.normalize import pick_speaker, to_body_frame
from gesturedata.pipeline import recording_to_trajectory
from gesturedata.robots import get_robot

CMU_WAVE = "cmu_13_26_direct_traffic_wave__mb_rig.bvh"
RIGS = [
    CMU_WAVE,
    "cmu_13_14_laugh__daz_rig_cm.bvh",
    "cmu_131_01_mj_start_walk_stop__3dsmax_rig_metres.bvh",
    "test_mocapbank.bvh",
    "test_freebvh.bvh",
    "zup_xzy_spine3_rig__pybvh_example.bvh",
]


def _fk_points(path: Path) -> tuple[dict[str, np.ndarray], np.ndarray, float]:
    """Mapped joint positions (T, 3) in the file's frame and units, the up vector, frame time."""
    res = resolve(path)
    pos, _ = forward_kinematics(res.bvh.hierarchy, res.bvh.motion)
    up = np.zeros(3)
    up["xyz".index(res.up[-1])] = -1.0 if res.up.startswith("-") else 1.0
    return {k: pos[:, j] for k, j in res.rig.joints.items()}, up, res.bvh.frame_time


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


@pytest.mark.parametrize("name", RIGS)
def test_arm_directions_in_the_body_frame_match_the_bvh(bvh_dir: Path, name: str) -> None:
    path = bvh_dir / name
    fk, up, _ = _fk_points(path)
    rec = read(path, ReadOptions(keep_tpose=True))
    assert rec.people is not None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        body = to_body_frame(pick_speaker(rec.people))
    # the body frame built directly from the BVH joints: z neck - hips, y left, x = y x z
    hips = 0.5 * (fk["LHip"] + fk["RHip"])
    z = _unit(fk["Neck"] - hips)
    lat = fk["LShoulder"] - fk["RShoulder"]
    y = _unit(lat - np.sum(lat * z, axis=1, keepdims=True) * z)
    axes = np.stack([np.cross(y, z), y, z], axis=1)
    tilt = np.einsum("ti,i->t", z, up)  # the neck is above the hips: the up axis is right
    assert np.all(tilt > 0) and tilt.max() > 0.95  # (test_mocapbank crouches)
    for side in "LR":
        for a, b in (("Shoulder", "Elbow"), ("Elbow", "Wrist")):
            want = np.einsum("tij,tj->ti", axes, _unit(fk[f"{side}{b}"] - fk[f"{side}{a}"]))
            p = body.points
            got = _unit(
                (p[:, layouts.index(body.layout, f"{side}{b}")]
                 - p[:, layouts.index(body.layout, f"{side}{a}")]).astype(np.float64)
            )  # fmt: skip
            err = np.degrees(np.arccos(np.clip(np.sum(want * got, axis=1), -1, 1)))
            assert float(err.max()) < 0.5, (name, side, a, float(err.max()))


def test_cmu_13_26_right_hand_above_the_head(bvh_dir: Path) -> None:
    """Where the BVH's right wrist is above its head joint, the normalised right wrist is above
    the head and the robot's right wrist is above its shoulder; where the right hand alone is up
    (left wrist below the left shoulder), the robot's right hand is the higher one."""
    path = bvh_dir / CMU_WAVE
    fk, up, dt = _fk_points(path)
    h = {k: v @ up for k, v in fk.items()}
    cmu_m = 0.0254 / 0.45
    r_up = (h["RWrist"] - h["Head"]) * cmu_m  # m
    l_low = (h["LWrist"] - h["LShoulder"]) * cmu_m
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = recording_to_trajectory(path)
    traj, kp = res.trajectory, res.keypoints
    assert kp is not None
    t_file = np.arange(r_up.size) * dt
    t_out = traj.times + dt  # the T-pose frame 0 was dropped: output time 0 is file frame 1
    r_up_out = np.interp(t_out, t_file, r_up)
    l_low_out = np.interp(t_out, t_file, l_low)
    # the reader, frame by frame: up is -y of its virtual camera
    rec = read(path)
    assert rec.people is not None
    cam = {n: rec.people.points[:, 0, layouts.index(kp.layout, n)] for n in ("RWrist", "Neck")}
    np.testing.assert_allclose(
        cam["Neck"][:, 1] - cam["RWrist"][:, 1],
        (h["RWrist"] - h["Neck"])[1:] * cmu_m,
        atol=2e-6,
    )
    # after the body frame (torso axes: the person leans), the 4 Hz low-pass and resampling,
    # where the wrist is over 5 cm above the head
    raised = r_up_out > 0.05
    assert raised.sum() > 30  # the clip waves for seconds
    pts = {n: kp.points[:, layouts.index(kp.layout, n)] for n in ("RWrist", "LEar", "REar")}
    head_joint_z = 0.5 * (pts["LEar"][:, 2] + pts["REar"][:, 2]) - 0.09
    assert np.mean(pts["RWrist"][raised, 2] > head_joint_z[raised]) > 0.9
    model = get_robot("pepper")
    joints = tuple(model.unit_joints)
    fkr = model.forward_kinematics(traj.q[:, [traj.joints.index(j) for j in joints]], joints)
    assert np.mean(fkr["RWrist"][raised, 2] > fkr["RShoulder"][raised, 2]) > 0.95
    one_armed = raised & (l_low_out < -0.1)
    assert one_armed.sum() > 10
    assert np.all(fkr["RWrist"][one_armed, 2] > fkr["LWrist"][one_armed, 2] + 0.1)
    q = dict(zip(traj.joints, traj.q.T, strict=True))
    assert np.all(q["RShoulderPitch"][one_armed] < q["LShoulderPitch"][one_armed])
    # mirror imitation swaps the arms
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        mir = recording_to_trajectory(res.recording, mirror=True).trajectory
    fkm = model.forward_kinematics(mir.q[:, [mir.joints.index(j) for j in joints]], joints)
    assert np.all(fkm["LWrist"][one_armed, 2] > fkm["RWrist"][one_armed, 2] + 0.1)


def test_units_and_up_overrides_are_recorded(bvh_dir: Path) -> None:
    path = bvh_dir / "zup_xzy_spine3_rig__pybvh_example.bvh"
    a = read(path).people
    b = read(path, ReadOptions(units="cm", up="z")).people
    assert a is not None and b is not None
    sa, sb = a.provenance.steps[0], b.provenance.steps[0]
    assert (sa["units"], sa["units_source"], sa["up_source"]) == ("inch", "guessed", "guessed")
    assert (sb["units"], sb["units_source"], sb["up_source"]) == ("cm", "given", "given")
    # the same skeleton in another unit: every distance scales by 2.54
    i, k = layouts.index(a.layout, "LWrist"), layouts.index(a.layout, "RWrist")
    da = np.linalg.norm(a.points[:, 0, i] - a.points[:, 0, k], axis=1)
    db = np.linalg.norm(b.points[:, 0, i] - b.points[:, 0, k], axis=1)
    np.testing.assert_allclose(da, db * 2.54, rtol=1e-5)


def test_convert_folder_with_jobs_and_audit(bvh_dir: Path, tmp_path: Path) -> None:
    import shutil
    import subprocess
    import sys

    import rerun as rr
    from click.testing import CliRunner

    from gesturedata.cli import _group
    from gesturedata.dataset import read_dataset

    folder = tmp_path / "corpus"
    folder.mkdir()
    for n in ("test_freebvh.bvh", "zup_xzy_spine3_rig__pybvh_example.bvh"):
        shutil.copy(bvh_dir / n, folder / n)
    out = tmp_path / "ds"
    run = CliRunner().invoke(_group, ["convert", str(folder), "-o", str(out), "--jobs", "2"])
    assert run.exit_code == 0, run.output
    ds = read_dataset(out)
    assert sorted(ds.recording_names()) == ["test_freebvh", "zup_xzy_spine3_rig__pybvh_example"]
    rrd = tmp_path / "a.rrd"
    run = CliRunner().invoke(_group, ["audit", str(out), "-o", str(rrd)])
    assert run.exit_code == 0, run.output
    rerun = Path(sys.executable).parent / "rerun"
    assert subprocess.run([str(rerun), "rrd", "verify", str(rrd)], check=False).returncode == 0
    rows: dict[str, int] = defaultdict(int)
    for chunk in rr.chunk.RrdReader(rrd).stream():
        if not chunk.is_static:
            rows[chunk.entity_path] += chunk.num_rows
    for name, traj in ds.trajectories().items():
        assert rows[f"/{name}/world/human/points"] == traj.n_frames
        assert rows[f"/{name}/world/human/bones"] == traj.n_frames
        assert rows[f"/{name}/world/robot/points"] == traj.n_frames
