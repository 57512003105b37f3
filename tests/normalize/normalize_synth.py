"""Synthetic people for the normalisation and pipeline tests: a BODY_25+HANDS speaker."""

from __future__ import annotations

from typing import Any

import numpy as np

from gesturedata import layouts
from gesturedata.types import KeypointSequence, PeopleSequence, Provenance

LAYOUT = "BODY_25+HANDS"

# body frame: X forward, Y the person's left, Z up, origin neck (metres)
_REST = {
    "Neck": (0.0, 0.0, 0.0),
    "Nose": (0.09, 0.0, 0.17),
    "LEye": (0.07, 0.035, 0.21),
    "REye": (0.07, -0.035, 0.21),
    "LEar": (0.0, 0.07, 0.19),
    "REar": (0.0, -0.07, 0.19),
    "LShoulder": (0.0, 0.18, -0.02),
    "RShoulder": (0.0, -0.18, -0.02),
    "MidHip": (0.0, 0.0, -0.52),
    "LHip": (0.0, 0.1, -0.52),
    "RHip": (0.0, -0.1, -0.52),
    "LKnee": (0.02, 0.1, -0.95),
    "RKnee": (0.02, -0.1, -0.95),
    "LAnkle": (0.0, 0.1, -1.38),
    "RAnkle": (0.0, -0.1, -1.38),
}

# camera optical frame from body frame, for a person facing the camera:
# body X (forward) -> -z, body Y (left) -> +x (image right), body Z (up) -> -y
R_CAM_FROM_BODY = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]])


def body_motion(times: np.ndarray, *, freq_hz: float = 1.0, amp_rad: float = 0.6) -> np.ndarray:
    """(T, 67, 3) body-frame points of a speaker waving both forearms at ``freq_hz``."""
    pts = layouts.layout_points(LAYOUT)
    t = np.asarray(times, dtype=np.float64)
    out = np.full((t.size, len(pts), 3), np.nan)
    for name, p in _REST.items():
        out[:, layouts.index(LAYOUT, name)] = p
    phase = amp_rad * np.sin(2 * np.pi * freq_hz * t)
    for side, sgn in (("L", 1.0), ("R", -1.0)):
        sh = np.array(_REST[f"{side}Shoulder"])
        # upper arm hangs down and slightly out; forearm swings up/forward
        a = 0.25 + 0.2 * np.sin(2 * np.pi * freq_hz * t + (0.0 if side == "L" else 1.0))
        upper = np.stack([0.3 * np.sin(a), sgn * 0.25 * np.ones_like(t), -np.cos(a)], 1)
        upper /= np.linalg.norm(upper, axis=1, keepdims=True)
        elbow = sh + 0.28 * upper
        fa = 1.0 + phase
        fore = np.stack([np.sin(fa), sgn * 0.2 * np.ones_like(t), -np.cos(fa)], 1)
        fore /= np.linalg.norm(fore, axis=1, keepdims=True)
        wrist = elbow + 0.25 * fore
        out[:, layouts.index(LAYOUT, f"{side}Elbow")] = elbow
        out[:, layouts.index(LAYOUT, f"{side}Wrist")] = wrist
        base = layouts.index(LAYOUT, f"{side}Hand.Wrist")
        for j in range(21):
            finger, knuckle = divmod(max(j - 1, 0), 4)
            off = np.array([0.02 * (finger - 2), 0.0, -0.02 * (knuckle + 1) * (j > 0)])
            out[:, base + j] = wrist + 0.25 * fore * (j > 0) * 0.3 + off
    return out


def camera_from_body(
    body: np.ndarray, rotation: np.ndarray | None = None, translation: Any = (0.1, -0.2, 2.2)
) -> np.ndarray:
    """Body-frame points → camera optical frame (facing the camera, or a given rotation)."""
    r = R_CAM_FROM_BODY if rotation is None else rotation
    return body @ r.T + np.asarray(translation, dtype=np.float64)


def make_seq(
    points: np.ndarray,
    times: np.ndarray,
    *,
    space: str = "metric",
    frame_id: str = "camera_color_optical_frame",
    layout: str = LAYOUT,
    confidence: np.ndarray | None = None,
    image_size: tuple[int, int] | None = None,
) -> KeypointSequence:
    conf = (
        np.where(np.isnan(points).any(axis=2), 0.0, 0.9).astype(np.float32)
        if confidence is None
        else confidence.astype(np.float32)
    )
    return KeypointSequence(
        times=np.asarray(times, dtype=np.float64),
        start_ns=1_700_000_000_000_000_000,
        points=points.astype(np.float32),
        confidence=conf,
        layout=layout,
        space=space,  # type: ignore[arg-type]
        frame_id=frame_id,
        provenance=Provenance(file="synthetic"),
        image_size=image_size,
    )


def make_people(
    points: np.ndarray, times: np.ndarray, *, space: str = "pixel", image_size=(640, 480)
) -> PeopleSequence:
    """(T, P, K, D) slots → PeopleSequence with confidence 0.9 where present."""
    conf = np.where(np.isnan(points).any(axis=3), 0.0, 0.9).astype(np.float32)
    return PeopleSequence(
        times=np.asarray(times, dtype=np.float64),
        start_ns=0,
        points=points.astype(np.float32),
        confidence=conf,
        layout=LAYOUT,
        space=space,  # type: ignore[arg-type]
        frame_id="camera_color_optical_frame",
        provenance=Provenance(file="synthetic"),
        image_size=image_size,
    )
