"""The report's links to a study folder (gesturedata/report/_study_links.py)."""

from __future__ import annotations

from pathlib import Path

from gesturedata.report._study_links import find_studies, study_link_blocks
from gesturedata.stimuli import RenderOptions, StudyConfig, build_study


def test_links_to_pages_clips_and_manifest(tmp_path: Path, two_systems: dict[str, Path]) -> None:
    reports = tmp_path / "reports"
    reports.mkdir()
    assert study_link_blocks(reports) == []  # no study, no section
    res = build_study(StudyConfig(
        systems=tuple(two_systems.items()), out=tmp_path / "studies" / "pilot", clip_s=1.0,
        render=RenderOptions(width_px=96, height_px=72, fps=5.0, web=False),
    ))  # fmt: skip
    (tmp_path / "studies" / "not_a_study").mkdir()
    assert find_studies(reports) == [res.out.resolve()]
    blocks = study_link_blocks(reports)
    assert [b[0] for b in blocks] == ["text", "links"]
    assert blocks[0][1] == "Stimuli and user study" and res.study in blocks[0][2]
    links = blocks[1][2]
    assert sorted(links.values()) == sorted([
        "../studies/pilot/study/version-1.html", "../studies/pilot/study/version-2.html",
        "../studies/pilot/study/clips", "../studies/pilot/manifest.json",
    ])  # fmt: skip
    for rel in links.values():  # every link resolves from the report folder
        assert (reports / rel).exists(), rel


def test_the_written_report_links_the_study(tmp_path: Path, two_systems: dict[str, Path]) -> None:
    """The report writers (render.py) append the section; its links open from the report."""
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "report"))
    from test_report_text import write_sample_report

    reports = tmp_path / "reports"
    reports.mkdir()
    build_study(StudyConfig(
        systems=tuple(two_systems.items()), out=tmp_path / "studies" / "pilot", clip_s=1.0,
        render=RenderOptions(width_px=96, height_px=72, fps=5.0, web=False),
    ))  # fmt: skip
    text = write_sample_report(reports)
    md, html = text["md"], text["html"]
    assert "Stimuli and user study" in md and "Stimuli and user study" in html
    for rel in ("../studies/pilot/study/version-1.html", "../studies/pilot/manifest.json"):
        assert rel in md and f"href='{rel}'" in html.replace('"', "'")
