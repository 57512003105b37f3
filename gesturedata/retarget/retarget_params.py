"""``RetargetParams``: the tunable parameters of :func:`~gesturedata.retarget.retarget`, typed.

Every field is recorded in the ``"retarget"`` provenance step, in the order of the fields
(:meth:`RetargetParams.as_dict`); :data:`~gesturedata.retarget.DEFAULTS` is the same table as a
dict. Values are checked once, when the object is built (:class:`RetargetError` naming the field
and the value).
"""

from __future__ import annotations

from collections.abc import Collection, Iterable, Mapping
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from gesturedata.errors import RetargetError

__all__ = ["RetargetParams", "reject_unknown_params"]


@dataclass(frozen=True)
class RetargetParams:
    """Retarget parameters (the defaults are those of the seed and of issue 12's solver).

    Attributes
    ----------
    singular_deg
        Upper arm this close to the shoulder axis (deg): ShoulderPitch is held.
    straight_elbow_deg
        Elbow this close to straight (deg): ElbowYaw is held.
    min_bone_m
        Shorter upper arm or forearm (m): the frame counts as missing.
    head_neutral_pitch
        ``"3d"`` head: the neutral pitch (rad); None = the speaker's median pitch.
    head_yaw_range, head_pitch_range
        ``"seed"`` head: the robot's HeadYaw and HeadPitch ranges (rad) of ``rangeConv``.
    wrist_yaw_max
        Hands: WristYaw half range (rad) of ``rangeConv``.
    wrist_low_scale
        Hands: factor on the WristYaw range while the wrist is low (in front of the chest
        tablet), dimensionless.
    percentiles
        Per-speaker robust range of ``rangeConv`` (lower, upper), percent.
    torso_length_m
        Fallback neck–hip length (m) when the hips are missing.
    velocity_plan
        Limit-aware arms: plan the velocity limits over windows (False: the frame-by-frame rate
        limiter alone).
    upper_arm_weight, forearm_weight, hand_weight
        Limit-aware solver: weights ``w_u``, ``w_f``, ``w_h`` of the upper-arm, forearm and hand
        direction errors, finite and >= 0, not all 0.
    max_iter
        Limit-aware solver: Gauss–Newton steps, >= 1.
    grid_step_deg
        Limit-aware solver: ShoulderPitch grid of the third start (deg), in (0, 240].
    grid_cost
        Limit-aware solver: the grid start is tried where both branch starts cost more
        (dimensionless cost, about 8° of one segment), >= 0.
    reach_sweeps
        Re-solve frames that move faster than the robot can within reach, this many sweeps
        (opt-in), >= 0.
    tie_cost
        Warm start kept if within this cost (dimensionless, about 4°) and nearer, >= 0.

    Raises
    ------
    RetargetError
        A field out of its range (the error's ``field`` and ``value`` name it).
    """

    singular_deg: float = 0.5
    straight_elbow_deg: float = 1.5
    min_bone_m: float = 0.01
    head_neutral_pitch: float | None = None
    head_yaw_range: tuple[float, float] = (-0.5, 0.5)
    head_pitch_range: tuple[float, float] = (-0.3, 0.3)
    wrist_yaw_max: float = 1.0
    wrist_low_scale: float = 0.5
    percentiles: tuple[float, float] = (5.0, 95.0)
    torso_length_m: float = 0.5
    velocity_plan: bool = True
    upper_arm_weight: float = 1.0
    forearm_weight: float = 1.0
    hand_weight: float = 0.0
    max_iter: int = 60
    grid_step_deg: float = 30.0
    grid_cost: float = 0.02
    reach_sweeps: int = 0
    tie_cost: float = 0.005

    def __post_init__(self) -> None:
        _validate(self)

    @classmethod
    def from_overrides(
        cls, overrides: Mapping[str, Any], base: RetargetParams | None = None
    ) -> RetargetParams:
        """``base`` (default: the defaults) with the named fields replaced.

        Raises
        ------
        RetargetError
            A name that is no field (listing the known ones), or a value out of its range.
        """
        reject_unknown_params(overrides, [f.name for f in fields(cls)], what="retarget")
        return replace(base if base is not None else cls(), **dict(overrides))

    def as_dict(self) -> dict[str, Any]:
        """Every parameter by name, in field order (what the provenance step records)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def changed(self) -> dict[str, Any]:
        """The parameters that differ from the defaults, in field order."""
        default = RetargetParams()
        return {k: v for k, v in self.as_dict().items() if v != getattr(default, k)}


def reject_unknown_params(given: Iterable[str], known: Collection[str], *, what: str) -> None:
    """Refuse parameter names that are not among ``known``.

    Parameters
    ----------
    given
        The names passed (e.g. the keys of an overrides mapping).
    known
        The accepted names, in the order the message lists them.
    what
        Whose parameters, for the message: ``"retarget"``, ``"pan-tilt"``.

    Raises
    ------
    RetargetError
        "unknown <what> parameters [...]; known: ...", with ``field="params"`` and the sorted
        unknown names as ``value``.
    """
    unknown = sorted(set(given) - set(known))
    if unknown:
        raise RetargetError(
            f"unknown {what} parameters {unknown}; known: {', '.join(known)}",
            field="params",
            value=unknown,
        )


def _validate(p: RetargetParams) -> None:
    """The solver's parameters in range (the others are used as given)."""
    for key in ("upper_arm_weight", "forearm_weight", "hand_weight", "tie_cost", "grid_cost"):
        v = getattr(p, key)
        if not (isinstance(v, (int, float)) and np.isfinite(v) and v >= 0):
            raise RetargetError(
                f"{key} must be a finite number >= 0, got {v!r}", field=key, value=v
            )
    if p.upper_arm_weight + p.forearm_weight + p.hand_weight <= 0:
        raise RetargetError(
            "upper_arm_weight, forearm_weight and hand_weight are all 0; give one a weight > 0",
            field="forearm_weight",
            value=0,
        )
    if not isinstance(p.velocity_plan, bool):
        raise RetargetError(
            f"velocity_plan must be true or false, got {p.velocity_plan!r}",
            field="velocity_plan",
            value=p.velocity_plan,
        )
    if not (isinstance(p.reach_sweeps, int) and p.reach_sweeps >= 0):
        raise RetargetError(
            f"reach_sweeps must be an integer >= 0, got {p.reach_sweeps!r}",
            field="reach_sweeps",
            value=p.reach_sweeps,
        )
    if not (isinstance(p.max_iter, int) and p.max_iter >= 1):
        raise RetargetError(
            f"max_iter must be an integer >= 1, got {p.max_iter!r}",
            field="max_iter",
            value=p.max_iter,
        )
    if not (isinstance(p.grid_step_deg, (int, float)) and 0 < p.grid_step_deg <= 240):
        raise RetargetError(
            f"grid_step_deg must be in (0, 240], got {p.grid_step_deg!r}",
            field="grid_step_deg",
            value=p.grid_step_deg,
        )
