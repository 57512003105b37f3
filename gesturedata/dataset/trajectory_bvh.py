"""Robot joint trajectories → BVH, to look at robot motion in any mocap viewer (Blender, bvhio).

The skeleton is the robot model's kinematic table (:mod:`gesturedata.robots`): ROOT ``torso``,
then one BVH joint per robot joint, named like it, at its URDF origin (``OFFSET`` = the joint's
origin in its parent link). Each joint's three rotation channels (``Zrotation Yrotation
Xrotation``, intrinsic) hold its fixed origin rotation composed with its joint rotation, so a BVH
reader's joint positions are the robot's joint origins. Coordinates are the ``torso`` frame
(X forward, Y left, **Z up**), in centimetres by default. Hand actuators (opening 0 … 1) rotate
nothing; the head carries an End Site at the model's head point.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gesturedata.errors import GestureDataError
from gesturedata.types import F64, JointTrajectory

__all__ = ["write_bvh"]


_SCALE = {"m": 1.0, "cm": 100.0, "mm": 1000.0}


def _axis_rot(axis: tuple[float, float, float], q: F64) -> F64:
    """(T, 3, 3) rotations about a unit ``axis`` by ``q`` rad (Rodrigues)."""
    k = np.asarray(axis, np.float64)
    k = k / np.linalg.norm(k)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    s, c = np.sin(q)[:, None, None], np.cos(q)[:, None, None]
    out: F64 = np.eye(3) + s * kx + (1 - c) * (kx @ kx)
    return out


def _rpy(rpy: tuple[float, float, float]) -> F64:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    out: F64 = rz @ ry @ rx
    return out


def _zyx_deg(m: F64) -> F64:
    """(T, 3) intrinsic Z, Y, X angles (degrees) with ``m = Rz · Ry · Rx``."""
    sy = np.clip(-m[:, 2, 0], -1.0, 1.0)
    b = np.arcsin(sy)
    lock = np.abs(sy) > 1 - 1e-12
    a = np.where(lock, 0.0, np.arctan2(m[:, 1, 0], m[:, 0, 0]))
    c = np.where(lock, np.arctan2(-m[:, 1, 2], m[:, 1, 1]), np.arctan2(m[:, 2, 1], m[:, 2, 2]))
    out: F64 = np.degrees(np.stack([a, b, c], axis=1))
    return out


def write_bvh(
    traj: JointTrajectory, path: str | Path, *, robot: str | None = None, units: str = "cm"
) -> Path:
    """Write a robot joint trajectory as a BVH file.

    Parameters
    ----------
    traj
        (T, J) joint values (rad; hands 0 … 1); model joints it lacks stay at 0.
    path
        The ``.bvh`` file to write (written to a temporary name, then renamed).
    robot
        Robot model (default ``traj.robot``, else ``"pepper"``).
    units
        Length unit of the file: ``"cm"`` (default), ``"m"`` or ``"mm"``.

    Returns
    -------
    Path
        The file written. ``Frame Time`` is the median time step of ``traj`` (s).

    Raises
    ------
    GestureDataError
        Fewer than one frame, an unknown unit or robot.
    """
    from gesturedata.robots import get_robot
    from gesturedata.robots.model import HAND_ACTUATORS

    if units not in _SCALE:
        raise GestureDataError(
            f"units {units!r} is not one of {', '.join(_SCALE)}", field="units", value=units
        )
    if traj.n_frames < 1:
        raise GestureDataError("the trajectory has no frames to write", field="frames")
    model = get_robot(robot or traj.robot or "pepper")
    scale = _SCALE[units]
    n = traj.n_frames
    col = {j: i for i, j in enumerate(traj.joints)}
    children: dict[str, list[int]] = {}
    for i, spec in enumerate(model.table):
        children.setdefault(spec.parent, []).append(i)
    head_link, head_off = model.points.get("Head", ("", (0.0, 0.0, 0.0)))
    lines = [
        "HIERARCHY",
        "ROOT torso",
        "{",
        "  OFFSET 0.000000 0.000000 0.000000",
        "  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation",
    ]
    values: list[F64] = [np.zeros((n, 6))]

    def joint(i: int, depth: int) -> None:
        spec = model.table[i]
        pad = "  " * depth
        off = " ".join(f"{v * scale:.6f}" for v in spec.xyz)
        lines.extend([f"{pad}JOINT {spec.name}", f"{pad}{{", f"{pad}  OFFSET {off}"])
        lines.append(f"{pad}  CHANNELS 3 Zrotation Yrotation Xrotation")
        q = np.zeros(n)
        if spec.name in col and spec.name not in HAND_ACTUATORS:
            q = np.asarray(traj.q[:, col[spec.name]], np.float64)
        local = _rpy(spec.rpy) @ _axis_rot(spec.axis, q)
        values.append(_zyx_deg(local))
        kids = children.get(spec.child, [])
        for k in kids:
            joint(k, depth + 1)
        if spec.child == head_link or not kids:
            tip = head_off if spec.child == head_link else (0.0, 0.0, 0.0)
            end = " ".join(f"{v * scale:.6f}" for v in tip)
            lines.extend([f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET {end}", f"{pad}  }}"])
        lines.append(f"{pad}}}")

    for i in children.get("torso", []):
        joint(i, 1)
    lines.append("}")
    dt = float(np.median(np.diff(traj.times))) if n > 1 else 1.0 / 15.0
    lines.extend(["MOTION", f"Frames: {n}", f"Frame Time: {dt:.9f}"])
    out = Path(path)
    tmp = out.with_name(f".{out.name}.part")
    with tmp.open("w") as fh:
        fh.write("\n".join(lines) + "\n")
        np.savetxt(fh, np.concatenate(values, axis=1), fmt="%.6f")
    tmp.replace(out)
    return out
