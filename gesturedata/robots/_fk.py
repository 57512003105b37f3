"""Batched rigid-transform helpers of the forward kinematics.

Rotations are stored component-major, (3, 3, T), and positions (3, T), so that every operation is
a contiguous length-T vector operation (a stacked (T, 3, 3) matrix product is several times
slower in numpy). ``None`` stands for the identity rotation.
"""

from __future__ import annotations

import numpy as np

from gesturedata.types import F64


def rot_rpy(rpy: tuple[float, float, float]) -> F64:
    """(3, 3) rotation of URDF roll-pitch-yaw angles: ``Rz(yaw) @ Ry(pitch) @ Rx(roll)``."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def rot_axis(axis: F64, angle: F64) -> F64:
    """(3, 3, T) rotations by ``angle`` (T,) rad about the unit ``axis`` (3,) (Rodrigues)."""
    c, s = np.cos(angle), np.sin(angle)
    x, y, z = axis
    one_c = 1.0 - c
    return np.stack(
        [
            np.stack([c + x * x * one_c, x * y * one_c - z * s, x * z * one_c + y * s]),
            np.stack([y * x * one_c + z * s, c + y * y * one_c, y * z * one_c - x * s]),
            np.stack([z * x * one_c - y * s, z * y * one_c + x * s, c + z * z * one_c]),
        ]
    )


def offset(r: F64 | None, p: F64, xyz: tuple[float, ...]) -> F64:
    """``p + r @ xyz`` for (3, 3, T) ``r`` and (3, T) ``p``, skipping zero components."""
    if r is None:
        shifted: F64 = p + np.asarray(xyz, dtype=np.float64)[:, None]
        return shifted
    out = p.copy()
    for k, v in enumerate(xyz):
        if v != 0.0:
            out += v * r[:, k]
    return out


def times_const(r: F64 | None, m: F64, n: int) -> F64:
    """``r @ m`` for (3, 3, T) ``r`` and a constant (3, 3) ``m``."""
    if r is None:
        return np.repeat(m[:, :, None], n, axis=2)
    out = np.empty_like(r)
    for j in range(3):
        out[:, j] = r[:, 0] * m[0, j] + r[:, 1] * m[1, j] + r[:, 2] * m[2, j]
    return out


def rotate(r: F64 | None, axis: tuple[float, float, float], angle: F64) -> F64:
    """``r @ R_axis(angle)`` for (3, 3, T) ``r`` and (T,) angles (rad).

    For a principal axis only two columns of ``r`` mix; any other axis uses Rodrigues' formula
    and a full product.
    """
    a = np.asarray(axis, dtype=np.float64)
    k = int(np.argmax(np.abs(a)))
    if r is None or np.count_nonzero(a) != 1 or abs(abs(a[k]) - 1.0) > 1e-12:
        rot = rot_axis(a, angle)
        return rot if r is None else np.einsum("ikt,kjt->ijt", r, rot)
    theta = angle * np.sign(a[k])
    c, s = np.cos(theta), np.sin(theta)
    i, j = ((1, 2), (2, 0), (0, 1))[k]  # R_k mixes columns i, j: i' = c·i + s·j, j' = c·j − s·i
    out = r.copy()
    out[:, i] = c * r[:, i] + s * r[:, j]
    out[:, j] = c * r[:, j] - s * r[:, i]
    return out
