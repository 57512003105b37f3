"""Errors and warnings a user of gesturedata can meet.

Every error a user can cause (bad input file, wrong option, inconsistent data) is a
:class:`GestureDataError` or one of its subclasses. The CLI prints its message (no traceback) and
exits with code 1. A message says what was wrong, where, and what to do about it.
"""

from __future__ import annotations

from pathlib import Path

__all__ = [
    "AuditError",
    "ConfigError",
    "ConvergenceWarning",
    "DatasetError",
    "DroppedFramesWarning",
    "GestureDataError",
    "GestureDataWarning",
    "IngestError",
    "MetricsError",
    "ModelError",
    "NormalizeError",
    "OutputError",
    "OutputExistsError",
    "RecognitionError",
    "RetargetError",
    "StatsError",
]


class GestureDataError(Exception):
    """Base class of every error a user of gesturedata can cause.

    Parameters
    ----------
    message
        What was wrong, where, and what to do.
    path
        The file or folder concerned, when there is one.
    field
        The topic, column, joint or parameter concerned, when there is one.
    value
        The offending value, when there is one.
    """

    def __init__(
        self,
        message: str,
        *,
        path: str | Path | None = None,
        field: str | None = None,
        value: object = None,
    ) -> None:
        super().__init__(message)
        self.message = message
        self.path = None if path is None else str(path)
        self.field = field
        self.value = value

    def __str__(self) -> str:
        return self.message


class IngestError(GestureDataError):
    """A recording cannot be read: unsupported, corrupt, truncated, or without the asked stream."""


class NormalizeError(GestureDataError):
    """Keypoints cannot be cleaned, lifted to 3D or put into the body frame."""


class RetargetError(GestureDataError):
    """Keypoints cannot be mapped onto robot joints (unknown robot, degenerate pose, ...)."""


class DatasetError(GestureDataError):
    """A dataset folder is missing, of another version, or out of step with its sources."""


class MetricsError(GestureDataError):
    """A metric cannot be computed from the given data (too few samples, NaN, ...)."""


class StatsError(GestureDataError):
    """A questionnaire file or statistical request is invalid."""


class ModelError(GestureDataError):
    """A generator or recognition model cannot be trained, saved or loaded."""


class RecognitionError(GestureDataError):
    """Gesture segmentation or recognition cannot run on the given data."""


class AuditError(GestureDataError):
    """A rerun audit recording cannot be written."""


class ConfigError(GestureDataError):
    """A configuration file (e.g. ``reports/report.toml``) names missing or unknown things."""


class OutputError(GestureDataError):
    """An output file or folder cannot be written: permission denied, no space left on device, a
    read-only file system, or a file where a folder should be (``value``: the ``errno`` name)."""


class OutputExistsError(GestureDataError):
    """An output file or folder exists and ``--force`` (``force=True``) was not given."""


class GestureDataWarning(UserWarning):
    """Base class of gesturedata's warnings, so users and tests can filter them."""


class DroppedFramesWarning(GestureDataWarning):
    """Frames or points were dropped, de-duplicated or masked; the message counts them."""


class ConvergenceWarning(GestureDataWarning):
    """An iterative fit (EM, attractor dynamics) stopped before converging."""
