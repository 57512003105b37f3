"""Ingest: read recordings into core types.

Reads MCAP files (ROS 2 CDR and the project's JSON keypoint channel, zstd/lz4 chunks), ROS 1
bags and rosbag2 folders (sqlite3 or MCAP storage, split bags), OpenPose ``--write_json`` folders,
MediaPipe CSV trials and BVH motion capture (any common rig, or a TOML mapping); returns a
:class:`~gesturedata.types.Recording` holding keypoints
(:class:`~gesturedata.types.PeopleSequence`), depth images, camera intrinsics and robot joint
states. ``inspect`` lists what a recording holds. See ``docs/ingest.md`` for every format.

Public names: ``read``, ``ReadOptions`` (the reader options beyond topic, rate and salvage),
``read_mediapipe``, ``inspect``, ``InspectResult``, ``TopicInfo``, ``BvhInfoRecord`` (the
``InspectResult.bvh`` of a BVH file), ``SUPPORTED_FORMATS``, ``KEYPOINTS_SCHEMA``,
``KEYPOINTS_JSONSCHEMA``, ``keypoints_json``;
speech sidecars: ``read_speech``, ``find_speech``, ``SpeechTrack``. For the dataset stage above
(which files a folder holds, and what a source is): ``detect_format``, ``check_reachable``,
``source_sha256``, ``MEDIAPIPE_SUFFIXES``, ``mediapipe_trial_prefix``, ``SPEECH_SUFFIXES``.
Animation readers (Choregraphe, QiSDK): :mod:`gesturedata.ingest.animations`.
"""

from __future__ import annotations

from pathlib import Path

from gesturedata.ingest._bvh import BvhInfoRecord, expand_bvh_folders
from gesturedata.ingest._common import KEYPOINTS_SCHEMA
from gesturedata.ingest._formats import SUPPORTED_FORMATS
from gesturedata.ingest._formats import detect as detect_format
from gesturedata.ingest._inspect import InspectResult, TopicInfo
from gesturedata.ingest._inspect import inspect as _inspect
from gesturedata.ingest._jsonkp import KEYPOINTS_JSONSCHEMA, keypoints_json
from gesturedata.ingest._mediapipe import SUFFIXES as MEDIAPIPE_SUFFIXES
from gesturedata.ingest._mediapipe import trial_prefix as mediapipe_trial_prefix
from gesturedata.ingest._read import read as _read
from gesturedata.ingest._read import read_mediapipe as _read_mediapipe
from gesturedata.ingest._read import source_sha256
from gesturedata.ingest._reader_limits import check_reachable
from gesturedata.ingest._speech import (
    SPEECH_SUFFIXES,
    SpeechTrack,
    check_alignment,
    find_speech,
    read_speech,
)
from gesturedata.ingest.read_options import ReadOptions
from gesturedata.types import Recording

__all__ = [
    "KEYPOINTS_JSONSCHEMA",
    "KEYPOINTS_SCHEMA",
    "MEDIAPIPE_SUFFIXES",
    "SPEECH_SUFFIXES",
    "SUPPORTED_FORMATS",
    "BvhInfoRecord",
    "InspectResult",
    "ReadOptions",
    "SpeechTrack",
    "TopicInfo",
    "check_alignment",
    "check_reachable",
    "detect_format",
    "expand_bvh_folders",
    "find_speech",
    "inspect",
    "keypoints_json",
    "mediapipe_trial_prefix",
    "read",
    "read_mediapipe",
    "read_speech",
    "source_sha256",
]


def read(
    path: str | Path,
    options: ReadOptions | None = None,
    *,
    topic: str | None = None,
    fps: float | None = None,
    salvage: bool = False,
) -> Recording:
    """Read a recording into core types.

    Parameters
    ----------
    path
        An MCAP file, a ROS 1 ``.bag``, a rosbag2 folder, an OpenPose JSON folder, a MediaPipe
        CSV trial (any of its files, or their common prefix), or a BVH file.
    options
        Further reader options (:class:`~gesturedata.ingest.read_options.ReadOptions`): the depth,
        camera-info and joint-state streams to read (None picks them when present); BVH only
        (ignored elsewhere) the length unit (default guessed from the stature), the up axis
        (default from the rest pose), a rig mapping file (TOML; default ``bvh-mapping.toml``
        beside the file when present, else the rig found by name) and whether to keep a
        converter's T-pose first frame (dropped by default, counted as
        ``counts["tpose_frames_dropped"]``), see ``docs/ingest.md``, "BVH"; MediaPipe only
        whether to read the image landmarks (lifted to metric 3-D) even where world landmark
        files exist, and the video's (width, height) in pixels when known (else the aspect is
        estimated from the recording; a trial without world files is always read from its image
        landmarks, lifted), see ``docs/ingest.md``, "MediaPipe image landmarks". Default: all
        at their defaults.
    topic
        Keypoint topic; None picks the only one (an error lists them when there are several).
        ROS4HRI ``/humans/bodies/<id>/skeleton2d`` topics together form one stream.
    fps
        Frame rate in Hz of an OpenPose JSON folder (required there; ignored elsewhere).
    salvage
        For a truncated or corrupt MCAP: read the messages before (and around) the damage instead
        of raising; ``Recording.counts`` says how many were lost.
    Returns
    -------
    Recording
        ``people``: (T, P, K, D) keypoints (``BODY_25+HANDS`` pixels for OpenPose,
        ``COCO_18`` normalised for Skeleton2D, ``MEDIAPIPE_33+HANDS``, or the JSON channel's
        layout; ``BODY_25+HANDS`` metres for BVH, in a virtual camera frame facing the person),
        times from header stamps when set, else log times (``provenance.time_source``), or
        for BVH ``frame * Frame Time``.
        A file with joint states only gives ``people=None`` and ``joints``.

    Raises
    ------
    IngestError
        Unsupported or damaged input, no keypoint stream, unknown topic, wrong point count,
        empty messages, nobody detected; the message names the file and what to do.

    Warns
    -----
    DroppedFramesWarning
        Out-of-order or repeated stamps were sorted / dropped, or NaN/inf points masked.
    """
    opts = options if options is not None else ReadOptions()
    return _read(path, topic=topic, fps=fps, salvage=salvage, **opts.as_kwargs())


def read_mediapipe(
    path: str | Path,
    *,
    world: bool = True,
    image_coords: bool = False,
    image_size: tuple[int, int] | None = None,
) -> Recording:
    """Read a MediaPipe CSV trial. See :func:`read`.

    The world landmark files (metres) are read where they exist; otherwise, or with
    ``image_coords=True``, the image landmarks lifted to metric 3-D (monocular depth: the image
    aspect ``image_size`` = (width, height) pixels, or estimated; the scale from a shoulder-width
    prior; recorded as the ``monocular_lift`` provenance step). ``world=False`` reads the image
    landmarks as they are: normalised 2-D (with hands), not lifted.
    """
    return _read_mediapipe(
        Path(path), world=world, image_coords=image_coords, image_size=image_size
    )


def inspect(
    path: str | Path,
    *,
    units: str | None = None,
    up: str | None = None,
    mapping: str | Path | None = None,
) -> InspectResult:
    """Topics, types, counts, rates and readable roles of a recording.

    Works on any MCAP or bag, also one without keypoints. OpenPose folders, MediaPipe trials and
    BVH files appear as one ``keypoints`` stream; for BVH, ``InspectResult.bvh`` lists the
    joints, frames, rate, unit guess, up axis and the rig mapping that matched (``units``,
    ``up``, ``mapping`` as in :func:`read`).

    Raises
    ------
    IngestError
        The path is not a supported recording, or it is damaged.
    """
    if units is None and up is None and mapping is None:
        return _inspect(path)
    return _inspect(path, units=units, up=up, mapping=mapping)
