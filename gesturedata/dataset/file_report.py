"""``FileReport``: one file's result as :func:`~gesturedata.dataset.conversion.convert` hands it
to ``RunOptions.on_file``, and :func:`warning_kind`, the kind a summary counts a warning under."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

__all__ = ["FileReport", "warning_kind"]


@dataclass(frozen=True)
class FileReport:
    """One file's result, handed to ``on_file`` as soon as it is known (in input order).

    Attributes
    ----------
    path
        The file as given.
    ok
        True when it converted.
    reason
        Why it failed ("" when it converted).
    warnings
        ``(kind, message)`` of each warning its conversion emitted.
    """

    path: str
    ok: bool
    reason: str
    warnings: tuple[tuple[str, str], ...]

    def warning_counts(self) -> dict[str, int]:
        """Warnings by kind (:func:`warning_kind`), most frequent first."""
        return dict(Counter(warning_kind(k, m) for k, m in self.warnings).most_common())


def warning_kind(category: str, message: str) -> str:
    """A warning's kind for summaries: the stage a message names first (``"retarget: ..."`` ->
    ``retarget``), else the warning class's name."""
    head, sep, _ = message.partition(": ")
    if sep and head.isidentifier() and head.islower():
        return head
    return category
