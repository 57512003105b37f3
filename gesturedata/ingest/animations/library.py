"""The project's own library of designed robot gestures: the default FGD reference set.

The seed (Zabala et al., section 4.1) fits the FGD's Gaussian mixture on robot animations designed
by hand in Choregraphe, a source independent of the motion capture it evaluates. Fetched animations
may not be shipped with the project, so this module designs such a library itself: talking
gestures for Pepper (explaining, enumerating, pointing, shrugging, framing, negating, welcoming,
...) written as key poses, turned into Choregraphe ``.qianim`` files with smooth Bézier key curves,
and read back by the project's own ``.qianim`` reader. Variants differ in amplitude, tempo and
side, drawn from a seeded generator. It is independent of the human recordings and of every
evaluated system (the text-driven ``rules`` system keeps its own, different lexicon).

Point ``reports/report.toml`` (``[reference] animations``) at a folder of your own Choregraphe
files to use a real library instead.
"""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from gesturedata.util.files import atomic_dir

__all__ = ["GESTURES", "REST_POSE_DEG", "write_reference_library"]

# A relaxed talking pose (degrees; hands 0..1): upper arms down and slightly out, forearms forward.
REST_POSE_DEG: dict[str, float] = {
    "HeadYaw": 0.0, "HeadPitch": -5.0,
    "LShoulderPitch": 80.0, "LShoulderRoll": 10.0, "LElbowYaw": -70.0, "LElbowRoll": -40.0,
    "LWristYaw": -20.0, "LHand": 0.4,
    "RShoulderPitch": 80.0, "RShoulderRoll": -10.0, "RElbowYaw": 70.0, "RElbowRoll": 40.0,
    "RWristYaw": 20.0, "RHand": 0.4,
    "HipRoll": 0.0, "HipPitch": -2.0, "KneePitch": 0.0,
}  # fmt: skip

# Each gesture: key poses as (time in s, offsets from the rest pose for the LEFT-handed or
# symmetric version). Right-arm offsets are given explicitly where the gesture is symmetric.
_Pose = dict[str, float]
GESTURES: dict[str, list[tuple[float, _Pose]]] = {
    "explain_open": [
        (0.0, {}),
        (0.6, {"LShoulderPitch": -25, "RShoulderPitch": -25, "LElbowRoll": 10, "RElbowRoll": -10,
               "LHand": 0.5, "RHand": 0.5, "LWristYaw": -40, "RWristYaw": 40}),
        (1.2, {"LShoulderPitch": -20, "RShoulderPitch": -20, "LShoulderRoll": 15,
               "RShoulderRoll": -15, "LHand": 0.55, "RHand": 0.55}),
        (2.0, {}),
    ],
    "enumerate": [
        (0.0, {}),
        (0.5, {"LShoulderPitch": -30, "LElbowRoll": -20, "LHand": 0.6, "HeadYaw": 8}),
        (0.9, {"LShoulderPitch": -22, "LElbowRoll": -28, "LHand": 0.6}),
        (1.3, {"LShoulderPitch": -30, "LElbowRoll": -20, "LHand": 0.6, "HeadYaw": 5}),
        (1.7, {"LShoulderPitch": -22, "LElbowRoll": -28}),
        (2.4, {}),
    ],
    "point_side": [
        (0.0, {}),
        (0.7, {"LShoulderPitch": -45, "LShoulderRoll": 45, "LElbowRoll": 32, "LElbowYaw": -10,
               "LHand": 0.9, "HeadYaw": 25}),
        (1.6, {"LShoulderPitch": -42, "LShoulderRoll": 42, "LElbowRoll": 30, "LHand": 0.9,
               "HeadYaw": 22}),
        (2.3, {}),
    ],
    "you": [
        (0.0, {}),
        (0.5, {"RShoulderPitch": -40, "RElbowRoll": -25, "RElbowYaw": 20, "RHand": 0.7,
               "HeadPitch": 5}),
        (1.1, {"RShoulderPitch": -38, "RElbowRoll": -22, "RHand": 0.7}),
        (1.8, {}),
    ],
    "me": [
        (0.0, {}),
        (0.6, {"LShoulderPitch": -10, "LShoulderRoll": -5, "LElbowRoll": -40, "LElbowYaw": -20,
               "RShoulderPitch": -10, "RShoulderRoll": 5, "RElbowRoll": 40, "RElbowYaw": 20,
               "LHand": 0.2, "RHand": 0.2, "HeadPitch": 8}),
        (1.3, {"LShoulderPitch": -8, "LElbowRoll": -42, "RShoulderPitch": -8, "RElbowRoll": 42}),
        (2.0, {}),
    ],
    "shrug": [
        (0.0, {}),
        (0.5, {"LShoulderPitch": -15, "RShoulderPitch": -15, "LShoulderRoll": 20,
               "RShoulderRoll": -20, "LElbowYaw": -25, "RElbowYaw": 25, "LHand": 0.9,
               "RHand": 0.9, "HeadPitch": -8, "HeadYaw": -6}),
        (1.2, {"LShoulderPitch": -12, "RShoulderPitch": -12, "LShoulderRoll": 18,
               "RShoulderRoll": -18, "LHand": 0.9, "RHand": 0.9}),
        (1.9, {}),
    ],
    "frame_big": [
        (0.0, {}),
        (0.7, {"LShoulderPitch": -35, "RShoulderPitch": -35, "LShoulderRoll": 40,
               "RShoulderRoll": -40, "LElbowRoll": 20, "RElbowRoll": -20, "LHand": 0.8,
               "RHand": 0.8, "LWristYaw": -60, "RWristYaw": 60}),
        (1.5, {"LShoulderPitch": -32, "RShoulderPitch": -32, "LShoulderRoll": 44,
               "RShoulderRoll": -44, "LHand": 0.85, "RHand": 0.85}),
        (2.3, {}),
    ],
    "frame_small": [
        (0.0, {}),
        (0.6, {"LShoulderPitch": -30, "RShoulderPitch": -30, "LShoulderRoll": -5,
               "RShoulderRoll": 5, "LElbowRoll": -25, "RElbowRoll": 25, "LHand": 0.3,
               "RHand": 0.3}),
        (1.2, {"LShoulderPitch": -28, "RShoulderPitch": -28, "LHand": 0.25, "RHand": 0.25}),
        (1.9, {}),
    ],
    "negate": [
        (0.0, {}),
        (0.4, {"RShoulderPitch": -30, "RElbowRoll": -10, "RWristYaw": 50, "RHand": 0.9,
               "HeadYaw": 15}),
        (0.8, {"RShoulderPitch": -30, "RShoulderRoll": -20, "RWristYaw": 50, "RHand": 0.9,
               "HeadYaw": -15}),
        (1.2, {"RShoulderPitch": -30, "RShoulderRoll": 0, "RWristYaw": 50, "RHand": 0.9,
               "HeadYaw": 12}),
        (1.9, {}),
    ],
    "welcome": [
        (0.0, {}),
        (0.8, {"LShoulderPitch": -40, "RShoulderPitch": -40, "LShoulderRoll": 30,
               "RShoulderRoll": -30, "LElbowRoll": 25, "RElbowRoll": -25, "LElbowYaw": 30,
               "RElbowYaw": -30, "LHand": 0.95, "RHand": 0.95, "HeadPitch": -8}),
        (1.8, {"LShoulderPitch": -36, "RShoulderPitch": -36, "LShoulderRoll": 28,
               "RShoulderRoll": -28, "LHand": 0.95, "RHand": 0.95}),
        (2.6, {}),
    ],
    "think": [
        (0.0, {}),
        (0.8, {"RShoulderPitch": -25, "RShoulderRoll": 2, "RElbowRoll": 45, "RElbowYaw": 30,
               "RHand": 0.2, "HeadPitch": -10, "HeadYaw": -10}),
        (2.0, {"RShoulderPitch": -27, "RElbowRoll": 46, "RHand": 0.2, "HeadPitch": -12,
               "HeadYaw": -12}),
        (2.8, {}),
    ],
    "calm_down": [
        (0.0, {}),
        (0.5, {"LShoulderPitch": -20, "RShoulderPitch": -20, "LWristYaw": 70, "RWristYaw": -70,
               "LHand": 0.9, "RHand": 0.9}),
        (0.9, {"LShoulderPitch": -8, "RShoulderPitch": -8, "LWristYaw": 70, "RWristYaw": -70}),
        (1.3, {"LShoulderPitch": -20, "RShoulderPitch": -20, "LWristYaw": 70, "RWristYaw": -70}),
        (1.7, {"LShoulderPitch": -8, "RShoulderPitch": -8, "LWristYaw": 70, "RWristYaw": -70}),
        (2.4, {}),
    ],
    "nod_yes": [
        (0.0, {}),
        (0.3, {"HeadPitch": 15}),
        (0.6, {"HeadPitch": -3}),
        (0.9, {"HeadPitch": 14}),
        (1.4, {}),
    ],
    "look_around": [
        (0.0, {}),
        (0.8, {"HeadYaw": 35, "HeadPitch": -8}),
        (1.8, {"HeadYaw": -35, "HeadPitch": -6}),
        (2.6, {}),
    ],
    "emphasis_both": [
        (0.0, {}),
        (0.4, {"LShoulderPitch": -30, "RShoulderPitch": -30, "LHand": 0.7, "RHand": 0.7}),
        (0.7, {"LShoulderPitch": -5, "RShoulderPitch": -5, "LHand": 0.5, "RHand": 0.5,
               "HeadPitch": 8}),
        (1.3, {}),
    ],
    "present": [
        (0.0, {}),
        (0.7, {"RShoulderPitch": -35, "RShoulderRoll": -30, "RElbowRoll": -20, "RElbowYaw": -20,
               "RWristYaw": 70, "RHand": 0.95, "HeadYaw": -20}),
        (1.6, {"RShoulderPitch": -33, "RShoulderRoll": -28, "RWristYaw": 70, "RHand": 0.95,
               "HeadYaw": -18}),
        (2.3, {}),
    ],
    "count_fingers": [
        (0.0, {}),
        (0.5, {"LShoulderPitch": -30, "LElbowRoll": -30, "LHand": 0.2,
               "RShoulderPitch": -25, "RElbowRoll": 35, "RHand": 0.6, "RElbowYaw": 40}),
        (1.1, {"LShoulderPitch": -30, "LElbowRoll": -30, "LHand": 0.6,
               "RShoulderPitch": -25, "RElbowRoll": 35, "RHand": 0.6}),
        (1.7, {"LShoulderPitch": -30, "LElbowRoll": -30, "LHand": 0.9}),
        (2.4, {}),
    ],
    "far_away": [
        (0.0, {}),
        (0.9, {"LShoulderPitch": -70, "LShoulderRoll": 20, "LElbowRoll": 35, "LElbowYaw": -40,
               "LHand": 0.9, "HeadYaw": 15, "HeadPitch": -15}),
        (1.9, {"LShoulderPitch": -72, "LShoulderRoll": 22, "LElbowRoll": 34, "LHand": 0.9,
               "HeadYaw": 18, "HeadPitch": -15}),
        (2.8, {}),
    ],
    "hesitate": [
        (0.0, {}),
        (0.6, {"LShoulderPitch": -15, "LWristYaw": 40, "LHand": 0.6, "HeadYaw": 10,
               "HeadPitch": 5}),
        (1.0, {"LShoulderPitch": -15, "LWristYaw": -40, "LHand": 0.6}),
        (1.4, {"LShoulderPitch": -15, "LWristYaw": 40, "LHand": 0.6, "HeadYaw": -5}),
        (2.0, {}),
    ],
    "together": [
        (0.0, {}),
        (0.6, {"LShoulderPitch": -35, "RShoulderPitch": -35, "LShoulderRoll": 30,
               "RShoulderRoll": -30, "LHand": 0.8, "RHand": 0.8}),
        (1.3, {"LShoulderPitch": -30, "RShoulderPitch": -30, "LShoulderRoll": -5,
               "RShoulderRoll": 5, "LElbowRoll": -20, "RElbowRoll": 20, "LHand": 0.4,
               "RHand": 0.4}),
        (2.0, {}),
    ],
}  # fmt: skip

_FPS = 25  # Choregraphe's default animation frame rate
_MIRROR_SIGN = {
    "ShoulderPitch": 1.0,
    "ShoulderRoll": -1.0,
    "ElbowYaw": -1.0,
    "ElbowRoll": -1.0,
    "WristYaw": -1.0,
    "Hand": 1.0,
}
# Pepper's position limits (degrees; hands 0..1), to keep designed keys inside them.
_LIMITS_DEG: dict[str, tuple[float, float]] = {
    "HeadYaw": (-119.5, 119.5), "HeadPitch": (-40.5, 25.5),
    "LShoulderPitch": (-119.5, 119.5), "LShoulderRoll": (0.5, 89.5),
    "LElbowYaw": (-119.5, 119.5), "LElbowRoll": (-89.5, -0.5), "LWristYaw": (-104.5, 104.5),
    "RShoulderPitch": (-119.5, 119.5), "RShoulderRoll": (-89.5, -0.5),
    "RElbowYaw": (-119.5, 119.5), "RElbowRoll": (0.5, 89.5), "RWristYaw": (-104.5, 104.5),
    "LHand": (0.02, 0.98), "RHand": (0.02, 0.98),
    "HipRoll": (-29.5, 29.5), "HipPitch": (-59.5, 59.5), "KneePitch": (-29.5, 29.5),
}  # fmt: skip


def _mirror(pose: _Pose) -> _Pose:
    """Swap the arms of a pose (and the head's yaw), as the robot's mirror image."""
    out: _Pose = {}
    for name, value in pose.items():
        if name == "HeadYaw":
            out[name] = -value
        elif name[0] in "LR" and name[1:] in _MIRROR_SIGN:
            other = ("R" if name[0] == "L" else "L") + name[1:]
            out[other] = value * _MIRROR_SIGN[name[1:]]
        else:
            out[name] = value
    return out


def _keys_for_variant(
    keys: list[tuple[float, _Pose]], *, amplitude: float, tempo: float, mirror: bool
) -> dict[str, list[tuple[int, float]]]:
    """Per joint: (frame, value) keys of one gesture variant, absolute values, inside limits."""
    curves: dict[str, list[tuple[int, float]]] = {name: [] for name in REST_POSE_DEG}
    for time_s, offsets in keys:
        pose = _mirror(offsets) if mirror else offsets
        frame = round(time_s / tempo * _FPS)
        for name, rest in REST_POSE_DEG.items():
            scale = amplitude if not name.endswith("Hand") else 1.0
            value = rest + scale * pose.get(name, 0.0)
            lo, hi = _LIMITS_DEG[name]
            curves[name].append((frame, float(min(max(value, lo), hi))))
    return curves


def _auto_tangent(frames: list[int], values: list[float], i: int) -> tuple[float, float]:
    """Smooth 'bezier_auto'-like tangent at key i: flat at extrema and ends, else the neighbours'
    slope; returned as (frames, value units) per third of the neighbouring interval."""
    if i == 0 or i == len(frames) - 1:
        return 0.0, 0.0
    dv_prev = values[i] - values[i - 1]
    dv_next = values[i + 1] - values[i]
    if dv_prev * dv_next <= 0:
        return 0.0, 0.0
    slope = (values[i + 1] - values[i - 1]) / (frames[i + 1] - frames[i - 1])
    return 1.0, slope


def _qianim_text(curves: dict[str, list[tuple[int, float]]]) -> str:
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        '<Animation xmlns:editor="http://www.ald.softbankrobotics.com/animation/editor" '
        f'typeVersion="2.0" editor:fps="{_FPS}">',
    ]
    for actuator, keys in curves.items():
        unit = "dimensionless" if actuator.endswith("Hand") else "degree"
        lines.append(
            f'    <ActuatorCurve fps="{_FPS}" actuator={quoteattr(actuator)} mute="false" '
            f'unit="{unit}">'
        )
        frames = [f for f, _ in keys]
        values = [v for _, v in keys]
        for i, (frame, value) in enumerate(keys):
            lines.append(f'        <Key value="{value:.6f}" frame="{frame}">')
            _, slope = _auto_tangent(frames, values, i)
            if i > 0:
                dx = (frames[i - 1] - frame) / 3.0
                lines.append(
                    f'            <Tangent side="left" abscissaParam="{dx:.6f}" '
                    f'ordinateParam="{slope * dx:.6f}" editor:interpType="bezier_auto"/>'
                )
            if i < len(keys) - 1:
                dx = (frames[i + 1] - frame) / 3.0
                lines.append(
                    f'            <Tangent side="right" abscissaParam="{dx:.6f}" '
                    f'ordinateParam="{slope * dx:.6f}" editor:interpType="bezier_auto"/>'
                )
            lines.append("        </Key>")
        lines.append("    </ActuatorCurve>")
    lines.append("</Animation>")
    return "\n".join(lines) + "\n"


def write_reference_library(
    folder: str | Path, *, seed: int = 0, variants: int = 3, force: bool = True
) -> list[Path]:
    """Write the designed gesture library as Choregraphe ``.qianim`` files.

    Parameters
    ----------
    folder
        Output folder (written atomically; replaced when ``force``).
    seed
        Seed of the variant draws (amplitude in [0.7, 1.2], tempo in [0.8, 1.25], mirrored or not).
    variants
        Variants per designed gesture (the first is the design as written).

    Returns
    -------
    list of Path
        The files written, in name order.
    """
    rng = np.random.default_rng(seed)
    names: list[str] = []
    with atomic_dir(folder, force=force) as tmp:
        for gesture, keys in GESTURES.items():
            for v in range(variants):
                if v == 0:
                    amplitude, tempo, mirror = 1.0, 1.0, False
                else:
                    amplitude = float(rng.uniform(0.7, 1.2))
                    tempo = float(rng.uniform(0.8, 1.25))
                    mirror = bool(rng.integers(0, 2))
                curves = _keys_for_variant(keys, amplitude=amplitude, tempo=tempo, mirror=mirror)
                name = f"{gesture}_{v + 1:02d}.qianim"
                (tmp / name).write_text(_qianim_text(curves), encoding="utf-8")
                names.append(name)
    folder = Path(folder)
    return [folder / n for n in sorted(names)]
