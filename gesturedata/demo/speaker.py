"""The synthetic speakers: seeded beat-gesture motion and its true 3-D keypoints.

A :class:`SpeakerMotion` is drawn once from a seed and then evaluated at any times: it gives the
joint-angle channels of :mod:`gesturedata.demo.skeleton` and the true BODY_25+HANDS keypoints in the
demo camera's optical frame (:mod:`gesturedata.demo.camera`). The demo files are written from these
keypoints, so tests can compare what a reader or a lifting stage recovers with the truth.

The speaker stands facing the camera, hands moving in the gesture space in front of the torso:
phrases of beats with one or both hands (strokes of 0.5-1 s), forearm rotations, hands opening and
closing, head nods on some strokes, slow head turns, and a small sway of the whole body.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from gesturedata.demo import _schedule as sch
from gesturedata.demo._seeds import stream_seed
from gesturedata.demo.camera import optical_from_world
from gesturedata.demo.skeleton import LAYOUT, Proportions, pose_points, rot_z
from gesturedata.errors import GestureDataError

F64 = npt.NDArray[np.float64]

__all__ = ["DEMO_SPEAKERS", "LAYOUT", "Passerby", "SpeakerMotion", "SpeakerProfile", "demo_speaker"]

_DEG = np.pi / 180.0
_SIDES = ("l", "r")


@dataclass(frozen=True)
class SpeakerProfile:
    """Who speaks and where.

    Parameters
    ----------
    name
        File stem of the recording (``speaker_a``...).
    body
        Body proportions.
    distance_m
        Distance of the speaker's pelvis from the camera along its optical axis, metres.
    lateral_m
        Offset to the camera's left (image left), metres.
    facing_deg
        Turn of the whole body away from facing the camera squarely (+ to the speaker's left).
    beat_interval_s
        Mean time between beat onsets (tempo).
    both_hands_p, right_hand_p
        Probabilities that a phrase is two-handed / right-handed only (else left only).
    """

    name: str
    body: Proportions
    distance_m: float = 2.0
    lateral_m: float = 0.0
    facing_deg: float = 0.0
    beat_interval_s: float = 0.8
    both_hands_p: float = 0.5
    right_hand_p: float = 0.3


DEMO_SPEAKERS: dict[str, SpeakerProfile] = {
    "speaker_a": SpeakerProfile("speaker_a", Proportions(1.75), 2.0, 0.0, 4.0, 0.80, 0.35, 0.55),
    "speaker_b": SpeakerProfile(
        "speaker_b",
        Proportions(1.62, shoulder_scale=0.92, arm_scale=1.04, hand_scale=0.95, hip_scale=1.1),
        2.15,
        -0.12,
        -6.0,
        0.65,
        0.3,
        0.6,
    ),
    "speaker_c": SpeakerProfile(
        "speaker_c",
        Proportions(1.86, shoulder_scale=1.06, arm_scale=0.98, hand_scale=1.05),
        2.3,
        0.10,
        0.0,
        0.95,
        0.4,
        0.5,
    ),
    "speaker_d": SpeakerProfile(
        "speaker_d",
        Proportions(1.68, shoulder_scale=0.97, arm_scale=1.02, hand_scale=0.98, hip_scale=1.04),
        2.1,
        -0.05,
        3.0,
        0.72,
        0.3,
        0.6,
    ),
}
"""The four demo speakers (different proportions, position, tempo and handedness; like most
people, each gestures more with the right hand than with the left)."""

# rest pose (arms hanging, hands relaxed) and the centre of the gesture space, degrees / closure
_REST = {
    "sh_flex": 4.0,
    "sh_abd": 7.0,
    "sh_rot": 8.0,
    "elbow": 12.0,
    "pron": 0.0,
    "wrist_flex": 5.0,
    "close": 0.35,
}
_SPACE = {
    "sh_flex": 28.0,
    "sh_abd": 14.0,
    "sh_rot": 28.0,
    "elbow": 82.0,
    "pron": -25.0,
    "wrist_flex": 0.0,
    "close": 0.25,
}
_SPREAD = {
    "sh_flex": 10.0,
    "sh_abd": 6.0,
    "sh_rot": 12.0,
    "elbow": 12.0,
    "pron": 30.0,
    "wrist_flex": 10.0,
    "close": 0.2,
}
# change of each channel at the bottom of a beat stroke (hand flicks down and opens a little)
_STROKE = {"sh_flex": -10.0, "elbow": -30.0, "wrist_flex": 16.0, "pron": 6.0, "close": -0.12}
_DRIFT = {"sh_flex": 5.0, "sh_abd": 3.0, "sh_rot": 8.0, "elbow": 7.0, "pron": 15.0}


def _unit(name: str, value: float) -> float:
    return value if name == "close" else value * _DEG


@dataclass(frozen=True, eq=False)
class SpeakerMotion:
    """Seeded beat-gesture motion of one speaker; evaluate it at any times.

    Build it with :meth:`draw` (or :func:`demo_speaker`); the same seed gives the same motion.

    Attributes
    ----------
    profile
        The speaker.
    duration_s
        Length of the talk, seconds; motion is defined on ``[0, duration_s)``.
    seed
        The seed it was drawn from.
    schedule
        Phrases and beats.
    """

    profile: SpeakerProfile
    duration_s: float
    seed: int
    schedule: sch.Schedule
    _phrase_pose: F64 = field(repr=False)  # (P, 2, C) offset of each phrase's pose from _SPACE
    _wobbles: dict[str, sch.Wobble] = field(repr=False)
    _head_keys: tuple[F64, F64] = field(repr=False)  # key times (s), yaw (rad)

    @classmethod
    def draw(cls, profile: SpeakerProfile, *, duration_s: float, seed: int) -> SpeakerMotion:
        """Draw a speaker's motion for ``duration_s`` seconds from ``seed``."""
        rng = np.random.default_rng(seed)
        schedule = sch.make_schedule(
            rng,
            duration_s,
            beat_interval_s=profile.beat_interval_s,
            both_hands_p=profile.both_hands_p,
            right_hand_p=profile.right_hand_p,
        )
        names = list(_SPACE)
        n_phr = len(schedule.phrase_start_s)
        spread = np.array([_SPREAD[n] for n in names])
        phrase_pose = rng.uniform(-1.0, 1.0, size=(n_phr, 2, len(names))) * spread
        wobbles = {
            f"{s}_{n}": sch.Wobble.draw(rng, _unit(n, a), (0.15, 0.45))
            for s in _SIDES
            for n, a in _DRIFT.items()
        }
        wobbles |= {
            "sway_x_m": sch.Wobble.draw(rng, 0.006, (0.05, 0.2)),
            "sway_y_m": sch.Wobble.draw(rng, 0.015, (0.05, 0.25)),
            "pelvis_yaw": sch.Wobble.draw(rng, 3.0 * _DEG, (0.03, 0.15)),
            "torso_pitch": sch.Wobble.draw(rng, 1.5 * _DEG, (0.05, 0.2)),
            "torso_roll": sch.Wobble.draw(rng, 1.5 * _DEG, (0.05, 0.2)),
            "head_pitch": sch.Wobble.draw(rng, 3.0 * _DEG, (0.1, 0.3)),
            "head_roll": sch.Wobble.draw(rng, 3.0 * _DEG, (0.05, 0.2)),
        }
        n_keys = int(duration_s / 1.5) + 3
        key_t = np.concatenate([[-1.0], np.cumsum(rng.uniform(1.5, 4.0, size=n_keys))])
        key_yaw = rng.normal(0.0, 12.0, size=key_t.shape) * _DEG
        key_yaw = np.clip(key_yaw, -30 * _DEG, 30 * _DEG)
        return cls(
            profile, float(duration_s), int(seed), schedule, phrase_pose, wobbles, (key_t, key_yaw)
        )

    def angles(self, times_s: F64) -> dict[str, F64]:
        """Joint-angle channels at ``times_s``.

        Parameters
        ----------
        times_s
            (T,) times in seconds from the start of the talk.

        Returns
        -------
        Channel name -> (T,) float64 (radians, metres for ``sway_*_m``, 0..1 for ``*_close``), as
        :func:`gesturedata.demo.skeleton.pose_points` takes them.
        """
        t = np.asarray(times_s, dtype=np.float64)
        env = sch.envelopes(self.schedule, t)  # (P, 2, T)
        raised = env.sum(axis=0)  # (2, T)
        strokes, nod = sch.pulses(self.schedule, t)  # (2, T), (T,)
        out: dict[str, F64] = {}
        for i, s in enumerate(_SIDES):
            for c, name in enumerate(_SPACE):
                rest, space = _unit(name, _REST[name]), _unit(name, _SPACE[name])
                offset = np.array([_unit(name, v) for v in self._phrase_pose[:, i, c]])
                curve = rest + raised[i] * (space - rest) + offset @ env[:, i, :]
                curve = curve + raised[i] * _unit(name, _STROKE.get(name, 0.0)) * strokes[i]
                if f"{s}_{name}" in self._wobbles:
                    curve = curve + raised[i] * self._wobbles[f"{s}_{name}"](t)
                out[f"{s}_{name}"] = curve
            out[f"{s}_close"] = np.clip(out[f"{s}_close"], 0.0, 1.0)
        for name in ("sway_x_m", "sway_y_m", "pelvis_yaw", "torso_roll", "head_roll"):
            out[name] = self._wobbles[name](t)
        gesturing = np.clip(raised.sum(axis=0), 0.0, 1.0)
        out["torso_pitch"] = (2.0 + 1.5 * gesturing) * _DEG + self._wobbles["torso_pitch"](t)
        out["head_pitch"] = 9.0 * _DEG * nod + self._wobbles["head_pitch"](t)
        out["head_yaw"] = _cosine_keys(t, *self._head_keys)
        out["l_knee"] = out["r_knee"] = np.full(t.shape, 3.0 * _DEG)
        return out

    def keypoints(self, times_s: F64) -> F64:
        """True BODY_25+HANDS keypoints at ``times_s``.

        Returns
        -------
        (T, 67, 3) float64 points in the camera optical frame (z forward, x right, y down), metres,
        in :data:`~gesturedata.demo.skeleton.LAYOUT` order (body, left hand, right hand).
        """
        body = pose_points(self.profile.body, self.angles(times_s))
        return _to_camera(
            body, self.profile.distance_m, self.profile.lateral_m, 180.0 + self.profile.facing_deg
        )


def _cosine_keys(t: F64, key_t: F64, key_v: F64) -> F64:
    """C1 interpolation through keyed values with cosine easing between neighbouring keys."""
    j = np.clip(np.searchsorted(key_t, t, side="right") - 1, 0, len(key_t) - 2)
    u = np.clip((t - key_t[j]) / (key_t[j + 1] - key_t[j]), 0.0, 1.0)
    w = 0.5 - 0.5 * np.cos(np.pi * u)
    out: F64 = key_v[j] + w * (key_v[j + 1] - key_v[j])
    return out


def _to_camera(points_body_m: F64, x_m: F64 | float, y_m: F64 | float, yaw_deg: F64 | float) -> F64:
    """Body-frame points of a person standing at world (x, y) turned by ``yaw_deg`` (180 faces the
    camera) -> optical frame."""
    t = points_body_m.shape[0]
    yaw = np.broadcast_to(np.asarray(yaw_deg, dtype=np.float64) * _DEG, (t,))
    root = np.stack(
        [
            np.broadcast_to(np.asarray(x_m, dtype=np.float64), (t,)),
            np.broadcast_to(np.asarray(y_m, dtype=np.float64), (t,)),
            np.zeros(t),
        ],
        axis=1,
    )
    world = root[:, None] + np.einsum(
        "tij,tkj->tki", rot_z(np.ascontiguousarray(yaw)), points_body_m
    )
    return optical_from_world(world)


_PASSERBY_BODY = Proportions(1.66, shoulder_scale=0.95)


@dataclass(frozen=True)
class Passerby:
    """A second person walking across the background, behind the speaker.

    Parameters
    ----------
    start_s
        When they enter (their pelvis at ``y_from_m``), seconds.
    duration_s
        How long the crossing takes, seconds.
    depth_m
        Distance from the camera along the optical axis, metres (behind the speaker).
    y_from_m, y_to_m
        World y (+ = camera's left, image left) where they enter and leave, metres.
    body
        Their proportions.
    """

    start_s: float
    duration_s: float
    depth_m: float = 3.05
    y_from_m: float = 1.6
    y_to_m: float = -1.6
    body: Proportions = _PASSERBY_BODY

    def visible(self, times_s: F64) -> npt.NDArray[np.bool_]:
        """(T,) bool: whether the walker is in the scene at ``times_s``."""
        t = np.asarray(times_s, dtype=np.float64)
        return (t >= self.start_s) & (t < self.start_s + self.duration_s)

    def keypoints(self, times_s: F64) -> F64:
        """(T, 67, 3) true keypoints in the optical frame, metres (meaningful where visible)."""
        t = np.asarray(times_s, dtype=np.float64)
        u = np.clip((t - self.start_s) / self.duration_s, 0.0, 1.0)
        y = self.y_from_m + u * (self.y_to_m - self.y_from_m)
        speed = abs(self.y_to_m - self.y_from_m) / self.duration_s
        phase = 2 * np.pi * t * speed / (0.75 * self.body.height_m)  # one stride ~0.75 x height
        swing = 22.0 * _DEG * np.sin(phase)
        ch = {
            "l_hip_flex": swing,
            "r_hip_flex": -swing,
            "l_knee": 20.0 * _DEG * (1 + np.cos(phase)) / 2,
            "r_knee": 20.0 * _DEG * (1 - np.cos(phase)) / 2,
            "l_sh_flex": -0.7 * swing,
            "r_sh_flex": 0.7 * swing,
            "l_sh_abd": np.full(t.shape, 6 * _DEG),
            "r_sh_abd": np.full(t.shape, 6 * _DEG),
            "l_elbow": np.full(t.shape, 20 * _DEG),
            "r_elbow": np.full(t.shape, 20 * _DEG),
            "l_close": np.full(t.shape, 0.4),
            "r_close": np.full(t.shape, 0.4),
            "head_yaw": np.full(t.shape, -25 * _DEG),  # glances toward the camera
        }
        heading = -90.0 if self.y_to_m < self.y_from_m else 90.0
        return _to_camera(pose_points(self.body, ch), self.depth_m, y, heading)


def demo_speaker(name: str, *, seed: int = 0, duration_s: float = 120.0) -> SpeakerMotion:
    """The motion of one demo speaker, exactly as :func:`gesturedata.demo.write_demo` writes it.

    Parameters
    ----------
    name
        ``"speaker_a"`` … ``"speaker_d"``.
    seed
        The ``write_demo`` seed.
    duration_s
        The ``write_demo`` duration, seconds.
    """
    if name not in DEMO_SPEAKERS:
        raise GestureDataError(
            f"no demo speaker {name!r}; the demo speakers are {', '.join(DEMO_SPEAKERS)}",
            field="name",
            value=name,
        )
    return SpeakerMotion.draw(
        DEMO_SPEAKERS[name], duration_s=duration_s, seed=stream_seed(seed, name, "motion")
    )
