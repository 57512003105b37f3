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

import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import sys
import warnings
from collections.abc import Sequence
from types import ModuleType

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

MOVED_MODULES: dict[str, str] = {
    "gesturedata.animations": "gesturedata.ingest.animations",
    "gesturedata.trajectory": "gesturedata.util.trajectory",
    "gesturedata.trajectory_bvh": "gesturedata.dataset.trajectory_bvh",
}
"""Old module paths that the documentation named -> where the modules live now.

``import gesturedata.animations`` (and ``from gesturedata.trajectory import ...``) still work: the
old name is bound to the module at its new place (the same object), with a
:class:`DeprecationWarning` that names the new path. No file stands at the old place, so the top
of the package holds only its core modules."""


class _MovedModules(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Resolves the old paths of :data:`MOVED_MODULES` to the modules at their new place."""

    def find_spec(
        self,
        fullname: str,
        path: Sequence[str] | None = None,
        target: ModuleType | None = None,
    ) -> importlib.machinery.ModuleSpec | None:
        if fullname not in MOVED_MODULES:
            return None
        return importlib.util.spec_from_loader(fullname, self)

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        new = MOVED_MODULES[spec.name]
        warnings.warn(
            f"{spec.name} moved to {new}; import it from there (the old path will go away)",
            DeprecationWarning,
            stacklevel=2,
        )
        module = importlib.import_module(new)
        spec.loader_state = module.__spec__  # the import system re-binds __spec__ to ``spec``
        return module

    def exec_module(self, module: ModuleType) -> None:
        """Nothing to run (the module was loaded at its new place): its own spec put back."""
        moved = module.__spec__
        if moved is not None and moved.loader_state is not None:
            module.__spec__ = moved.loader_state


if not any(isinstance(f, _MovedModules) for f in sys.meta_path):
    sys.meta_path.append(_MovedModules())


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
    "MOVED_MODULES",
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
