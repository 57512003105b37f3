"""gesturedata: robot gesture datasets and evaluation, from ROS recordings to reports.

Stages (each a subpackage): :mod:`gesturedata.ingest` (read recordings),
:mod:`gesturedata.normalize`
(clean, lift to 3D, filter, resample, body frame), :mod:`gesturedata.robots` (kinematic models),
:mod:`gesturedata.retarget` (keypoints to joint angles), :mod:`gesturedata.dataset` (units of
movement, dataset folders, exports), :mod:`gesturedata.generators` (plug-in generators),
:mod:`gesturedata.metrics` (jerk, path length, GMM, FGD, questionnaire statistics),
:mod:`gesturedata.recognition` (segmentation and attractor-network recognition),
:mod:`gesturedata.audit` (rerun recordings) and :mod:`gesturedata.report`.
"""

from __future__ import annotations

from gesturedata.errors import GestureDataError
from gesturedata.types import (
    CameraInfo,
    DepthStream,
    JointTrajectory,
    KeypointSequence,
    PeopleSequence,
    Provenance,
    Recording,
    UnitSet,
)


def __getattr__(name: str) -> str:
    """``__version__``, looked up on first use (``importlib.metadata`` costs ~40 ms to import)."""
    if name != "__version__":
        raise AttributeError(f"module 'gesturedata' has no attribute {name!r}")
    from importlib.metadata import PackageNotFoundError, version

    try:
        found = version("gesturedata")
    except PackageNotFoundError:  # running from a source tree that is not installed
        found = "0.0.0+unknown"
    globals()["__version__"] = found
    return found


__all__ = [
    "CameraInfo",
    "DepthStream",
    "GestureDataError",
    "JointTrajectory",
    "KeypointSequence",
    "PeopleSequence",
    "Provenance",
    "Recording",
    "UnitSet",
    "__version__",
]
