"""Compatibility module: moved to :mod:`gesturedata.dataset.trajectory_bvh` (this path is
documented, so it keeps working; new code imports from there)."""

from __future__ import annotations

from gesturedata.dataset.trajectory_bvh import write_bvh

__all__ = ["write_bvh"]
