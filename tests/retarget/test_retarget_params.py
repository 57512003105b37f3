"""RetargetParams: the typed retarget parameters, their order, validation and overrides."""

from __future__ import annotations

import dataclasses
import inspect

import numpy as np
import pytest
from retarget_helpers import body_points_from_q, build_seq

from gesturedata.errors import RetargetError
from gesturedata.retarget import DEFAULTS, RetargetParams, retarget
from gesturedata.retarget.limit_aware import SOLVER_DEFAULTS
from gesturedata.robots import get_robot

# the table as it stood before the dataclass (its order is the provenance step's order)
_OLD_DEFAULTS = {
    "singular_deg": 0.5,
    "straight_elbow_deg": 1.5,
    "min_bone_m": 0.01,
    "head_neutral_pitch": None,
    "head_yaw_range": (-0.5, 0.5),
    "head_pitch_range": (-0.3, 0.3),
    "wrist_yaw_max": 1.0,
    "wrist_low_scale": 0.5,
    "percentiles": (5.0, 95.0),
    "torso_length_m": 0.5,
    "velocity_plan": True,
    **SOLVER_DEFAULTS,
}


def _seq(n: int = 40):  # type: ignore[no-untyped-def]
    model = get_robot("pepper")
    lo, hi, _ = model.limits()
    t = np.arange(n) / 30.0
    q = (lo + hi) / 2 + (hi - lo) / 4 * np.sin(2 * np.pi * 0.5 * t[:, None])
    q, _ = model.clip(q)
    return build_seq(body_points_from_q(model, q), times=t)


def test_the_defaults_are_the_old_table_in_its_order() -> None:
    assert list(DEFAULTS.items()) == list(_OLD_DEFAULTS.items())
    assert RetargetParams().as_dict() == DEFAULTS
    assert [type(v) for v in DEFAULTS.values()] == [type(v) for v in _OLD_DEFAULTS.values()]
    assert RetargetParams().changed() == {}
    assert RetargetParams(velocity_plan=False, reach_sweeps=2).changed() == {
        "velocity_plan": False,
        "reach_sweeps": 2,
    }


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("upper_arm_weight", -1.0, "upper_arm_weight must be a finite number >= 0"),
        ("tie_cost", float("nan"), "tie_cost must be a finite number >= 0"),
        ("velocity_plan", "yes", "velocity_plan must be true or false"),
        ("reach_sweeps", -1, "reach_sweeps must be an integer >= 0"),
        ("max_iter", 0, "max_iter must be an integer >= 1"),
        ("grid_step_deg", 300.0, "grid_step_deg must be in \\(0, 240\\]"),
    ],
)
def test_a_value_out_of_range_names_its_field_and_value(
    field: str, value: object, message: str
) -> None:
    with pytest.raises(RetargetError, match=message) as info:
        RetargetParams(**{field: value})  # type: ignore[arg-type]
    assert info.value.field == field
    assert info.value.value == value or value != value  # NaN is not equal to itself


def test_all_weights_zero_is_refused() -> None:
    with pytest.raises(RetargetError, match="all 0; give one a weight > 0"):
        RetargetParams(upper_arm_weight=0.0, forearm_weight=0.0, hand_weight=0.0)


def test_unknown_overrides_are_listed_with_the_known_names() -> None:
    with pytest.raises(RetargetError, match="unknown retarget parameters \\['cutoff'\\]") as info:
        RetargetParams.from_overrides({"cutoff": 3.0})
    assert info.value.field == "params" and ", ".join(DEFAULTS) in str(info.value)


def test_params_and_keyword_overrides_give_the_same_trajectory() -> None:
    seq = _seq()
    by_object = retarget(seq, params=RetargetParams(velocity_plan=False, wrist_yaw_max=0.8))
    by_keywords = retarget(seq, velocity_plan=False, wrist_yaw_max=0.8)
    base = RetargetParams(velocity_plan=False)
    mixed = retarget(seq, params=base, wrist_yaw_max=0.8)
    for other in (by_keywords, mixed):
        np.testing.assert_array_equal(by_object.q, other.q)
        assert by_object.provenance.steps == other.provenance.steps
    step = by_object.provenance.steps[-1]
    assert step["velocity_plan"] is False and step["wrist_yaw_max"] == 0.8
    assert [k for k in step if k in DEFAULTS] == list(DEFAULTS)  # every parameter, in order


def test_the_object_is_frozen_and_the_signature_narrow() -> None:
    p = RetargetParams()
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.max_iter = 3  # type: ignore[misc]
    named = [
        n
        for n, q in inspect.signature(retarget).parameters.items()
        if q.kind is not inspect.Parameter.VAR_KEYWORD
    ]
    assert len(named) <= 8
