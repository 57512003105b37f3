"""Depth images, camera info and joint states from decoded messages."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
import numpy.typing as npt

from gesturedata.errors import IngestError

__all__ = ["camera_info_from_msg", "decode_depth", "infer_robot", "joint_rows"]

_PNG = b"\x89PNG\r\n\x1a\n"


def decode_depth(msg: Any, *, where: str) -> tuple[npt.NDArray[Any], float, str]:
    """(H, W) depth image, metres per unit and frame_id of a ``sensor_msgs`` Image or
    CompressedImage message.

    ``16UC1`` / ``mono16`` images are uint16 millimetres (scale 0.001), ``32FC1`` float32 metres.
    CompressedImage with a ``compressedDepth`` format (ROS ``compressed_depth_image_transport``)
    holds a 12-byte configuration header (int32 format, two float32 depth-quantisation
    parameters) and then a PNG, decoded with OpenCV unchanged (16-bit).
    """
    frame_id = str(msg.header.frame_id)
    if hasattr(msg, "encoding"):  # sensor_msgs/Image
        enc = str(msg.encoding)
        h, w, step = int(msg.height), int(msg.width), int(msg.step)
        data = np.asarray(
            bytearray(msg.data) if isinstance(msg.data, (bytes, list)) else msg.data, dtype=np.uint8
        )
        dtype: np.dtype[Any]
        if enc in ("16UC1", "mono16"):
            dtype, scale = np.dtype(">u2" if msg.is_bigendian else "<u2"), 0.001
        elif enc == "32FC1":
            dtype, scale = np.dtype(">f4" if msg.is_bigendian else "<f4"), 1.0
        else:
            raise IngestError(
                f"{where}: image encoding {enc!r} is not depth; gesturedata reads 16UC1 "
                "(millimetres) and 32FC1 (metres); pass depth_topic= / --depth-topic for another",
                field="encoding",
                value=enc,
            )
        if data.size < h * step or step < w * dtype.itemsize:
            raise IngestError(
                f"{where}: image data ({data.size} bytes) is shorter than {h} x {step}"
            )
        rows = data[: h * step].reshape(h, step)[:, : w * dtype.itemsize]
        img = np.ascontiguousarray(rows).view(dtype).reshape(h, w)
        return img.astype(np.uint16 if scale != 1.0 else np.float32), scale, frame_id
    fmt = str(msg.format)
    if "compresseddepth" not in fmt.lower().replace(" ", ""):
        raise IngestError(
            f"{where}: compressed image format {fmt!r} is not compressedDepth; depth must be "
            "16UC1 or 32FC1 (raw or compressedDepth png)",
            field="format",
            value=fmt,
        )
    raw = bytes(bytearray(msg.data)) if not isinstance(msg.data, bytes) else msg.data
    start = raw.find(_PNG)
    if start < 0:
        raise IngestError(f"{where}: compressedDepth data holds no PNG image", field="data")
    import cv2

    png: npt.NDArray[Any] | None = cv2.imdecode(
        np.frombuffer(raw[start:], np.uint8), cv2.IMREAD_UNCHANGED
    )
    if png is None or png.ndim != 2:
        raise IngestError(f"{where}: the compressedDepth PNG does not decode", field="data")
    if fmt.startswith("32FC1"):
        # inverse-depth quantisation: depth = depthQuantA / (value - depthQuantB), 0 = none
        qa, qb = np.frombuffer(raw[4:12], "<f4")
        v = png.astype(np.float32)
        with np.errstate(divide="ignore"):
            depth = np.where(v > 0, qa / (v - qb), np.nan).astype(np.float32)
        return depth, 1.0, frame_id
    return png.astype(np.uint16), 0.001, frame_id


def camera_info_from_msg(msg: Any) -> dict[str, Any]:
    """Fields of a ``sensor_msgs/CameraInfo`` for :class:`gesturedata.types.CameraInfo`."""
    k = msg.k if hasattr(msg, "k") else msg.K
    d = msg.d if hasattr(msg, "d") else msg.D
    return {
        "width": int(msg.width),
        "height": int(msg.height),
        "K": np.asarray(k, dtype=np.float64).reshape(3, 3).copy(),
        "D": np.asarray(d, dtype=np.float64).copy(),
        "distortion_model": str(msg.distortion_model),
        "frame_id": str(msg.header.frame_id),
    }


def joint_rows(
    msgs: Iterable[Any], *, where: str
) -> tuple[tuple[str, ...], npt.NDArray[np.float64]]:
    """Joint names of the first message and (T, J) float64 positions (NaN where absent)."""
    names: tuple[str, ...] | None = None
    col: dict[str, int] = {}
    rows: list[npt.NDArray[np.float64]] = []
    for msg in msgs:
        these = tuple(str(n) for n in msg.name)
        pos = np.asarray(msg.position, dtype=np.float64)
        if names is None:
            names = these
            col = {n: i for i, n in enumerate(names)}
        if len(pos) != len(these):
            raise IngestError(
                f"{where}: a JointState has {len(these)} names but {len(pos)} positions",
                field="position",
            )
        if these == names:
            rows.append(pos)
            continue
        row = np.full(len(names), np.nan)
        for n, v in zip(these, pos, strict=True):
            if n in col:
                row[col[n]] = v
        rows.append(row)
    if names is None:
        raise IngestError(f"{where}: no JointState messages", field="joint_states")
    return names, np.vstack(rows) if rows else np.zeros((0, len(names)))


def infer_robot(joints: Iterable[str]) -> str:
    """``"pepper"`` / ``"nao"`` from NAOqi joint names (Pepper has HipPitch and KneePitch, NAO
    has leg joints like LHipYawPitch), ``""`` when neither."""
    names = set(joints)
    if {"HipPitch", "KneePitch"} & names:
        return "pepper"
    if {"LHipYawPitch", "LKneePitch", "RKneePitch", "LAnklePitch"} & names:
        return "nao"
    return ""
