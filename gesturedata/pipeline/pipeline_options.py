"""``PipelineOptions``: how :func:`~gesturedata.pipeline.recording_to_trajectory` reads,
normalises and retargets a recording, beyond the topic, rate, robot and mirroring."""

from __future__ import annotations

from dataclasses import dataclass, field

from gesturedata.ingest import ReadOptions
from gesturedata.normalize import NormalizeParams
from gesturedata.retarget import RetargetParams

__all__ = ["PipelineOptions"]


@dataclass(frozen=True)
class PipelineOptions:
    """The stages' options of one pipeline run (each at its default unless given).

    Attributes
    ----------
    salvage
        Read what precedes (and surrounds) the damage of a truncated or corrupt MCAP instead of
        raising (:func:`gesturedata.ingest.read`); ignored for a ``Recording``.
    read
        Further reader options (:class:`~gesturedata.ingest.ReadOptions`: extra streams, BVH
        units, up axis, mapping and T-pose, MediaPipe image landmarks); ignored for a
        ``Recording``.
    normalize
        Speaker choice, confidence threshold, longest gap filled (s), low-pass cutoff (Hz)...
        (:class:`~gesturedata.normalize.NormalizeParams`).
    method
        Arm inverse: ``"closed_form"`` or ``"pantilt"``.
    solver
        Joint limits: ``"limit_aware"`` (the in-limit arm pose of least shape error) or
        ``"closed_form"`` (each joint clipped on its own); see
        :func:`gesturedata.retarget.retarget`.
    retarget
        The retarget parameters (:class:`~gesturedata.retarget.RetargetParams`: solver
        weights, the velocity plan, reach sweeps...).
    """

    salvage: bool = False
    read: ReadOptions = field(default_factory=ReadOptions)
    normalize: NormalizeParams = field(default_factory=NormalizeParams)
    method: str = "closed_form"
    solver: str = "limit_aware"
    retarget: RetargetParams = field(default_factory=RetargetParams)
