"""What the console says: every option has help, each in words true for its verb; the stats
table shows the zero differences it dropped; printed JSON rounds rates and times to what they
mean."""

from __future__ import annotations

import importlib
import json
from pathlib import Path
from typing import Any

import click
import pytest
from click.testing import CliRunner

from gesturedata.cli import _COMMANDS, _group
from gesturedata.cli._common import round_for_json


def _commands() -> dict[str, click.Command]:
    out: dict[str, click.Command] = {}
    for verb, (module, _) in _COMMANDS.items():
        cmd = importlib.import_module(f"gesturedata.cli.{module}").command
        subs = cmd.commands.items() if isinstance(cmd, click.Group) else [("", cmd)]
        for sub, c in subs:
            out[f"{verb} {sub}".strip()] = c
    return out


def test_every_option_has_help_and_executor_help_fits_its_verb() -> None:
    cmds = _commands()
    lacking = [f"{verb} {p.opts[0]}" for verb, c in cmds.items() for p in c.params
               if isinstance(p, click.Option) and not p.help]  # fmt: skip
    assert lacking == []
    helps = {v: next(p.help for p in cmds[v].params if p.name == "executor")
             for v in ("convert", "evaluate", "report")}  # fmt: skip
    assert "convert:" not in helps["evaluate"] and "in this process" in helps["evaluate"]
    assert "--jobs" in helps["convert"] and "folds" in helps["report"]


def _floats(obj: Any, key: str = "") -> list[tuple[str, float]]:
    if isinstance(obj, dict):
        return [f for k, v in obj.items() for f in _floats(v, k)]
    if isinstance(obj, list):
        return [f for v in obj for f in _floats(v, key)]
    return [(key, obj)] if isinstance(obj, float) else []


def test_stats_table_shows_n_and_the_zeros_dropped(demo_recordings: Path) -> None:
    csv = str(demo_recordings / "questionnaire_example.csv")
    doc = json.loads(CliRunner().invoke(_group, ["stats", csv, "--json"]).stdout)
    res = CliRunner().invoke(_group, ["stats", csv])
    assert res.exit_code == 0, res.output
    lines = res.stdout.splitlines()
    head = lines[0].split("  ")
    assert "n" in [h.strip() for h in head] and "zeros dropped" in lines[0]
    assert any(it["n_zeros"] for it in doc["items"])
    for it in doc["items"]:
        row = next(line for line in lines if line.startswith(it["item"] + " "))
        cells = row.split()
        # item, mean ± SD (3 cells), mean ± SD (3 cells), n, zeros, V, ...
        assert cells[7] == str(it["n"]) and cells[8] == str(it["n_zeros"]), row
    assert "left out of the test" in res.stdout
    pratt = CliRunner().invoke(_group, ["stats", csv, "--zero-method", "pratt"]).stdout
    assert "zeros kept" in pratt.splitlines()[0]


@pytest.mark.slow  # several seconds: the fuller target (make test-slow, CI)
def test_printed_json_rounds_rates_and_times(demo_recordings: Path, tmp_path: Path) -> None:
    assert round_for_json({"rate_hz": 15.000000000000053, "end_s": 2.6000000000000005,
                           "times_s": [48.800000000000004], "threshold_rad_s": 1e-7,
                           "timings_s": {"convert": 1.23456789}, "jerk": 0.1 + 0.2}) == {
        "rate_hz": 15.0, "end_s": 2.6, "times_s": [48.8], "threshold_rad_s": 1e-7,
        "timings_s": {"convert": 1.234568}, "jerk": 0.1 + 0.2}  # fmt: skip
    res = CliRunner().invoke(
        _group, ["speak", "hello there, how are you doing today", "-o", str(tmp_path / "s"),
                 "--json"],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    times = [(k, v) for k, v in _floats(json.loads(res.stdout)) if k.endswith("_s")]
    assert times and all(round(v, 6) == v for _, v in times), times
    res = CliRunner().invoke(
        _group, ["retarget", str(demo_recordings / "speaker_a.mcap"), "-o",
                 str(tmp_path / "a.parquet"), "--json"],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["rate_hz"] == 15.0  # 15.000000000000053 before
    assert round(doc["duration_s"], 6) == doc["duration_s"]
