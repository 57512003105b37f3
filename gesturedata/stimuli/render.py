"""Render what a system's robot does to video: MP4 through OpenCV's VideoWriter.

One panel per system: the shaded robot of :mod:`gesturedata.stimuli.scene` from its fixed
camera, on the same light grey background with the same lights. A pair clip puts two panels
side by side, labelled "Robot A" (left) and "Robot B" (right). An optional caption runs along
the bottom.

Files: ``NAME.mp4`` (MPEG-4 part 2, fourcc ``mp4v``: the codec OpenCV's wheels can write) and,
unless ``web=False``, ``NAME.webm`` (VP8) for the study page, because browsers play WebM but not
``mp4v``. Each is written to a hidden temporary file and renamed into place when complete.

Cost (docs/stimuli.md has the measurements): on one core of the 2-core machine, casting the
moving parts of a 480 × 360 panel takes about 7 ms a frame, the MP4 encoder about 1.5 ms and the
VP8 encoder about 8 ms (640 × 480: about 10, 3 and 14 ms).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gesturedata.errors import ConfigError, OutputError
from gesturedata.robots import get_robot
from gesturedata.stimuli.raster import Rasterizer
from gesturedata.stimuli.scene import body_frames, camera_for, static_body
from gesturedata.stimuli.sources import SystemMotion
from gesturedata.types import F64, U8
from gesturedata.util.files import atomic_file

__all__ = ["RenderOptions", "frame_times", "render_clip"]


_BACKGROUND = (236, 236, 234)  # BGR
_TEXT = (40, 40, 40)


@dataclass(frozen=True)
class RenderOptions:
    """How clips look.

    Attributes
    ----------
    width_px, height_px
        Size of one panel (a pair clip is twice as wide), pixels; even numbers.
    fps
        Frames per second of the video.
    caption
        Text along the bottom of every clip, or empty.
    web
        Also write a ``.webm`` (VP8) copy for the study page.
    """

    width_px: int = 480
    height_px: int = 360
    fps: float = 30.0
    caption: str = ""
    web: bool = True

    def check(self) -> RenderOptions:
        """Validated options (``ConfigError`` naming the field otherwise)."""
        for name, v in (("width_px", self.width_px), ("height_px", self.height_px)):
            if not 64 <= v <= 4096 or v % 2:
                raise ConfigError(f"{name} must be an even number of pixels in 64 … 4096, got "
                                  f"{v}", field=name, value=v)  # fmt: skip
        if not (np.isfinite(self.fps) and 1.0 <= self.fps <= 120.0):
            raise ConfigError(
                f"fps must be in 1 … 120, got {self.fps}", field="fps", value=self.fps
            )
        return self


def frame_times(start_s: float, stop_s: float, fps: float) -> F64:
    """(N,) frame times of the half-open window ``[start_s, stop_s)`` at ``fps``, seconds."""
    n = round((stop_s - start_s) * fps)
    return start_s + np.arange(n) / fps


def _panel_renderer(robot: str, opts: RenderOptions) -> Rasterizer:
    # a light grey wall, a little darker towards the floor (the same for every system)
    shade = np.linspace(0.0, 16.0, opts.height_px)[:, None, None]
    bg = np.broadcast_to(np.array(_BACKGROUND, dtype=np.float64) - shade,
                         (opts.height_px, opts.width_px, 3)).astype(np.uint8)  # fmt: skip
    r = Rasterizer(camera_for(robot, opts.width_px, opts.height_px), bg)
    r.set_static(*static_body(get_robot(robot)))
    return r


def _label(img: U8, text: str, y: int, scale: float) -> None:
    import cv2

    (w, _), _ = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, 2)
    cv2.putText(img, text, ((img.shape[1] - w) // 2, y), cv2.FONT_HERSHEY_SIMPLEX, scale, _TEXT,
                2, cv2.LINE_AA)  # fmt: skip


@contextlib.contextmanager
def _quiet_stderr() -> Iterator[None]:
    """Silence file descriptor 2 (C libraries' notes) for the block; failures are checked."""
    import sys

    try:
        fd = sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):  # no real stderr (tests capturing it)
        yield
        return
    sys.stderr.flush()
    saved = os.dup(fd)
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), fd)
            yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)


class _Writers:
    """The clip's video writers (MP4, and WebM when asked), writing into temporary paths."""

    def __init__(self, paths: Sequence[tuple[Path, str]], fps: float, size: tuple[int, int]):
        import cv2

        self.writers = []
        for path, fourcc in paths:
            with _quiet_stderr():  # FFmpeg's note that it maps the VP80 tag itself
                w = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*fourcc), fps, size)
            if not w.isOpened():
                raise OutputError(
                    f"OpenCV cannot open a {fourcc} video writer for {path.name}; check that "
                    "opencv-python-headless is installed with its FFmpeg backend",
                    path=path,
                )
            self.writers.append(w)

    def write(self, frame: U8) -> None:
        for w in self.writers:
            w.write(frame)

    def close(self) -> None:
        for w in self.writers:
            w.release()


@contextlib.contextmanager
def _video_tmp(target: Path) -> Iterator[Path]:
    """A temporary path ending in ``target``'s suffix (OpenCV picks the container from it),
    renamed into place atomically when the block succeeds, removed otherwise."""
    with atomic_file(target) as tmp:
        tmp_video = tmp.with_name(tmp.name + target.suffix)
        try:
            yield tmp_video
            os.replace(tmp_video, tmp)
        finally:
            tmp_video.unlink(missing_ok=True)


def render_clip(
    motions: Sequence[SystemMotion],
    start_s: float,
    stop_s: float,
    out_stem: Path,
    options: RenderOptions = RenderOptions(),
    *,
    on_frame: Callable[[int], None] | None = None,
) -> list[Path]:
    """Render one clip of one system (single) or two (a pair, "Robot A" left).

    Parameters
    ----------
    motions
        One or two systems, all of the same robot.
    start_s, stop_s
        The half-open window ``[start_s, stop_s)``, seconds on the systems' timelines.
    out_stem
        Path without suffix; ``.mp4`` (and ``.webm``) are added.
    options
        Size, rate, caption, WebM copy.
    on_frame
        Called with the number of frames written so far (progress), or None.

    Returns
    -------
    list of Path
        The files written (``.mp4`` first).
    """
    opts = options.check()
    if not 1 <= len(motions) <= 2:
        raise ConfigError(
            f"a clip shows one or two systems, got {len(motions)}", value=len(motions)
        )
    robots = {m.robot for m in motions}
    if len(robots) != 1:
        raise ConfigError(
            f"systems {[m.name for m in motions]} are of different robots {sorted(robots)}; "
            "render each robot's systems in a study of their own (the framing is per robot)",
            field="robot",
            value=sorted(robots),
        )
    robot = robots.pop()
    times = frame_times(start_s, stop_s, opts.fps)
    if len(times) == 0:
        raise ConfigError(
            f"the window [{start_s:g}, {stop_s:g}) s holds no frame at {opts.fps:g} fps; make "
            "the clips longer than one frame period",
            field="clip_s",
            value=stop_s - start_s,
        )
    model = get_robot(robot)
    bodies = [body_frames(model, m.sample(times)) for m in motions]
    panel = _panel_renderer(robot, opts)
    pair = len(motions) == 2
    size = (opts.width_px * (2 if pair else 1) + (8 if pair else 0), opts.height_px)
    kinds = [(".mp4", "mp4v")] + ([(".webm", "VP80")] if opts.web else [])
    targets = [out_stem.with_suffix(ext) for ext, _ in kinds]
    scale = opts.height_px / 480.0
    with contextlib.ExitStack() as stack:
        tmp_paths = [stack.enter_context(_video_tmp(t)) for t in targets]
        writers = _Writers(
            [(p, fc) for p, (_, fc) in zip(tmp_paths, kinds, strict=True)], opts.fps, size
        )
        gap = np.full((opts.height_px, 8, 3), 255, dtype=np.uint8)
        try:
            for k in range(len(times)):
                panels = [panel.render(*b.frame(k)) for b in bodies]
                if pair:
                    _label(panels[0], "Robot A", int(36 * scale), 0.9 * scale)
                    _label(panels[1], "Robot B", int(36 * scale), 0.9 * scale)
                    frame = np.ascontiguousarray(np.hstack([panels[0], gap, panels[1]]))
                else:
                    frame = panels[0]
                if opts.caption:
                    _label(frame, opts.caption, opts.height_px - int(18 * scale), 0.7 * scale)
                writers.write(frame)
                if on_frame is not None:
                    on_frame(k + 1)
        finally:
            writers.close()
    return targets
