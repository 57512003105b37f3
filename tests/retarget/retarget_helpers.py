"""Builders of body-frame keypoint sequences for the retarget tests (imported by them)."""

from __future__ import annotations

import numpy as np

from gesturedata import layouts
from gesturedata.robots import RobotModel
from gesturedata.types import KeypointSequence, Provenance


def build_seq(
    named: dict[str, np.ndarray],
    *,
    layout: str = "BODY_25",
    times: np.ndarray | None = None,
    frame_id: str = "body",
) -> KeypointSequence:
    """A KeypointSequence with the given (T, 3) points and NaN elsewhere."""
    n = next(iter(named.values())).shape[0]
    names = layouts.layout_points(layout)
    pts = np.full((n, len(names), 3), np.nan, dtype=np.float32)
    for name, p in named.items():
        pts[:, layouts.index(layout, name)] = p
    conf = np.where(np.isfinite(pts[..., 0]), 1.0, 0.0).astype(np.float32)
    return KeypointSequence(
        times=np.arange(n) / 30.0 if times is None else times,
        start_ns=0,
        points=pts,
        confidence=conf,
        layout=layout,
        space="metric",
        frame_id=frame_id,
        provenance=Provenance(file="synthetic"),
    )


def head_points(yaw: np.ndarray, pitch: np.ndarray, top: np.ndarray) -> dict[str, np.ndarray]:
    """Nose and ears of a head turned by ``yaw`` (left +) and pitched by ``pitch`` (down +)."""
    local = {"Nose": (0.10, 0.0, 0.0), "LEar": (0.0, 0.07, 0.0), "REar": (0.0, -0.07, 0.0)}
    cy, sy, cp, sp = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
    out = {}
    for name, (x, y, z) in local.items():
        # R_z(yaw) @ R_y(pitch) @ (x, y, z)
        x1, z1 = cp * x + sp * z, -sp * x + cp * z
        out[name] = np.stack([cy * x1 - sy * y, sy * x1 + cy * y, np.full_like(yaw, z1)], 1)
        out[name] += top
    return out


def body_points_from_q(model: RobotModel, q: np.ndarray) -> dict[str, np.ndarray]:
    """Body-frame keypoints (origin: shoulder midpoint) of the robot posed at (T, 14) ``q``."""
    fk = model.forward_kinematics(q)
    neck = 0.5 * (fk["LShoulder"] + fk["RShoulder"])
    pts = {
        name: fk[name] - neck
        for name in ("LShoulder", "LElbow", "LWrist", "RShoulder", "RElbow", "RWrist")
    }
    pts["Neck"] = np.zeros_like(neck)
    pts["MidHip"] = np.tile([0.0, 0.0, -0.45], (q.shape[0], 1))
    j = model.unit_joints
    pts.update(
        head_points(q[:, j.index("HeadYaw")], q[:, j.index("HeadPitch")], np.array([0, 0, 0.2]))
    )
    return pts


def sample_in_limits(model: RobotModel, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 14) joint vectors uniform inside the plain limits and the coupled limits."""
    lo, hi, _ = model.limits()
    q = rng.uniform(lo, hi, size=(n, len(lo)))
    joints = model.unit_joints
    for c in model.coupled:
        blo, bhi = model.coupled_bounds(c.joint, q[:, joints.index(c.depends_on)])
        q[:, joints.index(c.joint)] = rng.uniform(blo, bhi)
    return q
