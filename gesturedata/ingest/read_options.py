"""``ReadOptions``: the reader options of :func:`gesturedata.ingest.read` beyond the topic, the
frame rate and salvage (extra streams, BVH and MediaPipe options), as one frozen value that
the pipeline and ``convert`` pass on unchanged (and that pickles to a worker)."""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

__all__ = ["ReadOptions"]


@dataclass(frozen=True)
class ReadOptions:
    """Further options of :func:`gesturedata.ingest.read`; each is ignored by the formats it
    does not concern.

    Attributes
    ----------
    depth_topic, camera_info_topic, joint_states_topic
        Streams to read besides keypoints (MCAP and bags); None picks them when present.
    units
        BVH: the length unit of the file (``"m"``, ``"dm"``, ``"cm"``, ``"mm"``, ``"inch"``,
        ``"cmu"`` = 1/0.45 inch); None guesses it from the skeleton's stature.
    up
        BVH: the up axis of the file (``"x"``, ``"y"``, ``"z"``, ``"-x"``, ...); None detects it
        from the rest pose.
    mapping
        BVH: a rig mapping file (TOML ``[joints]`` table); None uses ``bvh-mapping.toml`` beside
        the file when present, else the rig found by joint names.
    keep_tpose
        BVH: keep a converter's T-pose first frame (dropped by default, counted as
        ``counts["tpose_frames_dropped"]``).
    image_coords
        MediaPipe: read the image landmarks (lifted to metric 3-D, m) even where world landmark
        files exist.
    image_size
        MediaPipe: the video's (width, height), pixels, for image landmarks; None estimates the
        aspect from the recording.

    See ``docs/ingest.md``, "BVH" and "MediaPipe image landmarks".
    """

    depth_topic: str | None = None
    camera_info_topic: str | None = None
    joint_states_topic: str | None = None
    units: str | None = None
    up: str | None = None
    mapping: str | Path | None = None
    keep_tpose: bool = False
    image_coords: bool = False
    image_size: tuple[int, int] | None = None

    def as_kwargs(self) -> dict[str, Any]:
        """The options as keyword arguments of the readers, by name (every field, in order)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}
