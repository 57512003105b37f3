"""Stimuli and a user study: robot videos, a counterbalanced plan, rating pages, back to Table 3.

What a system's robot does (a dataset folder, a generated dataset or a retargeted trajectory) is
rendered as a shaded 3-D robot from a fixed front camera to MP4 (single clips or "Robot A" /
"Robot B" pairs, the same time windows for every system); a plan puts the clips in
counterbalanced orders (a balanced Latin square, one questionnaire version per row) under
neutral names, with the key in a hidden manifest; each version gets a self-contained HTML page
that plays its clips, asks the questionnaire's Likert items and downloads the answers as CSV;
:func:`collect_ratings` maps the answers back to the systems for ``gesturedata stats``.

Public names
------------
build_study, StudyConfig, StudyResult
    The whole build (``gesturedata stimuli``).
read_system, SystemMotion
    A system's motion on one timeline.
render_clip, RenderOptions
    One clip to video.
make_plan, williams_square, StudyPlan, Clip
    The plan and its balanced orders.
read_questionnaire_toml, Questionnaire, Item, DEFAULT_QUESTIONNAIRE
    The questionnaire TOML.
collect_ratings, read_manifest, CollectResult
    Pages' CSVs → ratings per system (``gesturedata study collect``).
"""

from __future__ import annotations

from gesturedata.stimuli.collect import CollectResult, collect_ratings, read_manifest
from gesturedata.stimuli.plan import Clip, StudyPlan, make_plan, williams_square
from gesturedata.stimuli.questionnaire import (
    DEFAULT_QUESTIONNAIRE,
    Item,
    Questionnaire,
    read_questionnaire_toml,
)
from gesturedata.stimuli.render import RenderOptions, render_clip
from gesturedata.stimuli.sources import SystemMotion, read_system
from gesturedata.stimuli.study import StudyConfig, StudyResult, build_study

__all__ = [
    "DEFAULT_QUESTIONNAIRE",
    "Clip",
    "CollectResult",
    "Item",
    "Questionnaire",
    "RenderOptions",
    "StudyConfig",
    "StudyPlan",
    "StudyResult",
    "SystemMotion",
    "build_study",
    "collect_ratings",
    "make_plan",
    "read_manifest",
    "read_questionnaire_toml",
    "read_system",
    "render_clip",
    "williams_square",
]
