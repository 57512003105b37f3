"""BVH forward kinematics: blocks of frames (channels that stay zero in some blocks only) and the
global rotations against scipy's intrinsic Euler rotations."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gesturedata.ingest import _bvh_fk
from gesturedata.ingest._bvh_fk import forward_kinematics
from gesturedata.ingest._bvh_parse import parse_bvh

_HIER = (
    "HIERARCHY\nROOT Hips\n{\n OFFSET 1 2 3\n CHANNELS 6 Xposition Yposition Zposition "
    "Zrotation Xrotation Yrotation\n JOINT A\n {\n  OFFSET 0 10 0\n  CHANNELS 3 Yrotation "
    "Xrotation Zrotation\n  JOINT B\n  {\n   OFFSET 3 4 -2\n   CHANNELS 3 Xrotation Zrotation "
    "Yrotation\n   End Site\n   {\n    OFFSET 0 5 1\n   }\n  }\n }\n}\n"
)


def _write(path: Path, motion: np.ndarray) -> None:
    rows = "\n".join(" ".join(f"{v:.6f}" for v in r) for r in motion)
    path.write_text(f"{_HIER}MOTION\nFrames: {len(motion)}\nFrame Time: 0.01\n{rows}\n")


def _motion(n: int) -> np.ndarray:
    rng = np.random.default_rng(11)
    m = np.hstack([rng.normal(0, 20, (n, 3)), rng.uniform(-180, 180, (n, 9))])
    m[: n // 2, 7] = 0.0  # A's Xrotation still in the first half (whole blocks of it)
    m[:, 10] = 0.0  # B's Zrotation never moves
    m[n // 3 : n // 3 + 5, 4] = 0.0  # a few zeros inside a block
    return m


def test_blocks_of_frames_give_the_same_positions(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "m.bvh"
    _write(path, _motion(100))
    bvh = parse_bvh(path)
    whole, rot_whole = forward_kinematics(bvh.hierarchy, bvh.motion, rotations_of=(1, 2))
    monkeypatch.setattr(_bvh_fk, "_BLOCK", 7)
    blocks, rot_blocks = forward_kinematics(bvh.hierarchy, bvh.motion, rotations_of=(1, 2))
    np.testing.assert_allclose(blocks, whole, atol=1e-12, rtol=0)
    for j in (1, 2):
        np.testing.assert_allclose(rot_blocks[j], rot_whole[j], atol=1e-15, rtol=0)
    # per frame, the same as each frame alone
    for f in (0, 33, 49, 50, 99):
        alone, _ = forward_kinematics(bvh.hierarchy, bvh.motion[f : f + 1])
        np.testing.assert_allclose(alone[0], whole[f], atol=1e-12, rtol=0)


def test_global_rotations_match_scipy_intrinsic_euler(tmp_path: Path) -> None:
    path = tmp_path / "m.bvh"
    m = _motion(40)
    _write(path, m)
    bvh = parse_bvh(path)
    pos, rots = forward_kinematics(bvh.hierarchy, bvh.motion, rotations_of=(0, 1, 2))
    hips = Rotation.from_euler("ZXY", bvh.motion[:, 3:6], degrees=True)
    a = hips * Rotation.from_euler("YXZ", bvh.motion[:, 6:9], degrees=True)
    b = a * Rotation.from_euler("XZY", bvh.motion[:, 9:12], degrees=True)
    for j, want in ((0, hips), (1, a), (2, b)):
        np.testing.assert_allclose(rots[j], want.as_matrix(), atol=1e-12, rtol=0)
    np.testing.assert_allclose(pos[:, 0], bvh.motion[:, :3], atol=1e-12, rtol=0)
    np.testing.assert_allclose(pos[:, 1], pos[:, 0] + hips.apply([0, 10, 0]), atol=1e-10)
    np.testing.assert_allclose(pos[:, 2], pos[:, 1] + a.apply([3, 4, -2]), atol=1e-10)
    np.testing.assert_allclose(pos[:, 3], pos[:, 2] + b.apply([0, 5, 1]), atol=1e-10)
