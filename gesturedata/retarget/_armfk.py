"""Arm directions of a joint vector and their Jacobians, vectorised over frames.

Pepper's and NAO's arm is ``R_y(SP) · R_z(SR) · [offset d, fixed pitch τ] · R_x(EY) · R_z(ER)``
(see :mod:`gesturedata.retarget.arms`): the upper-arm direction (shoulder → elbow) is
``u = R_y(SP) R_z(SR) d̂`` and the forearm direction (elbow → wrist) is
``f = R_y(SP) R_z(SR) R_y(τ) R_x(EY) R_z(ER) x̂``, both in the body (torso) frame.

Vectors are kept as three (N,) component arrays (contiguous per component, as in
:mod:`gesturedata.robots._fk`). The Jacobians (in the frame after the shoulder joints) are in
:mod:`gesturedata.retarget._gn`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from gesturedata.robots import RobotModel
from gesturedata.types import F64

Vec = tuple[F64, F64, F64]


class ArmGeometry(NamedTuple):
    """Constant geometry of one arm: unit elbow offset ``dhat`` (3,), fixed pitch ``tau`` (rad),
    and the ShoulderRoll offset ``delta`` / lateral radius ``r`` of the closed form."""

    d: F64
    dhat: F64
    tau: float
    delta: float
    r: float


def geometry(robot: RobotModel, side: str) -> ArmGeometry:
    """The :class:`ArmGeometry` of one side (``"L"``/``"R"``) from the robot's table."""
    from gesturedata.retarget.arms import arm_geometry

    d, tau = arm_geometry(robot, side)  # type: ignore[arg-type]
    return ArmGeometry(
        d=d,
        dhat=d / np.linalg.norm(d),
        tau=tau,
        delta=float(np.arctan2(d[1], d[0])),
        r=float(np.hypot(d[0], d[1])),
    )


def cos_sin(a: F64 | float) -> tuple[F64, F64]:
    """``cos a`` and ``sin a`` from one tangent of the half angle, ``t = tan(a/2)``:
    ``cos a = 2/(1 + t²) − 1``, ``sin a = 2t/(1 + t²)``. numpy's float64 ``tan`` is vectorised,
    its ``cos`` and ``sin`` are not, so this is about four times faster than both; the absolute
    error is below 4e-16 for ``|a| <= 4`` (joint angles; checked against ``np.cos``/``np.sin``)."""
    t = np.tan(0.5 * np.asarray(a, dtype=np.float64))
    d = 2.0 / (1.0 + t * t)
    return d - 1.0, t * d


def rot_x(a: F64 | float, v: Vec) -> Vec:
    """``R_x(a) v``."""
    c, s = cos_sin(a)
    return v[0], c * v[1] - s * v[2], s * v[1] + c * v[2]


def rot_y(a: F64 | float, v: Vec) -> Vec:
    """``R_y(a) v``."""
    c, s = cos_sin(a)
    return c * v[0] + s * v[2], v[1], c * v[2] - s * v[0]


def rot_z(a: F64 | float, v: Vec) -> Vec:
    """``R_z(a) v``."""
    c, s = cos_sin(a)
    return c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]


def _apply_a(csp: F64, ssp: F64, csr: F64, ssr: F64, v: Vec) -> Vec:
    """``R_y(SP) R_z(SR) v`` from the cosines and sines of the two shoulder angles."""
    x = csr * v[0] - ssr * v[1]
    y = ssr * v[0] + csr * v[1]
    return csp * x + ssp * v[2], y, csp * v[2] - ssp * x


def forearm_local(cey: F64, sey: F64, cer: F64, ser: F64, g: ArmGeometry) -> Vec:
    """Forearm direction ``R_y(τ) R_x(EY) R_z(ER) x̂`` in the frame after the shoulder joints."""
    ct, st = float(np.cos(g.tau)), float(np.sin(g.tau))
    c = sey * ser
    return ct * cer + st * c, cey * ser, ct * c - st * cer


def directions(q: F64, g: ArmGeometry) -> tuple[Vec, Vec]:
    """Unit upper-arm and forearm directions of (N, 4) joint vectors (rad), body frame."""
    csp, ssp = cos_sin(q[:, 0])
    csr, ssr = cos_sin(q[:, 1])
    cey, sey = cos_sin(q[:, 2])
    cer, ser = cos_sin(q[:, 3])
    dx, dy, dz = (float(c) for c in g.dhat)
    ux = csr * dx - ssr * dy
    u = (csp * ux + ssp * dz, ssr * dx + csr * dy, csp * dz - ssp * ux)
    f = _apply_a(csp, ssp, csr, ssr, forearm_local(cey, sey, cer, ser, g))
    return u, f


def angle_between(a: Vec, b: Vec) -> F64:
    """(N,) angle (rad) between unit vectors, robust near 0 and π (from the chord length)."""
    c = np.sqrt((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 + (a[2] - b[2]) ** 2)
    out: F64 = 2.0 * np.arcsin(np.clip(0.5 * c, 0.0, 1.0))
    return out


def as_vec(v: F64) -> Vec:
    """(N, 3) array → component tuple."""
    return v[:, 0], v[:, 1], v[:, 2]
