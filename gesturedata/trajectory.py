"""Compatibility module: moved to :mod:`gesturedata.util.trajectory` (this path is documented, so
it keeps working; new code imports from there)."""

from __future__ import annotations

from gesturedata.util.trajectory import resample_trajectory, select_joints

__all__ = ["resample_trajectory", "select_joints"]
