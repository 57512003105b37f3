"""The timed message streams of a demo speaker recording, merged in log-time order.

Header stamps are the capture times (frame ``i`` at ``start + i / rate``); log times add the
latency a real pipeline has (OpenPose ~45 ms, the depth driver ~12 ms), so readers must prefer the
header stamps. Dropped frames produce no message; duplicated frames are logged twice with the same
stamp; a swapped frame is logged just after the next one, so its stamp goes backwards in log order.
"""

from __future__ import annotations

import heapq
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from gesturedata.demo import _rosmsgs as msgs
from gesturedata.demo.faults import Observations

F64 = npt.NDArray[np.float64]
U16 = npt.NDArray[np.uint16]

__all__ = [
    "CAMERA_INFO_TOPIC",
    "COMPRESSED_DEPTH_TOPIC",
    "DEPTH_TOPIC",
    "JOINT_STATES_TOPIC",
    "KEYPOINT_TOPIC",
    "START_NS",
    "Message",
    "speaker_messages",
    "stamps_ns",
]

START_NS = 1_710_410_400_000_000_000
"""Capture start of every demo file: 2024-03-14T10:00:00Z, in ns since the Unix epoch."""
KEYPOINT_TOPIC = "/openpose/human_list"
DEPTH_TOPIC = "/camera/aligned_depth_to_color/image_raw"
COMPRESSED_DEPTH_TOPIC = "/camera/aligned_depth_to_color/image_raw/compressedDepth"
CAMERA_INFO_TOPIC = "/camera/color/camera_info"
JOINT_STATES_TOPIC = "/joint_states"

_MS = 1_000_000


@dataclass(frozen=True)
class Message:
    """One message to write: log time (ns), topic, ROS type name, rosbags message object."""

    log_ns: int
    topic: str
    msgtype: str
    msg: Any


def stamps_ns(times_s: F64, start_ns: int = START_NS) -> npt.NDArray[np.int64]:
    """Header stamps (ns since the epoch) of frames at ``times_s`` seconds from the start."""
    return start_ns + np.round(np.asarray(times_s) * 1e9).astype(np.int64)


def _keypoints(
    store: Any, ros: int, obs: Observations, rng: np.random.Generator
) -> Iterator[Message]:
    stamp = stamps_ns(obs.times_s)
    log = stamp + np.round(rng.normal(45.0, 3.0, size=stamp.shape) * _MS).astype(np.int64)
    for i in np.flatnonzero(obs.swapped):
        log[i] = log[i + 1] + _MS  # arrives late: after the next frame
    order = np.argsort(log, kind="stable")
    seq = 0
    typename = "openpose_ros_msgs/msg/OpenPoseHumanList"
    for i in order:
        if obs.dropped[i]:
            continue
        people: list[tuple[F64, F64]] = []
        if obs.detected[i]:
            people.append((obs.pixels[i], obs.prob[i]))
        if obs.passerby_present[i]:
            other = (obs.passerby_pixels[i], obs.passerby_prob[i])
            people.insert(0 if obs.passerby_first[i] else len(people), other)
        copies = 2 if obs.duplicated[i] else 1
        for c in range(copies):
            msg = msgs.human_list_msg(store, ros, int(stamp[i]), people, seq=seq)
            seq += 1
            yield Message(int(log[i]) + 2 * _MS * c, KEYPOINT_TOPIC, typename, msg)


def _depth(
    store: Any,
    ros: int,
    frames: Iterable[U16],
    times_s: F64,
    dropped: npt.NDArray[np.bool_],
    rng: np.random.Generator,
    compressed: bool,
) -> Iterator[Message]:
    stamp = stamps_ns(times_s)
    log = stamp + np.round(rng.uniform(10.0, 14.0, size=stamp.shape) * _MS).astype(np.int64)
    seq = 0
    for i, image in enumerate(frames):
        if dropped[i]:
            continue
        if compressed:
            msg = msgs.compressed_depth_msg(store, ros, int(stamp[i]), image, seq=seq)
            yield Message(
                int(log[i]), COMPRESSED_DEPTH_TOPIC, "sensor_msgs/msg/CompressedImage", msg
            )
        else:
            msg = msgs.depth_image_msg(store, ros, int(stamp[i]), image, seq=seq)
            yield Message(int(log[i]), DEPTH_TOPIC, "sensor_msgs/msg/Image", msg)
        seq += 1


def _camera_info(store: Any, ros: int, duration_s: float, rate_hz: float) -> Iterator[Message]:
    times = np.arange(0.0, duration_s, 1.0 / rate_hz)
    for seq, stamp in enumerate(stamps_ns(times)):
        msg = msgs.camera_info_msg(store, ros, int(stamp), seq=seq)
        yield Message(int(stamp) + 5 * _MS, CAMERA_INFO_TOPIC, "sensor_msgs/msg/CameraInfo", msg)


def speaker_messages(
    store: Any,
    ros: int,
    obs: Observations,
    depth_frames: Iterable[U16],
    depth_times_s: F64,
    depth_dropped: npt.NDArray[np.bool_],
    rng: np.random.Generator,
    *,
    compressed_depth: bool,
    duration_s: float,
    camera_info_hz: float = 1.0,
) -> Iterator[Message]:
    """All messages of one speaker recording, in log-time order.

    Parameters
    ----------
    store, ros
        The rosbags typestore and its ROS version (1 or 2).
    obs
        The keypoint detections, one per keypoint frame.
    depth_frames
        (H, W) uint16 millimetre images, one per ``depth_times_s`` (consumed lazily).
    depth_times_s
        (M,) depth frame times, seconds from the start.
    depth_dropped
        (M,) depth frames with no message.
    rng
        Random generator for the latencies.
    compressed_depth
        ``compressedDepth`` PNG messages (True) or raw ``sensor_msgs/Image`` (False).
    duration_s
        Length of the recording, seconds (camera info covers it).
    camera_info_hz
        Camera info rate, Hz.
    """
    streams = [
        _keypoints(store, ros, obs, rng),
        _depth(store, ros, depth_frames, depth_times_s, depth_dropped, rng, compressed_depth),
        _camera_info(store, ros, duration_s, camera_info_hz),
    ]
    return heapq.merge(*streams, key=lambda m: m.log_ns)
