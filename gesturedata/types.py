"""Core data types passed between the stages (frozen dataclasses holding numpy arrays).

Conventions: times are seconds from the recording start (``times``, float64) with the absolute
start in nanoseconds since the Unix epoch (``start_ns``); missing points are NaN; arrays are never
mutated after construction (use :func:`dataclasses.replace` to derive a new value).

Types
-----
Provenance
    Where data came from (file, sha256, topic) and the processing steps applied, with parameters.
PeopleSequence
    Raw multi-person keypoints as a reader found them, (T, P, K, D).
KeypointSequence
    One person's keypoints, (T, K, D), after speaker selection.
DepthStream, CameraInfo
    Depth images and pinhole intrinsics kept for lifting 2D keypoints to 3D.
JointTrajectory
    Robot joint angles over time, (T, J), in the robot's own joint names.
Recording
    Everything one reader call returns.
UnitSet
    Units of movement (N, L, J) with an index table saying where each came from.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

__all__ = [
    "DEFAULT_RATE_HZ",
    "MAX_RATE_HZ",
    "CameraInfo",
    "DepthStream",
    "JointTrajectory",
    "KeypointSequence",
    "PeopleSequence",
    "Provenance",
    "Recording",
    "Space",
    "TimeSource",
    "UnitSet",
    "rate_hz_problem",
]

# The package's array aliases, defined here once: ``from gesturedata.types import F64``.
F32 = npt.NDArray[np.float32]
F64 = npt.NDArray[np.float64]
I32 = npt.NDArray[np.int32]
I64 = npt.NDArray[np.int64]
U8 = npt.NDArray[np.uint8]
U16 = npt.NDArray[np.uint16]
BoolArr = npt.NDArray[np.bool_]

DEFAULT_RATE_HZ: float = 15.0
"""The one default output frame rate of the toolkit, Hz: robot poses per second of a retargeted
trajectory and of a dataset's units (4 poses at 15 Hz are a 0.27 s unit, as in Zabala et al.
(2022)). Every function and CLI option with a default rate takes this constant."""

MAX_RATE_HZ: float = 1000.0
"""The highest rate (frames per second, Hz) any rate option or parameter accepts: 1 kHz is above
every capture device and robot controller the toolkit reads or drives; a larger value is a typo
(``--fps 5000`` turned 3,595 frames into 11)."""


def rate_hz_problem(value: Any) -> str | None:
    """Why ``value`` is no rate (a finite number of Hz with ``0 < x <= MAX_RATE_HZ``), else None.

    The one rule of every rate option (``--rate``, ``--fps``) and parameter (``rate_hz``,
    ``fps``, report.toml's ``data.rate_hz`` and ``data.fps``). The reason reads after the value:
    ``f"--fps {value} {why}"`` gives "--fps 5000 is outside 0 < x <= 1000 Hz (frames per
    second)".
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        return "is not a number of Hz"
    x = float(value)
    if not np.isfinite(x):
        return f"is not a finite number of Hz (0 < x <= {MAX_RATE_HZ:g})"
    if not 0.0 < x <= MAX_RATE_HZ:
        return f"is outside 0 < x <= {MAX_RATE_HZ:g} Hz (frames per second)"
    return None


Space = Literal["pixel", "normalized", "metric"]
"""Coordinate space of keypoints: image pixels, image coordinates in [0, 1], or metres."""

TimeSource = Literal["header", "log", "file", "column"]
"""Where timestamps came from: message header stamps, bag log times, file order at a user-given
frame rate (OpenPose JSON), or a time column (MediaPipe CSV)."""


@dataclass(frozen=True)
class Provenance:
    """Where a value came from and what was done to it.

    Attributes
    ----------
    file
        Path of the source file or folder, as given.
    sha256
        Hex digest of the source (for a folder: of its files' digests in name order).
    topic
        Topic or channel read, if the source has topics.
    time_source
        Where timestamps came from (see :data:`TimeSource`).
    steps
        Processing steps applied so far, each ``{"step": name, **parameters}``, in order.
    """

    file: str = ""
    sha256: str = ""
    topic: str | None = None
    time_source: str | None = None
    steps: tuple[dict[str, Any], ...] = ()

    def with_step(self, step: str, **params: Any) -> Provenance:
        """Return a copy with one more processing step recorded."""
        return Provenance(
            self.file,
            self.sha256,
            self.topic,
            self.time_source,
            (*self.steps, {"step": step, **params}),
        )


@dataclass(frozen=True, eq=False)
class _KeypointStream:
    """The fields every keypoint sequence starts with (:class:`PeopleSequence`,
    :class:`KeypointSequence`): points over time in one layout, space and frame.

    Attributes
    ----------
    times
        (T,) float64, seconds from ``start_ns``, strictly increasing.
    start_ns
        Absolute time of ``times == 0``, ns since the Unix epoch (0 when unknown).
    points
        (T, ..., K, D) float32, D = 2 or 3, NaN where a point is missing (the subclass says what
        stands between T and K).
    confidence
        (T, ..., K) float32 in [0, 1]; 0 where missing.
    layout
        Layout name from :mod:`gesturedata.layouts`, e.g. ``"BODY_25+HANDS"``.
    space
        Coordinate space (see :data:`Space`).
    frame_id
        Coordinate frame of the points (the camera optical frame for pixels, ``"body"`` once in
        the body frame).
    """

    times: F64
    start_ns: int
    points: F32
    confidence: F32
    layout: str
    space: Space
    frame_id: str = ""

    @property
    def n_frames(self) -> int:
        """Number of frames T."""
        return int(self.times.shape[0])


@dataclass(frozen=True, eq=False)
class PeopleSequence(_KeypointStream):
    """Keypoints of every detected person per frame, as a reader found them.

    Person slots are in message order and carry no identity across frames (OpenPose re-orders
    people); :func:`gesturedata.normalize.pick_speaker` tracks them into one person.

    Attributes
    ----------
    times, start_ns, layout, space, frame_id
        As for every keypoint sequence (``times`` (T,) seconds from ``start_ns``).
    points
        (T, P, K, D) float32, D = 2 or 3, NaN where a point is missing or a slot is empty.
    confidence
        (T, P, K) float32 in [0, 1]; 0 where missing.
    provenance
        Source and steps.
    image_size
        (width, height) in pixels when known, else None.
    """

    provenance: Provenance = field(default_factory=Provenance)
    image_size: tuple[int, int] | None = None

    @property
    def n_slots(self) -> int:
        """Number of person slots P (the most people seen in one frame)."""
        return int(self.points.shape[1])


@dataclass(frozen=True, eq=False)
class KeypointSequence(_KeypointStream):
    """One person's keypoints over time.

    Attributes
    ----------
    times, start_ns, layout, space, frame_id
        As for every keypoint sequence (``times`` (T,) seconds from ``start_ns``).
    points
        (T, K, D) float32, D = 2 or 3, NaN where missing.
    confidence
        (T, K) float32 in [0, 1].
    person
        Person index or id chosen by speaker selection, None when there was only one.
    segments
        (T,) int32 segment id per frame; consecutive frames with different ids are separated by a
        gap that no unit of movement may span. All zeros when there is no gap.
    provenance
        Source and steps.
    image_size
        (width, height) in pixels when known, else None.
    """

    person: int | None = None
    segments: I32 | None = None
    provenance: Provenance = field(default_factory=Provenance)
    image_size: tuple[int, int] | None = None

    def segment_ids(self) -> I32:
        """(T,) int32 segment ids (zeros when none were set)."""
        if self.segments is None:
            return np.zeros(self.n_frames, dtype=np.int32)
        return self.segments


@dataclass(frozen=True, eq=False)
class DepthStream:
    """Depth images aligned with a colour stream.

    Attributes
    ----------
    times
        (T,) float64 seconds from ``start_ns``.
    start_ns
        Absolute time of ``times == 0``, ns since the Unix epoch.
    images
        (T, H, W) depth images; uint16 millimetres (16UC1, compressedDepth) or float32 metres
        (32FC1). 0 (or NaN for float) means no measurement.
    scale_m
        Metres per unit of ``images`` (0.001 for uint16 millimetres, 1.0 for float metres).
    frame_id
        Optical frame of the depth camera.
    provenance
        Source.
    """

    times: F64
    start_ns: int
    images: npt.NDArray[np.uint16] | F32
    scale_m: float
    frame_id: str = ""
    provenance: Provenance = field(default_factory=Provenance)


@dataclass(frozen=True, eq=False)
class CameraInfo:
    """Pinhole intrinsics of a camera (ROS ``sensor_msgs/CameraInfo``).

    Attributes
    ----------
    width, height
        Image size in pixels.
    K
        (3, 3) float64 camera matrix.
    D
        (n,) float64 distortion coefficients (may be empty).
    distortion_model
        ``"plumb_bob"``, ``"rational_polynomial"``, ``"equidistant"`` or ``""``.
    frame_id
        Optical frame (z forward, x right, y down).
    """

    width: int
    height: int
    K: F64
    D: F64
    distortion_model: str = ""
    frame_id: str = ""


@dataclass(frozen=True, eq=False)
class JointTrajectory:
    """Robot joint positions over time.

    Attributes
    ----------
    times
        (T,) float64 seconds from ``start_ns``, strictly increasing.
    q
        (T, J) float64 joint values: radians, hands 0 (closed) … 1 (open).
    joints
        J joint names in the robot's own (NAOqi) naming.
    robot
        Robot name, e.g. ``"pepper"``.
    start_ns
        Absolute time of ``times == 0``, ns since the Unix epoch (0 when unknown).
    segments
        (T,) int32 segment id per frame, or None (one segment).
    clipped
        (T, J) bool, True where retargeting clipped a value to a limit, or None.
    provenance
        Source and steps.
    sample_rate_hz
        The rate of the uniform grid the frames lie on, Hz, when the trajectory was sampled on
        one (:func:`gesturedata.util.trajectory.resample_trajectory`, generators); None otherwise.
        Carried with the data so that later stages (datasets, metrics) use the rate it was made
        at instead of re-estimating it; :meth:`rate_hz` estimates it from the timestamps.
    """

    times: F64
    q: F64
    joints: tuple[str, ...]
    robot: str
    start_ns: int = 0
    segments: I32 | None = None
    clipped: BoolArr | None = None
    provenance: Provenance = field(default_factory=Provenance)
    sample_rate_hz: float | None = None

    @property
    def n_frames(self) -> int:
        """Number of frames T."""
        return int(self.times.shape[0])

    def segment_ids(self) -> I32:
        """(T,) int32 segment ids (zeros when none were set)."""
        if self.segments is None:
            return np.zeros(self.n_frames, dtype=np.int32)
        return self.segments

    def rate_hz(self) -> float:
        """Median frame rate from the timestamps within segments, in Hz (the steps across a gap
        between segments do not count; NaN when no two consecutive frames share a segment)."""
        if self.n_frames < 2:
            return float("nan")
        seg = self.segment_ids()
        steps = np.diff(self.times)[seg[1:] == seg[:-1]]
        if steps.size == 0:
            return float("nan")
        return float(1.0 / np.median(steps))

    def column(self, joint: str) -> F64:
        """(T,) values of one joint, by name."""
        return self.q[:, self.joints.index(joint)]


@dataclass(frozen=True, eq=False)
class Recording:
    """What :func:`gesturedata.ingest.read` returns for one file or folder.

    Attributes
    ----------
    path
        The path read.
    format
        Container or file format: ``"mcap"``, ``"ros1bag"``, ``"rosbag2"``, ``"openpose_json"``,
        ``"mediapipe_csv"``.
    people
        Keypoints read, or None when the file holds none (e.g. a robot ``/joint_states`` file).
    depth
        Depth images, when present.
    camera_info
        Camera intrinsics, when present.
    joints
        Robot joint states, when present.
    counts
        Counters of what was fixed or skipped while reading (e.g. ``"duplicate_stamps"``,
        ``"nonfinite_points"``, ``"salvaged_lost"``).
    """

    path: str
    format: str
    people: PeopleSequence | None = None
    depth: DepthStream | None = None
    camera_info: CameraInfo | None = None
    joints: JointTrajectory | None = None
    counts: dict[str, int] = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class UnitSet:
    """Units of movement: short windows of consecutive robot poses.

    Attributes
    ----------
    units
        (N, L, J) float32 joint values, L poses of J joints each.
    joints
        J joint names.
    robot
        Robot name.
    rate_hz
        Frame rate of the poses inside a unit, Hz.
    index
        polars DataFrame with one row per unit: ``unit_id`` (int), ``recording`` (str),
        ``speaker`` (str), ``segment`` (int), ``start_s`` (float, seconds).
    """

    units: F32
    joints: tuple[str, ...]
    robot: str
    rate_hz: float
    index: Any  # polars.DataFrame; typed loosely to keep polars out of this module's import

    @property
    def n_units(self) -> int:
        """Number of units N."""
        return int(self.units.shape[0])

    @property
    def unit_length(self) -> int:
        """Poses per unit L."""
        return int(self.units.shape[1])

    def flat(self) -> F32:
        """(N, L*J) float32 units flattened pose-major (all joints of pose 0, then pose 1, ...)."""
        n, length, j = self.units.shape
        return self.units.reshape(n, length * j)  # not -1: a recording may give 0 units
