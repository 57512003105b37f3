"""Singularity-robust modular pan-tilt inverse kinematics of a 4-DOF arm (Yan et al., eqs. 6–12).

Each arm is two 2-DOF pan-tilt modules (Yan et al. (2012) Fig. 8). A module with its base frame
``(Ox, Oy, Oz)`` (pan about ``Oz``) reaches a point ``(x, y, z)`` with

- ``pan = atan2(y, x)``, ``tilt = atan2(−z, x_r)``, ``x_r = x cos(pan) + y sin(pan)`` (eqs. 7–8);
- rates (eqs. 9–10), with ``e = p̂ − p`` the error between the point the module reaches with its
  current angles (``p̂``, the forward kinematics of eq. 6) and the desired point ``p``::

      pan'  = (x̂ (ẏ − k e_y) − ŷ (ẋ − k e_x)) / (x̂² + ŷ² + ε(x̂, ŷ))
      tilt' = (ẑ (ẋ_r − k e_r) − x̂_r (ż − k e_z)) / (x̂_r² + ẑ²)

- the time-varying regularisation (eqs. 11–12): ``ε = ε0`` for ``x² + y² < b1``, ``0`` for
  ``x² + y² > b2`` and ``ε0 + a1 (x² + y² − b1)³ + a2 (x² + y² − b1)²`` between, with
  ``a1 = 2 ε0 / (b2 − b1)³``, ``a2 = −3 ε0 / (b2 − b1)²`` (a C¹ cubic from ε0 down to 0).

So near the module's singularity ``x = y = 0`` (pan undefined) the pan rate is at most
``|v| / (2 √ε0)`` instead of growing like ``|v| / √(x² + y²)``, and the feedback ``k e`` pulls the
angles back onto the exact ones once the point leaves the neighbourhood.

Modules of Pepper's (and NAO's) arm ``R_y(SP) · R_z(SR) · [offset d, pitch τ] · R_x(EY) · R_z(ER)``
(see :mod:`gesturedata.retarget.arms`), points are unit directions (only directions matter):

- shoulder module: the upper-arm direction ``u`` in the body frame, module frame
  ``(x, y, z) = (u_x, −u_z, u_y)`` (pan axis = body Y): ``pan = ShoulderPitch`` and
  ``−tilt = ShoulderRoll + δ`` (δ the elbow-offset angle; the small vertical offset ``d_z`` shifts
  ShoulderPitch by ``atan2(−d_z, r cos(SR + δ))``, as in the closed form);
- elbow module: the forearm direction ``f'`` in the upper-arm frame of the *integrated* shoulder
  angles (that is the modular part), module frame ``(f'_y, f'_z, f'_x)`` for the right arm and
  ``(−f'_y, −f'_z, f'_x)`` for the left (pan axis = the upper arm): ``pan = ElbowYaw`` and
  ``|ElbowRoll| = tilt + π/2``. Its singularity is the straight elbow, where ElbowYaw is undefined.

Readings chosen where the extracted seed text is garbled: ``e(d) = d̂ − d`` (estimate minus
desired), ``ẋ, ẏ, ż`` the desired rates; the rates are integrated with forward Euler over the
frame intervals, the desired rate taken as the finite difference to the next frame, and the gain
given per frame (``feedback = k·Δt``, the fraction of the tracking error removed per frame), so the
behaviour does not depend on the frame rate.

Performance: the integration is a recurrence in time (each step needs the previous angles through
the feedback term and, for the elbow, the integrated shoulder angles), so it runs as one loop over
frames per module in plain floats (about 10 µs a frame and arm); everything that does not depend
on the previous step (desired directions, finite differences) is computed vectorised beforehand.

References
----------
Yan et al. (2012) ("Gesture recognition based on localist attractor networks with application
to robot control", IEEE CIM 2012), section III.C, eqs. 6–12, Figs. 7–8, after its ref. [34].
"""

from __future__ import annotations

import math

import numpy as np

from gesturedata.errors import RetargetError
from gesturedata.retarget._fill import finite_rows, norm_rows
from gesturedata.retarget.arms import Side, _continuous, arm_geometry
from gesturedata.retarget.retarget_params import reject_unknown_params
from gesturedata.robots import RobotModel
from gesturedata.types import F64

__all__ = ["PANTILT_DEFAULTS", "arm_angles", "epsilon", "pan_tilt", "pan_tilt_rates", "track"]


PANTILT_DEFAULTS: dict[str, float] = {
    "eps0": 0.01,  # ε0: the pan rate is at most |v| / (2 √ε0) = 5 |v| near the singularity
    "b1": 0.01,  # x² + y² below this (unit directions: within ~5.7° of the pan axis): ε = ε0
    "b2": 0.04,  # x² + y² above this (~11.5° off the axis): ε = 0, the plain inverse
    "feedback": 0.5,  # k·Δt: fraction of the tracking error removed per frame (0 < f ≤ 1)
}
"""Defaults of the pan-tilt parameters (dimensionless: module points are unit directions)."""


def epsilon(r2: F64 | float, *, eps0: float, b1: float, b2: float) -> F64:
    """The regularisation ε of Yan et al. (2012) eqs. 11–12.

    Parameters
    ----------
    r2
        ``x² + y²`` of the module point (any shape; for unit directions dimensionless).
    eps0, b1, b2
        ε0 > 0 and the band ``0 < b1 < b2`` of the cubic blend.

    Returns
    -------
    ndarray
        ε, same shape as ``r2``: ε0 below ``b1``, 0 above ``b2``, the C¹ cubic between.
    """
    r2 = np.asarray(r2, dtype=np.float64)
    span = b2 - b1
    a1 = 2.0 * eps0 / span**3
    a2 = -3.0 * eps0 / span**2
    s = np.clip(r2 - b1, 0.0, span)
    blend = np.maximum(eps0 + a1 * s**3 + a2 * s**2, 0.0)  # ≥ 0 despite rounding at b2
    out: F64 = np.where(r2 < b1, eps0, np.where(r2 > b2, 0.0, blend))
    return out


def pan_tilt(points: F64) -> tuple[F64, F64]:
    """Exact pan and tilt angles (Yan et al. (2012) eqs. 7–8) of points in a module's base frame.

    Parameters
    ----------
    points
        (..., 3) points ``(x, y, z)`` in the module frame (pan about z), any length unit.

    Returns
    -------
    pan, tilt
        (...) radians; ``pan = atan2(y, x)`` in (−π, π], ``tilt = atan2(−z, x_r)``.
    """
    p = np.asarray(points, dtype=np.float64)
    pan = np.arctan2(p[..., 1], p[..., 0])
    x_r = p[..., 0] * np.cos(pan) + p[..., 1] * np.sin(pan)
    return pan, np.arctan2(-p[..., 2], x_r)


def pan_tilt_rates(points: F64, velocities: F64, eps: F64 | float = 0.0) -> tuple[F64, F64]:
    """Pan and tilt rates (Yan et al. (2012) eqs. 9–10 without feedback) for points moving at
    velocities.

    Parameters
    ----------
    points, velocities
        (..., 3) module-frame points and their time derivatives (unit/s).
    eps
        ε added to the pan denominator (0: the plain inverse, unbounded at ``x = y = 0``).

    Returns
    -------
    pan_rate, tilt_rate
        (...) rad/s.
    """
    p = np.asarray(points, dtype=np.float64)
    v = np.asarray(velocities, dtype=np.float64)
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        pan_rate = (x * v[..., 1] - y * v[..., 0]) / (x * x + y * y + eps)
        pan = np.arctan2(y, x)
        x_r = x * np.cos(pan) + y * np.sin(pan)
        vr = v[..., 0] * np.cos(pan) + v[..., 1] * np.sin(pan)
        tilt_rate = (z * vr - x_r * v[..., 2]) / (x_r * x_r + z * z)
    return pan_rate, tilt_rate


def track(
    points: F64,
    *,
    eps0: float = PANTILT_DEFAULTS["eps0"],
    b1: float = PANTILT_DEFAULTS["b1"],
    b2: float = PANTILT_DEFAULTS["b2"],
    feedback: float = PANTILT_DEFAULTS["feedback"],
) -> tuple[F64, F64]:
    """Integrate one pan-tilt module along a path of unit directions (eqs. 9–12).

    Parameters
    ----------
    points
        (T, 3) desired unit directions in the module frame, one per frame (finite).
    eps0, b1, b2
        Regularisation (eqs. 11–12), see :data:`PANTILT_DEFAULTS`.
    feedback
        ``k·Δt`` in (0, 1]: fraction of the tracking error removed per frame.

    Returns
    -------
    pan, tilt
        (T,) radians, continuous (pan is not wrapped), starting at the exact angles of frame 0.
    """
    p = np.asarray(points, dtype=np.float64)
    n = p.shape[0]
    pan = np.empty(n)
    tilt = np.empty(n)
    if n == 0:
        return pan, tilt
    p0, t0 = pan_tilt(p[0])
    a, b = float(p0), float(t0)
    pan[0], tilt[0] = a, b
    # desired displacement to the next frame (ẋ Δt), vectorised; the loop only closes the feedback
    step = np.diff(p, axis=0)
    px, py, pz = p[:-1, 0].tolist(), p[:-1, 1].tolist(), p[:-1, 2].tolist()
    dx, dy, dz = step[:, 0].tolist(), step[:, 1].tolist(), step[:, 2].tolist()
    span = b2 - b1
    a1, a2 = 2.0 * eps0 / span**3, -3.0 * eps0 / span**2
    cos, sin = math.cos, math.sin
    for i in range(n - 1):
        ca, sa, cb, sb = cos(a), sin(a), cos(b), sin(b)
        # the point the module reaches now (eq. 6 for one module), on the unit sphere
        hx, hy, hz = cb * ca, cb * sa, -sb
        # commanded displacement ẋΔt − kΔt·e: the desired one plus feedback toward frame i's point
        vx = dx[i] - feedback * (hx - px[i])
        vy = dy[i] - feedback * (hy - py[i])
        vz = dz[i] - feedback * (hz - pz[i])
        r2 = hx * hx + hy * hy
        if r2 < b1:
            eps = eps0
        elif r2 > b2:
            eps = 0.0
        else:
            s = r2 - b1
            eps = eps0 + a1 * s * s * s + a2 * s * s
        x_r = cb  # = hx cos(pan) + hy sin(pan) on the unit sphere
        v_r = vx * ca + vy * sa
        a += (hx * vy - hy * vx) / (r2 + eps)
        b += (hz * v_r - x_r * vz) / (x_r * x_r + hz * hz)
        pan[i + 1], tilt[i + 1] = a, b
    return pan, tilt


def _unit(v: F64) -> F64:
    out: F64 = v / norm_rows(v)[:, None]
    return out


def _check(
    shoulder: F64, elbow: F64, wrist: F64, times: F64, side: str, params: dict[str, float]
) -> dict[str, float]:
    if side not in ("L", "R"):
        raise RetargetError(f"side must be 'L' or 'R', got {side!r}", field="side", value=side)
    if not (shoulder.shape == elbow.shape == wrist.shape) or shoulder.ndim != 2:
        raise RetargetError(
            f"shoulder, elbow and wrist must be (T, 3) arrays of equal shape; got "
            f"{shoulder.shape}, {elbow.shape}, {wrist.shape}",
            field="points",
        )
    if times.shape != (shoulder.shape[0],):
        raise RetargetError(
            f"times must be ({shoulder.shape[0]},) like the points, got {times.shape}",
            field="times",
        )
    reject_unknown_params(params, PANTILT_DEFAULTS, what="pan-tilt")
    p = {**PANTILT_DEFAULTS, **{k: float(v) for k, v in params.items()}}
    if not (p["eps0"] > 0 and 0 < p["b1"] < p["b2"] and 0 < p["feedback"] <= 1):
        raise RetargetError(
            f"pan-tilt parameters need eps0 > 0, 0 < b1 < b2 and 0 < feedback <= 1; got {p}",
            field="params",
            value=p,
        )
    return p


def arm_angles(
    shoulder: F64,
    elbow: F64,
    wrist: F64,
    *,
    side: Side,
    robot: RobotModel,
    times: F64,
    **params: float,
) -> F64:
    """Joint angles of one arm from body-frame shoulder, elbow and wrist points, by pan-tilt IK.

    The same contract as :func:`gesturedata.retarget.arms.arm_angles` (what
    :func:`gesturedata.retarget.retarget` calls with ``method="pantilt"``).

    Parameters
    ----------
    shoulder, elbow, wrist
        (T, 3) finite points in the body frame (X forward, Y left, Z up; metres, only
        directions matter); the caller fills missing frames.
    side
        ``"L"`` or ``"R"``.
    robot
        Robot model (elbow offset and fixed ElbowYaw pitch, as in the closed form).
    times
        (T,) seconds, increasing. Only the order of frames enters (the gain is per frame, see the
        module notes); kept so a rate-dependent gain can be given later.
    **params
        Overrides of :data:`PANTILT_DEFAULTS` (``eps0``, ``b1``, ``b2``, ``feedback``).

    Returns
    -------
    ndarray
        (T, 4) float64 radians: ShoulderPitch, ShoulderRoll, ElbowYaw, ElbowRoll, not clipped to
        the limits; on the robot's branch (``|ShoulderRoll + δ| ≤ π/2``, ElbowRoll of the side's
        sign: after a module passes its singularity on the mirrored solution, it is folded back,
        which flips ElbowYaw by π at a straight elbow, where it has no effect), ShoulderPitch and
        ElbowYaw unwrapped toward their limits as the closed form does.

    Raises
    ------
    RetargetError
        Bad shapes, non-finite or zero-length bones, unknown or invalid parameters.
    """
    shoulder, elbow, wrist = (np.asarray(a, dtype=np.float64) for a in (shoulder, elbow, wrist))
    times = np.asarray(times, dtype=np.float64)
    p = _check(shoulder, elbow, wrist, times, side, params)
    with np.errstate(invalid="ignore", divide="ignore"):
        u = _unit(elbow - shoulder)
        f = _unit(wrist - elbow)
    ok = finite_rows(u) & finite_rows(f)
    if not ok.all():
        raise RetargetError(
            f"{side} arm: non-finite or zero-length upper arm or forearm in "
            f"{int((~ok).sum())} frames; fill or mask them before calling pantilt.arm_angles",
            field=f"{side}arm",
        )
    d, tau = arm_geometry(robot, side)
    r = float(np.hypot(d[0], d[1]))
    delta = float(np.arctan2(d[1], d[0]))
    # shoulder module: pan about body Y
    pan_s, tilt_s = track(np.stack([u[:, 0], -u[:, 2], u[:, 1]], axis=1), **p)
    alpha = -tilt_s  # ShoulderRoll + δ
    sr = alpha - delta
    sp = pan_s - np.arctan2(-d[2], r * np.cos(alpha))
    # elbow module: the forearm in the frame of the integrated upper arm, pan about its axis
    c, s = np.cos(sp), np.sin(sp)
    f1 = np.stack([c * f[:, 0] - s * f[:, 2], f[:, 1], s * f[:, 0] + c * f[:, 2]], axis=1)
    c, s = np.cos(sr), np.sin(sr)
    f2 = np.stack([c * f1[:, 0] + s * f1[:, 1], c * f1[:, 1] - s * f1[:, 0], f1[:, 2]], axis=1)
    c, s = math.cos(tau), math.sin(tau)
    fp = np.stack([c * f2[:, 0] - s * f2[:, 2], f2[:, 1], s * f2[:, 0] + c * f2[:, 2]], axis=1)
    sign = 1.0 if side == "R" else -1.0
    module = np.stack([sign * fp[:, 1], sign * fp[:, 2], fp[:, 0]], axis=1)
    ey, tilt_e = track(module, **p)
    er = sign * (tilt_e + np.pi / 2)
    # a module that passed through its singularity may continue on the mirrored solution of
    # the same point (pan + π, tilt over the top); fold each onto the robot's branch, as the
    # closed form does: |SR + δ| ≤ π/2 for the shoulder, ElbowRoll of the side's sign
    over = np.cos(alpha) < 0
    if over.any():
        alpha = np.where(over, np.where(alpha > 0, np.pi, -np.pi) - alpha, alpha)
        sr = alpha - delta
        sp = np.where(over, pan_s + np.pi, pan_s) - np.arctan2(-d[2], r * np.cos(alpha))
    flipped = sign * er < 0
    er = np.where(flipped, -er, er)
    ey = np.where(flipped, ey + np.pi, ey)
    lo, hi, _ = robot.limits((f"{side}ShoulderPitch", f"{side}ElbowYaw"))
    sp = _continuous(sp, lo[0], hi[0])
    ey = _continuous(ey, lo[1], hi[1])
    return np.stack([sp, sr, ey, er], axis=1)
