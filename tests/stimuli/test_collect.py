"""From the pages' CSVs back to Table 3: mapping, checks against the manifest, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import polars as pl
import pytest
import scipy.stats

from gesturedata.cli import main
from gesturedata.errors import ConfigError, StatsError
from gesturedata.stimuli import (
    RenderOptions,
    StudyConfig,
    build_study,
    collect_ratings,
    read_questionnaire_toml,
)
from gesturedata.stimuli.page import CSV_HEADER

TINY = RenderOptions(width_px=96, height_px=72, fps=5.0, web=False)


@pytest.fixture
def study(tmp_path: Path, two_systems: dict[str, Path]) -> dict:
    cfg = StudyConfig(
        systems=tuple(two_systems.items()), out=tmp_path / "study", n_clips=2, clip_s=2.0,
        render=TINY, name="pilot",
    )  # fmt: skip
    res = build_study(cfg)
    doc = json.loads(res.manifest.read_text())
    doc["_out"] = res.out
    return doc


def _page_csv(path: Path, doc: dict, version: str, ratings: dict[str, dict[str, int]]) -> Path:
    """Hand-written bytes in the page's format: ratings participant -> {system: rating}."""
    clips = next(v["clips"] for v in doc["versions"] if v["version"] == version)
    by_clip = {c["name"]: c for c in doc["clips"]}
    items = [i["id"] for i in doc["questionnaire"]["items"]]
    lines = [",".join(CSV_HEADER)]
    for participant, per_system in ratings.items():
        for pos, name in enumerate(clips, start=1):
            ((target, system),) = by_clip[name]["targets"].items()
            for k, item in enumerate(items):
                r = per_system[system] if k % 2 == 0 else max(1, per_system[system] - 1)
                lines.append(
                    f"{participant},{target},{item},{r},{doc['study']},{version},{name},{pos}"
                )
    path.write_bytes(("\r\n".join(lines) + "\r\n").encode())
    return path


def test_study_folder_hides_the_systems(study: dict) -> None:
    out: Path = study["_out"]
    assert study["study"].startswith("pilot-")
    assert len(study["versions"]) == 2 and len(study["clips"]) == 4
    public = [p for p in (out / "study").rglob("*") if p.is_file()]
    assert {p.suffix for p in public} == {".html", ".mp4"}
    for page in (out / "study").glob("*.html"):
        text = page.read_text()
        assert "lively" not in text and "calm" not in text  # names only in the manifest
        assert study["study"] in text
    assert not list(out.parent.glob(".study*"))  # nothing half-written beside it


def test_collect_maps_clips_to_systems_and_averages_clips(study: dict, tmp_path: Path) -> None:
    a = _page_csv(tmp_path / "v1.csv", study, "1", {"p1": {"lively": 5, "calm": 2},
                                                    "p2": {"lively": 4, "calm": 3}})  # fmt: skip
    b = _page_csv(tmp_path / "v2.csv", study, "2", {"p3": {"lively": 3, "calm": 3}})
    res = collect_ratings([a, b], study["_out"] / "manifest.json", tmp_path / "ratings.csv")
    table = pl.read_csv(tmp_path / "ratings.csv")
    assert table.columns[:4] == ["participant", "system", "item", "rating"]
    assert res.participants == {"1": 2, "2": 1}
    row = table.filter((pl.col("participant") == "p1") & (pl.col("system") == "lively"))
    assert row.filter(pl.col("item") == "naturalness")["rating"][0] == 5.0
    assert row.filter(pl.col("item") == "fluency")["rating"][0] == 4.0
    assert set(row["n_clips"].to_list()) == {2}  # two clips per system, averaged


def test_collect_then_stats_matches_scipy(study: dict, tmp_path: Path, capsys) -> None:
    rng = np.random.default_rng(5)
    ratings = {f"p{i:02d}": {"lively": int(rng.integers(3, 6)), "calm": int(rng.integers(1, 4))}
               for i in range(12)}  # fmt: skip
    v1 = dict(list(ratings.items())[:6])
    v2 = dict(list(ratings.items())[6:])
    files = [
        _page_csv(tmp_path / "a.csv", study, "1", v1),
        _page_csv(tmp_path / "b.csv", study, "2", v2),
    ]
    collect_ratings(files, study["_out"], tmp_path / "r.csv")
    main(["stats", str(tmp_path / "r.csv"), "--systems", "lively,calm", "--json"])
    doc = json.loads(capsys.readouterr().out)
    # independent: the item "naturalness" is the participant's rating itself (both clips alike)
    x = np.array([ratings[p]["lively"] for p in sorted(ratings)], float)
    y = np.array([ratings[p]["calm"] for p in sorted(ratings)], float)
    ref = scipy.stats.wilcoxon(x, y, zero_method="wilcox", correction=True, method="approx")
    nat = next(it for it in doc["items"] if it["item"] == "naturalness")
    assert nat["p_value"] == pytest.approx(ref.pvalue, rel=1e-9)
    assert nat["p_adjusted"] == pytest.approx(min(1.0, 6 * ref.pvalue), rel=1e-9)


def test_ratings_of_another_study_or_version_are_refused(study: dict, tmp_path: Path) -> None:
    good = _page_csv(tmp_path / "v1.csv", study, "1", {"p1": {"lively": 5, "calm": 2}})
    text = good.read_text()
    other = tmp_path / "other.csv"
    other.write_text(text.replace(study["study"], "pilot-000000000000"))
    with pytest.raises(StatsError) as err:
        collect_ratings([other], study["_out"] / "manifest.json")
    msg = str(err.value)
    assert "pilot-000000000000" in msg and study["study"] in msg and "line 2" in msg
    wrong_version = tmp_path / "v9.csv"
    wrong_version.write_text(text.replace(f"{study['study']},1,", f"{study['study']},9,"))
    with pytest.raises(StatsError, match="version '9' is not a version"):
        collect_ratings([wrong_version], study["_out"] / "manifest.json")
    # a clip of version 1 claimed by version 2 (the pages' orders differ, their clips do not,
    # but a row naming a clip that is not in the manifest is refused)
    forged = tmp_path / "forged.csv"
    forged.write_text(text.replace("clip-0", "clip-9"))
    with pytest.raises(StatsError, match="is not rated in version"):
        collect_ratings([forged], study["_out"] / "manifest.json")


def test_bad_ratings_and_participants(study: dict, tmp_path: Path) -> None:
    good = _page_csv(tmp_path / "v1.csv", study, "1", {"p1": {"lively": 5, "calm": 2}})
    bad = tmp_path / "bad.csv"
    bad.write_text(good.read_text().replace(",5,", ",7,", 1))
    with pytest.raises(StatsError, match="not a whole number in the study's scale 1-5"):
        collect_ratings([bad], study["_out"])
    again = _page_csv(tmp_path / "v2.csv", study, "2", {"p1": {"lively": 5, "calm": 2}})
    with pytest.raises(StatsError, match="more than one version"):
        collect_ratings([good, again], study["_out"])
    with pytest.raises(StatsError, match="not a gesturedata study manifest"):
        (tmp_path / "m.json").write_text('{"format": {"name": "x"}}')
        collect_ratings([good], tmp_path / "m.json")


def test_cli_collect_and_stimuli_errors(study: dict, tmp_path: Path, two_systems, capsys) -> None:
    good = _page_csv(tmp_path / "v1.csv", study, "1", {"p1": {"lively": 5, "calm": 2}})
    main(["study", "collect", str(good), "-m", str(study["_out"]), "-o", str(tmp_path / "o.csv")])
    assert "next: gesturedata stats" in capsys.readouterr().out
    args = ["stimuli", "-o", str(tmp_path / "s2"), "--clips", "4", "--clip-seconds", "2"]
    args += [f"--system={n}={p}" for n, p in two_systems.items()]
    with pytest.raises(SystemExit) as code:
        main(args)
    assert code.value.code == 1
    err = capsys.readouterr().err
    assert "system 'lively' has 6.00 s of motion, but 4 clips of 2 s" in err
    assert "Traceback" not in err
    assert not (tmp_path / "s2").exists()


def test_questionnaire_toml(tmp_path: Path) -> None:
    p = tmp_path / "q.toml"
    p.write_text('title = "T"\n[scale]\nlow = 1\nhigh = 7\n[[items]]\nid = "warmth"\n'
                 'text = "The robot seems warm."\n')  # fmt: skip
    q = read_questionnaire_toml(p)
    assert (q.low, q.high, [i.id for i in q.items]) == (1, 7, ["warmth"])
    p.write_text(
        '[scale]\nlow = 1\nhigh = 5\nlabels = ["a", "b"]\n[[items]]\nid = "x"\ntext = "y"\n'
    )
    with pytest.raises(ConfigError, match="labels has 2 entries; the scale 1-5 has 5 points"):
        read_questionnaire_toml(p)
    p.write_text('[[items]]\nid = "x"\ntext = "y"\n[[items]]\nid = "x"\ntext = "z"\n')
    with pytest.raises(ConfigError, match="given twice"):
        read_questionnaire_toml(p)
    p.write_text("title = \n")
    with pytest.raises(ConfigError, match="cannot read the questionnaire"):
        read_questionnaire_toml(p)


def test_repeated_and_empty_files_are_refused(study: dict, tmp_path: Path) -> None:
    good = _page_csv(tmp_path / "v1.csv", study, "1", {"p1": {"lively": 5, "calm": 2}})
    copy = tmp_path / "copy.csv"
    copy.write_bytes(good.read_bytes())
    with pytest.raises(StatsError, match=r"more than once \(.*v1.csv line 2, .*copy.csv line 2\)"):
        collect_ratings([good, copy], study["_out"])
    empty = tmp_path / "empty.csv"
    empty.write_text(",".join(CSV_HEADER) + "\n")
    with pytest.raises(StatsError, match="no ratings"):
        collect_ratings([empty], study["_out"])


def test_systems_of_two_robots_are_refused(tmp_path: Path, two_systems: dict[str, Path]) -> None:
    from stimuli_helpers import write_system_trajectory

    nao = write_system_trajectory(tmp_path / "nao.parquet", 6.0, robot="nao")
    cfg = StudyConfig(
        systems=(("lively", two_systems["lively"]), ("nao", nao)), out=tmp_path / "s",
        clip_s=1.0, render=TINY,
    )  # fmt: skip
    with pytest.raises(ConfigError, match="different robots"):
        build_study(cfg)
    assert not (tmp_path / "s").exists()


@pytest.mark.slow  # two spawned worker processes start in ~2 s
def test_jobs_give_the_same_study(tmp_path: Path, two_systems: dict[str, Path]) -> None:
    built = []
    for jobs in (1, 2):
        cfg = StudyConfig(
            systems=tuple(two_systems.items()), out=tmp_path / f"j{jobs}", n_clips=2,
            clip_s=1.0, render=TINY, jobs=jobs,
        )  # fmt: skip
        built.append(build_study(cfg))
    one, two = built
    assert one.study == two.study
    for a in one.clips:
        b = two.out / a.relative_to(one.out)
        assert a.read_bytes() == b.read_bytes(), a.name
