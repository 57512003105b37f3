"""The recording pipeline: one recording → one robot joint trajectory (ingest → normalise →
retarget, or a recording's own ``/joint_states`` resampled), the stage between ``retarget`` and
``dataset``.

:func:`recording_to_trajectory` is what ``gesturedata retarget`` runs and what ``convert`` calls
per recording (:mod:`.chain`).

Public names: ``recording_to_trajectory``, ``PipelineOptions`` (the stages' options,
:mod:`.pipeline_options`), ``PipelineResult``, ``summarize``, ``shape_error_of``.
"""

from __future__ import annotations

from gesturedata.pipeline.chain import (
    PipelineResult,
    recording_to_trajectory,
    shape_error_of,
    summarize,
)
from gesturedata.pipeline.pipeline_options import PipelineOptions

__all__ = [
    "PipelineOptions",
    "PipelineResult",
    "recording_to_trajectory",
    "shape_error_of",
    "summarize",
]
