"""The reader options of the commands that read recordings (BVH: :mod:`._bvh_options`;
MediaPipe: :mod:`._mediapipe_options`) as one :class:`~gesturedata.ingest.ReadOptions`."""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from typing import Any

from gesturedata.cli._bvh_options import bvh_options, bvh_read_options
from gesturedata.cli._mediapipe_options import mediapipe_options, mediapipe_read_options

__all__ = ["reader_options"]


def reader_options(f: Callable[..., None]) -> Callable[..., None]:
    """Add the BVH and the MediaPipe options; ``f`` takes what they give as one ``read_options``
    (:class:`~gesturedata.ingest.ReadOptions`) parameter."""

    @functools.wraps(f)
    def wrapper(
        *,
        units: str | None,
        up: str | None,
        mapping: Path | None,
        keep_tpose: bool,
        image_coords: bool,
        image_size: tuple[int, int] | None,
        **kw: Any,
    ) -> None:
        from gesturedata.ingest import ReadOptions

        read_options = ReadOptions(
            **bvh_read_options(units, up, mapping, keep_tpose),
            **mediapipe_read_options(image_coords, image_size),
        )
        f(read_options=read_options, **kw)

    return bvh_options(mediapipe_options(wrapper))
