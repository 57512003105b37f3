"""Build the demo's ROS messages as rosbags message objects, for ROS 1 or ROS 2 typestores.

Message layouts come from :func:`gesturedata.ingest.msgdefs.typestore` (standard types plus
``openpose_ros_msgs``); serialisation is done by rosbags (``serialize_cdr`` / ``serialize_ros1``),
the same code real tools' files are checked against.
"""

from __future__ import annotations

import struct
from functools import cache
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from gesturedata.demo import camera
from gesturedata.layouts import BODY_25

F64 = npt.NDArray[np.float64]

__all__ = [
    "COMPRESSED_DEPTH_FORMAT",
    "camera_info_msg",
    "compressed_depth_msg",
    "depth_image_msg",
    "header",
    "human_list_msg",
    "joint_state_msg",
]

COMPRESSED_DEPTH_FORMAT = "16UC1; compressedDepth png"
"""``format`` of the compressed depth messages (compressed_depth_image_transport, PNG mode)."""
_N_BODY = len(BODY_25)
_N_FACE = 70


def header(store: Any, ros: int, stamp_ns: int, frame_id: str, seq: int = 0) -> Any:
    """A ``std_msgs/Header`` (ROS 1 headers carry ``seq``)."""
    t = store.types
    stamp = t["builtin_interfaces/msg/Time"](sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9)
    if ros == 1:
        return t["std_msgs/msg/Header"](seq=seq, stamp=stamp, frame_id=frame_id)
    return t["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id)


@cache
def _face_zeros(store: Any) -> list[Any]:
    """70 undetected face points (the face is not tracked); shared, since messages are only read."""
    point = store.types["openpose_ros_msgs/msg/PointWithProb"]
    return [point(x=0.0, y=0.0, prob=0.0) for _ in range(_N_FACE)]


def _human(store: Any, pixels: F64, prob: F64) -> Any:
    """One ``OpenPoseHuman`` from (67, 2) pixels and (67,) probabilities in BODY_25+HANDS order."""
    t = store.types
    point = t["openpose_ros_msgs/msg/PointWithProb"]
    box = t["openpose_ros_msgs/msg/BoundingBox"]
    rows = np.concatenate([pixels, prob[:, None]], axis=1).tolist()
    pts = [point(x=x, y=y, prob=p) for x, y, p in rows]
    body = pts[:_N_BODY]
    left, right = pts[_N_BODY : _N_BODY + 21], pts[_N_BODY + 21 :]
    seen = prob[:_N_BODY] > 0
    if seen.any():
        lo, hi = pixels[:_N_BODY][seen].min(axis=0), pixels[:_N_BODY][seen].max(axis=0)
        body_box = box(
            x=float(lo[0]), y=float(lo[1]), width=float(hi[0] - lo[0]), height=float(hi[1] - lo[1])
        )
    else:
        body_box = box(x=0.0, y=0.0, width=0.0, height=0.0)
    return t["openpose_ros_msgs/msg/OpenPoseHuman"](
        num_body_key_points_with_non_zero_prob=int(seen.sum()),
        num_face_key_points_with_non_zero_prob=0,
        num_right_hand_key_points_with_non_zero_prob=int((prob[_N_BODY + 21 :] > 0).sum()),
        num_left_hand_key_points_with_non_zero_prob=int((prob[_N_BODY : _N_BODY + 21] > 0).sum()),
        body_bounding_box=body_box,
        face_bounding_box=box(x=0.0, y=0.0, width=0.0, height=0.0),
        body_key_points_with_prob=body,
        face_key_points_with_prob=_face_zeros(store),
        # the message lists the right hand before the left
        right_hand_key_points_with_prob=right,
        left_hand_key_points_with_prob=left,
    )


def human_list_msg(
    store: Any,
    ros: int,
    stamp_ns: int,
    people: list[tuple[F64, F64]],
    *,
    seq: int = 0,
) -> Any:
    """An ``openpose_ros_msgs/OpenPoseHumanList`` of ``people``: (pixels (67, 2), prob (67,))."""
    hdr = header(store, ros, stamp_ns, camera.CAMERA_FRAME, seq)
    humans = [_human(store, px, pr) for px, pr in people]
    return store.types["openpose_ros_msgs/msg/OpenPoseHumanList"](
        header=hdr, image_header=hdr, num_humans=len(humans), human_list=humans
    )


def camera_info_msg(store: Any, ros: int, stamp_ns: int, *, seq: int = 0) -> Any:
    """``sensor_msgs/CameraInfo`` of the demo camera (plumb_bob, zero distortion)."""
    t = store.types
    k = camera.camera_matrix()
    p = np.concatenate([k, np.zeros((3, 1))], axis=1)
    arrays = {"d": np.zeros(5), "k": k.ravel(), "r": np.eye(3).ravel(), "p": p.ravel()}
    if ros == 1:
        arrays = {key.upper(): value for key, value in arrays.items()}
    roi = t["sensor_msgs/msg/RegionOfInterest"](
        x_offset=0, y_offset=0, height=0, width=0, do_rectify=False
    )
    return t["sensor_msgs/msg/CameraInfo"](
        header=header(store, ros, stamp_ns, camera.CAMERA_FRAME, seq),
        height=camera.HEIGHT,
        width=camera.WIDTH,
        distortion_model="plumb_bob",
        binning_x=0,
        binning_y=0,
        roi=roi,
        **arrays,
    )


def compressed_depth_msg(
    store: Any, ros: int, stamp_ns: int, depth_mm: npt.NDArray[np.uint16], *, seq: int = 0
) -> Any:
    """``sensor_msgs/CompressedImage`` in the ``compressedDepth`` PNG layout.

    ``data`` is a 12-byte configuration header (int32 format 0 = PNG, two float32 depth
    quantisation parameters, unused for 16UC1) followed by the 16-bit PNG.
    """
    ok, png = cv2.imencode(".png", depth_mm, [cv2.IMWRITE_PNG_COMPRESSION, 1])
    if not ok:  # pragma: no cover - OpenCV failing to encode a valid uint16 array
        raise RuntimeError("OpenCV could not encode a depth frame as PNG")
    data = struct.pack("<iff", 0, 0.0, 0.0) + png.tobytes()
    return store.types["sensor_msgs/msg/CompressedImage"](
        header=header(store, ros, stamp_ns, camera.CAMERA_FRAME, seq),
        format=COMPRESSED_DEPTH_FORMAT,
        data=np.frombuffer(data, dtype=np.uint8),
    )


def depth_image_msg(
    store: Any, ros: int, stamp_ns: int, depth_mm: npt.NDArray[np.uint16], *, seq: int = 0
) -> Any:
    """``sensor_msgs/Image`` 16UC1 (little-endian millimetres), as RealSense drivers publish it."""
    h, w = depth_mm.shape
    return store.types["sensor_msgs/msg/Image"](
        header=header(store, ros, stamp_ns, camera.CAMERA_FRAME, seq),
        height=h,
        width=w,
        encoding="16UC1",
        is_bigendian=0,
        step=2 * w,
        data=np.ascontiguousarray(depth_mm, dtype="<u2").view(np.uint8).ravel(),
    )


def joint_state_msg(
    store: Any,
    ros: int,
    stamp_ns: int,
    names: tuple[str, ...],
    position: F64,
    velocity: F64,
    *,
    seq: int = 0,
) -> Any:
    """``sensor_msgs/JointState`` (positions in radians, hands 0..1; velocities per second; no
    effort), with an empty ``frame_id`` as NAOqi bridges publish it."""
    return store.types["sensor_msgs/msg/JointState"](
        header=header(store, ros, stamp_ns, "", seq),
        name=list(names),
        position=np.asarray(position, dtype=np.float64),
        velocity=np.asarray(velocity, dtype=np.float64),
        effort=np.zeros(0, dtype=np.float64),
    )
