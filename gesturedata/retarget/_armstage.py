"""The arm stage of :func:`gesturedata.retarget.retarget`: points → arm joints, solver, counts.

For each arm: the frames with valid shoulder, elbow and wrist points (finite, bones at least
``min_bone_m``) are solved; the others hold the last valid angles (the neutral pose with none) and
are counted. ``solver="closed_form"`` returns the closed-form (or pan-tilt) angles unclipped, as
before issue 12 (the caller clips joint by joint); ``solver="limit_aware"`` returns in-limit
angles from :func:`gesturedata.retarget.limit_aware.solve_arm`, which re-solves only the frames
where no exact in-limit solution exists (for ``method="pantilt"``: the frames where the pan-tilt
angles leave the limits).
"""

from __future__ import annotations

import importlib
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from gesturedata.errors import GestureDataWarning, RetargetError
from gesturedata.retarget import arms
from gesturedata.retarget._fill import finite_rows, hold_last, norm_rows
from gesturedata.retarget.limit_aware import SOLVER_DEFAULTS, SolveInfo, solve_arm
from gesturedata.robots import RobotModel
from gesturedata.types import F64, BoolArr

KNOWN_SOLVERS: tuple[str, ...] = ("limit_aware", "closed_form")


@dataclass
class ArmResult:
    """One arm: (T, 4) joints (rad, held where invalid), (T,) valid mask, the person's (N, 3) unit
    directions over the valid frames, the solver's counts (None for the closed form) and the
    warning about missing frames (None when there are none), given back to be raised by the
    caller (arms may be solved on threads; warnings are raised in a fixed order)."""

    q: F64
    valid: BoolArr
    u_t: F64
    f_t: F64
    info: SolveInfo | None
    warning: str | None


def missing_message(what: str, n_missing: int, n: int, fallback: str) -> str | None:
    """The text of the warning about ``n_missing`` of ``n`` frames (None when there are none)."""
    if not n_missing:
        return None
    return f"retarget: {what} missing or degenerate in {n_missing} of {n} frames; {fallback}"


def warn_all(messages: list[str | None], stacklevel: int) -> None:
    """One GestureDataWarning per message, in order (None: nothing); ``stacklevel`` counts from
    the caller of this function."""
    for message in messages:
        if message is not None:
            warnings.warn(message, GestureDataWarning, stacklevel=stacklevel + 1)


def arm(
    s: F64,
    e: F64,
    w: F64,
    side: arms.Side,
    model: RobotModel,
    method: str,
    solver: str,
    times: F64,
    p: dict[str, Any],
) -> ArmResult:
    """Solve one arm from (T, 3) body-frame shoulder, elbow and wrist points (NaN = missing)."""
    n = s.shape[0]
    valid = finite_rows(s) & finite_rows(e) & finite_rows(w)
    with np.errstate(invalid="ignore"):
        valid &= norm_rows(e - s) >= p["min_bone_m"]
        valid &= norm_rows(w - e) >= p["min_bone_m"]
    names = tuple(f"{side}{j}" for j in ("ShoulderPitch", "ShoulderRoll", "ElbowYaw", "ElbowRoll"))
    neutral = np.array([model.neutral[j] for j in names])
    every = bool(valid.all())
    sv, ev, wv = (s, e, w) if every else (s[valid], e[valid], w[valid])
    ub, fb = ev - sv, wv - ev
    u_t = ub / norm_rows(ub)[:, None]
    f_t = fb / norm_rows(fb)[:, None]
    info: SolveInfo | None = None
    if valid.any():
        if solver == "limit_aware":
            sp = {k: p[k] for k in SOLVER_DEFAULTS}
            qla, info = solve_arm(u_t, f_t, model, side, None, sp, times[valid])
            if method != "closed_form":
                qv = _method(sv, ev, wv, side, model, method, times[valid], p)
                # keep the method's own angles where they are inside the limits
                wrapped = qv.copy()
                wrapped[:, [0, 2]] = (qv[:, [0, 2]] + np.pi) % (2 * np.pi) - np.pi
                inside = np.all(model.clip(wrapped, names)[0] == wrapped, axis=1)
                qla[inside] = wrapped[inside]
            qv = qla
        else:
            qv = _method(sv, ev, wv, side, model, method, times[valid], p)
    else:
        qv = np.zeros((0, 4))
    if every:
        out = qv
    else:
        out = np.tile(neutral, (n, 1))
        out[valid] = qv
        out = hold_last(out, valid, neutral)
    fallback = "held the last valid angles" if valid.any() else "used the neutral arm pose"
    what = f"{side} arm points (Shoulder, Elbow, Wrist)"
    return ArmResult(
        out, valid, u_t, f_t, info, missing_message(what, int((~valid).sum()), n, fallback)
    )


def _method(
    s: F64,
    e: F64,
    w: F64,
    side: arms.Side,
    model: RobotModel,
    method: str,
    times: F64,
    p: dict[str, Any],
) -> F64:
    if method == "closed_form":
        return arms.arm_angles(
            s,
            e,
            w,
            side=side,
            robot=model,
            singular_deg=p["singular_deg"],
            straight_elbow_deg=p["straight_elbow_deg"],
        )
    try:
        pantilt = importlib.import_module("gesturedata.retarget.pantilt")
    except ModuleNotFoundError as err:
        if err.name != "gesturedata.retarget.pantilt":
            raise
        raise RetargetError(
            "method 'pantilt' is not available in this installation (no "
            "gesturedata.retarget.pantilt module); use method='closed_form'",
            field="method",
            value=method,
        ) from err
    out: F64 = pantilt.arm_angles(s, e, w, side=side, robot=model, times=times)
    return out
