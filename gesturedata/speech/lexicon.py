# ruff: noqa: E501  (the lexicon is a table of joint values, one key frame a line)
"""The gesture lexicon of the text-driven system: templates as key frames in Pepper's joint space.

Each template is the stroke of one gesture lexeme: key poses (absolute joint values, radians;
hands 0 closed … 1 open) at normalised times in [0, 1], optionally a cycle of poses repeated as
often as the stroke's length and the style's frequency allow (waving, circling, rolling), and the
arms it uses (the head looks at them). Joints a pose does not name stay at :data:`REST`. The
lexicon is this module's own design and shares no pose with the FGD reference library
(:mod:`gesturedata.ingest.animations.library`), so that reference stays independent of the systems it
scores.

References
----------
Ng-Thow-Hing et al. (2010), "Synchronized gesture and speech production for humanoid robots",
section IV-D (gesture templates of few key points, hands held apart for size, waving for goodbye,
outward "erupt" motions, cyclic motions, pointing).
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["GESTURE_TYPES", "LEXICON", "REST", "Template"]

GESTURE_TYPES = ("none", "beat", "iconic", "metaphoric", "deictic", "emblem")
"""Gesture types in the seed's order of increasing expressivity (``none``: no gesture)."""

REST: dict[str, float] = {
    "HeadYaw": 0.0, "HeadPitch": -0.05,
    "LShoulderPitch": 1.45, "LShoulderRoll": 0.15, "LElbowYaw": -1.25, "LElbowRoll": -0.5,
    "LWristYaw": -0.1, "LHand": 0.35,
    "RShoulderPitch": 1.45, "RShoulderRoll": -0.15, "RElbowYaw": 1.25, "RElbowRoll": 0.5,
    "RWristYaw": 0.1, "RHand": 0.35,
}  # fmt: skip
"""Rest posture of the text-driven system (arms hanging, elbows a little bent)."""

_Pose = dict[str, float]


def _arm(side: str, sp: float, sr: float, ey: float, er: float, wy: float, hand: float) -> _Pose:
    """One arm's pose given for the LEFT arm's sign convention; ``side`` "R" mirrors it."""
    s = -1.0 if side == "R" else 1.0
    return {
        f"{side}ShoulderPitch": sp,
        f"{side}ShoulderRoll": s * sr,
        f"{side}ElbowYaw": s * ey,
        f"{side}ElbowRoll": s * er,
        f"{side}WristYaw": s * wy,
        f"{side}Hand": hand,
    }


def _both(sp: float, sr: float, ey: float, er: float, wy: float, hand: float) -> _Pose:
    return {**_arm("L", sp, sr, ey, er, wy, hand), **_arm("R", sp, sr, ey, er, wy, hand)}


@dataclass(frozen=True)
class Template:
    """One gesture lexeme's stroke.

    Attributes
    ----------
    name
        Lexeme name, e.g. ``"wave"``.
    gtype
        Gesture type (one of :data:`GESTURE_TYPES` but ``none``).
    hands
        ``"left"``, ``"right"`` or ``"both"``: the arms the gesture uses.
    keys
        (phase in [0, 1], pose) stroke key frames; the first is where the preparation leads.
    cycle
        Poses repeated between the first and the last key (empty: none).
    cycles_per_s
        Repetitions of ``cycle`` per second at frequency 1.
    min_stroke_s
        Shortest stroke, s (a stroke may run past its words when nothing follows).
    """

    name: str
    gtype: str
    hands: str
    keys: tuple[tuple[float, _Pose], ...]
    cycle: tuple[_Pose, ...] = field(default=())
    cycles_per_s: float = 0.0
    min_stroke_s: float = 0.5


# A lateral wave as a listener facing the robot sees it: the upper arm raised up and out to the
# side, the forearm upright, the open palm to the listener (+x), and the forearm swinging side to
# side about the elbow. With RElbowYaw at 0.4 rad the elbow's roll axis lies along the torso's x
# axis, so RElbowRoll (0.6 <-> 1.4 rad) moves the hand along y (about 14 cm) and hardly along x
# (checked through forward kinematics in tests/speech/test_wave.py).
_WAVE_UP = _arm("R", -1.1, 1.2, -0.4, -1.0, 0.3, 0.98)
_CIRCLE = tuple(
    _arm("R", sp, sr, -1.4, -0.5, -0.2, 0.7)
    for sp, sr in ((0.1, 0.6), (0.4, 0.9), (0.7, 0.6), (0.4, 0.3))
)

LEXICON: dict[str, Template] = {
    t.name: t
    for t in (
        Template(
            "wave", "emblem", "right",
            ((0.0, _WAVE_UP), (1.0, _WAVE_UP)),
            cycle=({**_WAVE_UP, "RElbowRoll": 0.6}, {**_WAVE_UP, "RElbowRoll": 1.4}),
            cycles_per_s=1.6, min_stroke_s=1.2,
        ),
        Template(
            "thanks", "emblem", "both",
            ((0.0, _both(0.75, 0.02, -0.9, -1.3, 0.0, 0.6)), (1.0, _both(0.85, 0.02, -0.9, -1.35, 0.0, 0.6))),
            min_stroke_s=0.8,
        ),
        Template(
            "stop", "emblem", "right",
            ((0.0, _arm("R", 0.1, 0.2, -1.0, -0.9, 1.5, 0.98)), (1.0, _arm("R", 0.05, 0.2, -1.0, -0.85, 1.5, 0.98))),
            min_stroke_s=0.7,
        ),
        Template(
            "apart", "iconic", "both",
            ((0.0, _both(0.35, 0.95, -1.7, -0.3, -0.9, 0.9)), (1.0, _both(0.3, 1.0, -1.7, -0.28, -0.9, 0.9))),
            min_stroke_s=0.6,
        ),
        Template(
            "close", "iconic", "both",
            ((0.0, _both(0.55, 0.02, -1.5, -1.2, -0.6, 0.3)), (1.0, _both(0.5, 0.02, -1.5, -1.25, -0.6, 0.25))),
        ),
        Template(
            "rise", "iconic", "both",
            ((0.0, _both(0.8, 0.3, -1.4, -0.7, -0.3, 0.8)), (1.0, _both(-0.25, 0.35, -1.4, -0.5, -0.3, 0.9))),
        ),
        Template(
            "orient_between", "iconic", "both",
            (
                (0.0, {**_arm("L", 0.6, 0.75, -1.3, -0.55, 0.0, 0.85), **_arm("R", 0.75, 0.05, -1.3, -1.25, 0.0, 0.7)}),
                (0.4, {**_arm("L", 0.55, 0.8, -1.3, -0.5, 0.0, 0.85), **_arm("R", 0.7, 0.05, -1.3, -1.2, 0.0, 0.7)}),
                (0.6, {**_arm("R", 0.6, 0.75, -1.3, -0.55, 0.0, 0.85), **_arm("L", 0.75, 0.05, -1.3, -1.25, 0.0, 0.7)}),
                (1.0, {**_arm("R", 0.55, 0.8, -1.3, -0.5, 0.0, 0.85), **_arm("L", 0.7, 0.05, -1.3, -1.2, 0.0, 0.7)}),
            ),
            min_stroke_s=1.0,
        ),
        Template(
            "erupt", "metaphoric", "both",
            ((0.0, _both(0.75, 0.02, -1.2, -1.1, -0.4, 0.2)), (1.0, _both(0.4, 0.85, -1.6, -0.35, -1.0, 0.95))),
        ),
        Template(
            "cyclic", "metaphoric", "right",
            ((0.0, _arm("R", 0.6, 0.2, -1.3, -0.9, -0.6, 0.7)), (1.0, _arm("R", 0.65, 0.2, -1.3, -0.9, -0.6, 0.7))),
            cycle=(_arm("R", 0.5, 0.25, -1.3, -1.3, 0.3, 0.7), _arm("R", 0.75, 0.15, -1.3, -0.8, -0.7, 0.7)),
            cycles_per_s=1.8, min_stroke_s=0.8,
        ),
        Template(
            "circle", "metaphoric", "right",
            ((0.0, _CIRCLE[0]), (1.0, _CIRCLE[0])), cycle=_CIRCLE[1:] + _CIRCLE[:1],
            cycles_per_s=0.8, min_stroke_s=1.0,
        ),
        Template(
            "offer", "metaphoric", "right",
            ((0.0, _arm("R", 0.55, 0.2, -2.0, -0.7, -1.3, 0.9)), (1.0, _arm("R", 0.5, 0.25, -2.0, -0.65, -1.3, 0.95))),
        ),
        Template(
            "weigh", "metaphoric", "both",
            (
                (0.0, {**_arm("L", 0.5, 0.4, -2.0, -0.7, -1.3, 0.9), **_arm("R", 0.9, 0.15, -2.0, -0.7, -1.3, 0.9)}),
                (1.0, {**_arm("L", 0.9, 0.15, -2.0, -0.7, -1.3, 0.9), **_arm("R", 0.5, 0.4, -2.0, -0.7, -1.3, 0.9)}),
            ),
            min_stroke_s=0.8,
        ),
        Template(
            "self", "deictic", "both",
            ((0.0, _both(0.8, 0.02, -0.6, -1.45, 0.0, 0.7)), (1.0, _both(0.85, 0.02, -0.6, -1.45, 0.0, 0.7))),
        ),
        Template(
            "you", "deictic", "right",
            ((0.0, _arm("R", 0.15, 0.05, -1.3, -0.1, 0.0, 0.95)), (1.0, _arm("R", 0.12, 0.05, -1.3, -0.1, 0.0, 0.95))),
        ),
        Template(
            "there", "deictic", "left",
            ((0.0, _arm("L", 0.35, 0.75, -1.0, -0.15, 0.0, 0.95)), (1.0, _arm("L", 0.3, 0.8, -1.0, -0.15, 0.0, 0.95))),
        ),
        Template(
            "here", "deictic", "both",
            ((0.0, _both(0.95, 0.25, -1.2, -0.35, -0.5, 0.8)), (1.0, _both(1.05, 0.25, -1.2, -0.3, -0.5, 0.8))),
        ),
        Template(
            "beat_right", "beat", "right",
            ((0.0, _arm("R", 1.0, 0.2, -1.4, -0.95, -0.3, 0.6)), (0.5, _arm("R", 1.18, 0.2, -1.4, -0.75, -0.3, 0.55)),
             (1.0, _arm("R", 1.02, 0.2, -1.4, -0.9, -0.3, 0.6))),
            min_stroke_s=0.35,
        ),
        Template(
            "beat_left", "beat", "left",
            ((0.0, _arm("L", 1.0, 0.2, -1.4, -0.95, -0.3, 0.6)), (0.5, _arm("L", 1.18, 0.2, -1.4, -0.75, -0.3, 0.55)),
             (1.0, _arm("L", 1.02, 0.2, -1.4, -0.9, -0.3, 0.6))),
            min_stroke_s=0.35,
        ),
        Template(
            "beat_both", "beat", "both",
            ((0.0, _both(1.0, 0.25, -1.4, -0.95, -0.3, 0.6)), (0.5, _both(1.18, 0.25, -1.4, -0.75, -0.3, 0.55)),
             (1.0, _both(1.02, 0.25, -1.4, -0.9, -0.3, 0.6))),
            min_stroke_s=0.35,
        ),
    )
}  # fmt: skip
