"""The demo camera: one pinhole model shared by every demo file, and the scene around it.

The camera stands ``CAMERA_HEIGHT_M`` above the floor and looks horizontally at the speaker. Points
are expressed in its optical frame (z forward, x right, y down, metres), as RealSense drivers
publish them. Distortion is zero (``plumb_bob`` with five zero coefficients), so projection is
exactly ``u = fx x / z + cx``, ``v = fy y / z + cy``.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from gesturedata.types import CameraInfo

__all__ = [
    "CAMERA_FRAME",
    "CAMERA_HEIGHT_M",
    "CX",
    "CY",
    "FX",
    "FY",
    "HEIGHT",
    "WALL_DEPTH_M",
    "WIDTH",
    "camera_info",
    "camera_matrix",
    "optical_from_world",
    "project",
]

WIDTH = 320
"""Image width in pixels."""
HEIGHT = 240
"""Image height in pixels."""
FX = 300.0
"""Focal length along x in pixels."""
FY = 300.0
"""Focal length along y in pixels."""
CX = 159.5
"""Principal point x in pixels (image centre)."""
CY = 119.5
"""Principal point y in pixels (image centre)."""
CAMERA_FRAME = "camera_color_optical_frame"
"""``frame_id`` of every camera message (depth is aligned to colour)."""
CAMERA_HEIGHT_M = 1.25
"""Height of the optical centre above the floor, metres."""
WALL_DEPTH_M = 3.5
"""Distance of the background wall along the optical axis, metres."""


def camera_matrix() -> npt.NDArray[np.float64]:
    """The (3, 3) intrinsic matrix K in pixels."""
    return np.array([[FX, 0.0, CX], [0.0, FY, CY], [0.0, 0.0, 1.0]])


def camera_info() -> CameraInfo:
    """The demo intrinsics as the toolkit's :class:`~gesturedata.types.CameraInfo`."""
    return CameraInfo(
        width=WIDTH,
        height=HEIGHT,
        K=camera_matrix(),
        D=np.zeros(5),
        distortion_model="plumb_bob",
        frame_id=CAMERA_FRAME,
    )


def optical_from_world(points_world_m: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Express world points in the camera optical frame.

    Parameters
    ----------
    points_world_m
        (..., 3) points in the world frame (REP-103: X forward along the camera's view, Y left,
        Z up; origin on the floor below the camera), metres.

    Returns
    -------
    (..., 3) points in the optical frame (z forward, x right, y down), metres.
    """
    p = np.asarray(points_world_m, dtype=np.float64)
    return np.stack([-p[..., 1], CAMERA_HEIGHT_M - p[..., 2], p[..., 0]], axis=-1)


def project(points_optical_m: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Pinhole projection to pixels (no distortion).

    Parameters
    ----------
    points_optical_m
        (..., 3) points in the optical frame, metres; z must be positive.

    Returns
    -------
    (..., 2) pixel coordinates (u right, v down); pixel centres at integers.
    """
    p = np.asarray(points_optical_m, dtype=np.float64)
    z = p[..., 2]
    return np.stack([FX * p[..., 0] / z + CX, FY * p[..., 1] / z + CY], axis=-1)
