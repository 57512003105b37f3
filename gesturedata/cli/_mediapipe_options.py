"""``--image-coords`` and ``--image-size``: the MediaPipe reader's options, shared by the commands
that read recordings."""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import Any, TypedDict, TypeVar

import click

__all__ = ["MediapipeReadOptions", "mediapipe_options", "mediapipe_read_options"]

F = TypeVar("F", bound=Callable[..., Any])


class MediapipeReadOptions(TypedDict, total=False):
    """The MediaPipe options given (only those given), as keyword arguments of
    :class:`~gesturedata.ingest.ReadOptions`: the image landmarks wanted, the video's
    (width, height) in pixels."""

    image_coords: bool
    image_size: tuple[int, int]


def _image_size(ctx: click.Context, param: click.Parameter, value: str | None) -> Any:
    if value is None:
        return None
    m = re.fullmatch(r"\s*(\d{1,6})\s*[xX]\s*(\d{1,6})\s*", value)
    if m is None or int(m[1]) == 0 or int(m[2]) == 0:
        raise click.BadParameter(
            f"{value!r} is not WIDTHxHEIGHT in pixels (e.g. 1920x1080)", ctx=ctx, param=param
        )
    return (int(m[1]), int(m[2]))


def mediapipe_options(fn: F) -> F:
    """Add ``--image-coords`` and ``--image-size`` (parameters ``image_coords``, ``image_size``)."""
    fn = click.option(
        "--image-size",
        default=None,
        callback=_image_size,
        metavar="WxH",
        help="MediaPipe: the video's size in pixels, for image landmarks (default: the aspect "
        "is estimated from the body's constant bone lengths).",
    )(fn)
    fn = click.option(
        "--image-coords",
        is_flag=True,
        help="MediaPipe: read the image landmarks (lifted to 3-D) even where *_world.csv files "
        "exist, e.g. when the world hands repeat the image values.",
    )(fn)
    return fn


def mediapipe_read_options(
    image_coords: bool, image_size: tuple[int, int] | None
) -> MediapipeReadOptions:
    """The options given, as keyword arguments of :func:`gesturedata.ingest.read`."""
    out: MediapipeReadOptions = {}
    if image_coords:
        out["image_coords"] = True
    if image_size is not None:
        out["image_size"] = (image_size[0], image_size[1])
    return out
