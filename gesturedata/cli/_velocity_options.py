"""The velocity-stage options shared by ``retarget`` and ``convert`` (docs/retarget.md)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypedDict, TypeVar

from gesturedata.cli._common import choice_option, count_option

__all__ = ["VelocityOverrides", "retarget_params", "velocity_options"]

F = TypeVar("F", bound=Callable[..., Any])


class VelocityOverrides(TypedDict, total=False):
    """The :class:`~gesturedata.retarget.RetargetParams` fields that ``--velocity`` and
    ``--reach-sweeps`` set (only those away from their defaults)."""

    velocity_plan: bool
    reach_sweeps: int


def velocity_options(fn: F) -> F:
    """``--velocity plan|rate-limit`` and ``--reach-sweeps N``."""
    fn = count_option(
        "--reach-sweeps",
        minimum=0,
        default=0,
        help="Re-solve frames that move faster than the robot can within reach, this many "
        "sweeps (opt-in; slower).",
    )(fn)
    fn = choice_option(
        "--velocity",
        choices=["plan", "rate-limit"],
        default="plan",
        help="Velocity limits of the limit-aware arms: plan over windows around what the robot "
        "cannot follow (least shape error, docs/retarget.md), or the frame-by-frame rate "
        "limiter.",
    )(fn)
    return fn


def retarget_params(velocity: str, reach_sweeps: int) -> VelocityOverrides:
    """The retarget parameter overrides the two options stand for (none at their defaults)."""
    out: VelocityOverrides = {}
    if velocity != "plan":
        out["velocity_plan"] = False
    if reach_sweeps:
        out["reach_sweeps"] = int(reach_sweeps)
    return out
