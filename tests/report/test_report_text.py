"""The report's words (issue 29): every row names what it is, symbols are defined where they are
used, counts say what they count, headings carry no Markdown syntax and stay with their figure
in print. Rendered from a small hand-built report document, so each rule is checked without
running the pipeline (the end-to-end test renders a real one)."""

from __future__ import annotations

import re
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import pytest

from gesturedata.evaluation.sanity import DEGRADATIONS
from gesturedata.report.render import (
    table1_rows,
    table2_rows,
    table3_rows,
    write_html,
    write_markdown,
)
from gesturedata.report.wording import fits_text, sentence

SYSTEMS = ("human", "human (units shuffled)", "robot", "gmm", "random")
SPEAKERS = ("speaker_a", "speaker_b", "speaker_c")


def _system(name: str, k: int) -> dict[str, Any]:
    eff = {"jerk": 10.0 + k, "jerk_within": 9.0, "jerk_boundary": 11.0,
           "boundary_path_share": 0.25, "path_length": 5.0, "path_length_per_min": 1.0}  # fmt: skip
    kinds = {"human": "human, other speakers (the train part of each fold), as recorded",
             "human (units shuffled)": "human train units in random order",
             "robot": "recorded robot (/joint_states), as recorded",
             "gmm": "generator 'gmm' (trained on the other speakers)",
             "random": "uniform random joint values within the limits (baseline)"}  # fmt: skip
    fgd = {"mean": 1.0 + k, "ci95": [0.5 + k, 1.5 + k], "fold_values": [0.9 + k, 1.0 + k, 1.1 + k]}
    out: dict[str, Any] = {
        "status": "ok",
        "kind": kinds[name],
        "effectors": {e: dict(eff) for e in ("LHand", "RHand", "LElbow", "RElbow")},
        "head": {"pitch_jerk": 1.0, "yaw_jerk": 2.0},
        "duration_s": 60.0,
        "fgd_spaces": {"kinematic": fgd, "toy": fgd, "gmm_posterior": fgd},
        "diversity": {"mean_pairwise_distance": 2.0},
        "memorisation": {
            "median_nn_to_train": 1.0,
            "median_nn_new_motion": 1.2,
            "threshold": 0.6,
            "copies": 0.0,
            "flagged": False,
        },
    }
    if name == "gmm":
        out["trained_on_units"] = [300, 301, 302]
    return out


def _battery() -> dict[str, Any]:
    b: dict[str, Any] = {k: 5.0 for k in DEGRADATIONS}
    b.update(noise_floor=1.0, noise_floor_ci95=[0.5, 2.0], human_train=3.0,
             above_floor={k: True for k in DEGRADATIONS},
             worse_than_human_train={k: True for k in DEGRADATIONS})  # fmt: skip
    return b


def _space(per_fit: int, floors: list[float], diagnostics: bool = False) -> dict[str, Any]:
    info: dict[str, Any] = {
        "status": "ok",
        "description": {"kind": "toy_windows"},
        "per_fit": [{"fit_seed": i} for i in range(per_fit)],
        "noise_floor": {"mean": floors[0], "values": floors, "ci95": [0.5, 2.0]},
        "window": 12,
        "items": "windows",
        "n_reference_items": 100,
    }
    if diagnostics:
        info["diagnostics"] = {"all": {
            "mean_max_posterior": 1.0, "components_used": 3, "n_components": 8,
            "mean_entropy": 1e-9,
            "warning": "the GMM-posterior space is degenerate on these data (mean max posterior "
                       "1.000, 3 of 8 components used): its feature is close to a one-hot "
                       "histogram and cannot see motion within a component",
        }}  # fmt: skip
    return info


def _doc(method: str = "leave-one-speaker-out") -> dict[str, Any]:
    folds = [
        {"name": s, "test_speakers": [s], "train_speakers": [t for t in SPEAKERS if t != s]}
        for s in SPEAKERS
    ]
    by_time = method == "by-time"
    n_folds = 1 if by_time else len(folds)
    split = {"method": method, "fraction": 0.3, "why": "held out", "train_speakers": list(SPEAKERS),
             "test_speakers": list(SPEAKERS), "train_units": 700, "test_units": 300}  # fmt: skip
    return {
        "gesturedata_version": "0.0.test",
        "data": {
            "recordings": [
                {
                    "name": s,
                    "speaker": s,
                    "format": "mcap",
                    "source_frames": 900,
                    "frames": 450,
                    "segments": 1,
                    "units": 112,
                    "dropped_frames": 0,
                    "sha256": "ab" * 32,
                }
                for s in SPEAKERS
            ],
            "frames": 1350,
            "rate_hz": 15.0,
            "units": 336,
            "dropped_frames": 0,
            "clipped_frames": {"LElbowYaw": 900, "RElbowYaw": 300, "HeadYaw": 0},
            "failures": [],
        },
        "reference": {"kind": "designed library", "frames": 2000},
        "protocol": {
            "split": split,
            "n_folds": n_folds,
            "default_space": "kinematic",
            "ranking_spaces": [],
            "fit_seeds": [1, 2, 3],
            "n_boot": 200,
            "n_boot_requested": 200,
            "block_s": 6.0,
            "matched_n": 150 if by_time else [150, 151, 152],
            "transition": "minjerk",
            "rank_agreement": None if by_time else 0.5,
        },
        "folds": [] if by_time else folds,
        "systems": {n: _system(n, k) for k, n in enumerate(SYSTEMS)},
        "sanity": {
            sp: {
                "per_fold": {s: _battery() for s in SPEAKERS},
                "passed": False,
                "failed": ["fold speaker_a: sine"],
                "folds_passed": [],
            }
            for sp in ("kinematic", "toy", "gmm_posterior")
        },
        "spaces": {
            "kinematic": _space(1, [1.0]),  # deterministic: fitted once
            "toy": _space(3, [1.0, 1.0, 1.0]),  # three identical fits
            "gmm_posterior": _space(3, [1.0, 1.2, 1.4], diagnostics=True),
        },
        "pairwise": [],
        "questionnaire": {
            "systems": ["A", "B"],
            "items": [
                {
                    "item": "naturalness",
                    "n": 20,
                    "n_zeros": 6,
                    "mean_a": 3.5,
                    "sd_a": 0.5,
                    "mean_b": 3.0,
                    "sd_b": 0.7,
                    "statistic": 50.0,
                    "p_value": 0.02,
                    "p_adjusted": 0.04,
                    "significant": True,
                }
            ],
            "correction": "bonferroni",
            "n_comparisons": 2,
            "alpha": 0.05,
            "alpha_per_test": 0.025,
            "method": "Wilcoxon signed-rank test",
            "zero_method": "wilcox",
            "files": ["ratings.csv"],
            "note": "ratings.csv: SIMULATED ratings (declared in the configuration)",
        },
        "figures": {
            "elbow_clouds": "figures/elbow_clouds.png",
            "loss_curves": "figures/loss_curves.png",
        },
        "audits": {"human": "audit/human_train.rrd", "gmm": "audit/gmm.rrd"},
        "timings_s": {"convert recordings": 1.0},
    }


def write_sample_report(folder: Path) -> dict[str, str]:
    """Write the report of :func:`_doc` into ``folder`` (its figures as stand-in PNG bytes) and
    return its text: ``{"md": ..., "html": ...}``."""
    doc = _doc()
    (folder / "figures").mkdir()
    for rel in doc["figures"].values():
        (folder / rel).write_bytes(b"\x89PNG\r\n\x1a\n not a real picture")
    write_markdown(doc, folder / "report.md")
    write_html(doc, folder / "report.html", root=folder)
    return {
        "md": (folder / "report.md").read_text(encoding="utf-8"),
        "html": (folder / "report.html").read_text(encoding="utf-8"),
    }


@pytest.fixture()
def rendered(tmp_path: Path) -> dict[str, str]:
    return write_sample_report(tmp_path)


def _section(md: str, heading: str) -> str:
    """The Markdown of one section: from its heading to the next."""
    start = md.index(f"## {heading}")
    nxt = md.find("\n## ", start + 3)
    return md[start : nxt if nxt >= 0 else len(md)]


def test_the_human_row_says_which_humans_it_is() -> None:
    doc = _doc()
    header, _ = table1_rows(doc)
    assert "human" not in header and "human, other speakers (train part)" in header
    names = [r[0] for r in table2_rows(doc)[1]]
    assert names[0] == "human, other speakers (train part)" and "human" not in names
    # a by-time split's train part is the same speakers, earlier
    by_time = _doc("by-time")
    assert table1_rows(by_time)[0][2] == "human, same speakers, earlier in time (train part)"


def test_every_system_is_named_with_what_it_is(rendered: dict[str, str]) -> None:
    systems = _section(rendered["md"], "Systems compared")
    for name in ("human, other speakers (train part)", "robot", "gmm", "random",
                 "human (units shuffled)"):  # fmt: skip
        assert f"| {name} |" in systems, name
    assert "recorded robot (/joint_states)" in systems and "300 / 301 / 302 train units" in systems
    # the audits are listed by the same names
    assert "- human, other speakers (train part): [audit/human_train.rrd]" in rendered["md"]
    assert "e.g. rerun audit/human_train.rrd (rerun is installed" in rendered["md"]


def test_symbols_are_defined_where_they_are_used(rendered: dict[str, str]) -> None:
    md = rendered["md"]
    table3 = _section(md, "Table 3")
    assert "mean ± SD" in table3 and "mean ± SD: the mean rating" in table3
    assert "V: the Wilcoxon signed-rank statistic" in table3
    assert "α = 0.05 (family-wise)" in table3
    # Table 3 shows the zero differences beside n, as `gesturedata stats` does
    header, rows = table3_rows(_doc())
    assert header[:3] == ["item", "n", "zeros dropped"]
    assert rows[0][:3] == ["naturalness", "20", "6"]
    protocol = _section(md, "Protocol")
    assert "p = 2(k + 1)/(B + 1), k the number of draws" in protocol
    assert "mean Kendall τ of the systems' order" in protocol
    table2 = _section(md, "Table 2 — FGD against the held-out human test part, space 'kinematic'")
    assert "95% CI low / high: Student's t interval over the 3 folds" in table2
    assert "diversity: the mean distance" in table2
    battery = _section(md, "Sanity battery")
    assert "separated by ·, in the fold order speaker_a · speaker_b · speaker_c" in battery


def test_fits_are_described_in_words(rendered: dict[str, str]) -> None:
    md = rendered["md"]
    assert "the space is fitted once (its fit uses no random numbers" in _section(
        md, "Table 2 — FGD against the held-out human test part, space 'kinematic'"
    )
    assert "identical over 3 fits" in _section(
        md, "Table 2 — FGD against the held-out human test part, space 'toy'"
    )
    assert "standard deviation over fits: 0.2" in _section(
        md, "Table 2 — FGD against the held-out human test part, space 'gmm_posterior'"
    )
    assert "std over fits" not in md and "0.0000" not in _section(md, "Protocol")
    assert fits_text({"per_fit": [{}] * 3, "noise_floor": {"values": [2.0] * 3}}, 3) == (
        "identical over 3 fits (every fit seed gave the same noise floor)"
    )


def test_the_clipped_count_says_it_counts_joint_frames(rendered: dict[str, str]) -> None:
    data = _section(rendered["md"], "Data")
    assert "clipped frames (all joints)" not in data
    row = next(line for line in data.splitlines() if "joint-frames" in line)
    assert "| 1200 of 4050 (1350 frames × 3 joints); most: LElbowYaw 900, RElbowYaw 300 |" in row


def test_sentences_start_with_a_capital_and_headings_have_no_markup(
    rendered: dict[str, str],
) -> None:
    md = rendered["md"]
    prose = [line for line in md.splitlines() if line and not line.startswith(("|", "#", "!"))]
    for line in prose:
        # no sentence after a full stop starts in lower case ("nats. the GMM-posterior ...")
        assert not re.search(r"(?<!e\.g)\. [a-z]", line), line
    assert "nats. The GMM-posterior space is degenerate" in md
    assert "within a component." in md
    for line in md.splitlines():
        if line.startswith("#"):
            assert "`" not in line, line
    headings = re.findall(r"<h2>(.*?)</h2>", rendered["html"])
    assert headings and not [h for h in headings if "`" in h]
    assert "Rerun audits" in headings
    assert sentence("the space is degenerate") == "The space is degenerate."


def test_figures_are_captioned_and_stay_with_their_heading_in_print(
    rendered: dict[str, str],
) -> None:
    html = rendered["html"]
    css = html[html.index("<style>") : html.index("</style>")]
    assert "h2{break-after:avoid" in css
    assert "section.figure,figure{break-inside:avoid" in css

    class Sections(HTMLParser):
        def __init__(self) -> None:
            super().__init__()
            self.stack: list[dict[str, Any]] = []
            self.figures: list[dict[str, Any]] = []

        def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
            if tag == "section":
                self.stack.append({"class": dict(attrs).get("class"), "h2": False, "img": 0})
            elif self.stack and tag == "h2":
                self.stack[-1]["h2"] = True
            elif self.stack and tag == "img":
                self.stack[-1]["img"] += 1

        def handle_endtag(self, tag: str) -> None:
            if tag == "section":
                sec = self.stack.pop()
                if sec["img"]:
                    self.figures.append(sec)

    parser = Sections()
    parser.feed(html)
    assert len(parser.figures) == 2
    for sec in parser.figures:  # a heading and its one figure in one unbreakable section
        assert sec == {"class": "figure", "h2": True, "img": 1}
    md = rendered["md"]
    gan = _section(md, "Training curves (GAN)")
    assert "D's mean output" in gan and "not a loss" in gan
    clouds = _section(md, "Elbows' motion paths")
    assert "every panel has the same axes" in clouds
    assert "Fold 1 of 3 (test speaker speaker_a" in clouds
