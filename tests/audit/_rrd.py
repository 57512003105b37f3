"""Reading back what an audit wrote: rows per entity of a rerun ``.rrd`` file."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import rerun as rr

__all__ = ["rows_by_entity"]


def rows_by_entity(path: Path) -> dict[str, int]:
    """Rows of the non-static chunks of the ``.rrd`` file at ``path``, by entity path."""
    rows: dict[str, int] = defaultdict(int)
    for chunk in rr.chunk.RrdReader(path).stream():
        if not chunk.is_static:
            rows[chunk.entity_path] += chunk.num_rows
    return rows
