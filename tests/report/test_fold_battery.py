"""The sanity battery as the report reads it (``report.fold_battery.fold_batteries``): one
:class:`FoldBattery` per fold, a fold whose space failed without numbers, and the battery table
and warning built from them (the expected cells hold for the code before FoldBattery too)."""

from __future__ import annotations

from typing import Any

from gesturedata.evaluation.document import MetricsDocument
from gesturedata.evaluation.sanity import DEGRADATIONS, GROSS
from gesturedata.report.fold_battery import fold_batteries
from gesturedata.report.render import sanity_rows
from gesturedata.report.wording import statue_warning


def _battery(human_train: float | None, closer: str | None = None) -> dict[str, Any]:
    values = {k: 10.0 + i for i, k in enumerate(DEGRADATIONS)}
    if closer is not None:
        values[closer] = 1.5
    return {
        **values,
        "noise_floor": 1.0,
        "noise_floor_ci95": [0.5, 2.0],
        "human_train": human_train,
        "worse_than_human_train": {k: closer != k for k in DEGRADATIONS},
        "above_floor": {k: closer != k for k in DEGRADATIONS},
        "passed": closer is None,
    }


def test_per_fold_batteries_keep_the_fold_order_and_a_failed_fold_has_no_numbers() -> None:
    gross = GROSS[0]
    doc: MetricsDocument = {
        "sanity": {
            "kinematic": {
                "passed": False,
                "folds_passed": ["a"],
                "per_fold": {"a": _battery(5.0), "b": _battery(5.0, closer=gross), "c": None},
            }
        }
    }
    a, b, c = fold_batteries(doc, "kinematic")
    assert (a.fold, b.fold, c.fold) == ("a", "b", "c")
    assert a.ran and b.ran and not c.ran
    assert a.noise_floor == 1.0 and a.noise_floor_hi == 2.0
    assert set(a.fgd) == {*DEGRADATIONS, "human_train"}
    assert b.fgd[gross] == 1.5 and not b.worse_than_human_train[gross]
    assert c.fgd == {} and c.noise_floor is None and c.noise_floor_hi == 0
    assert f"{gross.replace('_', ' ')} (in b)" in statue_warning(doc, "kinematic")
    header, rows = sanity_rows(doc)
    assert header[1] == "kinematic"
    by_name = {r[0]: r[1] for r in rows}
    assert by_name["noise floor's 95 % upper bound"] == "failed"  # fold c has no numbers
    assert by_name["noise floor, absolute (test half A vs half B, split in time)"] == (
        "1.0000 · 1.0000 · —"
    )


def test_a_single_split_is_one_battery_and_no_train_part_reads_as_a_dash() -> None:
    doc: MetricsDocument = {"sanity": {"toy": _battery(None)}}
    (only,) = fold_batteries(doc, "toy")
    assert only.fold == "" and only.ran and only.fgd["human_train"] is None
    assert statue_warning(doc, "toy") == ""
    by_name = {r[0]: r[1] for r in sanity_rows(doc)[1]}
    assert by_name["human, other speakers (train part)"] == "—"
    assert by_name["noise floor's 95 % upper bound"] == "2"
    assert by_name[DEGRADATIONS[0].replace("_", " ")] == "10"
    assert fold_batteries(doc, "absent") == [fold_batteries({}, "absent")[0]]
    assert not fold_batteries(doc, "absent")[0].ran
