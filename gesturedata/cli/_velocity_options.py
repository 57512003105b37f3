"""The velocity-stage options shared by ``retarget`` and ``convert`` (docs/retarget.md)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

import click

__all__ = ["retarget_params", "velocity_options"]

F = TypeVar("F", bound=Callable[..., Any])


def velocity_options(fn: F) -> F:
    """``--velocity plan|rate-limit`` and ``--reach-sweeps N``."""
    fn = click.option(
        "--reach-sweeps",
        type=click.IntRange(min=0),
        default=0,
        show_default=True,
        help="Re-solve frames that move faster than the robot can within reach, this many "
        "sweeps (opt-in; slower).",
    )(fn)
    fn = click.option(
        "--velocity",
        type=click.Choice(["plan", "rate-limit"]),
        default="plan",
        show_default=True,
        help="Velocity limits of the limit-aware arms: plan over windows around what the robot "
        "cannot follow (least shape error, docs/retarget.md), or the frame-by-frame rate "
        "limiter.",
    )(fn)
    return fn


def retarget_params(velocity: str, reach_sweeps: int) -> dict[str, Any]:
    """The retarget parameter overrides the two options stand for (none at their defaults)."""
    out: dict[str, Any] = {}
    if velocity != "plan":
        out["velocity_plan"] = False
    if reach_sweeps:
        out["reach_sweeps"] = int(reach_sweeps)
    return out
