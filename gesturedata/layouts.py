"""Keypoint layouts and their named points.

A layout is an ordered tuple of point names. Body and hand layouts combine with ``+``:
``"BODY_25+HANDS"`` is BODY_25's 25 points, then the left hand's 21 (``LHand.<name>``), then the
right hand's 21 (``RHand.<name>``) — 67 points. Names follow the body's side (the person's own
left), not the image side.
"""

from __future__ import annotations

from functools import cache

__all__ = [
    "BODY_25",
    "BONES",
    "COCO_18",
    "HAND_21",
    "KNOWN_LAYOUTS",
    "MEDIAPIPE_33",
    "bones",
    "index",
    "layout_points",
    "n_points",
]

BODY_25: tuple[str, ...] = (
    "Nose", "Neck", "RShoulder", "RElbow", "RWrist", "LShoulder", "LElbow", "LWrist", "MidHip",
    "RHip", "RKnee", "RAnkle", "LHip", "LKnee", "LAnkle", "REye", "LEye", "REar", "LEar",
    "LBigToe", "LSmallToe", "LHeel", "RBigToe", "RSmallToe", "RHeel",
)  # fmt: skip

COCO_18: tuple[str, ...] = (
    "Nose", "Neck", "RShoulder", "RElbow", "RWrist", "LShoulder", "LElbow", "LWrist", "RHip",
    "RKnee", "RAnkle", "LHip", "LKnee", "LAnkle", "LEye", "REye", "LEar", "REar",
)  # fmt: skip
"""COCO-18 in the order of ``hri_msgs/Skeleton2D`` (ROS4HRI): note LEye before REye."""

HAND_21: tuple[str, ...] = (
    "Wrist",
    "Thumb1", "Thumb2", "Thumb3", "ThumbTip",
    "Index1", "Index2", "Index3", "IndexTip",
    "Middle1", "Middle2", "Middle3", "MiddleTip",
    "Ring1", "Ring2", "Ring3", "RingTip",
    "Pinky1", "Pinky2", "Pinky3", "PinkyTip",
)  # fmt: skip
"""Shared by OpenPose and MediaPipe: 0 wrist, each finger knuckle to tip (tips 4, 8, 12, 16, 20)."""

MEDIAPIPE_33: tuple[str, ...] = (
    "Nose", "LEyeInner", "LEye", "LEyeOuter", "REyeInner", "REye", "REyeOuter", "LEar", "REar",
    "MouthL", "MouthR", "LShoulder", "RShoulder", "LElbow", "RElbow", "LWrist", "RWrist",
    "LPinky", "RPinky", "LIndex", "RIndex", "LThumb", "RThumb", "LHip", "RHip", "LKnee", "RKnee",
    "LAnkle", "RAnkle", "LHeel", "RHeel", "LFootIndex", "RFootIndex",
)  # fmt: skip

_BASE: dict[str, tuple[str, ...]] = {
    "BODY_25": BODY_25,
    "COCO_18": COCO_18,
    "MEDIAPIPE_33": MEDIAPIPE_33,
    "HAND_21": HAND_21,
}

KNOWN_LAYOUTS: tuple[str, ...] = (
    "BODY_25",
    "BODY_25+HANDS",
    "COCO_18",
    "MEDIAPIPE_33",
    "MEDIAPIPE_33+HANDS",
    "HAND_21",
)

_HAND_BONES: tuple[tuple[str, str], ...] = tuple(
    (a, b)
    for finger in ("Thumb", "Index", "Middle", "Ring", "Pinky")
    for a, b in zip(
        ("Wrist", f"{finger}1", f"{finger}2", f"{finger}3"),
        (f"{finger}1", f"{finger}2", f"{finger}3", f"{finger}Tip"),
        strict=True,
    )
)

_BODY_BONES: tuple[tuple[str, str], ...] = (
    ("Neck", "Nose"), ("Neck", "RShoulder"), ("RShoulder", "RElbow"), ("RElbow", "RWrist"),
    ("Neck", "LShoulder"), ("LShoulder", "LElbow"), ("LElbow", "LWrist"), ("Neck", "MidHip"),
    ("MidHip", "RHip"), ("RHip", "RKnee"), ("RKnee", "RAnkle"), ("MidHip", "LHip"),
    ("LHip", "LKnee"), ("LKnee", "LAnkle"), ("Nose", "REye"), ("REye", "REar"), ("Nose", "LEye"),
    ("LEye", "LEar"), ("LAnkle", "LBigToe"), ("LBigToe", "LSmallToe"), ("LAnkle", "LHeel"),
    ("RAnkle", "RBigToe"), ("RBigToe", "RSmallToe"), ("RAnkle", "RHeel"),
    # COCO has no MidHip: connect hips to the neck instead
    ("Neck", "RHip"), ("Neck", "LHip"),
    # MediaPipe
    ("LShoulder", "RShoulder"), ("LShoulder", "LHip"), ("RShoulder", "RHip"), ("LHip", "RHip"),
    ("LWrist", "LPinky"), ("LWrist", "LIndex"), ("LWrist", "LThumb"), ("RWrist", "RPinky"),
    ("RWrist", "RIndex"), ("RWrist", "RThumb"), ("Nose", "LEyeInner"), ("LEyeInner", "LEye"),
    ("LEye", "LEyeOuter"), ("LEyeOuter", "LEar"), ("Nose", "REyeInner"), ("REyeInner", "REye"),
    ("REye", "REyeOuter"), ("REyeOuter", "REar"), ("MouthL", "MouthR"), ("LAnkle", "LFootIndex"),
    ("RAnkle", "RFootIndex"),
)  # fmt: skip

BONES = _BODY_BONES
"""Candidate body bones by point name; :func:`bones` keeps those a layout has."""


@cache
def layout_points(layout: str) -> tuple[str, ...]:
    """Point names of a layout, in array order.

    Parameters
    ----------
    layout
        ``"BODY_25"``, ``"BODY_25+HANDS"``, ``"COCO_18"``, ``"MEDIAPIPE_33"``,
        ``"MEDIAPIPE_33+HANDS"`` or ``"HAND_21"``.

    Raises
    ------
    KeyError
        For an unknown layout name (callers turn it into a user-facing error).
    """
    base, _, extra = layout.partition("+")
    if base not in _BASE or extra not in ("", "HANDS") or (extra and base == "HAND_21"):
        raise KeyError(f"unknown keypoint layout {layout!r}; known: {', '.join(KNOWN_LAYOUTS)}")
    names = _BASE[base]
    if extra == "HANDS":
        names = (
            *names,
            *(f"LHand.{n}" for n in HAND_21),
            *(f"RHand.{n}" for n in HAND_21),
        )
    return names


def n_points(layout: str) -> int:
    """Number of points K of a layout."""
    return len(layout_points(layout))


def index(layout: str, name: str) -> int:
    """Array index of a named point in a layout (``KeyError`` when the layout lacks it)."""
    return _index_map(layout)[name]


@cache
def _index_map(layout: str) -> dict[str, int]:
    return {n: i for i, n in enumerate(layout_points(layout))}


@cache
def bones(layout: str) -> tuple[tuple[int, int], ...]:
    """Bones of a layout as pairs of point indices (body bones, then hand bones)."""
    idx = _index_map(layout)
    out = [(idx[a], idx[b]) for a, b in _BODY_BONES if a in idx and b in idx]
    for prefix in ("LHand.", "RHand.", ""):
        for a, b in _HAND_BONES:
            pa, pb = prefix + a, prefix + b
            if pa in idx and pb in idx:
                out.append((idx[pa], idx[pb]))
    # hands attached to the body's wrists
    for side in ("L", "R"):
        w, hw = f"{side}Wrist", f"{side}Hand.Wrist"
        if w in idx and hw in idx:
            out.append((idx[w], idx[hw]))
    return tuple(dict.fromkeys(out))
