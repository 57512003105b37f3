"""The study page in a real browser: participants answer, the CSV goes through `study collect`
and `gesturedata stats`, and Table 3 matches scipy.stats.wilcoxon computed here."""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path

import numpy as np
import pytest
import scipy.stats
from stimuli_cdp import Browser

from gesturedata.cli import main
from gesturedata.stimuli import RenderOptions, StudyConfig, build_study, collect_ratings

# a browser, two pages, eight participants, per layout: about 10 s each
pytestmark = pytest.mark.slow


def _chromium() -> str:
    found = shutil.which("chromium") or shutil.which("chromium-browser")
    if found is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed in CI (.ci/run installs it)")
        pytest.skip("chromium is not installed (apt-get install chromium); browser test skipped")
    return found


def _oracle(x: np.ndarray, y: np.ndarray) -> float:
    """R's wilcox.test(x, y, paired = TRUE) p-value, chosen and computed with scipy alone:
    exact for n < 50 non-zero differences without ties or zeros, else the normal approximation
    with continuity correction."""
    d = x - y
    nz = d[d != 0]
    exact = len(nz) < 50 and len(nz) == len(d) and len(np.unique(np.abs(nz))) == len(nz)
    method = "exact" if exact else "approx"
    return float(scipy.stats.wilcoxon(x, y, zero_method="wilcox", correction=not exact,
                                      method=method).pvalue)  # fmt: skip


def _answer(b: Browser, participant: str, ratings: dict[str, dict[str, int]], cfg: dict,
            manifest: dict, width: int) -> None:  # fmt: skip
    """One participant: code, every clip watched to its end, every item clicked, Next."""
    system_of = {t: s for c in manifest["clips"] for t, s in c["targets"].items()}
    b.evaluate(f"document.getElementById('participant').value = '{participant}'; "
               "document.getElementById('begin').click(); true")  # fmt: skip
    for clip in cfg["clips"]:
        b.wait_for(f"document.getElementById('progress').textContent.includes("
                   f"'Video {cfg['clips'].index(clip) + 1} of')")  # fmt: skip
        b.wait_for("document.getElementById('video').readyState >= 2")
        assert b.evaluate("document.getElementById('video').videoWidth") == width
        # the questions stay hidden until the video has played to its end
        assert b.evaluate("document.getElementById('rating').classList.contains('hidden')")
        b.evaluate("(() => { const v = document.getElementById('video'); v.playbackRate = 4; "
                   "return v.play().then(() => true); })()")  # fmt: skip
        b.wait_for("!document.getElementById('rating').classList.contains('hidden')")
        for target in clip["targets"]:
            for item in cfg["items"]:
                r = ratings[system_of[target]][item["id"]]
                sel = f'input[name="{target}|{item["id"]}"][value="{r}"]'
                assert b.evaluate("document.getElementById('next').disabled")
                b.evaluate(f"document.querySelector('{sel}').click(); true")
        assert not b.evaluate("document.getElementById('next').disabled")
        b.evaluate("document.getElementById('next').click(); true")
    b.wait_for("!document.getElementById('end').classList.contains('hidden')")
    b.evaluate("document.getElementById('download').click(); true")


def _wait_file(folder: Path, name: str) -> Path:
    end = time.monotonic() + 30
    while time.monotonic() < end:
        if (folder / name).is_file() and not list(folder.glob("*.crdownload")):
            return folder / name
        time.sleep(0.05)
    raise TimeoutError(f"no download {name} in {sorted(p.name for p in folder.iterdir())}")


@pytest.mark.parametrize("layout", ["single", "pair"])
def test_study_page_end_to_end(
    tmp_path: Path, two_systems: dict[str, Path], capsys: pytest.CaptureFixture[str], layout: str
) -> None:
    chromium = _chromium()
    width = 160 if layout == "single" else 2 * 160 + 8
    res = build_study(StudyConfig(
        systems=tuple(two_systems.items()), out=tmp_path / "study", clip_s=1.5, name="e2e",
        layout=layout,
        render=RenderOptions(width_px=160, height_px=120, fps=10.0, web=True),
    ))  # fmt: skip
    manifest = json.loads(res.manifest.read_text())
    items = [i["id"] for i in manifest["questionnaire"]["items"]]
    rng = np.random.default_rng(11)
    people: dict[str, dict[str, dict[str, int]]] = {}
    for i in range(8):
        lively = {it: int(rng.integers(3, 6)) for it in items}
        # the first two items clearly worse for "calm", the rest about the same
        calm = {it: (max(1, lively[it] - 2) if k < 2 else int(rng.integers(3, 6)))
                for k, it in enumerate(items)}  # fmt: skip
        people[f"p{i}"] = {"lively": lively, "calm": calm}
    downloads = tmp_path / "downloads"
    downloads.mkdir()
    b = Browser(chromium, tmp_path / "profile")
    files = []
    try:
        b.send("Browser.setDownloadBehavior",
               {"behavior": "allow", "downloadPath": str(downloads)}, page=False)  # fmt: skip
        for v, page in enumerate(res.pages, start=1):
            b.open(page.resolve().as_uri())
            cfg = b.evaluate("window.gesturedataStudy.config")
            assert cfg["version"] == str(v) and cfg["study"] == res.study
            assert [c["name"] for c in cfg["clips"]] == manifest["versions"][v - 1]["clips"]
            # the pages play the WebM copies: browsers do not play MPEG-4 part 2 (mp4v)
            assert b.evaluate("document.createElement('video').canPlayType('video/webm')")
            assert not b.evaluate(
                "document.createElement('video').canPlayType('video/mp4; codecs=\"mp4v.20.8\"')"
            )
            for who in list(people)[(v - 1) * 4 : v * 4]:
                _answer(b, who, people[who], cfg, manifest, width)
                name = f"ratings_{res.study}_v{v}_{who}.csv"
                files.append(_wait_file(downloads, name))
                if who == list(people)[v * 4 - 1]:
                    # every finished participant stays stored in the page: one file of them all
                    b.evaluate("document.getElementById('download-all').click(); true")
                    merged = _wait_file(downloads, f"ratings_{res.study}_v{v}_all.csv")
                    rows = [r for f in files[-4:] for r in f.read_text().splitlines()[1:]]
                    assert sorted(merged.read_text().splitlines()[1:]) == sorted(rows)
                b.evaluate("document.getElementById('another').click(); true")
            # answers are kept in the page: a reload resumes with the last participant's state
            b.evaluate("document.getElementById('participant').value = 'resume'; "
                       "document.getElementById('begin').click(); true")  # fmt: skip
            b.send("Page.reload")
            b.wait_for("document.readyState === 'complete' && window.gesturedataStudy")
            assert b.evaluate("window.gesturedataStudy.state().participant") == "resume"
            assert not b.evaluate("document.getElementById('clip').classList.contains('hidden')")
    finally:
        b.close()
    header = files[0].read_text().splitlines()[0]
    assert header == "participant,system,item,rating,study,version,clip,position"
    assert "lively" not in "".join(f.read_text() for f in files)  # the page never names a system
    collect_ratings(files, res.manifest, tmp_path / "ratings.csv")
    main(["stats", str(tmp_path / "ratings.csv"), "--systems", "lively,calm", "--json"])
    table = json.loads(capsys.readouterr().out)
    assert table["correction"] == "bonferroni" and table["n_comparisons"] == len(items)
    order = sorted(people)
    for row in table["items"]:
        x = np.array([people[p]["lively"][row["item"]] for p in order], float)
        y = np.array([people[p]["calm"][row["item"]] for p in order], float)
        p = _oracle(x, y)
        assert row["n"] == len(order), row["item"]
        assert row["n_zeros"] == int(np.sum(x == y)), row["item"]
        assert row["mean_a"] == pytest.approx(x.mean()) and row["mean_b"] == pytest.approx(y.mean())
        assert row["p_value"] == pytest.approx(p, rel=1e-9), row["item"]
        assert row["p_adjusted"] == pytest.approx(min(1.0, p * len(items)), rel=1e-9)
        assert row["significant"] == (p * len(items) < 0.05), row["item"]
    # the designed difference is found where it was put (8 participants, every difference +2:
    # p = 0.014 before the correction)
    assert [r["item"] for r in table["items"]] == items  # in the questionnaire's order
    assert all(r["p_value"] < 0.05 for r in table["items"][:2]), table["items"]
