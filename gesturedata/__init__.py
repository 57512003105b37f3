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
import importlib.machinery
import sys
import warnings
from collections.abc import Sequence
from types import ModuleType
from typing import Any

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

``import gesturedata.animations`` (and ``from gesturedata.trajectory import ...``, and the modules
below an old path) still work: the old name is bound to the module at its new place (the same
object), with a :class:`DeprecationWarning` that names the new path, at the importer's line. No
file stands at the old place, so the top of the package holds only its core modules."""


def _moved_to(fullname: str) -> str | None:
    """The new name of an old module path or of a module below it; None for any other name."""
    if not fullname.startswith("gesturedata."):
        return None
    for old, new in MOVED_MODULES.items():
        if fullname == old or fullname.startswith(old + "."):
            return new + fullname[len(old) :]
    return None


def _importer() -> tuple[str, int, dict[str, Any]]:
    """File, line and globals of the frame that asked for a module: the first one outside the
    import system and this module (``import x``, ``from x import y`` and
    ``importlib.import_module(x)`` alike)."""
    frame = sys._getframe(1)
    inside = (importlib.__file__, __file__)
    while frame.f_back is not None and (
        frame.f_code.co_filename.startswith("<frozen importlib")
        or frame.f_code.co_filename in inside
    ):
        frame = frame.f_back
    return frame.f_code.co_filename, frame.f_lineno, frame.f_globals


class _MovedModules:
    """Import hook (finder and loader) that binds the old paths of :data:`MOVED_MODULES`, and
    the modules below them, to the modules at their new place. First on ``sys.meta_path``, so
    that a module below an old path is not found a second time under that path; any other name
    costs one prefix test."""

    def find_spec(
        self,
        fullname: str,
        path: Sequence[str] | None = None,
        target: ModuleType | None = None,
    ) -> importlib.machinery.ModuleSpec | None:
        if _moved_to(fullname) is None:
            return None
        # a loader by its methods: importlib.abc.Loader would import importlib.resources & co.
        return importlib.machinery.ModuleSpec(fullname, self)  # type: ignore[arg-type]

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        new = _moved_to(spec.name)
        assert new is not None  # find_spec answered only for moved names
        filename, lineno, where = _importer()
        warnings.warn_explicit(
            f"{spec.name} moved to {new}; import it from there (the old path will go away)",
            DeprecationWarning,
            filename,
            lineno,
            module=where.get("__name__"),
            registry=where.setdefault("__warningregistry__", {}),
            module_globals=where,
        )
        module = importlib.import_module(new)
        spec.loader_state = module.__spec__  # the import system re-binds __spec__ to ``spec``
        return module

    def exec_module(self, module: ModuleType) -> None:
        """Nothing to run (the module was loaded at its new place): its own spec put back."""
        moved = module.__spec__
        if moved is not None and moved.loader_state is not None:
            module.__spec__ = moved.loader_state

    def get_code(self, fullname: str) -> None:
        """No code of its own (``python -m`` of an old path then says so, instead of failing
        on a missing method)."""
        return None


if not any(type(f).__name__ == "_MovedModules" for f in sys.meta_path):  # once, also on reload
    sys.meta_path.insert(0, _MovedModules())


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
