"""The one error boundary of the readers: whatever goes wrong inside a reader on a user's file
leaves it as an :class:`~gesturedata.errors.IngestError` naming the file and what is wrong.

Readers raise their own ``IngestError`` for everything they check; this boundary catches what a
check missed (a library's exception on a damaged file, a ``MemoryError`` or ``RecursionError``
on a hostile one) so that no traceback reaches the user. Warnings turned into errors, and
``KeyboardInterrupt`` / ``SystemExit``, pass through unchanged.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar, cast

from gesturedata.errors import GestureDataError, IngestError

__all__ = ["reader_boundary"]

F = TypeVar("F", bound=Callable[..., Any])


def _translate(path: object, err: Exception) -> IngestError:
    if isinstance(err, MemoryError):
        what = (
            "reading it would need more memory than is available: a size or count in the file "
            "is wrong (the file is damaged or hostile)"
        )
    elif isinstance(err, RecursionError):
        what = "it is nested too deeply to read (damaged or hostile)"
    else:
        said = str(err).strip() or "no detail"
        what = f"it is damaged or not what its format says ({type(err).__name__}: {said[:300]})"
    shown = path if isinstance(path, str | Path) else None
    return IngestError(
        f"{path}: cannot read this file: {what}; check the file or re-export it", path=shown
    )


def reader_boundary(fn: F) -> F:
    """Decorate a reader whose first argument is the user's path (see the module docstring)."""

    @functools.wraps(fn)
    def guarded(path: Any, *args: Any, **kwargs: Any) -> Any:
        try:
            return fn(path, *args, **kwargs)
        except (GestureDataError, Warning):
            raise
        except Exception as err:  # the boundary: anything else becomes an IngestError
            raise _translate(path, err) from err

    return cast(F, guarded)
