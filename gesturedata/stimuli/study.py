"""Build a study folder: render every clip of the plan, write the pages and the hidden manifest.

Layout of ``OUT/`` (written atomically: a failed or interrupted build leaves nothing)::

    OUT/manifest.json          the key, for the experimenter only: which clip shows which system
                               (and on which side), the windows, every source with its sha256,
                               the questionnaire, the render settings, the seed
    OUT/study/                 what participants get (no system names anywhere in it)
        version-1.html …       one self-contained page per questionnaire version
        clips/clip-01.mp4 …    the stimuli (and .webm copies the pages play)

``study`` in the manifest is the study id, ``NAME-`` and 12 hex digits of the sha256 of the
plan, questionnaire, sources and render settings: ratings carry it, and
``gesturedata study collect`` refuses ratings of another study or version.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from gesturedata.errors import ConfigError
from gesturedata.stimuli.page import page_config, study_page
from gesturedata.stimuli.plan import StudyPlan, make_plan
from gesturedata.stimuli.questionnaire import DEFAULT_QUESTIONNAIRE, Questionnaire
from gesturedata.stimuli.render import RenderOptions, render_clip
from gesturedata.stimuli.scene import CAMERA_ELEVATION_DEG, CAMERA_VFOV_DEG, FRAMING
from gesturedata.stimuli.sources import SystemMotion, read_system
from gesturedata.util.files import atomic_dir

__all__ = ["MANIFEST_FORMAT", "StudyConfig", "StudyResult", "build_study"]

MANIFEST_FORMAT = {"name": "gesturedata.study", "version": 1}


@dataclass(frozen=True)
class StudyConfig:
    """Everything a study build needs.

    Attributes
    ----------
    systems
        (name, dataset folder or trajectory parquet) per system, in display order.
    out
        The study folder to write.
    name
        Study name, the first part of the study id (letters, digits, ``_``, ``-``).
    n_clips, clip_s, start_s
        Clips per system, seconds per clip, start of the first window (s).
    layout
        ``"single"`` or ``"pair"``.
    questionnaire
        Scale and items.
    render
        Size, rate, caption, WebM copies.
    seed
        Seed of the neutral clip names.
    force
        Replace an existing ``out``.
    jobs
        Clips rendered at once, in worker processes (1: one after another, in this process).
    """

    systems: tuple[tuple[str, Path], ...]
    out: Path
    name: str = "study"
    n_clips: int = 1
    clip_s: float = 60.0
    start_s: float = 0.0
    layout: str = "single"
    questionnaire: Questionnaire = DEFAULT_QUESTIONNAIRE
    render: RenderOptions = field(default_factory=RenderOptions)
    seed: int = 0
    force: bool = False
    jobs: int = 1


@dataclass(frozen=True)
class StudyResult:
    """What a build wrote: the study id, the folder, its pages and clips, the manifest."""

    study: str
    out: Path
    manifest: Path
    pages: tuple[Path, ...]
    clips: tuple[Path, ...]
    render_s: float
    frames: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-able summary (``--json``)."""
        return {
            "study": self.study,
            "out": str(self.out),
            "manifest": str(self.manifest),
            "pages": [str(p) for p in self.pages],
            "clips": [str(p) for p in self.clips],
            "render_s": self.render_s,
            "frames": self.frames,
        }


def _check_config(cfg: StudyConfig) -> StudyConfig:
    import re

    if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_-]{0,39}", cfg.name):
        raise ConfigError(f"study name must be letters, digits, _ and - (1-40), got {cfg.name!r}",
                          field="name", value=cfg.name)  # fmt: skip
    names = [n for n, _ in cfg.systems]
    if len(set(names)) != len(names):
        raise ConfigError(f"system names must differ, got {names}", field="system", value=names)
    cfg.render.check()
    return cfg


def _study_id(name: str, plan: StudyPlan, motions: Sequence[SystemMotion], cfg: StudyConfig) -> str:
    doc = {
        "plan": asdict(plan),
        "questionnaire": cfg.questionnaire.to_dict(),
        "sources": [[m.name, m.sha256] for m in motions],
        "render": asdict(cfg.render),
    }
    digest = hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()
    return f"{name}-{digest[:12]}"


def _render_task(
    task: tuple[list[SystemMotion], float, float, Path, RenderOptions],
) -> list[Path]:
    """One clip in a worker process (see :func:`render_clip`)."""
    motions, start_s, stop_s, stem, options = task
    return render_clip(motions, start_s, stop_s, stem, options)


def build_study(
    config: StudyConfig, *, on_frame: Callable[[int, int], None] | None = None
) -> StudyResult:
    """Read the systems, plan the study, render its clips and write pages and manifest.

    Parameters
    ----------
    config
        The study (see :class:`StudyConfig`).
    on_frame
        Progress: called with (frames written, frames in all) after each frame.

    Raises
    ------
    DatasetError
        A source that is not a dataset or trajectory, or whose robot has no model.
    ConfigError
        A plan asking for more seconds than a system has, or bad settings.
    """
    import time

    cfg = _check_config(config)
    motions = [read_system(n, p) for n, p in cfg.systems]
    robots = {m.name: m.robot for m in motions}
    if len(set(robots.values())) > 1:
        raise ConfigError(
            f"the systems are of different robots ({robots}); every clip of a study has the "
            "same framing, which is per robot: build one study per robot",
            field="robot",
            value=robots,
        )
    plan = make_plan(
        {m.name: m.duration_s for m in motions},
        n_clips=cfg.n_clips,
        clip_s=cfg.clip_s,
        start_s=cfg.start_s,
        layout=cfg.layout,
        seed=cfg.seed,
    )
    study_id = _study_id(cfg.name, plan, motions, cfg)
    by_name = {m.name: m for m in motions}
    per_clip = round(cfg.clip_s * cfg.render.fps)
    total = per_clip * len(plan.clips)
    t0 = time.perf_counter()
    with atomic_dir(cfg.out, force=cfg.force) as tmp:
        clips_dir = tmp / "study" / "clips"
        clips_dir.mkdir(parents=True)
        tasks = [
            ([by_name[s] for s in clip.systems], clip.start_s, clip.stop_s, clips_dir / clip.name,
             cfg.render)
            for clip in plan.clips
        ]  # fmt: skip
        written = _render_all(tasks, cfg.jobs, per_clip, on_frame)
        render_s = time.perf_counter() - t0
        pages = []
        for v in range(1, len(plan.versions) + 1):
            page = tmp / "study" / f"version-{v}.html"
            config_doc = page_config(plan, cfg.questionnaire, study_id, v, web=cfg.render.web)
            page.write_text(study_page(config_doc), encoding="utf-8")
            pages.append(cfg.out / "study" / page.name)
        manifest = _manifest(cfg, plan, study_id, motions)
        (tmp / "manifest.json").write_text(json.dumps(manifest, indent=2), encoding="utf-8")
    return StudyResult(
        study=study_id,
        out=cfg.out,
        manifest=cfg.out / "manifest.json",
        pages=tuple(pages),
        clips=tuple(cfg.out / p.relative_to(tmp) for p in written),
        render_s=render_s,
        frames=total,
    )


def _render_all(
    tasks: list[tuple[Any, ...]],
    jobs: int,
    per_clip: int,
    on_frame: Callable[[int, int], None] | None,
) -> list[Path]:
    """Render every clip (:func:`render_clip` of each task), in ``jobs`` worker processes when
    more than one and more than one clip; the files written, in clip order. ``on_frame`` is
    called with (frames written, frames in all): per frame in this process, per clip from
    workers."""
    total = per_clip * len(tasks)
    written: list[Path] = []
    done = 0
    if jobs > 1 and len(tasks) > 1:
        from gesturedata.executors import LocalExecutor

        # spawn: this process has run polars (its threads), a forked child could hang
        ex = LocalExecutor(min(jobs, len(tasks)), start_method="spawn")
        try:
            for files in ex.map(_render_task, tasks):
                written += files
                done += per_clip
                if on_frame is not None:
                    on_frame(done, total)
        finally:
            ex.close()
        return written
    for task in tasks:

        def progress(k: int, base: int = done) -> None:
            if on_frame is not None:
                on_frame(base + k, total)

        written += render_clip(*task, on_frame=progress)
        done += per_clip
    return written


def _manifest(
    cfg: StudyConfig, plan: StudyPlan, study_id: str, motions: list[SystemMotion]
) -> dict[str, Any]:
    """The study's ``manifest.json``: what was shown, from which files, how it was rendered."""
    from gesturedata import __version__

    return {
        "format": MANIFEST_FORMAT,
        "gesturedata_version": __version__,
        "study": study_id,
        "name": cfg.name,
        "layout": plan.layout,
        "n_clips": cfg.n_clips,
        "clip_s": plan.clip_s,
        "start_s": plan.start_s,
        "seed": plan.seed,
        "systems": [
            {
                "name": m.name,
                "robot": m.robot,
                "source": m.source,
                "sha256": m.sha256,
                "seconds": round(m.duration_s, 6),
            }
            for m in motions
        ],
        "clips": [
            {
                "name": c.name,
                "systems": list(c.systems),
                "targets": dict(zip(c.targets(), c.systems, strict=True)),
                "window": c.window,
                "start_s": c.start_s,
                "stop_s": c.stop_s,
                "files": [
                    f"study/clips/{c.name}{ext}"
                    for ext in ([".mp4", ".webm"] if cfg.render.web else [".mp4"])
                ],
            }
            for c in plan.clips
        ],
        "versions": [
            {"version": str(v + 1), "page": f"study/version-{v + 1}.html", "clips": list(o)}
            for v, o in enumerate(plan.versions)
        ],
        "questionnaire": cfg.questionnaire.to_dict(),
        "render": {
            **asdict(cfg.render),
            "camera": {
                "elevation_deg": CAMERA_ELEVATION_DEG,
                "vfov_deg": CAMERA_VFOV_DEG,
                "distance_m, aim_z_m": FRAMING[motions[0].robot],
            },
            "codecs": {".mp4": "mp4v", ".webm": "VP8"},
        },
    }
