"""The format-version check of a saved file: one message for every reader of versioned files.

A saved Gaussian mixture (``params.json``), a recognition model (``model.json``) and a dataset
manifest each record the version of their layout; a reader that meets another version says which
one it found, which one it reads, and how to write the file again with this version.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from gesturedata.errors import GestureDataError

__all__ = ["check_format_version"]


def check_format_version(
    doc: Mapping[str, object],
    key: str,
    expected: int,
    *,
    path: str | Path,
    remedy: str,
    error: type[GestureDataError],
    field: str | None = None,
    what: str = "has format version",
) -> None:
    """Check that ``doc[key]`` is the format version ``expected``; raise ``error`` if not.

    The message reads "<path> has format version X; this gesturedata reads version Y; <remedy>".

    Parameters
    ----------
    doc
        The document (or the part of it) that holds the version.
    key
        The version's key in ``doc``, e.g. ``"version"``.
    expected
        The version this gesturedata reads.
    path
        The file or folder named in the message and the error's ``path``.
    remedy
        What to do, e.g. ``"refit the model with `gesturedata recognize fit`"``.
    error
        The :class:`~gesturedata.errors.GestureDataError` subclass to raise.
    field
        The error's ``field``, when it differs from ``key`` (e.g. ``"format.version"`` for a
        version nested under ``format``).
    what
        The words between the path and the version found, e.g. ``"is dataset format version"``.

    Raises
    ------
    GestureDataError
        Of class ``error``, with ``path``, ``field`` and the version found as ``value``, when
        ``doc[key]`` is missing or differs from ``expected``.
    """
    found = doc.get(key)
    if found != expected:
        raise error(
            f"{path} {what} {found!r}; this gesturedata reads version {expected}; {remedy}",
            path=path,
            field=key if field is None else field,
            value=found,
        )
