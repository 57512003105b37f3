"""Questionnaire CSVs (long and wide form), validation, compare_systems and `gesturedata stats`."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import polars as pl
import pytest
import scipy.stats
from click.testing import CliRunner

from gesturedata.cli._stats import command as stats_command
from gesturedata.errors import GestureDataWarning, StatsError
from gesturedata.metrics.stats import (
    compare_systems,
    format_table,
    parse_scale,
    read_questionnaire,
    write_example_questionnaire,
)
from gesturedata.metrics.stats.example import EXAMPLE_ITEMS, EXAMPLE_SYSTEMS

ITEM_KEYS = {
    "item", "n", "mean_a", "sd_a", "mean_b", "sd_b", "statistic", "p_value", "p_adjusted",
    "significant", "effect_size", "method",
}  # fmt: skip


def _write(path: Path, text: str) -> Path:
    path.write_text(text.strip() + "\n", encoding="utf-8")
    return path


@pytest.fixture
def long_csv(tmp_path: Path) -> Path:
    rows = ["Participant,System,Item,Rating"]
    rng = np.random.default_rng(1)
    for p in range(12):
        for item in ("natural", "fluent"):
            a = int(rng.integers(3, 6))
            rows.append(f"p{p},A,{item},{a}")
            rows.append(f"p{p},B,{item},{max(1, a - int(rng.integers(0, 3)))}")
    return _write(tmp_path / "long.csv", "\n".join(rows))


def test_long_form_read_and_compare(long_csv: Path) -> None:
    table = read_questionnaire(long_csv)
    assert table.form == "long"
    assert table.systems == ("A", "B") and table.items == ("natural", "fluent")
    assert any("participant <- column 'Participant'" in line for line in table.columns)
    report = compare_systems(table, "A", "B")
    data = pl.read_csv(long_csv)
    for it in report.items:
        sub = data.filter(pl.col("Item") == it.item).sort("Participant")
        a = sub.filter(pl.col("System") == "A")["Rating"].to_numpy()
        b = sub.filter(pl.col("System") == "B")["Rating"].to_numpy()
        ref = scipy.stats.wilcoxon(a, b, correction=True, method="asymptotic")
        assert it.p_value == pytest.approx(ref.pvalue, rel=1e-10)
        assert it.mean_a == pytest.approx(a.mean()) and it.sd_b == pytest.approx(b.std(ddof=1))
        assert it.n == 12
    doc = report.to_dict()
    assert set(doc) >= {"items", "alpha", "alpha_per_test", "correction", "n_comparisons", "method"}
    assert set(doc["items"][0]) >= ITEM_KEYS
    assert doc["n_comparisons"] == 2 and doc["alpha_per_test"] == pytest.approx(0.025)


def test_wide_form_with_pattern_and_ignored_columns(tmp_path: Path) -> None:
    csv = _write(
        tmp_path / "wide.csv",
        """
id,age,natural-A,natural-B,fluent-A,fluent-B
1,30,4,3,5,3
2,41,5,4,4,4
3,25,3,3,4,2
4,38,4,2,5,4
""",
    )
    table = read_questionnaire(csv, pattern="{item}-{system}")
    assert table.form == "wide" and table.systems == ("A", "B")
    assert table.items == ("natural", "fluent")
    text = "\n".join(table.columns)
    assert "'natural-A' -> item 'natural', system 'A'" in text
    assert "ignored columns" in text and "'age'" in text
    assert table.data.height == 16


def test_wide_form_systems_with_separator_and_explicit_systems(tmp_path: Path) -> None:
    csv = tmp_path / "example.csv"
    write_example_questionnaire(csv, seed=0)
    auto = read_questionnaire(csv)
    assert auto.systems == EXAMPLE_SYSTEMS and auto.items == tuple(EXAMPLE_ITEMS)
    exact = read_questionnaire(csv, systems=list(EXAMPLE_SYSTEMS))
    assert exact.data.sort(["participant", "item", "system"]).equals(
        auto.data.sort(["participant", "item", "system"])
    )
    only = read_questionnaire(csv, item_columns=["fluency_OpenPose_GAN", "fluency_OpenNI_GAN"])
    assert only.items == ("fluency",)


def test_example_is_deterministic_and_labelled_simulated(tmp_path: Path) -> None:
    a = write_example_questionnaire(tmp_path / "a.csv", seed=4)
    b = write_example_questionnaire(tmp_path / "b.csv", seed=4)
    c = write_example_questionnaire(tmp_path / "c.csv", seed=5)
    assert a.read_bytes() == b.read_bytes() != c.read_bytes()
    frame = pl.read_csv(a)
    assert frame.height == 30
    assert all("simulated" in n for n in frame["note"])
    assert len(frame.columns) == 2 + 2 * 6


def test_multiple_files_are_concatenated(tmp_path: Path) -> None:
    one = _write(tmp_path / "one.csv", "participant,q_A,q_B\np1,4,3\np2,5,3\np3,4,4")
    two = _write(tmp_path / "two.csv", "participant,q_A,q_B\np4,2,1\np5,5,2")
    table = read_questionnaire([one, two])
    assert table.data["participant"].n_unique() == 5
    assert compare_systems(table, "A", "B").items[0].n == 5


def test_out_of_scale_names_file_line_and_value(tmp_path: Path) -> None:
    csv = _write(tmp_path / "bad.csv", "participant,q_A,q_B\np1,4,3\np2,7,3\np3,4,0")
    with pytest.raises(StatsError, match=r"2 ratings outside the scale 1-5") as err:
        read_questionnaire(csv)
    assert "line 3" in str(err.value) and "line 4" in str(err.value) and ": 7" in str(err.value)
    read_questionnaire(csv, scale=(0, 7))  # a declared wider scale accepts them
    read_questionnaire(csv, scale=None)


def test_non_number_rating_names_line_and_column(tmp_path: Path) -> None:
    csv = _write(tmp_path / "bad.csv", "participant,q_A,q_B\np1,4,3\np2,four,3")
    with pytest.raises(StatsError, match=r"column 'q_A'.*line 3 'four'"):
        read_questionnaire(csv)


def test_duplicates_are_an_error_naming_lines(tmp_path: Path) -> None:
    csv = _write(
        tmp_path / "dup.csv",
        "participant,system,item,rating\np1,A,q,4\np1,B,q,3\np1,A,q,5\np2,A,q,1\np2,B,q,2",
    )
    with pytest.raises(StatsError, match=r"duplicate answers.*'p1'.*line 2, .*line 4"):
        read_questionnaire(csv)


def test_one_system_only(tmp_path: Path) -> None:
    csv = _write(tmp_path / "one.csv", "participant,system,item,rating\np1,A,q,4\np2,A,q,3")
    table = read_questionnaire(csv)
    with pytest.raises(StatsError, match="one system only"):
        compare_systems(table, "A", "B")


def test_unpaired_participants_dropped_with_warning(tmp_path: Path) -> None:
    csv = _write(
        tmp_path / "unpaired.csv",
        "participant,q_A,q_B,r_A,r_B\np1,4,3,4,4\np2,5,,5,1\np3,4,2,3,2\np4,,3,5,2\np5,5,1,2,2",
    )
    table = read_questionnaire(csv)
    assert table.n_missing == 2
    with pytest.warns(GestureDataWarning, match=r"item 'q': 2 participants.*'p2', 'p4'"):
        report = compare_systems(table, "A", "B")
    q, r = report.items
    assert q.n == 3 and q.dropped == ("p2", "p4")
    assert r.n == 5 and r.dropped == ()


def test_all_equal_item_gives_p_one_with_reason(tmp_path: Path) -> None:
    csv = _write(tmp_path / "eq.csv", "participant,q_A,q_B,r_A,r_B\np1,4,4,5,1\np2,3,3,5,2")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        report = compare_systems(read_questionnaire(csv), "A", "B")
    assert report.items[0].p_value == 1.0 and "zero" in report.items[0].note
    assert "zero" in format_table(report)


def test_bad_requests(long_csv: Path, tmp_path: Path) -> None:
    table = read_questionnaire(long_csv)
    with pytest.raises(StatsError, match="system 'C' is not in"):
        compare_systems(table, "A", "C")
    with pytest.raises(StatsError, match="alpha"):
        compare_systems(table, "A", "B", alpha=0)
    with pytest.raises(StatsError, match="scale"):
        parse_scale("5-1")
    assert parse_scale("1-7") == (1.0, 7.0)
    empty = _write(tmp_path / "nothing.csv", "participant,age\np1,3")
    with pytest.raises(StatsError, match="no column matches"):
        read_questionnaire(empty)
    with pytest.raises(StatsError, match="no such questionnaire"):
        read_questionnaire(tmp_path / "missing.csv")


def test_cli_table_and_json(tmp_path: Path) -> None:
    csv = write_example_questionnaire(tmp_path / "q.csv", seed=0)
    runner = CliRunner()
    res = runner.invoke(stats_command, [str(csv), "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert [it["item"] for it in doc["items"]] == list(EXAMPLE_ITEMS)
    assert doc["n_comparisons"] == 6 and doc["correction"] == "bonferroni"
    assert set(doc["items"][0]) >= ITEM_KEYS
    res = runner.invoke(
        stats_command,
        [str(csv), "--systems", "OpenNI_GAN,OpenPose_GAN", "--correction", "holm"],
    )
    assert res.exit_code == 0, res.output
    assert "OpenNI_GAN (mean ± SD)" in res.stdout and "holm correction" in res.stdout


def test_cli_p_values_table3() -> None:
    runner = CliRunner()
    arg = (
        "naturalness=0.013,fluency=0.0007,appropriateness=0.12,variability=7.71e-5,"
        "synchronization=0.41,liking=0.042"
    )
    res = runner.invoke(stats_command, ["--p-values", arg, "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert [it["item"] for it in doc["items"] if it["significant"]] == ["fluency", "variability"]
    bad = runner.invoke(stats_command, ["--p-values", "fluency:0.1"])
    assert bad.exit_code != 0
