"""Arm directions of a joint vector and their Jacobians, vectorised over frames.

Pepper's and NAO's arm is ``R_y(SP) · R_z(SR) · [offset d, fixed pitch τ] · R_x(EY) · R_z(ER)``
(see :mod:`gesturedata.retarget.arms`): the upper-arm direction (shoulder → elbow) is
``u = R_y(SP) R_z(SR) d̂`` and the forearm direction (elbow → wrist) is
``f = R_y(SP) R_z(SR) R_y(τ) R_x(EY) R_z(ER) x̂``, both in the body (torso) frame.

Vectors are kept as three (N,) component arrays (contiguous per component, as in
:mod:`gesturedata.robots._fk`). The derivative of a rotated vector ``v`` with respect to joint
``k`` is ``ω_k × v``, with ``ω_k`` the joint's axis in the body frame (rotations before it
applied); that gives the Jacobian in closed form.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from gesturedata.robots import RobotModel

F64 = npt.NDArray[np.float64]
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


def rot_x(a: F64 | float, v: Vec) -> Vec:
    """``R_x(a) v``."""
    c, s = np.cos(a), np.sin(a)
    return v[0], c * v[1] - s * v[2], s * v[1] + c * v[2]


def rot_y(a: F64 | float, v: Vec) -> Vec:
    """``R_y(a) v``."""
    c, s = np.cos(a), np.sin(a)
    return c * v[0] + s * v[2], v[1], c * v[2] - s * v[0]


def rot_z(a: F64 | float, v: Vec) -> Vec:
    """``R_z(a) v``."""
    c, s = np.cos(a), np.sin(a)
    return c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]


def cross(a: Vec, b: Vec) -> Vec:
    """``a × b``."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def const(v: F64 | tuple[float, float, float], n: int) -> Vec:
    """A constant vector broadcast to N frames."""
    return (np.full(n, float(v[0])), np.full(n, float(v[1])), np.full(n, float(v[2])))


def _apply_a(csp: F64, ssp: F64, csr: F64, ssr: F64, v: Vec) -> Vec:
    """``R_y(SP) R_z(SR) v`` from the cosines and sines of the two shoulder angles."""
    x = csr * v[0] - ssr * v[1]
    y = ssr * v[0] + csr * v[1]
    return csp * x + ssp * v[2], y, csp * v[2] - ssp * x


def directions(q: F64, g: ArmGeometry) -> tuple[Vec, Vec]:
    """Unit upper-arm and forearm directions of (N, 4) joint vectors (rad), body frame."""
    u, f, _ = _directions(q, g)
    return u, f


def _directions(q: F64, g: ArmGeometry) -> tuple[Vec, Vec, tuple[F64, ...]]:
    csp, ssp = np.cos(q[:, 0]), np.sin(q[:, 0])
    csr, ssr = np.cos(q[:, 1]), np.sin(q[:, 1])
    cey, sey = np.cos(q[:, 2]), np.sin(q[:, 2])
    cer, ser = np.cos(q[:, 3]), np.sin(q[:, 3])
    ct, st = np.cos(g.tau), np.sin(g.tau)
    dx, dy, dz = (float(c) for c in g.dhat)
    ux = csr * dx - ssr * dy
    u = (csp * ux + ssp * dz, ssr * dx + csr * dy, csp * dz - ssp * ux)
    b, c = cey * ser, sey * ser
    f = _apply_a(csp, ssp, csr, ssr, (ct * cer + st * c, b, ct * c - st * cer))
    return u, f, (csp, ssp, csr, ssr, cey, sey)


def jacobian(q: F64, g: ArmGeometry) -> tuple[Vec, Vec, list[Vec], list[Vec]]:
    """Directions ``u, f`` and their derivatives ``du[k], df[k]`` for the 4 joints (rad⁻¹).

    ``du`` has entries for ShoulderPitch and ShoulderRoll only (the elbow joints do not move the
    upper arm).
    """
    u, f, (csp, ssp, csr, ssr, cey, sey) = _directions(q, g)
    ct, st = np.cos(g.tau), np.sin(g.tau)
    zero = np.zeros_like(csp)
    w_sp: Vec = (zero, zero + 1.0, zero)
    w_sr: Vec = (ssp, zero, csp)
    w_ey = _apply_a(csp, ssp, csr, ssr, (zero + ct, zero, zero - st))
    w_er = _apply_a(csp, ssp, csr, ssr, (st * cey, -sey, ct * cey))
    du = [cross(w_sp, u), cross(w_sr, u)]
    df = [cross(w, f) for w in (w_sp, w_sr, w_ey, w_er)]
    return u, f, du, df


def angle_between(a: Vec, b: Vec) -> F64:
    """(N,) angle (rad) between unit vectors, robust near 0 and π (from the chord length)."""
    c = np.sqrt((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 + (a[2] - b[2]) ** 2)
    out: F64 = 2.0 * np.arcsin(np.clip(0.5 * c, 0.0, 1.0))
    return out


def as_vec(v: F64) -> Vec:
    """(N, 3) array → component tuple."""
    return v[:, 0], v[:, 1], v[:, 2]
