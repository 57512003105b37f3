"""Compatibility module: the animation readers moved to :mod:`gesturedata.ingest.animations`
(they are ingest readers; this path is documented, so it keeps working; new code imports from
there)."""

from __future__ import annotations

from gesturedata.ingest.animations import (
    ANIMATION_SUFFIXES,
    animation_files,
    read_animation,
    read_choregraphe_py,
    read_qianim,
    read_reference_set,
    read_xar,
)

__all__ = [
    "ANIMATION_SUFFIXES",
    "animation_files",
    "read_animation",
    "read_choregraphe_py",
    "read_qianim",
    "read_reference_set",
    "read_xar",
]
